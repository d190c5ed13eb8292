"""Text and music together: is the prompt still performed when a segment also follows a song?

    rows = prompts_on_songs(generator, songs_folder)
    print(prompts_on_songs_table(rows))

For every validation song (`amd_core.audio.validation`) and every class of `PROMPT_CLASSES`,
one of the adherence benchmark's paraphrased prompts (never a caption) is generated as one
6-s segment over the song's excerpt, with the music and beat guidance, and again from the
text alone. The kinematic probe (`amd_core.evaluation.probe`) says whether each performs its
prompt; the mixed segments' Beat Align Score is scored against the same segment shuffled in
2-s blocks, so "follows the text" and "follows the song" are measured on the same motion.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.motion_format import FPS

PROMPT_CLASSES = ("wave_both_hands", "raise_right_hand", "walk", "bow")
SEGMENT_FRAMES = 120


@dataclass(frozen=True)
class PromptOnSong:
    song: str
    expected: str
    prompt: str
    with_music: str      # what the probe read with the music under the prompt
    text_only: str       # ... and from the prompt alone
    bas: float           # the mixed segment against the song's beats
    bas_shuffled: float


def held_out_prompts(classes=PROMPT_CLASSES) -> dict[str, list[str]]:
    """The adherence benchmark's paraphrases of `classes`."""
    from amd_core.evaluation.adherence import load_prompts

    prompts = load_prompts()
    missing = [c for c in classes if c not in prompts]
    if missing:
        raise InvalidInputError(f"the adherence prompts have no class {missing[0]!r}")
    return {c: list(prompts[c]) for c in classes}


def prompts_on_songs(generator, songs_folder: str | Path, seed: int = 0,
                     log: Callable[[str], None] | None = None, songs=None) -> list[PromptOnSong]:
    """Every class of PROMPT_CLASSES on every song found in `songs_folder` (`songs`: the manifest)."""
    from amd_core.audio.beats import beat_align_score, motion_beats
    from amd_core.audio.features import music_features
    from amd_core.audio.loading import load_audio
    from amd_core.audio.validation import songs_present
    from amd_core.evaluation.music import require_music_model
    from amd_core.evaluation.probe import probe
    from amd_core.evaluation.real_songs import shuffled_score
    from amd_core.features import features_to_joints
    from amd_core.generation.requests import SegmentRequest, SegmentResult

    require_music_model(generator)
    found = songs_present(songs_folder, songs)
    prompts = held_out_prompts()

    def generate(request):
        return next(r for r in generator.generate_segment(request) if isinstance(r, SegmentResult))

    rows = []
    for number, (song, path) in enumerate(found):
        excerpt = load_audio(path).excerpt(song.start_seconds, SEGMENT_FRAMES / FPS)
        analysis = music_features(excerpt, FPS, SEGMENT_FRAMES)
        beats = tuple(int(b) for b in analysis.beat_frames)
        for expected, paraphrases in prompts.items():
            prompt = paraphrases[number % len(paraphrases)]
            mixed = generate(SegmentRequest(prompt, SEGMENT_FRAMES, seed, music=analysis.features, beats=beats,
                                            beat_guidance=True))
            alone = generate(SegmentRequest(prompt, SEGMENT_FRAMES, seed))
            joints = features_to_joints(mixed.features)
            rng = np.random.default_rng(seed)
            row = PromptOnSong(song.id, expected, prompt, probe(joints).label,
                               probe(features_to_joints(alone.features)).label,
                               beat_align_score(np.asarray(beats), motion_beats(joints)),
                               shuffled_score(np.asarray(beats), joints, rng))
            rows.append(row)
            if log is not None:
                log(f"{song.id} / {prompt!r}: with music {row.with_music}, text only {row.text_only}, BAS {row.bas:.3f}")
    return rows


def prompts_on_songs_table(rows: list[PromptOnSong]) -> str:
    from amd_core.evaluation.probe import kind_of

    lines = ["Prompts on real songs (one 6-s segment per song and class, beat guidance on; the probe's reading)",
             "| class | with music: performed | text only: performed | same kind with music | BAS | BAS shuffled |",
             "| --- | --- | --- | --- | --- | --- |"]
    for expected in dict.fromkeys(r.expected for r in rows):
        chosen = [r for r in rows if r.expected == expected]
        n = len(chosen)
        lines.append(
            f"| {expected} | {sum(r.with_music == expected for r in chosen)}/{n} "
            f"| {sum(r.text_only == expected for r in chosen)}/{n} "
            f"| {sum(kind_of(r.with_music) == kind_of(expected) for r in chosen)}/{n} "
            f"| {np.mean([r.bas for r in chosen]):.3f} | {np.mean([r.bas_shuffled for r in chosen]):.3f} |")
    n = len(rows)
    lines.append(f"all: performed {sum(r.with_music == r.expected for r in rows)}/{n} with music, "
                 f"{sum(r.text_only == r.expected for r in rows)}/{n} from the text alone; "
                 f"BAS {np.mean([r.bas for r in rows]):.3f} against {np.mean([r.bas_shuffled for r in rows]):.3f} shuffled")
    return "\n".join(lines)
