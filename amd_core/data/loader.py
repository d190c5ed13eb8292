"""Torch datasets over a HumanML3D-format folder: single captioned segments, and segment pairs.

`SegmentDataset` yields one captioned stretch of motion per caption line, as HumanML3D's
Text2MotionDataset does: a caption with a time span selects that span (20 fps), spans shorter
than `min_frames` (40, 2 s) are left out, longer than `max_frames` (196, 9.8 s) are cropped.
Lengths are whole units of 4 frames (the duration predictor's unit); as in HumanML3D, one
sample in three drops one more unit, and the crop's start is random. `PairDataset` yields
(previous segment, current segment) from the folder's pairs file for the autoregressive
model: the previous segment keeps its *last* frames and the current one its *first*, so the
two still meet where the motion crosses from one to the other.

Randomness comes from a generator seeded by (seed, epoch, index), so a sample is the same in
any worker process and in any order; call `set_epoch` to draw new crops and captions.
Features are normalised with the folder's Mean/Std.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path

import numpy as np
import torch
from torch.utils.data import Dataset

from amd_core.data.folder import Caption, HumanML3DFolder
from amd_core.data.pairs import PAIR_KINDS, Pair
from amd_core.errors import FileFormatError, InvalidInputError

from amd_core.motion_format import MAX_FRAMES, MIN_FRAMES
UNIT_FRAMES = 4


def _folder(folder: HumanML3DFolder | str | Path) -> HumanML3DFolder:
    return folder if isinstance(folder, HumanML3DFolder) else HumanML3DFolder(folder)


def _check_limits(min_frames: int, max_frames: int, unit: int) -> None:
    if not (unit >= 1 and 1 <= min_frames <= max_frames):
        raise InvalidInputError(f"need 1 <= min_frames <= max_frames and unit >= 1, got {min_frames}, {max_frames}, {unit}")


def crop_length(rows: int, rng: np.random.Generator | None, min_frames: int, max_frames: int, unit: int) -> int:
    """HumanML3D's training length for a stretch of `rows` frames: whole units, at most max_frames,
    one unit shorter one time in three (never below min_frames); without rng, the longest."""
    length = min(rows, max_frames)
    units = length // unit
    if rng is not None and rng.random() < 1 / 3 and (units - 1) * unit >= min_frames:
        units -= 1
    return max(units * unit, min(min_frames, rows))


@dataclass(frozen=True)
class SegmentSample:
    motion: torch.Tensor  # (length, 263) normalised
    caption: str
    tokens: tuple[str, ...]
    name: str
    start: int  # first feature row of the crop in the motion file

    @property
    def length(self) -> int:
        return int(self.motion.shape[0])


@dataclass(frozen=True)
class PairSample:
    previous: torch.Tensor  # (previous_length, 263) normalised: the end of segment i-1
    previous_caption: str
    motion: torch.Tensor  # (length, 263) normalised: the start of segment i
    caption: str
    kind: str
    name: str  # motion file of the pair


@dataclass(frozen=True)
class _Entry:
    name: str
    caption: Caption
    start: int
    end: int


class SegmentDataset(Dataset):
    """One sample per (motion, caption) of a split, cropped and normalised (module docstring)."""

    def __init__(
        self,
        folder: HumanML3DFolder | str | Path,
        split: str = "train",
        *,
        min_frames: int = MIN_FRAMES,
        max_frames: int = MAX_FRAMES,
        unit: int = UNIT_FRAMES,
        seed: int = 0,
        random_crop: bool = True,
        normalize: bool = True,
    ):
        _check_limits(min_frames, max_frames, unit)
        self.folder = _folder(folder)
        self.min_frames, self.max_frames, self.unit = min_frames, max_frames, unit
        self.seed, self.epoch, self.random_crop, self.normalize = seed, 0, random_crop, normalize
        self.entries: list[_Entry] = []
        self.skipped: list[str] = []  # names left out, with the reason
        for name in self.folder.split(split):
            if not self.folder.motion_path(name).is_file() or not self.folder.text_path(name).is_file():
                self.skipped.append(f"{name}: motion or caption file missing")
                continue
            rows = self.folder.motion_rows(name)
            for caption in self.folder.captions(name):
                start, end = caption.rows(rows)
                if end - start >= min_frames:
                    self.entries.append(_Entry(name, caption, start, end))
        if not self.entries:
            raise FileFormatError(
                self.folder.root / f"{split}.txt",
                f"no captioned motion of at least {min_frames} frames in this split"
                + (f" ({len(self.skipped)} names lack files, e.g. {self.skipped[0]})" if self.skipped else ""),
            )

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.entries)

    def __getitem__(self, index: int) -> SegmentSample:
        entry = self.entries[index]
        rng = np.random.default_rng([self.seed, self.epoch, index]) if self.random_crop else None
        rows = entry.end - entry.start
        length = crop_length(rows, rng, self.min_frames, self.max_frames, self.unit)
        offset = int(rng.integers(0, rows - length + 1)) if rng is not None else 0
        start = entry.start + offset
        features = self.folder.features(entry.name, start, start + length)
        if self.normalize:
            features = self.folder.normalizer.normalize(features).astype(np.float32)
        return SegmentSample(torch.from_numpy(features), entry.caption.text, entry.caption.tokens, entry.name, start)


class PairDataset(Dataset):
    """(segment i-1, segment i) pairs of a split from the folder's pairs file (module docstring)."""

    def __init__(
        self,
        folder: HumanML3DFolder | str | Path,
        split: str = "train",
        *,
        min_frames: int = MIN_FRAMES,
        max_frames: int = MAX_FRAMES,
        max_previous_frames: int = MAX_FRAMES,
        unit: int = UNIT_FRAMES,
        kinds: tuple[str, ...] = PAIR_KINDS,
        seed: int = 0,
        normalize: bool = True,
    ):
        _check_limits(min_frames, max_frames, unit)
        if max_previous_frames < 1 or not set(kinds) <= set(PAIR_KINDS):
            raise InvalidInputError(f"max_previous_frames must be >= 1 and kinds among {PAIR_KINDS}")
        self.folder = _folder(folder)
        self.min_frames, self.max_frames, self.unit = min_frames, max_frames, unit
        self.max_previous_frames, self.seed, self.epoch, self.normalize = max_previous_frames, seed, 0, normalize
        pairs = [p for p in self.folder.pairs() if p.split == split and p.kind in kinds]
        self.pairs: list[Pair] = [p for p in pairs if p.current.length >= min_frames and p.previous.length >= 1]
        for pair in self.pairs:
            for segment in (pair.previous, pair.current):
                rows = self.folder.motion_rows(segment.motion)
                if segment.end > rows:
                    raise FileFormatError(
                        self.folder.root / "pairs.jsonl",
                        f"a pair refers to rows {segment.start}..{segment.end} of {segment.motion}, which has {rows}",
                    )
        if not self.pairs:
            raise FileFormatError(self.folder.root / "pairs.jsonl", f"no {'/'.join(kinds)} pair in the {split!r} split")

    def set_epoch(self, epoch: int) -> None:
        self.epoch = int(epoch)

    def __len__(self) -> int:
        return len(self.pairs)

    def __getitem__(self, index: int) -> PairSample:
        pair = self.pairs[index]
        rng = np.random.default_rng([self.seed, self.epoch, index])
        previous_rows = min(pair.previous.length, self.max_previous_frames)
        previous = self.folder.features(pair.previous.motion, pair.previous.end - previous_rows, pair.previous.end)
        length = crop_length(pair.current.length, rng, self.min_frames, self.max_frames, self.unit)
        current = self.folder.features(pair.current.motion, pair.current.start, pair.current.start + length)
        if self.normalize:
            previous = self.folder.normalizer.normalize(previous).astype(np.float32)
            current = self.folder.normalizer.normalize(current).astype(np.float32)
        previous_caption = pair.previous.captions[int(rng.integers(len(pair.previous.captions)))]
        caption = pair.current.captions[int(rng.integers(len(pair.current.captions)))]
        return PairSample(torch.from_numpy(previous), previous_caption, torch.from_numpy(current), caption, pair.kind, pair.current.motion)


def pad(motions: list[torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Motions (L_i, D) -> zero-padded (B, max L, D), mask (B, max L) True on real frames, lengths (B,)."""
    lengths = torch.tensor([m.shape[0] for m in motions], dtype=torch.long)
    batch = torch.zeros((len(motions), int(lengths.max()), motions[0].shape[-1]), dtype=motions[0].dtype)
    for row, motion in enumerate(motions):
        batch[row, : motion.shape[0]] = motion
    mask = torch.arange(batch.shape[1])[None, :] < lengths[:, None]
    return batch, mask, lengths


class _Batch:
    """Tensors of a batch move together; lists of strings stay put."""

    def to(self, device):
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return type(self)(**{k: v.to(device) if isinstance(v, torch.Tensor) else v for k, v in values.items()})

    def pin_memory(self):
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        return type(self)(**{k: v.pin_memory() if isinstance(v, torch.Tensor) else v for k, v in values.items()})


@dataclass(frozen=True)
class SegmentBatch(_Batch):
    motion: torch.Tensor  # (B, T, 263)
    mask: torch.Tensor  # (B, T) bool
    lengths: torch.Tensor  # (B,)
    captions: list[str]
    tokens: list[tuple[str, ...]]
    names: list[str]


@dataclass(frozen=True)
class PairBatch(_Batch):
    previous: torch.Tensor  # (B, Tp, 263)
    previous_mask: torch.Tensor  # (B, Tp) bool
    previous_lengths: torch.Tensor  # (B,)
    previous_captions: list[str]
    motion: torch.Tensor  # (B, T, 263)
    mask: torch.Tensor  # (B, T) bool
    lengths: torch.Tensor  # (B,)
    captions: list[str]
    kinds: list[str]


def collate_segments(samples: list[SegmentSample]) -> SegmentBatch:
    motion, mask, lengths = pad([s.motion for s in samples])
    return SegmentBatch(motion, mask, lengths, [s.caption for s in samples], [s.tokens for s in samples], [s.name for s in samples])


def collate_pairs(samples: list[PairSample]) -> PairBatch:
    previous, previous_mask, previous_lengths = pad([s.previous for s in samples])
    motion, mask, lengths = pad([s.motion for s in samples])
    return PairBatch(
        previous, previous_mask, previous_lengths, [s.previous_caption for s in samples],
        motion, mask, lengths, [s.caption for s in samples], [s.kind for s in samples],
    )
