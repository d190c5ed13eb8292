"""A HumanML3D-format folder as training pools: normalised clips with captions, and pairs.

Reads `train.txt` / `val.txt`, `new_joint_vecs/<name>.npy`, `texts/<name>.txt` (HumanML3D's
`caption#tokens#start#end` lines: a caption with a time span describes only that span),
`Mean.npy` / `Std.npy`, and `pairs.jsonl`, the pairs of consecutive segments, when it has one.
Clips shorter than `min_frames` are left out (the model never generates them).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.data.folder import Caption, parse_caption_line
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.motion_format import FEATURE_DIM
from amd_core.normalizer import Normalizer
from amd_core.training.batches import Clip, ClipPair, SegmentPool


@dataclass(frozen=True)
class TrainingData:
    train: SegmentPool
    val: SegmentPool
    normalizer: Normalizer
    data_id: str
    licence: str

    def duration_pairs(self, split: str) -> tuple[list[str], np.ndarray, np.ndarray]:
        """(caption, frames, group) of every captioned clip of a split, for the duration predictor.

        A clip and its mirror image are one group: they have the same length, so a fold that
        held out one and trained on the other would stop the predictor's training far too late.
        """
        from amd_core.data.mirror import MIRROR_PREFIX

        pool = self.train if split == "train" else self.val
        captions, frames, groups = [], [], []
        group_of: dict[str, int] = {}
        for clip in pool.clips:
            source = clip.name.removeprefix(MIRROR_PREFIX)
            group = group_of.setdefault(source, len(group_of))
            for caption in clip.captions:
                captions.append(caption)
                frames.append(clip.motion.shape[0])
                groups.append(group)
        return captions, np.asarray(frames, dtype=np.int64), np.asarray(groups, dtype=np.int64)


def _split_names(folder: Path, split: str) -> list[str]:
    path = folder / f"{split}.txt"
    if not path.is_file():
        raise FileFormatError(path, f"the {split} split list is missing: is {folder} a HumanML3D-format folder?")
    return [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def read_captions(path: Path) -> list[Caption]:
    """The caption lines of a `texts/NAME.txt` file, parsed as the data package reads them."""
    lines = path.read_text(encoding="utf-8").splitlines()
    return [parse_caption_line(line, path, number) for number, line in enumerate(lines, start=1) if line.strip()]


def _clips_of(folder: Path, name: str, normalizer: Normalizer, min_frames: int) -> list[Clip]:
    motion_path = folder / "new_joint_vecs" / f"{name}.npy"
    text_path = folder / "texts" / f"{name}.txt"
    if not motion_path.is_file() or not text_path.is_file():
        return []
    motion = np.load(motion_path).astype(np.float32)
    if motion.ndim != 2 or motion.shape[1] != FEATURE_DIM:
        raise FileFormatError(motion_path, f"expected (frames, {FEATURE_DIM}) features, got shape {motion.shape}")
    normalised = normalizer.normalize(motion).astype(np.float32)
    whole: list[str] = []
    spans: dict[tuple[int, int], list[str]] = {}
    for caption in read_captions(text_path):
        if caption.whole:
            whole.append(caption.text)
        else:
            spans.setdefault(caption.rows(len(normalised)), []).append(caption.text)
    clips = []
    if whole and len(normalised) >= min_frames:
        clips.append(Clip(normalised, tuple(whole), name))
    for (start, end), captions in sorted(spans.items()):
        part = normalised[start:end]
        if len(part) >= min_frames:
            clips.append(Clip(part, tuple(captions), f"{name}@{start}-{end}"))
    return clips


def _read_pairs(folder: Path, split: str, normalizer: Normalizer, cache: dict[str, np.ndarray]) -> list[ClipPair]:
    """The split's pairs of `pairs.jsonl` (see `amd_core.data.pairs`), motion normalised."""
    from amd_core.data.pairs import read_pairs

    path = folder / "pairs.jsonl"
    if not path.is_file():
        return []

    def segment_clip(segment) -> Clip:
        if segment.motion not in cache:
            motion_path = folder / "new_joint_vecs" / f"{segment.motion}.npy"
            if not motion_path.is_file():
                raise FileFormatError(path, f"a pair names the motion {segment.motion!r}, but {motion_path} is missing")
            cache[segment.motion] = normalizer.normalize(np.load(motion_path).astype(np.float32)).astype(np.float32)
        return Clip(cache[segment.motion][segment.start : segment.end], segment.captions, segment.motion)

    return [ClipPair(segment_clip(p.previous), segment_clip(p.current))
            for p in read_pairs(path) if p.split == split and p.previous.captions and p.current.captions]


def _licence(folder: Path) -> tuple[str, str]:
    info_path = folder / "dataset.json"
    if info_path.is_file():
        info = json.loads(info_path.read_text(encoding="utf-8"))
        return str(info.get("id", folder.name)), str(info.get("license", info.get("licence", "unknown")))
    return folder.name, "unknown"


def load_training_data(folder: str | Path, min_frames: int = 40) -> TrainingData:
    folder = Path(folder)
    if not folder.is_dir():
        raise InvalidInputError(f"the dataset folder {folder} does not exist: build one with `amd data build`")
    normalizer = Normalizer.from_folder(folder)
    pools = {}
    for split in ("train", "val"):
        names = _split_names(folder, split)
        clips = [clip for name in names for clip in _clips_of(folder, name, normalizer, min_frames)]
        pools[split] = SegmentPool(tuple(clips), tuple(_read_pairs(folder, split, normalizer, {})))
    if not pools["train"].clips:
        raise InvalidInputError(
            f"{folder} has no training clip of at least {min_frames} frames with a caption: check its texts/ folder")
    data_id, licence = _licence(folder)
    return TrainingData(pools["train"], pools["val"], normalizer, data_id, licence)
