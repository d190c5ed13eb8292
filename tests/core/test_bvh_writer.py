"""The BVH writer: write -> read -> forward kinematics gives the joints back, without flips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from amd_core.bvh import HIERARCHY_ORDER, read_bvh, write_bvh
from amd_core.bvh.smpl_pose import smpl_offsets, solve_local_rotations
from amd_core.errors import InvalidInputError
from amd_core.rotations import qinv, qmul
from amd_core.skeleton import JOINT_NAMES, PARENTS, forward_kinematics, target_offsets

bvhio = pytest.importorskip("bvhio")

BANDAI_CLIPS = (  # a bow, a fast punch, a run, a turning walk and raised hands
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_bow_active_001.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_punch_normal_002.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_run_normal_007.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk-turn-left_youthful_007.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_raise-up-both-hands_youthful_007.bvh",
)


@pytest.fixture(scope="module")
def reference_joints(shared_data) -> np.ndarray:
    return np.load(shared_data / "humanml3d_reference" / "new_joints" / "012314.npy").astype(np.float64)


@pytest.fixture(scope="module")
def bandai_joints(shared_data) -> dict[str, np.ndarray]:
    """Bandai clips as the dataset builder converts them: SMPL-22, 20 fps, canonical."""
    from amd_core.data.bandai import bandai_to_smpl
    from amd_core.data.clips import resample_positions
    from amd_core.features import canonicalize_joints

    clips = {}
    for name in BANDAI_CLIPS:
        motion = read_bvh(shared_data / "bandai" / name)
        clips[name] = canonicalize_joints(resample_positions(bandai_to_smpl(motion), motion.fps, 20.0))
    return clips


def _read_smpl(path: Path, units: str = "auto"):
    """Read a written file back; positions and local rotations in SMPL-22 joint order."""
    motion = read_bvh(path, units=units)
    order = [motion.names.index(name) for name in JOINT_NAMES]
    return motion, motion.positions[:, order], motion.local_rotations[:, order]


def _angle(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Rotation angle in degrees between quaternions (sign-blind)."""
    dot = np.abs(np.sum(a * b, axis=-1))
    return np.degrees(2 * np.arccos(np.clip(dot, 0.0, 1.0)))


def _errors_mm(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b, axis=-1).max() * 1000)


@pytest.mark.parametrize("order", ["XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"])
@pytest.mark.parametrize("units", ["cm", "m"])
def test_reference_clip_round_trip_within_a_millimetre(tmp_path, reference_joints, order, units):
    path = write_bvh(tmp_path / "clip.bvh", reference_joints, units=units, euler_order=order)
    motion, positions, _ = _read_smpl(path)
    assert motion.units == units and motion.fps == pytest.approx(20.0)
    assert motion.channels[0] == ("Xposition", "Yposition", "Zposition") + tuple(f"{a}rotation" for a in order)
    assert _errors_mm(positions, reference_joints) < 1.0


def test_bandai_clips_round_trip_within_a_millimetre(tmp_path, bandai_joints):
    for name, joints in bandai_joints.items():
        path = write_bvh(tmp_path / "clip.bvh", joints)
        _, positions, _ = _read_smpl(path)
        assert _errors_mm(positions, joints) < 1.0, name


def test_independent_reader_sees_the_same_motion_in_every_order(tmp_path, reference_joints):
    # bvhio decodes the Euler channels itself, so this checks the written order is the one used.
    clip = reference_joints[:40]
    for order in ("XYZ", "ZYX", "YXZ"):
        path = write_bvh(tmp_path / f"{order}.bvh", clip, units="cm", euler_order=order)
        root = bvhio.readAsHierarchy(str(path))
        names = [joint.Name for joint, _, _ in root.layout()]
        index = [names.index(name) for name in JOINT_NAMES]
        positions = np.zeros((len(clip), len(names), 3))
        for frame in range(len(clip)):
            root.loadPose(frame)
            positions[frame] = [tuple(joint.PositionWorld) for joint, _, _ in root.layout()]
        assert _errors_mm(positions[:, index] / 100.0, clip) < 1.0, order


def test_file_layout(tmp_path, reference_joints):
    path = write_bvh(tmp_path / "clip.bvh", reference_joints, units="cm")
    text = path.read_text()
    motion = read_bvh(path)
    assert motion.names == tuple(JOINT_NAMES[j] for j in HIERARCHY_ORDER)
    assert [PARENTS[j] for j in HIERARCHY_ORDER] == [
        -1 if p < 0 else HIERARCHY_ORDER[p] for p in motion.parents
    ]
    assert [len(c) for c in motion.channels] == [6] + [3] * 21
    # End Sites below the feet, the head and the wrists.
    assert sorted(motion.names[p] for p in motion.end_site_parents) == sorted(
        ["l_foot", "r_foot", "head", "l_wrist", "r_wrist"]
    )
    # Chain bones carry the target skeleton's offsets (centimetres in the file).
    chain = [4, 5, 7, 8, 10, 11, 16, 17, 18, 19, 20, 21, 6, 15]
    np.testing.assert_allclose(
        motion.offsets[[motion.names.index(JOINT_NAMES[j]) for j in chain]], target_offsets()[chain], atol=1e-8
    )
    assert "Frame Time: 0.05\n" in text and f"Frames: {len(reference_joints)}\n" in text
    assert not list(tmp_path.glob("*.partial"))


def test_branch_offsets_take_the_motions_shape_in_the_targets_orientation(reference_joints):
    from amd_core.bvh.smpl_pose import BRANCHES, _kabsch

    offsets = smpl_offsets(reference_joints)
    target = target_offsets()
    for joint, children in BRANCHES.items():
        kids = list(children)
        np.testing.assert_allclose(np.linalg.norm(offsets[kids], axis=-1), np.linalg.norm(target[kids], axis=-1))
        # The triangle has the motion's angles (SMPL's hips sit below the pelvis) ...
        posed = reference_joints[0, kids] - reference_joints[0, joint]
        unit = lambda v: v / np.linalg.norm(v, axis=-1, keepdims=True)  # noqa: E731
        np.testing.assert_allclose(unit(offsets[kids]) @ unit(offsets[kids]).T, unit(posed) @ unit(posed).T, atol=1e-4)
        # ... and the target's orientation, so the rest pose still faces +Z, Y up.
        turn = Rotation.from_matrix(_kabsch(target[kids], offsets[kids][None])[0])
        assert np.degrees(turn.magnitude()) < 5.0, joint


@pytest.mark.parametrize("fps", [30, 60])
def test_resampling_keeps_the_original_frames_and_is_smooth(tmp_path, reference_joints, fps):
    path = write_bvh(tmp_path / "clip.bvh", reference_joints, fps=fps)
    motion, positions, _ = _read_smpl(path)
    assert motion.fps == pytest.approx(fps)
    frames = len(reference_joints)
    assert motion.num_frames == int(np.floor((frames - 1) * fps / 20 + 1e-6)) + 1
    # Output frames falling on 20 fps instants reproduce the joints.
    step = 3 if fps == 60 else None
    if step:
        assert _errors_mm(positions[::step], reference_joints) < 1.0
    else:
        assert _errors_mm(positions[::3], reference_joints[::2]) < 1.0
    # In between, slerp follows the arcs of the joints' rotations: off the straight chord
    # between neighbouring frames by a fraction of how far the body moves, never a detour.
    times = np.arange(motion.num_frames) / fps
    source_times = np.arange(frames) / 20.0
    linear = np.stack(
        [np.stack([np.interp(times, source_times, reference_joints[:, j, k]) for k in range(3)], -1)
         for j in range(22)], 1)  # fmt: skip
    lower = np.minimum(np.floor(times * 20 + 1e-9).astype(int), frames - 2)
    chord = np.linalg.norm(reference_joints[lower + 1] - reference_joints[lower], axis=-1).max(axis=1)
    assert (np.linalg.norm(positions - linear, axis=-1).max(axis=1) <= 0.3 * chord + 1e-3).all()
    bones = np.linalg.norm(positions[:, 1:] - positions[:, list(PARENTS[1:])], axis=-1)
    assert bones.std(axis=0).max() < 1e-6  # rotations interpolate, bones never shrink


def _bone_turn(joints: np.ndarray, joint: int, child: int, parent_world: np.ndarray) -> np.ndarray:
    """Degrees the bone joint->child turns per frame, seen from its parent's frame."""
    from amd_core.rotations import qrot

    bone = qrot(qinv(parent_world), joints[:, child] - joints[:, joint])
    bone /= np.linalg.norm(bone, axis=-1, keepdims=True)
    return np.degrees(np.arccos(np.clip(np.sum(bone[1:] * bone[:-1], -1), -1, 1)))


def _world(local: np.ndarray) -> np.ndarray:
    world = np.zeros_like(local)
    for joint, parent in enumerate(PARENTS):
        world[:, joint] = local[:, joint] if parent < 0 else qmul(world[:, parent], local[:, joint])
    return world


def test_no_flips_on_real_clips(tmp_path, reference_joints, bandai_joints):
    """A joint's rotation changes between frames by the turn of its bone plus a bounded twist.

    A flip (a twist that jumps by about half a turn while the bone barely moves) would exceed
    the bone's own turn by ~180 degrees; real twisting at 20 fps stays far below 30.
    """
    from amd_core.bvh.smpl_pose import CHILDREN, LEAVES

    for name, joints in {"reference": reference_joints, **bandai_joints}.items():
        path = write_bvh(tmp_path / "clip.bvh", joints, euler_order="ZXY")
        _, _, local = _read_smpl(path)
        world = _world(local)
        steps = _angle(local[1:], local[:-1])
        for joint in range(1, 22):
            if joint in LEAVES or len(CHILDREN[joint]) != 1:
                continue
            turn = _bone_turn(joints, joint, CHILDREN[joint][0], world[:, PARENTS[joint]])
            assert (steps[:, joint] - turn).max() < 30.0, (name, JOINT_NAMES[joint])
        # Euler channels never wrap by 360 degrees between frames either.
        text = path.read_text().split("Frame Time: 0.05\n")[1]
        values = np.array([line.split() for line in text.splitlines()], dtype=float)
        assert np.abs(np.diff(values[:, 3:], axis=0)).max() < 180.0, name


def _limb_clip(thigh_twist_deg: np.ndarray, knee_bend_deg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joints by FK of the target skeleton: left thigh flexed 30 degrees and twisted, knee bent."""
    frames = len(thigh_twist_deg)
    local = np.zeros((frames, 22, 4))
    local[..., 0] = 1.0
    hip = Rotation.from_euler("x", -30, degrees=True) * Rotation.from_euler("y", thigh_twist_deg[:, None], degrees=True)
    local[:, 1] = hip.as_quat(scalar_first=True)
    local[:, 4] = Rotation.from_euler("x", knee_bend_deg[:, None], degrees=True).as_quat(scalar_first=True)
    root = np.tile([0.0, 0.9, 0.0], (frames, 1))
    return forward_kinematics(PARENTS, target_offsets(), local, root), local


def test_thigh_twist_recovered_from_the_bent_knee():
    twist = np.linspace(-40, 40, 30)
    joints, local = _limb_clip(twist, np.full(30, 60.0))
    solved = solve_local_rotations(joints, smpl_offsets(joints))
    assert _angle(solved[:, 1], local[:, 1]).max() < 1.0
    np.testing.assert_allclose(forward_kinematics(PARENTS, smpl_offsets(joints), solved, joints[:, 0]), joints, atol=1e-9)


def test_limb_passing_through_straight_keeps_its_twist():
    # The knee straightens, overshoots by 4 degrees (as locked knees do) and bends again; the
    # positions say nothing about the thigh's twist meanwhile, so it must hold, not flip.
    bend = np.concatenate([np.linspace(50, -4, 20), np.linspace(-4, 50, 20)])
    joints, local = _limb_clip(np.full(40, 35.0), bend)
    solved = solve_local_rotations(joints, smpl_offsets(joints))
    assert _angle(solved[1:, 1], solved[:-1, 1]).max() < 6.0
    bent = np.abs(bend) > 20
    assert _angle(solved[bent, 1], local[bent, 1]).max() < 3.0


def test_arm_circling_overhead_keeps_the_elbows_twist():
    # The left arm, elbow bent, circles 10 degrees off straight up: nearly half a turn from its
    # rest direction (hanging), where the twist-free guess spins about the arm. The bent elbow
    # shows the real twist, and the solved rotation follows it without jumps.
    frames = 60
    local = np.zeros((frames, 22, 4))
    local[..., 0] = 1.0
    circle = Rotation.from_euler("y", np.linspace(0, 354, frames)[:, None], degrees=True)
    arm = circle * Rotation.from_euler("z", 170, degrees=True)
    local[:, 16] = arm.as_quat(scalar_first=True)
    local[:, 18] = Rotation.from_euler("x", -70, degrees=True).as_quat(scalar_first=True)
    joints = forward_kinematics(PARENTS, target_offsets(), local, np.tile([0.0, 0.9, 0.0], (frames, 1)))
    solved = solve_local_rotations(joints, smpl_offsets(joints))
    assert _angle(solved[:, 16], local[:, 16]).max() < 3.0
    assert _angle(solved[1:, 16], solved[:-1, 16]).max() < 8.0  # the arm itself turns 6 a frame
    np.testing.assert_allclose(forward_kinematics(PARENTS, smpl_offsets(joints), solved, joints[:, 0]), joints, atol=1e-9)


def test_jittery_bones_stay_close_instead_of_piling_up(tmp_path, reference_joints):
    # Generated motion does not keep its bone lengths exactly. BVH bones are rigid, so each
    # joint is aimed from where the file puts its parent: the error stays about the jitter
    # (2 mm per joint here) rather than growing towards the hands and feet.
    jittery = reference_joints + np.random.default_rng(0).normal(scale=0.002, size=reference_joints.shape)
    _, positions, _ = _read_smpl(write_bvh(tmp_path / "clip.bvh", jittery))
    error = np.linalg.norm(positions - jittery, axis=-1)
    assert error.mean() < 0.003
    assert error[:, [20, 21, 10, 11]].mean() < 0.004  # wrists and toes, ends of the chains


def test_motion_skeleton_keeps_a_foreign_skeletons_bones(tmp_path, shared_data):
    # Bandai joints straight from the capture (its own bone lengths, 30 fps) round-trip too
    # when the file takes the motion's own bone lengths.
    from amd_core.data.bandai import bandai_to_smpl

    motion = read_bvh(shared_data / "bandai" / BANDAI_CLIPS[0])
    joints = bandai_to_smpl(motion)
    path = write_bvh(tmp_path / "clip.bvh", joints, fps=30, source_fps=30, skeleton="motion")
    _, positions, _ = _read_smpl(path)
    assert _errors_mm(positions, joints) < 1.0


@pytest.mark.parametrize(
    "change, message",
    [
        ({"joints": np.zeros((10, 263))}, "shape \\(frames, 22, 3\\)"),
        ({"euler_order": "XXY"}, "euler_order must be one of"),
        ({"units": "inch"}, "units must be one of"),
        ({"fps": 0}, "fps must be a positive"),
        ({"skeleton": "smpl"}, "skeleton must be"),
        ({"joint_names": ["a"] * 22}, "22 distinct names"),
    ],
)
def test_bad_arguments_are_clear_errors(tmp_path, reference_joints, change, message):
    arguments = {"joints": reference_joints[:5], **change}
    with pytest.raises(InvalidInputError, match=message):
        write_bvh(tmp_path / "x.bvh", **arguments)
    assert not (tmp_path / "x.bvh").exists()


def test_nan_and_collapsed_joints_are_clear_errors(tmp_path, reference_joints):
    broken = reference_joints[:5].copy()
    broken[3, 7] = np.nan
    with pytest.raises(InvalidInputError, match="frame 3 are not finite"):
        write_bvh(tmp_path / "x.bvh", broken)
    collapsed = reference_joints[:5].copy()
    collapsed[2, 18] = collapsed[2, 16]
    with pytest.raises(InvalidInputError, match="frame 2: l_elbow sits on its parent l_shoulder"):
        write_bvh(tmp_path / "x.bvh", collapsed)
