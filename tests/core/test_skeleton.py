"""The SMPL-22 skeleton, kinematics and rotation conversions."""

from __future__ import annotations

import numpy as np
import torch
from scipy.spatial.transform import Rotation

from amd_core import rotations as R
from amd_core.skeleton import (
    JOINT_NAMES,
    KINEMATIC_CHAINS,
    PARENTS,
    TARGET_BONE_LENGTHS,
    bone_lengths,
    chain_forward_kinematics,
    chain_inverse_kinematics,
    forward_kinematics,
    target_skeleton,
)


def test_chains_and_parents_agree():
    assert len(JOINT_NAMES) == len(PARENTS) == 22
    for chain in KINEMATIC_CHAINS:
        for parent, child in zip(chain[:-1], chain[1:]):
            assert PARENTS[child] == parent


def test_target_bone_lengths_are_the_reference_clips(reference_clip):
    lengths = bone_lengths(reference_clip["joints"].astype(np.float64))
    assert np.abs(lengths - TARGET_BONE_LENGTHS).max() < 2e-6


def test_chain_ik_then_fk_reproduces_joints(reference_clip):
    joints = reference_clip["joints"].astype(np.float64)
    quats = chain_inverse_kinematics(joints, smooth_forward=True)
    rebuilt = chain_forward_kinematics(quats, joints[:, 0])
    assert np.abs(rebuilt - joints).max() < 1e-5
    rebuilt_torch = chain_forward_kinematics(torch.from_numpy(quats), torch.from_numpy(joints[:, 0]))
    assert torch.allclose(rebuilt_torch, torch.from_numpy(rebuilt), atol=1e-9)


def test_hierarchical_fk_matches_scipy_composition():
    skeleton = target_skeleton()
    rng = np.random.default_rng(1)
    local = Rotation.random(22 * 5, random_state=2)
    quats = R.from_scipy(local, (5, 22))
    root = rng.normal(size=(5, 3))
    positions = forward_kinematics(skeleton.parents, skeleton.offsets, quats, root)
    # Independent: compose scipy rotations down the hierarchy.
    for frame in range(5):
        world = [None] * 22
        for joint, parent in enumerate(skeleton.parents):
            rot = local[frame * 22 + joint]
            if parent < 0:
                world[joint] = (rot, root[frame])
            else:
                parent_rot, parent_pos = world[parent]
                world[joint] = (parent_rot * rot, parent_pos + parent_rot.apply(skeleton.offsets[joint]))
        expected = np.stack([position for _, position in world])
        assert np.allclose(positions[frame], expected, atol=1e-10)


def test_rotation_conversions_round_trip():
    rotation = Rotation.random(64, random_state=3)
    quats = R.from_scipy(rotation)
    assert np.allclose(R.quat_to_matrix(quats), rotation.as_matrix(), atol=1e-12)
    back = R.sixd_to_quat(R.quat_to_6d(quats))
    assert np.allclose(np.abs((back * quats).sum(-1)), 1.0, atol=1e-10)
    vectors = np.random.default_rng(4).normal(size=(64, 3))
    assert np.allclose(R.qrot(quats, vectors), rotation.apply(vectors), atol=1e-12)
    assert np.allclose(R.qmul(quats, R.qinv(quats))[..., 0], 1.0)
    torch_quats = torch.from_numpy(quats)
    assert torch.allclose(R.quat_to_6d(torch_quats), torch.from_numpy(R.quat_to_6d(quats)))
    assert torch.allclose(R.sixd_to_matrix(R.quat_to_6d(torch_quats)), torch.from_numpy(rotation.as_matrix()))


def test_qbetween_turns_one_direction_onto_another():
    rng = np.random.default_rng(5)
    a = rng.normal(size=(100, 3))
    b = rng.normal(size=(100, 3))
    q = R.qbetween(a, b)
    turned = R.qrot(q, a / np.linalg.norm(a, axis=-1, keepdims=True))
    assert np.allclose(turned, b / np.linalg.norm(b, axis=-1, keepdims=True), atol=1e-9)


def test_qfix_removes_sign_flips():
    quats = R.from_scipy(Rotation.from_euler("y", np.linspace(0, 3, 50)[:, None]))
    flipped = quats.copy()
    flipped[10:30] *= -1
    fixed = R.qfix(flipped)
    assert (np.sum(fixed[1:] * fixed[:-1], axis=-1) > 0).all()
