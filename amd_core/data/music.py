"""Music-dance training pairs made from a dataset's own rhythmic motion and synthesised music.

There is no paired music-dance data among the sources, so pairs are made the other way round
(see `amd_core.audio.synthesis`): for every rhythmic motion of a HumanML3D-format folder
(walks, runs, dashes, waves, raised hands, dances, chosen by the clip's content label or, for
folders without one, by its captions) find its kinematic beats, synthesise several tracks
whose beats land on them, each with its own seeded timbre, meter, key and pulse (every
kinematic beat, or every other one: half time), and compute the 438-d music features of each
track at the motion's 20 fps, one row per feature row of the motion. Written into the folder:

    music_features/NAME__sK.npy   (rows, 438) float32, row k under motion feature row k
    music/NAME__sK.wav            the track, when asked for (to listen to what the model hears)
    music.jsonl                   one line per track: motion, seed, split, tempo_bpm, rows,
                                  beats (their feature-row indices), pulse ("full" or "half")
    MusicMean.npy, MusicStd.npy   statistics of the training split's music features

Transition motions (`A__B`, two clips joined) are included when both clips are rhythmic,
so consecutive pairs of `pairs.jsonl` get music that runs across their seam.
"""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import FileFormatError, InvalidInputError

from amd_core.motion_format import FPS, MUSIC_DIM
MUSIC_FILE = "music.jsonl"
FEATURES_FOLDER = "music_features"
AUDIO_FOLDER = "music"

# Content labels of the Bandai-Namco data whose motion has a steady kinematic pulse.
RHYTHMIC_CONTENTS = frozenset({
    "walk", "walk-back", "walk-left", "walk-right", "walk-turn-left", "walk-turn-right", "run", "dash",
    "wave-both-hands", "wave-left-hand", "wave-right-hand", "raise-up-both-hands", "raise-up-left-hand",
    "raise-up-right-hand", "dance-short", "byebye",
})
# For folders without content labels: caption words of rhythmic motion.
RHYTHMIC_WORDS = re.compile(r"\b(walk\w*|run\w*|jog\w*|dash\w*|march\w*|wav\w*|danc\w*|jump\w*|hop\w*|"
                            r"skip\w*|stomp\w*|clap\w*|sway\w*|bounc\w*|raises?\b|raising)")
_BANDAI_NAME = re.compile(r"^dataset-\d+_(?P<content>[a-z-]+)_[a-z-]+_\d+$")


@dataclass(frozen=True)
class MusicTrack:
    """One synthesised track under one motion of the folder (a line of music.jsonl)."""

    motion: str
    seed: int
    split: str
    tempo_bpm: float
    rows: int
    beats: tuple[int, ...]
    pulse: str

    @property
    def name(self) -> str:
        return f"{self.motion}__s{self.seed}"

    def to_json(self) -> dict:
        return {"motion": self.motion, "seed": self.seed, "split": self.split, "tempo_bpm": round(self.tempo_bpm, 2),
                "rows": self.rows, "beats": list(self.beats), "pulse": self.pulse}

    @classmethod
    def from_json(cls, data: dict) -> "MusicTrack":
        return cls(str(data["motion"]), int(data["seed"]), str(data["split"]), float(data["tempo_bpm"]),
                   int(data["rows"]), tuple(int(b) for b in data.get("beats", ())), str(data.get("pulse", "full")))


@dataclass(frozen=True)
class MusicBuildSummary:
    tracks: int
    motions: int
    skipped: dict[str, str]
    per_split: dict[str, int]

    def table(self) -> str:
        lines = ["| split | tracks |", "| --- | --- |"]
        lines += [f"| {split} | {count} |" for split, count in sorted(self.per_split.items())]
        lines.append(f"\n{self.tracks} tracks under {self.motions} rhythmic motions; "
                     f"{len(self.skipped)} motion(s) skipped (too few kinematic beats)")
        return "\n".join(lines)


def content_of(name: str) -> str | None:
    """The content label in a Bandai-Namco clip name (`dataset-2_walk_active_003` -> 'walk')."""
    match = _BANDAI_NAME.match(name)
    return match.group("content") if match else None


def is_rhythmic(name: str, captions: Iterable[str] = ()) -> bool:
    """Rhythmic by its content label(s), or by its captions when the name holds no label."""
    parts = name.split("__")
    contents = [content_of(part) for part in parts]
    if all(c is not None for c in contents):
        return all(c in RHYTHMIC_CONTENTS for c in contents)
    return any(RHYTHMIC_WORDS.search(caption.lower()) for caption in captions)


def _captions(folder: Path, name: str) -> list[str]:
    path = folder / "texts" / f"{name}.txt"
    if not path.is_file():
        return []
    return [line.split("#")[0] for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def _splits_of_motions(folder: Path) -> dict[str, str]:
    """Split of every motion: from the split lists, and for joined motions from pairs.jsonl."""
    splits: dict[str, str] = {}
    for split in ("train", "val", "test"):
        path = folder / f"{split}.txt"
        if path.is_file():
            for line in path.read_text(encoding="utf-8").split():
                splits[line] = split
    pairs = folder / "pairs.jsonl"
    if pairs.is_file():
        for line in pairs.read_text(encoding="utf-8").splitlines():
            if line.strip():
                pair = json.loads(line)
                for side in ("previous", "current"):
                    splits.setdefault(pair[side]["motion"], pair["split"])
    return splits


def rhythmic_motions(folder: str | Path) -> list[tuple[str, str]]:
    """(motion name, split) of every rhythmic motion of the folder that has joints."""
    folder = Path(folder)
    joints_dir = folder / "new_joints"
    if not joints_dir.is_dir():
        raise FileFormatError(joints_dir, "missing: music pairs need the motions' joints (build with `amd data build`)")
    splits = _splits_of_motions(folder)
    chosen = []
    for path in sorted(joints_dir.glob("*.npy")):
        name = path.stem
        split = splits.get(name)
        if split is None:
            continue
        captions = _captions(folder, name)
        if not captions and "__" in name:
            captions = [c for part in name.split("__") for c in _captions(folder, part)]
        if is_rhythmic(name, captions):
            chosen.append((name, split))
    return chosen


def make_track(joints: np.ndarray, seed: int, write_audio: Path | None = None, features: np.ndarray | None = None):
    """(features (F-1, 438), beat rows, tempo, pulse) of a track synthesised for `joints` (F, 22, 3).

    Given the `features` this track had before (same joints and seed), only its beats are
    worked out again: they and the music depend on the seed alone, so the result is the same.
    """
    from amd_core.audio.features import music_features
    from amd_core.audio.synthesis import beat_times_for_motion, synthesize_music

    rows = len(joints) - 1
    beats = beat_times_for_motion(joints, FPS)
    rng = np.random.default_rng(seed)
    pulse = "half" if len(beats) >= 6 and rng.random() < 0.35 else "full"
    if pulse == "half":  # a slower pulse whose every beat still lands on a kinematic beat
        beats = beats[int(rng.integers(0, 2))::2]
    beat_rows = tuple(int(round(t * FPS)) for t in beats if round(t * FPS) < rows)
    tempo = 60.0 / float(np.median(np.diff(beats))) if len(beats) > 1 else 0.0
    if features is not None and write_audio is None:
        return features, beat_rows, tempo, pulse
    audio = synthesize_music(beats, rows / FPS, seed=int(rng.integers(0, 2**31)))
    if write_audio is not None:
        import soundfile

        write_audio.parent.mkdir(parents=True, exist_ok=True)
        soundfile.write(str(write_audio), audio.samples, audio.sample_rate, subtype="PCM_16")
    analysis = music_features(audio, FPS, rows)
    return analysis.features, beat_rows, tempo or analysis.tempo_bpm, pulse


def build_music_pairs(
    folder: str | Path,
    seeds_per_motion: int = 2,
    seed: int = 0,
    audio: bool = False,
    limit: int | None = None,
    progress: Callable[[int, int], None] | None = None,
    reuse: bool = False,
    only_existing: bool = False,
) -> MusicBuildSummary:
    """Synthesise `seeds_per_motion` tracks under every rhythmic motion; see the module docstring.

    `reuse` keeps the feature files an earlier (interrupted) build of the same seed wrote;
    `only_existing` lists just those, without synthesising any more.
    """
    folder = Path(folder)
    if seeds_per_motion < 1:
        raise InvalidInputError(f"seeds per motion must be at least 1, got {seeds_per_motion}")
    motions = rhythmic_motions(folder)
    if not motions:
        raise InvalidInputError(
            f"{folder} has no rhythmic motion (walks, runs, waves, dances) to make music for")
    if limit is not None:
        motions = motions[:limit]
    features_dir = folder / FEATURES_FOLDER
    features_dir.mkdir(exist_ok=True)
    tracks: list[MusicTrack] = []
    skipped: dict[str, str] = {}
    train_sum = train_sq = None
    train_rows = 0
    for index, (name, split) in enumerate(motions):
        joints = np.load(folder / "new_joints" / f"{name}.npy").astype(np.float64)
        for k in range(seeds_per_motion):
            track_seed = seed * 1000 + k
            wav = folder / AUDIO_FOLDER / f"{name}__s{track_seed}.wav" if audio else None
            path = features_dir / f"{name}__s{track_seed}.npy"
            earlier = np.load(path) if (reuse or only_existing) and path.is_file() else None
            if only_existing and earlier is None:
                continue
            try:
                features, beats, tempo, pulse = make_track(joints, _mix(seed, name, k), wav, earlier)
            except InvalidInputError as error:
                skipped[name] = str(error)
                break
            track = MusicTrack(name, track_seed, split, tempo, len(features), beats, pulse)
            np.save(features_dir / f"{track.name}.npy", features.astype(np.float32))
            tracks.append(track)
            if split == "train":
                f64 = features.astype(np.float64)
                train_sum = f64.sum(0) if train_sum is None else train_sum + f64.sum(0)
                train_sq = (f64**2).sum(0) if train_sq is None else train_sq + (f64**2).sum(0)
                train_rows += len(f64)
        if progress is not None:
            progress(index + 1, len(motions))
    if train_rows == 0:
        raise InvalidInputError(f"{folder}: no rhythmic motion of the train split carried a pulse")
    mean = train_sum / train_rows
    std = np.sqrt(np.maximum(train_sq / train_rows - mean**2, 0.0))
    np.save(folder / "MusicMean.npy", mean.astype(np.float32))
    np.save(folder / "MusicStd.npy", np.maximum(std, 1e-3).astype(np.float32))
    temporary = folder / (MUSIC_FILE + ".tmp")
    temporary.write_text("".join(json.dumps(t.to_json(), sort_keys=True) + "\n" for t in tracks), encoding="utf-8")
    temporary.replace(folder / MUSIC_FILE)
    per_split: dict[str, int] = {}
    for track in tracks:
        per_split[track.split] = per_split.get(track.split, 0) + 1
    return MusicBuildSummary(len(tracks), len({t.motion for t in tracks}), skipped, per_split)


def _mix(seed: int, name: str, k: int) -> int:
    """A per-track seed that depends on the dataset seed, the motion and the track index only."""
    import zlib

    return (zlib.crc32(name.encode("utf-8")) * 1_000_003 + seed * 7919 + k) % (2**32)


def read_music_tracks(folder: str | Path) -> list[MusicTrack]:
    """The tracks listed in `music.jsonl` ([] when the folder has none)."""
    path = Path(folder) / MUSIC_FILE
    if not path.is_file():
        return []
    tracks = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            tracks.append(MusicTrack.from_json(json.loads(line)))
        except (ValueError, KeyError, TypeError) as error:
            raise FileFormatError(path, f"bad music track entry ({error})", line=number) from None
    return tracks


def load_track_features(folder: str | Path, track: MusicTrack) -> np.ndarray:
    path = Path(folder) / FEATURES_FOLDER / f"{track.name}.npy"
    if not path.is_file():
        raise FileFormatError(path, f"missing: {MUSIC_FILE} lists it; rebuild with `amd data music`")
    features = np.load(path, allow_pickle=False)
    if features.ndim != 2 or features.shape[1] != MUSIC_DIM:
        raise FileFormatError(path, f"expected (rows, {MUSIC_DIM}) music features, got {features.shape}")
    return features.astype(np.float32)


def music_statistics(folder: str | Path) -> tuple[np.ndarray, np.ndarray]:
    folder = Path(folder)
    paths = [folder / "MusicMean.npy", folder / "MusicStd.npy"]
    for path in paths:
        if not path.is_file():
            raise FileFormatError(path, "missing: run `amd data music` on this folder")
    return np.load(paths[0]), np.load(paths[1])
