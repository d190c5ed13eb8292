"""Write SMPL-22 joint positions as a BVH file for Blender, Maya or MotionBuilder.

The hierarchy is SMPL-22 with the target skeleton's offsets (see `amd_core.bvh.smpl_pose` for
the two branch triangles), Y up, the root with position and rotation channels, every other
joint with rotation channels only, and an End Site below each leaf. Rotations are solved from
the positions; reading the file back and running its kinematics reproduces the joints.
"""

from __future__ import annotations

import io
import warnings
from collections.abc import Sequence
from pathlib import Path
from types import MappingProxyType

import numpy as np

from amd_core.atomic_files import write_text_atomically
from amd_core.bvh.resample import resample_motion
from amd_core.bvh.smpl_pose import CHILDREN, LEAVES, smpl_offsets, solve_local_rotations
from amd_core.errors import InvalidInputError
from amd_core.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS, bone_lengths


def _depth_first(joint: int = 0) -> tuple[int, ...]:
    return (joint,) + tuple(j for child in CHILDREN[joint] for j in _depth_first(child))


# A BVH file lists joints depth first, so its joint order is not SMPL's: file joint i is
# SMPL joint HIERARCHY_ORDER[i] (pelvis, l_hip, l_knee, l_ankle, l_foot, r_hip, ...).
HIERARCHY_ORDER: tuple[int, ...] = _depth_first()

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
UNITS_PER_METRE = MappingProxyType({"m": 1.0, "cm": 100.0, "mm": 1000.0})

# End Sites give the leaf bones a length in Blender and Maya: the toes, the top of the head and
# the hands. Metres, in each leaf's rest frame (the rest pose has the arms hanging down).
END_SITE_OFFSETS = MappingProxyType({
    10: (0.0, 0.0, 0.05),  # l_foot: toe tips, forwards
    11: (0.0, 0.0, 0.05),
    15: (0.0, 0.12, 0.0),  # head: crown, upwards
    20: (0.0, -0.08, 0.0),  # l_wrist: the hand, continuing the forearm
    21: (0.0, -0.08, 0.0),
})


def write_bvh(
    path: str | Path,
    joints: np.ndarray,
    fps: float = 20,
    units: str = "cm",
    euler_order: str = "ZXY",
    source_fps: float = 20,
    joint_names: Sequence[str] = JOINT_NAMES,
    skeleton: str = "target",
) -> Path:
    """Write joints (F, 22, 3), metres, Y up, at `source_fps`, as BVH at `fps` (resampled with slerp).

    `units` is the file's length unit ("cm", the default of most tools, "m" or "mm");
    `euler_order` the rotation channel order, any of XYZ XZY YXZ YZX ZXY ZYX. `skeleton`
    "target" gives the bones HumanML3D's target lengths (what features decode to; joints of
    another skeleton keep their bone directions and root path but take these lengths),
    "motion" the clip's own mean bone lengths. The file is written to a temporary name and
    renamed, so an interrupted export never leaves half a file.
    """
    text = bvh_text(joints, fps=fps, units=units, euler_order=euler_order, source_fps=source_fps,
                    joint_names=joint_names, skeleton=skeleton)
    return write_text_atomically(path, text, newline="\n")


def bvh_text(
    joints: np.ndarray,
    fps: float = 20,
    units: str = "cm",
    euler_order: str = "ZXY",
    source_fps: float = 20,
    joint_names: Sequence[str] = JOINT_NAMES,
    skeleton: str = "target",
) -> str:
    """The BVH file's text; `write_bvh` documents the arguments."""
    joints = _check_joints(joints)
    order = _check_order(euler_order)
    scale = _check_units(units)
    names = _check_names(joint_names)
    for rate, what in ((fps, "fps"), (source_fps, "source_fps")):
        if not (np.isfinite(rate) and rate > 0):
            raise InvalidInputError(f"{what} must be a positive number of frames per second, got {rate}")

    if skeleton not in ("target", "motion"):
        raise InvalidInputError(f"skeleton must be 'target' or 'motion', got {skeleton!r}")
    offsets = smpl_offsets(joints, lengths=None if skeleton == "target" else bone_lengths(joints).mean(0))
    rotations = solve_local_rotations(joints, offsets)
    rotations, root = resample_motion(rotations, joints[:, 0], source_fps, fps)

    euler = _euler_degrees(rotations[:, list(HIERARCHY_ORDER)], order)  # channels in file order
    values = np.concatenate([root * scale, euler.reshape(len(euler), -1)], axis=-1)
    out = io.StringIO()
    out.write("HIERARCHY\n")
    _write_joint(out, 0, names, offsets * scale, order, depth=0, scale=scale)
    out.write(f"MOTION\nFrames: {len(values)}\nFrame Time: {1.0 / fps:.10g}\n")
    np.savetxt(out, values, fmt="%.6f")
    return out.getvalue()


def _write_joint(out: io.StringIO, joint: int, names, offsets, order: str, depth: int, scale: float) -> None:
    pad = "\t" * depth
    keyword = "ROOT" if PARENTS[joint] < 0 else "JOINT"
    rotation_channels = " ".join(f"{axis}rotation" for axis in order)
    channels = (
        f"CHANNELS 6 Xposition Yposition Zposition {rotation_channels}"
        if PARENTS[joint] < 0
        else f"CHANNELS 3 {rotation_channels}"
    )
    offset = np.zeros(3) if PARENTS[joint] < 0 else offsets[joint]
    out.write(f"{pad}{keyword} {names[joint]}\n{pad}{{\n")
    out.write(f"{pad}\tOFFSET {_vector(offset)}\n{pad}\t{channels}\n")
    for child in CHILDREN[joint]:
        _write_joint(out, child, names, offsets, order, depth + 1, scale)
    if joint in LEAVES:
        end = np.asarray(END_SITE_OFFSETS[joint]) * scale
        out.write(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {_vector(end)}\n{pad}\t}}\n")
    out.write(f"{pad}}}\n")


def _vector(values: np.ndarray) -> str:
    return " ".join(f"{v:.6f}" for v in values)


def _euler_degrees(quats: np.ndarray, order: str) -> np.ndarray:
    """Intrinsic Euler angles (F, J, 3) in `order`, unwrapped so no channel jumps by 360 degrees."""
    frames = quats.shape[0]
    with warnings.catch_warnings():
        # Gimbal lock: scipy still returns a valid decomposition, only one of many.
        warnings.filterwarnings("ignore", message="Gimbal lock detected")
        from scipy.spatial.transform import Rotation  # here: scipy.spatial takes long to import

        angles = Rotation.from_quat(quats.reshape(-1, 4), scalar_first=True).as_euler(order, degrees=True)
    return np.unwrap(angles.reshape(frames, -1, 3), period=360.0, axis=0)


def _check_joints(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3):
        raise InvalidInputError(
            f"joints must have shape (frames, {NUM_JOINTS}, 3) in metres, got {joints.shape}; "
            "features (frames, 263) decode to joints with amd_core.features.features_to_joints"
        )
    if len(joints) == 0:
        raise InvalidInputError("the motion has no frames")
    if not np.isfinite(joints).all():
        frame = int(np.flatnonzero(~np.isfinite(joints).all(axis=(1, 2)))[0])
        raise InvalidInputError(f"joint positions of frame {frame} are not finite (NaN or inf)")
    bones = np.linalg.norm(joints[:, 1:] - joints[:, list(PARENTS[1:])], axis=-1)
    if bones.min() < 1e-6:
        frame, bone = np.unravel_index(int(np.argmin(bones)), bones.shape)
        raise InvalidInputError(
            f"frame {frame}: {JOINT_NAMES[bone + 1]} sits on its parent {JOINT_NAMES[PARENTS[bone + 1]]}, "
            "so its rotation is undefined; are these SMPL-22 joints in HumanML3D order?"
        )
    return joints


def _check_order(order: str) -> str:
    normalised = str(order).upper()
    if normalised not in EULER_ORDERS:
        raise InvalidInputError(f"euler_order must be one of {', '.join(EULER_ORDERS)}, got {order!r}")
    return normalised


def _check_units(units: str) -> float:
    if units not in UNITS_PER_METRE:
        raise InvalidInputError(f"units must be one of {', '.join(UNITS_PER_METRE)}, got {units!r}")
    return UNITS_PER_METRE[units]


def _check_names(names: Sequence[str]) -> tuple[str, ...]:
    names = tuple(str(n) for n in names)
    if len(names) != NUM_JOINTS or len(set(names)) != NUM_JOINTS:
        raise InvalidInputError(f"joint_names must be {NUM_JOINTS} distinct names in SMPL-22 order")
    if any(not n or any(c.isspace() for c in n) for n in names):
        raise InvalidInputError("joint names must be non-empty and contain no spaces")
    return names
