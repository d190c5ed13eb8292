"""The song under a timeline: its samples, analysis and waveform, on the motion's frame axis.

    track = SongAnalysis.load("song.mp3")              # features at 20 fps over the whole song
    track.features_for(start_frame=120, frames=100)    # (100, 438) under one segment
    track.beats_between(120, 220)                      # beat frames inside that segment
    lows, highs = track.envelope(bins=800)             # min/max per bin, for a waveform lane

Frame k here is k / fps seconds into the song; where the song starts on the timeline (its
offset on the audio lane, `Settings.audio_offset`) is the caller's to add. Everything here is plain numpy: the studio draws and plays it, the generator
takes its features.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.audio.features import MusicAnalysis, music_features
from amd_core.audio.loading import Audio, load_audio
from amd_core.errors import InvalidInputError

from amd_core.motion_format import FPS


@dataclass(frozen=True, eq=False)
class SongAnalysis:
    audio: Audio
    analysis: MusicAnalysis
    path: str

    @classmethod
    def load(cls, path: str | Path, fps: float = FPS) -> "SongAnalysis":
        audio = load_audio(path)
        return cls.of(audio, str(path), fps)

    @classmethod
    def of(cls, audio: Audio, path: str = "", fps: float = FPS) -> "SongAnalysis":
        return cls(audio, music_features(audio, fps), path or audio.source)

    @property
    def fps(self) -> float:
        return self.analysis.fps

    @property
    def frames(self) -> int:
        return int(self.analysis.features.shape[0])

    @property
    def seconds(self) -> float:
        return self.audio.seconds

    @property
    def beat_frames(self) -> np.ndarray:
        return self.analysis.beat_frames

    @property
    def tempo_bpm(self) -> float:
        return self.analysis.tempo_bpm

    def covers(self, start_frame: int, frames: int) -> bool:
        return start_frame >= 0 and start_frame + frames <= self.frames

    def features_for(self, start_frame: int, frames: int) -> np.ndarray:
        """(frames, 438) music features under frames start..start+frames of the timeline."""
        if start_frame < 0:
            raise InvalidInputError(
                f"a segment at frames {start_frame}..{start_frame + frames} of the song starts "
                f"{-start_frame / self.fps:.1f} s before the song does: move the song earlier on the audio lane "
                "(Shift+drag it) or turn 'follow music' off for that segment")
        if not self.covers(start_frame, frames):
            raise InvalidInputError(
                f"the song is {self.seconds:.1f} s long ({self.frames} frames); a segment at frames "
                f"{start_frame}..{start_frame + frames} runs past its end: shorten the timeline or use a longer song")
        return self.analysis.features[start_frame:start_frame + frames]

    def beats_between(self, start_frame: int, end_frame: int) -> np.ndarray:
        """Beat frames in [start, end), relative to `start_frame`."""
        beats = self.beat_frames
        return beats[(beats >= start_frame) & (beats < end_frame)] - start_frame

    def envelope(self, bins: int) -> tuple[np.ndarray, np.ndarray]:
        """Per-bin minimum and maximum of the samples over the whole song (bins >= 1)."""
        if bins < 1:
            raise InvalidInputError(f"the waveform needs at least one bin, got {bins}")
        samples = self.audio.samples
        edges = np.linspace(0, len(samples), bins + 1).astype(np.int64)
        edges[1:] = np.maximum(edges[1:], edges[:-1] + 1)
        edges = np.minimum(edges, len(samples))
        starts = np.minimum(edges[:-1], len(samples) - 1)
        lows = np.minimum.reduceat(samples, starts)
        highs = np.maximum.reduceat(samples, starts)
        return lows.astype(np.float32), highs.astype(np.float32)
