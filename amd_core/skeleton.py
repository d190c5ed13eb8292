"""The SMPL-22 skeleton of the HumanML3D format, and forward / inverse kinematics.

Two rotation conventions live here, and the names say which one a function uses:

* **Hierarchical** (BVH's): a joint's local rotation turns the offsets of all its children;
  `forward_kinematics(parents, offsets, local_quats, root_positions)` works for any skeleton.
* **Per-bone** (HumanML3D's): the quaternion stored at joint k turns the rest bone
  parent(k) -> k, relative to the accumulated rotation of the bones before it *along its
  kinematic chain*, and every chain starts from the root's rotation (so the collars are
  relative to the pelvis, not to spine3). This is what HumanML3D's 6D features encode;
  `chain_inverse_kinematics` and `chain_forward_kinematics` implement it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.rotations import qbetween, qinv, qmul, qrot

JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "l_hip", "r_hip", "spine1", "l_knee", "r_knee", "spine2", "l_ankle", "r_ankle",
    "spine3", "l_foot", "r_foot", "neck", "l_collar", "r_collar", "head", "l_shoulder",
    "r_shoulder", "l_elbow", "r_elbow", "l_wrist", "r_wrist",
)  # fmt: skip
NUM_JOINTS = len(JOINT_NAMES)

PARENTS: tuple[int, ...] = (-1, 0, 0, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 9, 9, 12, 13, 14, 16, 17, 18, 19)

KINEMATIC_CHAINS: tuple[tuple[int, ...], ...] = (
    (0, 2, 5, 8, 11),
    (0, 1, 4, 7, 10),
    (0, 3, 6, 9, 12, 15),
    (9, 14, 17, 19, 21),
    (9, 13, 16, 18, 20),
)

FOOT_JOINTS: tuple[int, ...] = (7, 10, 8, 11)  # l_ankle, l_foot, r_ankle, r_foot: contact order
LEFT_FOOT_JOINTS: tuple[int, int] = (7, 10)
RIGHT_FOOT_JOINTS: tuple[int, int] = (8, 11)
LEGS: tuple[tuple[int, int, int, int], ...] = ((1, 4, 7, 10), (2, 5, 8, 11))  # hip, knee, ankle, foot: left, right
# r_hip, l_hip, r_shoulder, l_shoulder: the facing direction comes from these.
FACE_JOINTS: tuple[int, int, int, int] = (2, 1, 17, 16)

# Unit rest direction of the bone ending at each joint (HumanML3D's t2m_raw_offsets).
REST_DIRECTIONS = np.array(
    [
        [0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, -1, 0], [0, 1, 0],
        [0, -1, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, 1], [0, 1, 0], [1, 0, 0],
        [-1, 0, 0], [0, 0, 1], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0], [0, -1, 0],
        [0, -1, 0],
    ],
    dtype=np.float64,
)  # fmt: skip

# Bone lengths (metres) of HumanML3D's target skeleton, joints 1..21, as its reference clip
# 012314 carries them (tests/core check these against ../shared/data/humanml3d_reference).
TARGET_BONE_LENGTHS = np.array(
    [
        0.1030740, 0.1098834, 0.1315682, 0.3936232, 0.3901882, 0.1431902, 0.4324330,
        0.4256434, 0.0573647, 0.1433818, 0.1494191, 0.2193600, 0.1374868, 0.1433828,
        0.1030392, 0.1316140, 0.1229844, 0.2568399, 0.2630919, 0.2660118, 0.2698763,
    ]
)  # fmt: skip


@dataclass(frozen=True)
class Skeleton:
    """Joint names, parent indices (-1 for the root) and rest offsets (J, 3) in metres."""

    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray

    def __post_init__(self) -> None:
        if not (len(self.names) == len(self.parents) == len(self.offsets)):
            raise ValueError("names, parents and offsets must describe the same number of joints")
        for joint, parent in enumerate(self.parents):
            if parent >= joint:
                raise ValueError(f"joint {joint} ({self.names[joint]}) must come after its parent")

    @property
    def num_joints(self) -> int:
        return len(self.names)

    def children(self, joint: int) -> list[int]:
        return [j for j, p in enumerate(self.parents) if p == joint]


def target_offsets() -> np.ndarray:
    """Rest offsets (22, 3) of the target skeleton: unit directions times target bone lengths."""
    lengths = np.concatenate([[0.0], TARGET_BONE_LENGTHS])
    return REST_DIRECTIONS * lengths[:, None]


def target_skeleton() -> Skeleton:
    """The SMPL-22 target skeleton every HumanML3D clip is retargeted to."""
    return Skeleton(JOINT_NAMES, PARENTS, target_offsets())


def bone_lengths(joints: np.ndarray, parents: tuple[int, ...] = PARENTS) -> np.ndarray:
    """Length of the bone ending at each non-root joint, per frame: (..., J-1)."""
    child = np.arange(1, len(parents))
    parent = np.asarray(parents)[1:]
    return np.linalg.norm(joints[..., child, :] - joints[..., parent, :], axis=-1)


def forward_kinematics(parents, offsets, local_quats, root_positions):
    """Hierarchical FK: world positions (..., J, 3) from local rotations (..., J, 4) wxyz.

    `offsets` is (J, 3) or (..., J, 3); a joint's rotation turns its children's offsets.
    """
    num = len(parents)
    world_rot = [None] * num
    positions = [None] * num
    for joint, parent in enumerate(parents):
        if parent < 0:
            world_rot[joint] = local_quats[..., joint, :]
            positions[joint] = root_positions
        else:
            positions[joint] = positions[parent] + qrot(world_rot[parent], offsets[..., joint, :])
            world_rot[joint] = qmul(world_rot[parent], local_quats[..., joint, :])
    return _stack_joints(positions, like=local_quats)


def facing_directions(
    joints: np.ndarray, smooth_sigma: float | None = None, hip_sign: float = 1.0
) -> np.ndarray:
    """Unit forward direction (F, 3) on the ground plane from hips and shoulders.

    With `smooth_sigma`, the directions are smoothed over time by a Gaussian of that many
    frames with the edges held (HumanML3D smooths with sigma 20 for the root rotation).
    `hip_sign=-1` reproduces HumanML3D's inverse kinematics, which unpacks its face joints
    in another order and so subtracts the hip vector instead of adding it; every dataset
    and checkpoint in the format carries that, so the root rotation must too.
    """
    r_hip, l_hip, r_sdr, l_sdr = FACE_JOINTS
    hips = joints[:, r_hip] - joints[:, l_hip]
    across = hip_sign * hips + (joints[:, r_sdr] - joints[:, l_sdr])
    across = across / np.linalg.norm(across, axis=-1, keepdims=True)
    forward = np.cross(np.array([[0.0, 1.0, 0.0]]), across, axis=-1)
    if smooth_sigma:
        from scipy.ndimage import gaussian_filter1d  # here: scipy.ndimage takes long to import

        forward = gaussian_filter1d(forward, smooth_sigma, axis=0, mode="nearest")
    return forward / np.linalg.norm(forward, axis=-1, keepdims=True)


def chain_inverse_kinematics(joints: np.ndarray, smooth_forward: bool = False) -> np.ndarray:
    """HumanML3D's IK: per-bone rotations (F, 22, 4) wxyz aligning rest bones to posed bones.

    Index 0 holds the root rotation, which turns the facing direction onto +Z (smoothed over
    time when `smooth_forward`), the first frame's set to identity as HumanML3D does.
    """
    joints = np.asarray(joints, dtype=np.float64)
    frames = joints.shape[0]
    forward = facing_directions(joints, smooth_sigma=20 if smooth_forward else None, hip_sign=-1.0)
    root_quat = qbetween(forward, np.tile([[0.0, 0.0, 1.0]], (frames, 1)))
    root_quat[0] = [1.0, 0.0, 0.0, 0.0]
    quats = np.zeros(joints.shape[:-1] + (4,))
    quats[:, 0] = root_quat
    for chain in KINEMATIC_CHAINS:
        accumulated = root_quat
        for parent, child in zip(chain[:-1], chain[1:]):
            rest = np.broadcast_to(REST_DIRECTIONS[child], (frames, 3))
            bone = joints[:, child] - joints[:, parent]
            bone = bone / np.linalg.norm(bone, axis=-1, keepdims=True)
            local = qmul(qinv(accumulated), qbetween(rest, bone))
            quats[:, child] = local
            accumulated = qmul(accumulated, local)
    return quats


def chain_forward_kinematics(quats, root_positions, offsets=None):
    """HumanML3D's FK: joints (F, 22, 3) from per-bone rotations and root positions."""
    offsets = target_offsets() if offsets is None else offsets
    is_numpy = isinstance(quats, np.ndarray)
    positions = [None] * NUM_JOINTS
    positions[0] = root_positions
    for chain in KINEMATIC_CHAINS:
        accumulated = quats[..., 0, :]
        for parent, child in zip(chain[:-1], chain[1:]):
            accumulated = qmul(accumulated, quats[..., child, :])
            offset = offsets[..., child, :]
            if not is_numpy and isinstance(offset, np.ndarray):
                offset = quats.new_tensor(offset)
            positions[child] = qrot(accumulated, offset) + positions[parent]
    return _stack_joints(positions, like=quats)


def _stack_joints(positions: list, like):
    if isinstance(like, np.ndarray):
        return np.stack(positions, -2)
    import torch

    return torch.stack(positions, dim=-2)


def rotations_from_positions(joints: np.ndarray, smooth_forward: bool = True) -> np.ndarray:
    """Per-bone rotations (F, 22, 4) solved from joint positions (HumanML3D's convention)."""
    return chain_inverse_kinematics(joints, smooth_forward=smooth_forward)


def retarget_to_target(joints: np.ndarray) -> np.ndarray:
    """HumanML3D's uniform_skeleton: keep every bone's direction, take the target's lengths.

    The root path is scaled by the ratio of leg lengths (knee->ankle + ankle->foot along
    their rest axes) so the feet neither slide nor stride more than the new legs allow.
    """
    joints = np.asarray(joints, dtype=np.float64)
    source_offsets = REST_DIRECTIONS * np.concatenate([[0.0], bone_lengths(joints[0])])[:, None]
    target = target_offsets()
    leg = (5, 8)  # r_knee, r_ankle: HumanML3D's l_idx1, l_idx2
    source_leg = sum(np.abs(source_offsets[j]).max() for j in leg)
    target_leg = sum(np.abs(target[j]).max() for j in leg)
    scale = target_leg / source_leg
    quats = chain_inverse_kinematics(joints, smooth_forward=False)
    return chain_forward_kinematics(quats, joints[:, 0] * scale, target)
