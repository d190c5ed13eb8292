"""`amd data build --source deepmimic` on the real DeepMimic clips: mapping, tiled cycles, labels."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest

from amd_core.data.build import build_dataset
from amd_core.data.clips import resample_at_times
from amd_core.data.deepmimic import DEEPMIMIC_TO_SMPL, deepmimic_to_smpl, joint_positions, read_frames, read_skeleton
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.skeleton import FOOT_JOINTS, JOINT_NAMES, TARGET_BONE_LENGTHS, bone_lengths

UPRIGHT = ("walk", "run", "jog", "kick", "punch", "dance-a", "dance-b", "zombie-walk", "stealthy-walk")


@pytest.fixture(scope="module")
def deepmimic(shared_data: Path) -> Path:
    return shared_data / "deepmimic"


@pytest.fixture(scope="module")
def built(deepmimic: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("deepmimic_hml")
    build_dataset("deepmimic", deepmimic, out, seed=0, workers=1, progress=False)
    return out


def _joints(folder: Path, content: str) -> np.ndarray:
    return np.load(folder / "new_joints" / f"deepmimic_{content}.npy").astype(np.float64)


def _speeds(joints: np.ndarray) -> np.ndarray:
    return np.linalg.norm(joints[1:] - joints[:-1], axis=-1) * 20


def test_the_mapping_covers_every_smpl_joint_with_weights_summing_to_one():
    assert set(DEEPMIMIC_TO_SMPL) == set(JOINT_NAMES)
    assert all(abs(sum(w for _, w in sources) - 1) < 1e-9 for sources in DEEPMIMIC_TO_SMPL.values())


def test_every_clip_is_converted_with_target_bones(built):
    names = (built / "all.txt").read_text().split()
    assert len(names) == 40  # 20 clips and their mirror images
    assert sum(n.startswith("mirror-") for n in names) == 20
    for name in names:
        joints = np.load(built / "new_joints" / f"{name}.npy").astype(np.float64)
        np.testing.assert_allclose(bone_lengths(joints), np.broadcast_to(TARGET_BONE_LENGTHS, (len(joints), 21)), atol=1e-4)


@pytest.mark.parametrize("content", UPRIGHT)
def test_upright_clips_stand_on_their_feet(built, content):
    joints = _joints(built, content)
    assert np.isin(joints[..., 1].argmin(axis=1), FOOT_JOINTS).mean() > 0.95
    assert abs(joints[..., 1].min()) < 0.01
    assert (joints[:, 15, 1] > joints[:, 0, 1]).all()  # head above pelvis: Y up


@pytest.mark.parametrize("content, cycle_name", [("walk", "walk"), ("run", "run"), ("jog", "jog"), ("zombie-walk", "zombie_walk")])
def test_cycles_are_tiled_seamlessly_into_a_straight_path(built, deepmimic, content, cycle_name):
    tiled = _joints(built, content)
    names, parents, types, offsets = read_skeleton(deepmimic / "characters" / "humanoid3d.txt")
    frames = read_frames(deepmimic / "motions" / f"humanoid3d_{cycle_name}.txt", 44)
    positions, rotations = joint_positions(frames, parents, types, offsets)
    cycle = resample_at_times(deepmimic_to_smpl(names, positions, rotations), np.concatenate([[0], np.cumsum(frames[:-1, 0])]))
    assert len(cycle) < 40 <= 160 <= len(tiled)  # one cycle is too short to learn from; 8 s are not
    assert _speeds(tiled).max() <= _speeds(cycle).max() * 1.1  # no jump where one repeat meets the next
    travel = tiled[-1, 0] - tiled[0, 0]
    assert travel[2] > 4.0 and abs(np.degrees(np.arctan2(travel[0], travel[2]))) < 15  # forward, not in circles


def test_the_kick_is_with_the_right_leg_as_the_captions_say(built):
    joints = _joints(built, "kick")
    assert joints[:, 11, 1].max() > 1.0 and joints[:, 10, 1].max() < 0.3  # r_foot high, l_foot down
    captions = (built / "texts" / "deepmimic_kick.txt").read_text()
    assert captions.count("right") >= 4 and "left" not in captions


def test_a_folder_that_is_not_deepmimic_is_refused(tmp_path, deepmimic):
    with pytest.raises(InvalidInputError, match="characters/humanoid3d.txt"):
        build_dataset("deepmimic", tmp_path, tmp_path / "out", progress=False)
    broken = Path(shutil.copytree(deepmimic, tmp_path / "dm"))
    (broken / "motions" / "humanoid3d_walk.txt").write_text('{"Loop": "wrap", "Frames": [[0.03, 0, 0.9, 0]]}')
    only = {"deepmimic_walk", "deepmimic_run"}
    for workers in (1, 2):  # an error in a worker process reaches the user the same way
        with pytest.raises(FileFormatError, match=r"humanoid3d_walk.txt: expected at least 2 frames of 44 numbers"):
            build_dataset("deepmimic", broken, tmp_path / f"out{workers}", workers=workers, progress=False,
                          include=lambda clip: clip.name in only)
