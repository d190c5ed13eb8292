"""`amd data build` on real Bandai-Namco clips: mapping, features, captions, splits, statistics, pairs."""

from __future__ import annotations

import fnmatch
import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from amd_core.cli import main
from amd_core.data.bandai import BANDAI_TO_SMPL, find_clips
from amd_core.data.build import build_dataset
from amd_core.data.captions import CAPTIONS_PER_CLIP
from amd_core.data.captions import STYLE_PHRASES
from amd_core.data.folder import HumanML3DFolder
from amd_core.data.pairs import read_pairs
from amd_core.errors import InvalidInputError
from amd_core.features import FeatureLayout, features_to_joints, joints_to_features
from amd_core.skeleton import FOOT_JOINTS, JOINT_NAMES, TARGET_BONE_LENGTHS, bone_lengths, facing_directions

# Two contents with 20 clips each (so val and test get some), and dataset-1 clips for its skeleton.
PATTERNS = (
    "dataset-2_walk_normal_*", "dataset-2_walk_active_*", "dataset-2_wave-right-hand_normal_*",
    "dataset-2_wave-right-hand_active_*", "dataset-1_walk-back_normal_001", "dataset-1_bow_normal_001",
    "dataset-1_walk_normal_001",
)  # fmt: skip
UNIVERSAL_POS = {"ADJ", "ADP", "ADV", "AUX", "CCONJ", "DET", "INTJ", "NOUN", "NUM", "PART", "PRON", "PROPN", "SCONJ", "VERB"}


def _selected(patterns):
    return lambda clip: any(fnmatch.fnmatch(clip.name, p) for p in patterns)


@pytest.fixture(scope="module")
def bandai(shared_data: Path) -> Path:
    return shared_data / "bandai"


@pytest.fixture(scope="module")
def built(bandai: Path, tmp_path_factory) -> tuple[Path, object]:
    out = tmp_path_factory.mktemp("bandai_hml")
    summary = build_dataset("bandai", bandai, out, seed=0, workers=1, include=_selected(PATTERNS), progress=False)
    return out, summary


def _names(folder: Path, split: str) -> list[str]:
    return (folder / f"{split}.txt").read_text().split()


def _speeds(joints: np.ndarray) -> np.ndarray:
    """Joint speeds (F-1, 22) in m/s at 20 fps."""
    return np.linalg.norm(joints[1:] - joints[:-1], axis=-1) * 20


def test_the_mapping_covers_every_smpl_joint_with_weights_summing_to_one():
    assert set(BANDAI_TO_SMPL) == set(JOINT_NAMES)
    assert all(abs(sum(w for _, w in sources) - 1) < 1e-9 for sources in BANDAI_TO_SMPL.values())


def test_clips_and_labels_are_found_in_both_datasets(bandai):
    clips, orphans = find_clips(bandai)
    assert len(clips) == 874
    assert [p.name for p in orphans] == ["dataset-1_dance-long_normal_001.json"]
    by_name = {c.name: c for c in clips}
    assert (by_name["dataset-1_bow_active_001"].content, by_name["dataset-1_bow_active_001"].style) == ("bow", "active")
    assert by_name["dataset-2_raise-up-both-hands_active_001"].source == "bandai-2"


def test_folder_layout_and_summary(built):
    out, summary = built
    names = _names(out, "all")
    assert summary.clips == summary.mirrored == 43 and len(names) == 86
    assert sorted(n for n in names if n.startswith("mirror-")) == sorted(f"mirror-{n}" for n in names if not n.startswith("mirror-"))
    for name in names:
        features = np.load(out / "new_joint_vecs" / f"{name}.npy")
        joints = np.load(out / "new_joints" / f"{name}.npy")
        assert features.dtype == np.float32 and features.shape[1] == 263
        assert joints.shape == (features.shape[0], 22, 3)  # HumanML3D's new_joints: one frame per row
    info = json.loads((out / "dataset.json").read_text())
    assert info["license"] == "CC BY-NC 4.0" and info["summary"]["clips"] == 43
    assert summary.contents == {"bow": 1, "walk": 21, "walk-back": 1, "wave-right-hand": 20}
    assert "43" in summary.table() and "transitions" in summary.table()


def test_joints_keep_the_target_bone_lengths_and_stand_up(built):
    out, _ = built
    for name in _names(out, "all"):
        joints = np.load(out / "new_joints" / f"{name}.npy").astype(np.float64)
        np.testing.assert_allclose(bone_lengths(joints), np.broadcast_to(TARGET_BONE_LENGTHS, (len(joints), 21)), atol=1e-4)
        # Y up: the head is above the pelvis, which is above the ankles, in every frame.
        assert (joints[:, 15, 1] > joints[:, 0, 1]).all() and (joints[:, 0, 1] > joints[:, [7, 8], 1].max(-1)).all()


def test_feet_are_on_the_floor(built):
    out, _ = built
    for name in _names(out, "all"):
        joints = np.load(out / "new_joints" / f"{name}.npy")
        lowest = joints[..., 1].argmin(axis=1)
        assert np.isin(lowest, FOOT_JOINTS).mean() > 0.95, name  # what touches the ground is a foot
        assert abs(joints[..., 1].min()) < 0.01, name  # and it is at height 0, not floating or sunk


def test_clips_start_at_the_origin_facing_plus_z_and_walk_where_the_label_says(built):
    out, _ = built
    for name in _names(out, "all"):
        joints = np.load(out / "new_joints" / f"{name}.npy").astype(np.float64)
        np.testing.assert_allclose(joints[0, 0, [0, 2]], 0, atol=1e-5)
        np.testing.assert_allclose(facing_directions(joints[:1])[0], [0, 0, 1], atol=1e-4)
        assert joints[0, 1, 0] > joints[0, 2, 0]  # the left hip is on +X, as in SMPL
        travel = joints[-1, 0] - joints[0, 0]
        if "_walk_" in name:
            assert travel[2] > 2.0, name  # walks forward (a mirrored mapping would walk backward)
        if "_walk-back_" in name:
            assert travel[2] < -0.5, name


def test_features_round_trip_within_a_millimetre(built):
    out, _ = built
    for name in _names(out, "all"):
        features = np.load(out / "new_joint_vecs" / f"{name}.npy")
        joints = np.load(out / "new_joints" / f"{name}.npy").astype(np.float64)
        np.testing.assert_allclose(features_to_joints(features), joints, atol=1e-5)
        again = features_to_joints(joints_to_features(joints))
        assert np.abs(again - joints[:-1]).max() < 1e-3, name


def test_captions_are_humanml3d_lines(built):
    out, summary = built
    lines_total = 0
    for name in _names(out, "all"):
        lines = (out / "texts" / f"{name}.txt").read_text().splitlines()
        lines_total += len(lines)
        assert len(lines) == CAPTIONS_PER_CLIP and len(set(lines)) == CAPTIONS_PER_CLIP
        for line in lines:
            caption, tokens, start, end = line.split("#")
            assert (start, end) == ("0.0", "0.0")
            for token in tokens.split():
                word, pos = token.split("/")
                assert word.isalpha() and word.islower() and pos in UNIVERSAL_POS
        text = " ".join(line.split("#")[0] for line in lines)
        if "_wave-right-hand_" in name:
            side, other = ("left", "right") if name.startswith("mirror-") else ("right", "left")
            assert side in text and other not in text and ("wave" in text or "waves" in text)
        if "_active_" in name:  # the style is put in words
            adverbials, adjectives = STYLE_PHRASES["active"]
            assert any(phrase in text for phrase in adverbials + adjectives), text
    assert summary.captions == lines_total


def test_splits_are_disjoint_complete_and_stratified(built):
    out, _ = built
    splits = {split: set(_names(out, split)) for split in ("train", "val", "test")}
    assert not (splits["train"] & splits["val"] or splits["train"] & splits["test"] or splits["val"] & splits["test"])
    assert set().union(*splits.values()) == set(_names(out, "all"))
    for content in ("_walk_", "_wave-right-hand_"):
        assert all(any(content in n for n in splits[s]) for s in splits), content


def test_mean_and_std_are_the_training_splits_humanml3d_style(built):
    out, _ = built
    mean, std = np.load(out / "Mean.npy"), np.load(out / "Std.npy")
    assert mean.shape == std.shape == (263,) and mean.dtype == std.dtype == np.float32
    train = np.concatenate([np.load(out / "new_joint_vecs" / f"{n}.npy") for n in _names(out, "train")]).astype(np.float64)
    np.testing.assert_allclose(mean, train.mean(0), atol=1e-5)
    for part in FeatureLayout.parts().values():
        np.testing.assert_allclose(std[part], train.std(0)[part].mean(), rtol=1e-5)
    assert (std > 0).all()


def test_pairs_are_consecutive_segments_of_one_split(built):
    out, summary = built
    pairs = read_pairs(out / "pairs.jsonl")
    folder = HumanML3DFolder(out)
    split_of = {n: s for s in ("train", "val", "test") for n in _names(out, s)}
    assert len(pairs) == summary.window_pairs + summary.transition_pairs and summary.window_pairs and summary.transition_pairs
    for pair in pairs:
        rows = np.load(out / "new_joint_vecs" / f"{pair.current.motion}.npy", mmap_mode="r").shape[0]
        assert pair.previous.motion == pair.current.motion and pair.previous.end == pair.current.start
        assert 40 <= pair.previous.length <= 196 and 40 <= pair.current.length <= 196 and pair.current.end <= rows
        assert pair.previous.captions and pair.current.captions
        sources = pair.current.motion.split("__")
        assert {split_of[s] for s in sources} == {pair.split}  # never across splits
        if pair.kind == "window":
            assert sources == [pair.current.motion] and pair.previous.captions == pair.current.captions
            assert "_walk" in pair.current.motion or "_wave" in pair.current.motion  # no half bows
        else:
            assert pair.previous.captions != pair.current.captions
            # its texts say which span each clip's captions describe, as HumanML3D's spans do
            spans = {c.text: c.rows(rows) for c in folder.captions(pair.current.motion)}
            assert all(spans[c] == (0, pair.current.start) for c in pair.previous.captions)
            assert all(spans[c] == (pair.current.start, rows) for c in pair.current.captions)
    # joined motions are not listed in the splits: single-segment training sees each clip once
    assert not any("__" in n for n in _names(out, "all"))


def test_transitions_are_as_smooth_as_the_clips_they_join(built):
    out, _ = built
    transitions = [p for p in read_pairs(out / "pairs.jsonl") if p.kind == "transition"]
    assert len(transitions) >= 30
    for pair in transitions:
        joined = np.load(out / "new_joints" / f"{pair.current.motion}.npy")
        first, second = (np.load(out / "new_joints" / f"{n}.npy") for n in pair.current.motion.split("__"))
        seam = pair.current.start
        at_seam = _speeds(joined[max(0, seam - 6):seam + 6]).max()
        inside = max(_speeds(first).max(), _speeds(second).max())
        # A wave of one hand into a wave of the other brings one hand down as the other begins:
        # their speeds meet at the seam, a little over either clip's fastest (10% at most seen).
        assert at_seam <= 1.15 * inside, (pair.current.motion, at_seam, inside)
        # the root does not jump: its step at the seam is like its steps inside the clips
        root_step = np.linalg.norm(np.diff(joined[seam - 3:seam + 4, 0], axis=0), axis=-1).max()
        assert root_step <= max(np.linalg.norm(np.diff(m[:, 0], axis=0), axis=-1).max() for m in (first, second)) * 1.05


def test_mirrors_move_the_other_side_and_say_so(built):
    out, _ = built
    for name in [n for n in _names(out, "all") if "_wave-right-hand_" in n and not n.startswith("mirror-")][:5]:
        joints = np.load(out / "new_joints" / f"{name}.npy")
        mirrored = np.load(out / "new_joints" / f"mirror-{name}.npy")
        assert joints[:, 21, 1].max() > joints[:, 20, 1].max() + 0.2  # the right wrist goes up...
        assert mirrored[:, 20, 1].max() > mirrored[:, 21, 1].max() + 0.2  # ...and in the mirror the left
        # the same path, reflected across the starting heading
        np.testing.assert_allclose(mirrored[:, 0, [0, 2]] * [-1, 1], joints[:, 0, [0, 2]], atol=0.02)
        captions = (out / "texts" / f"mirror-{name}.txt").read_text()
        assert "left" in captions and "right" not in captions
    splits = {n: s for s in ("train", "val", "test") for n in _names(out, s)}
    assert all(splits[f"mirror-{n}"] == splits[n] for n in splits if not n.startswith("mirror-"))


def test_each_clip_leads_into_two_other_actions(built):
    out, _ = built
    transitions = [p for p in read_pairs(out / "pairs.jsonl") if p.kind == "transition"]
    leads: dict[str, set[str]] = {}
    for pair in transitions:
        first, second = pair.current.motion.split("__")
        leads.setdefault(first, set()).add(second)
    assert max(len(v) for v in leads.values()) == 2 and np.mean([len(v) for v in leads.values()]) > 1.5


def _digest(folder: Path) -> dict[str, str]:
    return {str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_same_seed_gives_identical_bytes_with_any_number_of_workers(bandai, tmp_path):
    few = _selected(("dataset-2_walk_normal_00[1-4]", "dataset-2_wave-right-hand_normal_00[1-4]"))
    build_dataset("bandai", bandai, tmp_path / "a", seed=3, workers=1, include=few, progress=False)
    build_dataset("bandai", bandai, tmp_path / "b", seed=3, workers=2, include=few, progress=False)
    build_dataset("bandai", bandai, tmp_path / "c", seed=4, workers=1, include=few, progress=False)
    a, b, c = _digest(tmp_path / "a"), _digest(tmp_path / "b"), _digest(tmp_path / "c")
    assert a == b and len(a) > 20
    assert a != c and a["new_joint_vecs/dataset-2_walk_normal_001.npy"] == c["new_joint_vecs/dataset-2_walk_normal_001.npy"]


def test_command_line_builds_and_refuses_to_overwrite(bandai, tmp_path, capsys):
    args = ["data", "build", "--source", "bandai", str(bandai), "--out", str(tmp_path / "ds"), "--seed", "1",
            "--workers", "1", "--no-progress", "--include", "dataset-1_bow_normal_001", "--include", "dataset-1_bye_normal_001"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "clips        2" in printed and "and 2 mirrored" in printed and f"captions     {4 * CAPTIONS_PER_CLIP}" in printed
    assert "bow 1, bye 1" in printed
    assert main(args) == 2
    assert "--overwrite" in capsys.readouterr().err
    assert main(args + ["--overwrite"]) == 0


def test_a_folder_without_bandai_data_is_refused(tmp_path):
    with pytest.raises(InvalidInputError, match="Bandai-Namco-Research-Motiondataset-1 or -2"):
        build_dataset("bandai", tmp_path, tmp_path / "out", progress=False)
    with pytest.raises(InvalidInputError, match="does not exist"):
        build_dataset("bandai", tmp_path / "nowhere", tmp_path / "out", progress=False)
    with pytest.raises(InvalidInputError, match="unknown source"):
        build_dataset("mocap", tmp_path, tmp_path / "out", progress=False)
