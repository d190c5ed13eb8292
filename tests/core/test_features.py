"""HumanML3D features against the real reference clip: the numbers the format's users rely on."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from amd_core.errors import InvalidInputError
from amd_core.features import (
    FEATURE_DIM,
    FeatureLayout,
    canonicalize_joints,
    features_to_joints,
    joints_to_features,
)
from amd_core.skeleton import TARGET_BONE_LENGTHS, bone_lengths, facing_directions

# HumanML3D's own pipeline, re-encoding the reference joints, reaches these errors; the
# project's encoder must do at least as well (see the motion core issue).
PIPELINE_TOLERANCE = {
    "root_rot_vel": 3.1e-4,
    "root_lin_vel": 5e-4,
    "root_y": 1e-6,
    "ric": 7e-3,
    "rot6d": 1.4e-2,
    "local_vel": 5e-4,
}


def test_reference_features_decode_to_reference_joints(reference_clip):
    joints = features_to_joints(reference_clip["features"])
    assert joints.shape == reference_clip["joints"].shape
    assert np.abs(joints - reference_clip["joints"]).max() < 1e-5


def test_torch_decoding_matches_numpy_and_batches(reference_clip):
    features = reference_clip["features"]
    batch = torch.from_numpy(np.stack([features, features[::-1].copy()]))
    decoded = features_to_joints(batch)
    assert decoded.shape == (2, len(features), 22, 3)
    assert torch.allclose(decoded[0].double(), torch.from_numpy(features_to_joints(features)), atol=1e-5)


def test_reference_joints_encode_back_to_reference_features(reference_clip):
    encoded = joints_to_features(reference_clip["joints"])
    reference = reference_clip["features"][: len(encoded)]
    assert encoded.shape == (len(reference_clip["joints"]) - 1, FEATURE_DIM)
    for part, tolerance in PIPELINE_TOLERANCE.items():
        column = FeatureLayout.parts()[part]
        error = np.abs(encoded[:, column] - reference[:, column]).max()
        assert error <= tolerance, f"{part}: {error} > {tolerance}"
    # Away from the end, where the smoothed facing sees the same frames, local positions agree closer.
    inner = np.abs(encoded[:-25, FeatureLayout.ric] - reference[:-25, FeatureLayout.ric]).max()
    assert inner <= 1.5e-3
    contacts = FeatureLayout.foot_contact
    assert np.array_equal(encoded[:, contacts], reference[:, contacts])


def test_canonical_joints_round_trip_through_features(reference_clip):
    canonical = canonicalize_joints(reference_clip["joints"])
    decoded = features_to_joints(joints_to_features(reference_clip["joints"]))
    assert np.abs(decoded - canonical[:-1]).max() < 1e-6


def test_canonical_joints_are_on_the_floor_at_the_origin_facing_z():
    rng = np.random.default_rng(0)
    reference = _a_walk()
    # Move, turn and lift the clip: canonicalisation must undo all of it.
    yaw = 1.3
    turn = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
    moved = reference @ turn.T + np.array([3.0, 0.7, -2.0]) + rng.normal(0, 1e-4, reference.shape)
    canonical = canonicalize_joints(moved)
    assert abs(canonical[..., 1].min()) < 1e-9
    assert np.allclose(canonical[0, 0, [0, 2]], 0.0)
    # Facing +Z at the first frame, from hips and shoulders.
    forward = facing_directions(canonical[:1])[0]
    assert np.allclose(forward, [0, 0, 1], atol=1e-9)
    lengths = bone_lengths(canonical)
    assert np.abs(lengths - TARGET_BONE_LENGTHS).max() < 1e-6


def test_bad_joint_arrays_get_a_clear_error():
    with pytest.raises(InvalidInputError, match=r"shape \(frames, 22, 3\)"):
        joints_to_features(np.zeros((10, 24, 3)))
    with pytest.raises(InvalidInputError, match="at least 2 frames"):
        joints_to_features(np.zeros((1, 22, 3)))
    bad = _a_walk()
    bad[3, 4, 1] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        joints_to_features(bad)
    with pytest.raises(InvalidInputError, match="263"):
        features_to_joints(np.zeros((10, 251)))


def _a_walk() -> np.ndarray:
    """A synthetic but plausible motion: the target skeleton's rest pose walking forward."""
    from amd_core.skeleton import target_skeleton, forward_kinematics

    skeleton = target_skeleton()
    frames = 60
    quats = np.zeros((frames, 22, 4))
    quats[..., 0] = 1.0
    phase = np.linspace(0, 4 * np.pi, frames)
    for joint, sign in ((1, 1), (2, -1)):  # swing the hips about X
        angle = 0.4 * sign * np.sin(phase)
        quats[:, joint] = np.stack([np.cos(angle / 2), np.sin(angle / 2), 0 * angle, 0 * angle], -1)
    root = np.stack([0 * phase, 0.95 + 0.02 * np.sin(2 * phase), np.linspace(0, 2.5, frames)], -1)
    return forward_kinematics(skeleton.parents, skeleton.offsets, quats, root)


def test_a_turn_through_the_back_keeps_the_root_on_its_path():
    """A walk that turns 270 degrees crosses facing -Z; decoding must not spin the body round."""
    from amd_core.rotations import qrot, yaw_quaternion

    walk = _a_walk()
    frames = len(walk)
    yaw = np.linspace(0, 1.5 * np.pi, frames)
    root = walk[:, :1]
    turned = qrot(yaw_quaternion(yaw)[:, None, :].repeat(22, 1), walk - root) + root
    canonical = canonicalize_joints(turned)
    decoded = features_to_joints(joints_to_features(turned))
    assert np.abs(decoded - canonical[:-1]).max() < 1e-3
