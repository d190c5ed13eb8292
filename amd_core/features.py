"""HumanML3D's 263-d motion features: joints -> features and features -> joints.

A clip of F joint frames encodes to F-1 feature rows (velocities need two frames). A row is:

    root_rot_vel  (1)   root angular velocity about Y (HumanML3D stores the quaternion's y,
                        i.e. the half angle's sine, through arcsin: half-angle radians)
    root_lin_vel  (2)   root velocity on XZ in the root's facing frame
    root_y        (1)   root height
    ric           (63)  joints 1..21 relative to the root, in the root's facing frame
    rot6d         (126) joints 1..21 per-bone rotations (see amd_core.skeleton), continuous 6D
    local_vel     (66)  all 22 joints' velocities in the facing frame
    foot_contact  (4)   l_ankle, l_foot, r_ankle, r_foot: squared displacement < 0.002

Decoding (`features_to_joints`) integrates root_rot_vel and root_lin_vel and places ric
around the root, as HumanML3D's recover_from_ric does; it yields one joint frame per row.
"""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.rotations import qbetween, qinv, qmul, qrot, quat_to_6d, yaw_quaternion
from amd_core.skeleton import (
    FOOT_JOINTS,
    NUM_JOINTS,
    chain_inverse_kinematics,
    facing_directions,
    retarget_to_target,
)

from amd_core.motion_format import FEATURE_DIM
FOOT_CONTACT_THRESHOLD = 0.002  # squared metres per frame, HumanML3D's feet_thre


class FeatureLayout:
    """Where each part of a 263-d row lives (read-only class attributes)."""

    root_rot_vel = slice(0, 1)
    root_lin_vel = slice(1, 3)
    root_y = slice(3, 4)
    ric = slice(4, 67)
    rot6d = slice(67, 193)
    local_vel = slice(193, 259)
    foot_contact = slice(259, FEATURE_DIM)

    PART_NAMES = ("root_rot_vel", "root_lin_vel", "root_y", "ric", "rot6d", "local_vel", "foot_contact")

    @classmethod
    def parts(cls) -> dict[str, slice]:
        return {name: getattr(cls, name) for name in cls.PART_NAMES}


LAYOUT = FeatureLayout()


def _check_joints(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise InvalidInputError(
            f"joints must have shape (frames, {NUM_JOINTS}, 3), got {joints.shape}; "
            "pass SMPL-22 joint positions in metres, Y up"
        )
    if joints.shape[0] < 2:
        raise InvalidInputError("a motion needs at least 2 frames to have velocities")
    if not np.isfinite(joints).all():
        raise InvalidInputError("joints contain NaN or infinite values")
    return joints


def canonicalize_joints(joints: np.ndarray) -> np.ndarray:
    """Retarget to the target skeleton, put on the floor, start at the XZ origin facing +Z.

    These are the joints a clip's features decode back to (HumanML3D's global positions).
    """
    positions = retarget_to_target(_check_joints(joints))
    positions[:, :, 1] -= positions[:, :, 1].min()
    positions = positions - positions[0, 0] * np.array([1.0, 0.0, 1.0])
    forward = facing_directions(positions[:1])
    turn = qbetween(forward, np.array([[0.0, 0.0, 1.0]]))
    return qrot(np.broadcast_to(turn, positions.shape[:-1] + (4,)), positions)


def foot_contacts(joints: np.ndarray, threshold: float = FOOT_CONTACT_THRESHOLD) -> np.ndarray:
    """(F-1, 4) contact flags for l_ankle, l_foot, r_ankle, r_foot as float 0/1."""
    feet = joints[:, list(FOOT_JOINTS)]
    displacement = ((feet[1:] - feet[:-1]) ** 2).sum(-1)
    return (displacement < threshold).astype(np.float64)


def joints_to_features(joints: np.ndarray) -> np.ndarray:
    """The full HumanML3D pipeline: joints (F, 22, 3) -> features (F-1, 263) float32."""
    positions = canonicalize_joints(joints)
    return canonical_joints_to_features(positions)


def canonical_joints_to_features(positions: np.ndarray) -> np.ndarray:
    """Features of joints already canonicalised (retargeted, floored, at origin, facing +Z)."""
    frames = positions.shape[0]
    contacts = foot_contacts(positions)

    quats = chain_inverse_kinematics(positions, smooth_forward=True)
    rot6d = quat_to_6d(quats)[:, 1:].reshape(frames, -1)
    root_rot = quats[:, 0]

    root_velocity = qrot(root_rot[1:], positions[1:, 0] - positions[:-1, 0])
    root_turn = qmul(root_rot[1:], qinv(root_rot[:-1]))
    # Take the short way round: when the facing crosses -Z the difference of two shortest-arc
    # quaternions comes out with w < 0, and HumanML3D's bare arcsin(y) would then spin the
    # root the wrong way (decoding such a clip makes the body whip round in one frame).
    root_turn = np.where(root_turn[:, :1] < 0, -root_turn, root_turn)
    root_rot_vel = np.arcsin(np.clip(root_turn[:, 2:3], -1.0, 1.0))

    local = positions.copy()
    local[..., 0] -= local[:, 0:1, 0]
    local[..., 2] -= local[:, 0:1, 2]
    per_joint_rot = np.broadcast_to(root_rot[:, None], local.shape[:-1] + (4,))
    local = qrot(per_joint_rot, local)

    velocity = qrot(per_joint_rot[:-1], positions[1:] - positions[:-1])

    features = np.concatenate(
        [
            root_rot_vel,
            root_velocity[:, [0, 2]],
            local[:-1, 0, 1:2],
            local[:-1, 1:].reshape(frames - 1, -1),
            rot6d[:-1],
            velocity.reshape(frames - 1, -1),
            contacts,
        ],
        axis=-1,
    )
    return features.astype(np.float32)


def root_trajectory(features):
    """Root rotation quaternions (..., F, 4) and positions (..., F, 3) integrated from features."""
    is_numpy = isinstance(features, np.ndarray)
    rot_vel = features[..., 0]
    if is_numpy:
        angle = np.zeros_like(rot_vel)
        angle[..., 1:] = rot_vel[..., :-1]
        angle = np.cumsum(angle, axis=-1)
    else:
        import torch

        angle = torch.cat([torch.zeros_like(rot_vel[..., :1]), rot_vel[..., :-1]], dim=-1)
        angle = torch.cumsum(angle, dim=-1)
    # HumanML3D's yaw quaternion is (cos a, 0, sin a, 0): a is the half angle.
    root_quat = yaw_quaternion(2 * angle)

    zeros = features[..., :1, 1:3] * 0
    planar = features[..., :-1, 1:3]
    if is_numpy:
        planar = np.concatenate([zeros, planar], axis=-2)
        step = np.stack([planar[..., 0], np.zeros_like(planar[..., 0]), planar[..., 1]], -1)
        position = np.cumsum(qrot(qinv(root_quat), step), axis=-2)
        position[..., 1] = features[..., 3]
    else:
        import torch

        planar = torch.cat([zeros, planar], dim=-2)
        step = torch.stack([planar[..., 0], torch.zeros_like(planar[..., 0]), planar[..., 1]], -1)
        position = torch.cumsum(qrot(qinv(root_quat), step), dim=-2)
        position = torch.cat([position[..., :1], features[..., 3:4], position[..., 2:3]], dim=-1)
    return root_quat, position


def features_to_joints(features):
    """Features (..., F, 263), numpy or torch, to joints (..., F, 22, 3) of the same kind."""
    if features.shape[-1] != FEATURE_DIM:
        raise InvalidInputError(
            f"features must have {FEATURE_DIM} values per frame, got shape {tuple(features.shape)}"
        )
    is_numpy = isinstance(features, np.ndarray)
    if is_numpy:
        features = np.asarray(features, dtype=np.float64)
    root_quat, root_pos = root_trajectory(features)
    local = features[..., LAYOUT.ric].reshape(tuple(features.shape[:-1]) + (NUM_JOINTS - 1, 3))
    unturn = qinv(root_quat)[..., None, :]
    if is_numpy:
        unturn = np.broadcast_to(unturn, local.shape[:-1] + (4,))
        world = qrot(unturn, local)
        world[..., 0] += root_pos[..., None, 0]
        world[..., 2] += root_pos[..., None, 2]
        return np.concatenate([root_pos[..., None, :], world], axis=-2)
    import torch

    world = qrot(unturn.expand(local.shape[:-1] + (4,)), local)
    offset = torch.stack(
        [root_pos[..., 0], torch.zeros_like(root_pos[..., 0]), root_pos[..., 2]], -1
    )
    world = world + offset[..., None, :]
    return torch.cat([root_pos[..., None, :], world], dim=-2)
