"""The loader on a folder built from real clips: spans, length limits, crops, normalisation, pairs, errors."""

from __future__ import annotations

import fnmatch
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
from torch.utils.data import DataLoader

from amd_core.data.build import build_dataset
from amd_core.data.folder import HumanML3DFolder
from amd_core.data.loader import PairDataset, SegmentDataset, collate_pairs, collate_segments
from amd_core.data.pairs import read_pairs
from amd_core.errors import FileFormatError

# A 63 s dance (longer than any segment), a 0.65 s dash (shorter than any), walks and waves.
PATTERNS = (
    "dataset-1_dance-short_normal_001", "dataset-1_dash_normal_001", "dataset-2_walk_normal_00[1-3]",
    "dataset-2_wave-right-hand_normal_00[1-3]", "dataset-1_bow_normal_001",
)  # fmt: skip


@pytest.fixture(scope="module")
def folder(shared_data: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("loader_hml")
    build_dataset(
        "bandai", shared_data / "bandai", out, seed=0, workers=1, progress=False,
        include=lambda clip: any(fnmatch.fnmatch(clip.name, p) for p in PATTERNS),
    )
    return out


@pytest.fixture
def copy(folder: Path, tmp_path: Path) -> Path:
    """A private copy to edit or break."""
    return Path(shutil.copytree(folder, tmp_path / "copy"))


def _raw(folder: Path, name: str) -> np.ndarray:
    return np.load(folder / "new_joint_vecs" / f"{name}.npy")


def test_segments_respect_the_duration_limits_and_units(folder):
    data = SegmentDataset(folder, "train")
    names = {e.name for e in data.entries}
    assert "dataset-1_dash_normal_001" not in names  # 13 frames: shorter than 2 s
    assert "dataset-1_dance-short_normal_001" in names
    for epoch in range(3):
        data.set_epoch(epoch)
        for index in range(len(data)):
            sample = data[index]
            assert 40 <= sample.length <= 196 and sample.length % 4 == 0
            assert sample.motion.dtype == torch.float32 and sample.motion.shape[1] == 263


def test_a_long_motion_is_cropped_at_random_places_reproducibly(folder):
    data = SegmentDataset(folder, "train", seed=5)
    index = next(i for i, e in enumerate(data.entries) if e.name == "dataset-1_dance-short_normal_001")
    starts = set()
    for epoch in range(6):
        data.set_epoch(epoch)
        sample = data[index]
        assert sample.length in (192, 196)  # 49 units, one in three times 48
        starts.add(sample.start)
        again = data[index]
        assert again.start == sample.start and torch.equal(again.motion, sample.motion)
    assert len(starts) >= 4
    still = SegmentDataset(folder, "train", random_crop=False)
    assert still[index].start == 0 and still[index].length == 196


def test_samples_are_normalised_rows_of_the_motion(folder):
    data = SegmentDataset(folder, "train")
    mean, std = np.load(folder / "Mean.npy"), np.load(folder / "Std.npy")
    for index in (0, len(data) // 2, len(data) - 1):
        sample = data[index]
        rows = _raw(folder, sample.name)[sample.start:sample.start + sample.length]
        np.testing.assert_allclose(sample.motion.numpy() * std + mean, rows, atol=1e-5)
    raw = SegmentDataset(folder, "train", normalize=False)[0]
    np.testing.assert_array_equal(raw.motion.numpy(), _raw(folder, raw.name)[raw.start:raw.start + raw.length])


def test_a_caption_with_a_time_span_selects_that_span(copy):
    name = "dataset-2_walk_normal_001"
    rows = _raw(copy, name).shape[0]
    (copy / "texts" / f"{name}.txt").write_text(
        "a person walks forward#a/DET person/NOUN walk/VERB forward/ADV#0.0#0.0\n"
        "a person takes the first steps#a/DET person/NOUN take/VERB the/DET first/ADJ step/NOUN#1.0#4.0\n"
        "a person stops#a/DET person/NOUN stop/VERB#7.0#8.5\n"  # 1.5 s: too short to train on
    )
    data = SegmentDataset(copy, "train", random_crop=False)
    spans = {e.caption.text: (e.start, e.end) for e in data.entries if e.name == name}
    assert spans == {"a person walks forward": (0, rows), "a person takes the first steps": (20, 80)}
    index = next(i for i, e in enumerate(data.entries) if e.caption.text == "a person takes the first steps")
    sample = data[index]
    assert (sample.start, sample.length, sample.tokens[-1]) == (20, 60, "step/NOUN")


def test_collate_pads_with_zeros_and_masks(folder):
    data = SegmentDataset(folder, "train")
    batch = collate_segments([data[i] for i in range(min(6, len(data)))])
    assert batch.motion.shape[0] == batch.mask.shape[0] == len(batch.captions)
    for row, length in enumerate(batch.lengths.tolist()):
        assert batch.mask[row].sum() == length and batch.mask[row, :length].all()
        assert torch.count_nonzero(batch.motion[row, length:]) == 0
    loader = DataLoader(data, batch_size=4, shuffle=True, collate_fn=collate_segments, generator=torch.Generator().manual_seed(0))
    seen = sum(len(b.captions) for b in loader)
    assert seen == len(data)


def test_pairs_meet_where_the_motion_crosses_over(folder):
    pairs = PairDataset(folder, "train", max_previous_frames=40, seed=1)
    records = [p for p in read_pairs(folder / "pairs.jsonl") if p.split == "train"]
    assert len(pairs) == len(records) and {p.kind for p in records} == {"window", "transition"}
    mean, std = np.load(folder / "Mean.npy"), np.load(folder / "Std.npy")
    for index in range(len(pairs)):
        sample, record = pairs[index], pairs.pairs[index]
        raw = _raw(folder, record.current.motion)
        previous = sample.previous.numpy() * std + mean
        current = sample.motion.numpy() * std + mean
        assert len(previous) == 40  # the last 40 frames of segment i-1 ...
        np.testing.assert_allclose(previous, raw[record.previous.end - 40:record.previous.end], atol=1e-5)
        assert 40 <= len(current) <= 196 and len(current) % 4 == 0  # ... and the start of segment i
        np.testing.assert_allclose(current, raw[record.current.start:record.current.start + len(current)], atol=1e-5)
        assert sample.previous_caption in record.previous.captions and sample.caption in record.current.captions
    batch = collate_pairs([pairs[i] for i in range(len(pairs))])
    assert batch.previous.shape == (len(pairs), 40, 263) and batch.previous_mask.all()
    assert batch.mask.sum(1).tolist() == batch.lengths.tolist()


def test_pairs_can_be_limited_to_one_kind(folder):
    windows = PairDataset(folder, "train", kinds=("window",))
    assert {p.kind for p in windows.pairs} == {"window"}
    assert all(p.previous.motion == p.current.motion and "__" not in p.current.motion for p in windows.pairs)


def test_a_folder_that_is_not_humanml3d_says_what_is_missing(copy, shared_data):
    with pytest.raises(FileFormatError, match="missing texts/, train.txt/val.txt/test.txt"):
        HumanML3DFolder(shared_data / "humanml3d_reference")  # features only
    (copy / "Std.npy").unlink()
    with pytest.raises(FileFormatError, match="missing Std.npy"):
        HumanML3DFolder(copy)


def test_broken_files_are_named_with_the_problem(copy):
    name = "dataset-2_walk_normal_002"
    broken_line = len((copy / "texts" / f"{name}.txt").read_text().splitlines()) + 1
    with open(copy / "texts" / f"{name}.txt", "a") as text:
        text.write("a person walks#a/DET person/NOUN walk/VERB\n")
    with pytest.raises(FileFormatError, match=rf"{name}.txt, line {broken_line}: expected 'caption#tokens#start#end'"):
        SegmentDataset(copy, "train")
    (copy / "texts" / f"{name}.txt").write_text("a person walks#a/DET#soon#later\n")
    with pytest.raises(FileFormatError, match="line 1: start and end must be seconds"):
        SegmentDataset(copy, "train")
    (copy / "texts" / f"{name}.txt").write_text("a person walks#a/DET#0.0#0.0\n")
    np.save(copy / "new_joint_vecs" / f"{name}.npy", np.zeros((50, 22, 3), np.float32))
    with pytest.raises(FileFormatError, match=rf"{name}.npy: expected .*\(frames, 263\), got \(50, 22, 3\)"):
        SegmentDataset(copy, "train")
    with pytest.raises(FileFormatError, match="no such split list; this folder has: all, test, train, val"):
        SegmentDataset(copy, "training")


def test_pair_problems_are_reported(copy):
    lines = (copy / "pairs.jsonl").read_text().splitlines()
    (copy / "pairs.jsonl").write_text("\n".join(lines[:2] + ['{"kind": "sequel"}']) + "\n")
    with pytest.raises(FileFormatError, match="pairs.jsonl, line 3: kind must be one of window, transition"):
        PairDataset(copy, "train")
    (copy / "pairs.jsonl").write_text(lines[0].replace('"end": ', '"end": 9999', 1) + "\n")
    with pytest.raises(FileFormatError, match="refers to rows"):
        PairDataset(copy, "train")
    (copy / "pairs.jsonl").unlink()
    with pytest.raises(FileFormatError, match="no pairs of consecutive segments"):
        PairDataset(copy, "train")
