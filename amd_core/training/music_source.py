"""Music segments for training: a dataset's motion with the tracks `amd data music` made for it.

    pools = load_music_pools(folder, normalizer, min_frames=40)    # None without music.jsonl
    items = sample_music_items(pools.train, 8, 40, 196, pair_fraction=0.5,
                               music_only_fraction=0.5, generator=g)

A music clip is one motion (normalised (F, 263)) under one of its tracks ((F, 438), row k
under motion row k); a music pair is a pair of `pairs.jsonl` (previous segment leading
straight into the current one) whose motion has music, so the model learns to continue a
dance over the next stretch of the same song. A share `music_only_fraction` of the items
carry no text ("music only"), the rest keep one of their captions, so a segment may have
music, text, or both.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from amd_core.normalizer import Normalizer
from amd_core.training.batches import TrainingItem


@dataclass(frozen=True)
class MusicClip:
    motion: np.ndarray  # (F, 263) normalised
    tracks: tuple[np.ndarray, ...]  # each (F, 438)
    captions: tuple[str, ...]
    name: str


@dataclass(frozen=True)
class MusicPair:
    clip: MusicClip  # the whole motion holding both segments
    previous: tuple[int, int]  # feature-row ranges of the two segments in `clip`
    current: tuple[int, int]
    previous_captions: tuple[str, ...]
    current_captions: tuple[str, ...]


@dataclass(frozen=True)
class MusicPool:
    clips: tuple[MusicClip, ...]
    pairs: tuple[MusicPair, ...]

    def __bool__(self) -> bool:
        return bool(self.clips or self.pairs)


@dataclass(frozen=True)
class MusicPools:
    train: MusicPool
    val: MusicPool
    mean: np.ndarray  # (438,) statistics of the training music
    std: np.ndarray


def _clip_captions(folder: Path, name: str) -> tuple[str, ...]:
    from amd_core.training.data_source import read_captions

    path = folder / "texts" / f"{name}.txt"
    if not path.is_file():
        return ()
    return tuple(caption.text for caption in read_captions(path) if caption.whole)


def load_music_pools(folder: str | Path, normalizer: Normalizer, min_frames: int = 40) -> MusicPools | None:
    """The folder's music clips and pairs per split, or None when it has no music.jsonl."""
    from amd_core.data.music import load_track_features, music_statistics, read_music_tracks
    from amd_core.data.pairs import read_pairs

    folder = Path(folder)
    tracks = read_music_tracks(folder)
    if not tracks:
        return None
    by_motion: dict[str, list] = {}
    for track in tracks:
        by_motion.setdefault(track.motion, []).append(track)
    clips: dict[str, MusicClip] = {}
    splits: dict[str, str] = {}
    for name, motion_tracks in by_motion.items():
        motion = np.load(folder / "new_joint_vecs" / f"{name}.npy").astype(np.float32)
        features = tuple(load_track_features(folder, t)[: len(motion)] for t in motion_tracks)
        clips[name] = MusicClip(normalizer.normalize(motion).astype(np.float32), features,
                                _clip_captions(folder, name), name)
        splits[name] = motion_tracks[0].split
    pairs: dict[str, list[MusicPair]] = {"train": [], "val": []}
    pairs_path = folder / "pairs.jsonl"
    if pairs_path.is_file():
        for pair in read_pairs(pairs_path):
            clip = clips.get(pair.current.motion)
            if clip is None or pair.previous.motion != pair.current.motion or pair.split not in pairs:
                continue
            if pair.current.length < min_frames or not pair.current.captions:
                continue
            pairs[pair.split].append(MusicPair(clip, (pair.previous.start, pair.previous.end),
                                               (pair.current.start, pair.current.end),
                                               pair.previous.captions, pair.current.captions))
    pools = {}
    for split in ("train", "val"):
        chosen = tuple(c for n, c in clips.items()
                       if splits[n] == split and len(c.motion) >= min_frames and c.captions)
        pools[split] = MusicPool(chosen, tuple(pairs[split]))
    mean, std = music_statistics(folder)
    return MusicPools(pools["train"], pools["val"], mean.astype(np.float32), std.astype(np.float32))


def _pick(options, generator: torch.Generator):
    return options[int(torch.randint(0, len(options), (1,), generator=generator))]


def sample_music_items(
    pool: MusicPool,
    count: int,
    min_frames: int,
    max_frames: int,
    pair_fraction: float,
    music_only_fraction: float,
    generator: torch.Generator,
) -> list[TrainingItem]:
    """`count` music items of one crop length; see the module docstring."""
    if count == 0 or not pool:
        return []
    length = int(torch.randint(min_frames // 4, max_frames // 4 + 1, (1,), generator=generator)) * 4
    draws = torch.rand(count, 2, generator=generator).tolist()
    items = []
    for pair_draw, text_draw in draws:
        music_only = text_draw < music_only_fraction
        if pool.pairs and (pair_draw < pair_fraction or not pool.clips):
            pair = _pick(pool.pairs, generator)
            track = _pick(pair.clip.tracks, generator)
            (p0, p1), (c0, c1) = pair.previous, pair.current
            c1 = min(c1, c0 + length)
            items.append(TrainingItem(
                pair.clip.motion[c0:c1], _pick(pair.current_captions, generator),
                pair.clip.motion[p0:p1], None if music_only else _pick(pair.previous_captions, generator),
                music=track[c0:c1], has_text=not music_only))
        else:
            clip = _pick(pool.clips, generator)
            track = _pick(clip.tracks, generator)
            frames = min(length, len(clip.motion))
            start = int(torch.randint(0, len(clip.motion) - frames + 1, (1,), generator=generator))
            items.append(TrainingItem(clip.motion[start:start + frames], _pick(clip.captions, generator),
                                      music=track[start:start + frames], has_text=not music_only))
    return items
