"""A dance to a song: the song cut into consecutive music segments, generated one after another.

    requests, music = dance_requests("song.mp3", start=30.0, seconds=20.0)
    results = [r for r in generator.generate_timeline(requests) if isinstance(r, SegmentResult)]
    motion = stitch(results)                  # frame k of motion.joints is music.features row k
    score = dance_beat_align_score(motion.joints, music)

The excerpt's 438-d features are computed once over its whole length (so no segment sees a
cut-off analysis window at its edges) and cut into segments of about `segment_seconds`
(never shorter than the model's 2 s minimum). Each segment is conditioned on its music and on
the previous segment's motion, so the dance runs the length of the song. `prompts` may steer
the segments too: one prompt for all, one per segment, or None for music alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from amd_core.audio.loading import Audio
from amd_core.errors import InvalidInputError
from amd_core.generation.requests import SegmentRequest
from amd_core.motion_format import FPS, MAX_FRAMES, MIN_FRAMES
DEFAULT_SEGMENT_SECONDS = 6.0

if TYPE_CHECKING:
    from amd_core.audio.features import MusicAnalysis


@dataclass(frozen=True, eq=False)
class DanceMusic:
    """The excerpt's analysis: features (N, 438), beats (frame indices), tempo, segment starts."""

    features: np.ndarray
    beat_frames: np.ndarray
    tempo_bpm: float
    segment_starts: tuple[int, ...]


def segment_lengths(frames: int, segment_frames: int) -> list[int]:
    """Lengths in MIN_FRAMES..MAX_FRAMES summing to `frames`, each near `segment_frames`."""
    if frames < MIN_FRAMES:
        raise InvalidInputError(
            f"the excerpt is {frames / FPS:.2f} s long; a dance needs at least {MIN_FRAMES / FPS:.0f} s of music")
    count = max(1, int(round(frames / segment_frames)))
    count = max(count, -(-frames // MAX_FRAMES))
    count = min(count, frames // MIN_FRAMES)
    base, extra = divmod(frames, count)
    return [base + (1 if i < extra else 0) for i in range(count)]


def dance_requests(
    song,
    start: float = 0.0,
    seconds: float | None = None,
    prompts: Sequence[str] | None = None,
    seed: int = 0,
    segment_seconds: float = DEFAULT_SEGMENT_SECONDS,
    beat_guidance: bool | None = None,
) -> tuple[list[SegmentRequest], DanceMusic]:
    """The segment requests of a dance to `song` (a path or an `Audio`), and its music.

    Each request carries the beats under it; `beat_guidance` (None: the generator's choice)
    says whether the sampler steers the motion's beats onto them."""
    from amd_core.audio.features import music_features

    plan = DancePlan.of(song, start, seconds, prompts, segment_seconds)
    return plan.requests(music_features(plan.excerpt, FPS, plan.frames), seed, beat_guidance)


@dataclass(frozen=True, eq=False)
class DancePlan:
    """A dance's excerpt, segment lengths and texts, checked before its music is analysed (the
    analysis takes seconds; `amd generate` runs it while the model loads)."""

    excerpt: Audio
    lengths: tuple[int, ...]
    texts: tuple[str, ...]

    @property
    def frames(self) -> int:
        return sum(self.lengths)

    @classmethod
    def of(cls, song, start: float = 0.0, seconds: float | None = None, prompts: Sequence[str] | None = None,
           segment_seconds: float = DEFAULT_SEGMENT_SECONDS) -> "DancePlan":
        from amd_core.audio.loading import load_audio

        audio = song if isinstance(song, Audio) else load_audio(Path(song))
        if start < 0:
            raise InvalidInputError(f"--start must be >= 0 seconds, got {start}")
        if seconds is not None and seconds <= 0:
            raise InvalidInputError(f"--seconds must be positive, got {seconds}")
        excerpt = audio.excerpt(start, seconds)
        lengths = segment_lengths(int(round(excerpt.seconds * FPS)), int(round(segment_seconds * FPS)))
        if prompts is None or len(prompts) == 0:
            texts = [""] * len(lengths)
        elif len(prompts) == 1:
            texts = list(prompts) * len(lengths)
        elif len(prompts) == len(lengths):
            texts = list(prompts)
        else:
            raise InvalidInputError(
                f"the dance has {len(lengths)} segments of about {segment_seconds:g} s; give one prompt for all, "
                f"one per segment ({len(lengths)}), or none, not {len(prompts)}")
        return cls(excerpt, tuple(lengths), tuple(texts))

    def requests(self, analysis: MusicAnalysis, seed: int = 0, beat_guidance: bool | None = None
                 ) -> tuple[list[SegmentRequest], DanceMusic]:
        """One request per segment, with the music and the beats under it, from the excerpt's analysis."""
        starts = np.concatenate([[0], np.cumsum(self.lengths)[:-1]]).astype(int)
        beats = np.asarray(analysis.beat_frames)
        requests = [SegmentRequest(text, None, seed + i, music=analysis.features[s:s + n],
                                   beats=tuple(beats[(beats >= s) & (beats < s + n)] - s),
                                   beat_guidance=beat_guidance)
                    for i, (text, s, n) in enumerate(zip(self.texts, starts, self.lengths))]
        music = DanceMusic(analysis.features, analysis.beat_frames, analysis.tempo_bpm, tuple(int(s) for s in starts))
        return requests, music


def dance_beat_align_score(joints: np.ndarray, music: DanceMusic) -> float:
    """Beat Align Score of a dance (joints (N, 22, 3), N = music rows) against its music's beats."""
    from amd_core.audio.beats import beat_align_score, motion_beats

    return beat_align_score(music.beat_frames, motion_beats(joints))
