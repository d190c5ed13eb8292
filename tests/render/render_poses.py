"""Known poses of the SMPL-22 target skeleton, built by forward kinematics for the tests."""

from __future__ import annotations

import numpy as np

from amd_core.skeleton import JOINT_NAMES, PARENTS, forward_kinematics, target_offsets

X, Z = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0])


def axis_angle(axis: np.ndarray, degrees: float) -> np.ndarray:
    half = np.radians(degrees) / 2.0
    return np.concatenate([[np.cos(half)], np.sin(half) * axis])  # w, x, y, z


def pose_from_rotations(rotations: dict[str, np.ndarray]) -> np.ndarray:
    """(22, 3) joints of the target skeleton with these local rotations, feet on the floor."""
    quats = np.tile([1.0, 0.0, 0.0, 0.0], (len(PARENTS), 1))
    for name, quat in rotations.items():
        quats[JOINT_NAMES.index(name)] = quat
    joints = forward_kinematics(PARENTS, target_offsets(), quats, np.zeros(3))
    joints[:, 1] -= joints[:, 1].min()
    return joints.astype(np.float32)


def t_pose() -> np.ndarray:
    """Standing, arms straight out to the sides (the rest pose hangs them down)."""
    return pose_from_rotations({"l_collar": axis_angle(Z, 90.0), "r_collar": axis_angle(Z, -90.0)})


def walking_pose() -> np.ndarray:
    """Mid-stride: left leg forward, right leg back with its knee bent, arms swinging opposite."""
    return pose_from_rotations(
        {
            "l_hip": axis_angle(X, -28.0),
            "l_knee": axis_angle(X, 8.0),
            "r_hip": axis_angle(X, 22.0),
            "r_knee": axis_angle(X, 35.0),
            "r_ankle": axis_angle(X, -20.0),
            "l_shoulder": axis_angle(X, 22.0),
            "l_elbow": axis_angle(X, -15.0),
            "r_shoulder": axis_angle(X, -24.0),
            "r_elbow": axis_angle(X, -30.0),
        }
    )
