"""How well dances follow real recorded songs: the validation set of `amd_core.audio.validation`.

    rows = evaluate_real_songs(generator, songs_folder, real_dances=real_dance_clips(BANDAI))
    print(real_songs_table(rows))

Per song (its manifest excerpt): a music-only dance, its Beat Align Score (Bailando's:
librosa's beats against the local minima of the smoothed mean joint speed), the same dance
shuffled in blocks of 2 s (ten shuffles: how often it moves is kept, when is broken) and the
ratio of the two, with and without beat guidance (`amd_core.generation.beat_guidance`).

The real dance floor: no real dance danced to these songs is at hand, so the floor is real
captured dance (the Bandai dance clips) played under each song, music it was not danced to:
the score real human dance rhythm reaches by chance. A dance that follows the song should be
clearly above it. The same clips are the reference of FID_k and FID_g (Bailando's kinetic and
geometric features): the generated dances and the real ones cut into 5-s windows, so the few
songs still give a set of motions to compare (`dance_fids`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from amd_core.audio.beats import beat_align_score, motion_beats
from amd_core.errors import InvalidInputError
from amd_core.evaluation.music import shuffled_in_time

from amd_core.motion_format import FPS

SHUFFLE_BLOCK_SECONDS = 2.0
SHUFFLES = 10
FID_WINDOW_SECONDS = 5.0


@dataclass(frozen=True)
class SongScore:
    song: str
    genre: str
    tempo_bpm: float
    beats: int
    beat_guidance: bool
    bas: float
    bas_shuffled: float
    real_dance_floor: float | None  # real dance not danced to this song, None without clips
    seconds: float                  # generation wall time
    joints: np.ndarray | None = field(default=None, repr=False, compare=False)  # the dance, for FIDs

    @property
    def ratio(self) -> float:
        return self.bas / self.bas_shuffled if self.bas_shuffled > 0 else float("inf")

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "joints"} | {"ratio": self.ratio}


def shuffled_score(beats: np.ndarray, joints: np.ndarray, rng: np.random.Generator) -> float:
    """Mean Beat Align Score of `joints` shuffled in 2-s blocks, over SHUFFLES shuffles."""
    block = int(round(SHUFFLE_BLOCK_SECONDS * FPS))
    return float(np.mean([beat_align_score(beats, motion_beats(shuffled_in_time(joints, rng, block)))
                          for _ in range(SHUFFLES)]))


def real_dance_clips(bandai_folder: str | Path) -> list[np.ndarray]:
    """The Bandai dance clips as SMPL-22 joints at 20 fps (the floor's real dances)."""
    from amd_core.data.bandai import find_clips, load_joints

    clips, _ = find_clips(Path(bandai_folder))
    dances = [load_joints(clip) for clip in clips if "dance" in clip.content]
    if not dances:
        raise InvalidInputError(f"{bandai_folder} holds no Bandai dance clip (content 'dance-...')")
    return dances


def real_dance_floor(beats: np.ndarray, frames: int, dances: Sequence[np.ndarray]) -> float:
    """Mean Beat Align Score of real dances (tiled or cut to `frames`) under these beats."""
    scores = []
    for joints in dances:
        repeats = -(-frames // len(joints))
        tiled = np.concatenate([joints] * repeats)[:frames]
        scores.append(beat_align_score(beats, motion_beats(tiled)))
    return float(np.mean(scores))


def evaluate_real_songs(
    generator,
    songs_folder: str | Path,
    guidance_choices: Sequence[bool] = (False, True),
    real_dances: Sequence[np.ndarray] | None = None,
    seed: int = 0,
    log: Callable[[str], None] | None = None,
) -> list[SongScore]:
    """A music-only dance to every validation song found in `songs_folder`, scored."""
    import time

    from amd_core.audio.loading import load_audio
    from amd_core.audio.validation import songs_present
    from amd_core.evaluation.music import require_music_model
    from amd_core.generation.dance import dance_requests
    from amd_core.generation.requests import SegmentResult
    from amd_core.generation.stitching import stitch

    require_music_model(generator)
    found = songs_present(songs_folder)
    rows = []
    for song, path in found:
        audio = load_audio(path)
        for guided in guidance_choices:
            requests, music = dance_requests(audio, song.start_seconds, song.seconds, seed=seed, beat_guidance=guided)
            started = time.perf_counter()
            results = [r for r in generator.generate_timeline(requests) if isinstance(r, SegmentResult)]
            seconds = time.perf_counter() - started
            joints = stitch(results).joints
            beats = np.asarray(music.beat_frames)
            rng = np.random.default_rng(seed)
            floor = real_dance_floor(beats, len(joints), real_dances) if real_dances else None
            row = SongScore(song.id, song.genre, music.tempo_bpm, len(beats), guided,
                            beat_align_score(beats, motion_beats(joints)), shuffled_score(beats, joints, rng),
                            floor, seconds, joints)
            rows.append(row)
            if log is not None:
                log(f"{song.id} (beat guidance {'on' if guided else 'off'}): BAS {row.bas:.3f}, "
                    f"shuffled {row.bas_shuffled:.3f}")
    return rows


def motion_windows(motions: Sequence[np.ndarray], seconds: float = FID_WINDOW_SECONDS) -> list[np.ndarray]:
    """Every motion (F, 22, 3) cut into back-to-back windows of `seconds` (a shorter rest is dropped)."""
    size = int(round(seconds * FPS))
    return [m[k:k + size] for m in motions for k in range(0, len(m) - size + 1, size)]


def dance_fids(rows: Sequence[SongScore], real_dances: Sequence[np.ndarray]) -> dict[bool, tuple[float, float]]:
    """(FID_k, FID_g) of the dances of each beat-guidance setting against the real dance clips."""
    from amd_core.evaluation.music import geometric_features, kinetic_features, scaled_fid

    real = motion_windows(real_dances)
    if len(real) < 2:
        raise InvalidInputError("the real dance clips give fewer than two 5-s windows: FIDs need more")
    real_k = np.stack([kinetic_features(w) for w in real])
    real_g = np.stack([geometric_features(w) for w in real])
    fids = {}
    for guided in sorted({r.beat_guidance for r in rows}):
        windows = motion_windows([r.joints for r in rows if r.beat_guidance == guided and r.joints is not None])
        if len(windows) < 2:
            continue
        fids[guided] = (scaled_fid(real_k, np.stack([kinetic_features(w) for w in windows])),
                        scaled_fid(real_g, np.stack([geometric_features(w) for w in windows])))
    return fids


def real_songs_table(rows: Sequence[SongScore], fids: dict[bool, tuple[float, float]] | None = None) -> str:
    lines = ["Real songs (validation set; shuffled: 2-s blocks, 10 shuffles; real dance floor: Bandai dance "
             "clips under the song, not danced to it)",
             "| song | genre | bpm | beats | beat guidance | BAS | BAS shuffled | ratio | real dance floor | s |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        floor = f"{r.real_dance_floor:.3f}" if r.real_dance_floor is not None else "-"
        lines.append(f"| {r.song} | {r.genre} | {r.tempo_bpm:.0f} | {r.beats} | {'on' if r.beat_guidance else 'off'} "
                     f"| {r.bas:.3f} | {r.bas_shuffled:.3f} | {r.ratio:.2f} | {floor} | {r.seconds:.1f} |")
    for guided in sorted({r.beat_guidance for r in rows}):
        chosen = [r for r in rows if r.beat_guidance == guided]
        met = sum(r.bas >= 0.25 and r.ratio >= 1.3 for r in chosen)
        fid = ""
        if fids and guided in fids:
            fid = f"; FID_k {fids[guided][0]:.1f}, FID_g {fids[guided][1]:.2f} against the real dance clips (5-s windows)"
        lines.append(f"beat guidance {'on' if guided else 'off'}: mean BAS {np.mean([r.bas for r in chosen]):.3f}, "
                     f"{met} of {len(chosen)} songs at BAS >= 0.25 and >= 1.3x shuffled{fid}")
    return "\n".join(lines)
