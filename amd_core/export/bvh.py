"""Write a RigidMotion of any skeleton as a BVH file.

Y up, metres scaled to the chosen units, joints depth first from the root, the root with
position and rotation channels, every other joint with rotation channels, an End Site below
each leaf (the profile's, else a short continuation of the leaf's bone). The rest pose is the
skeleton's own offsets with every rotation the identity, which is how BVH readers (Blender,
MotionBuilder, Maya) build the armature: a T-pose rig's file opens in its T-pose.
"""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from types import MappingProxyType

import numpy as np

from amd_core.bvh.writer import _euler_degrees, _vector
from amd_core.atomic_files import write_text_atomically
from amd_core.bvh.resample import resample_motion
from amd_core.errors import InvalidInputError
from amd_core.pose import RigidMotion

EULER_ORDERS = ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX")
UNITS_PER_METRE = MappingProxyType({"m": 1.0, "cm": 100.0, "mm": 1000.0})


def write_rigid_bvh(path: str | Path, motion: RigidMotion, fps: float | None = None, units: str = "cm",
                    euler_order: str = "ZXY", end_sites: Mapping[int, np.ndarray] | None = None) -> Path:
    """Write `motion` to `path` (atomically), resampled to `fps` (default: the motion's) by slerp."""
    text = rigid_bvh_text(motion, fps=fps, units=units, euler_order=euler_order, end_sites=end_sites)
    return write_text_atomically(path, text, newline="\n")


def rigid_bvh_text(motion: RigidMotion, fps: float | None = None, units: str = "cm", euler_order: str = "ZXY",
                   end_sites: Mapping[int, np.ndarray] | None = None) -> str:
    if units not in UNITS_PER_METRE:
        raise InvalidInputError(f"units must be one of {', '.join(UNITS_PER_METRE)}, got {units!r}")
    order = str(euler_order).upper()
    if order not in EULER_ORDERS:
        raise InvalidInputError(f"euler_order must be one of {', '.join(EULER_ORDERS)}, got {euler_order!r}")
    fps = motion.fps if fps is None else float(fps)
    if not (np.isfinite(fps) and fps > 0):
        raise InvalidInputError(f"fps must be a positive number of frames per second, got {fps}")
    if any(not n or any(c.isspace() for c in n) for n in motion.names):
        raise InvalidInputError("joint names must be non-empty and contain no spaces to be written as BVH")
    scale = UNITS_PER_METRE[units]
    rotations, root = resample_motion(np.asarray(motion.local_rotations, dtype=np.float64),
                                      np.asarray(motion.root_positions, dtype=np.float64), motion.fps, fps)
    children = [[c for c, p in enumerate(motion.parents) if p == j] for j in range(len(motion.names))]
    roots = [j for j, p in enumerate(motion.parents) if p < 0]
    if len(roots) != 1:
        raise InvalidInputError(f"a BVH file has one root joint; this skeleton has {len(roots)}")
    order_in_file = _depth_first(roots[0], children)
    ends = _end_sites(motion, children, end_sites)

    euler = _euler_degrees(rotations[:, order_in_file], order)
    values = np.concatenate([root * scale, euler.reshape(len(euler), -1)], axis=-1)
    out = io.StringIO()
    out.write("HIERARCHY\n")
    _write_joint(out, roots[0], motion, children, ends, order, scale, 0)
    out.write(f"MOTION\nFrames: {len(values)}\nFrame Time: {1.0 / fps:.10g}\n")
    np.savetxt(out, values, fmt="%.6f")
    return out.getvalue()


def _depth_first(joint: int, children) -> list[int]:
    return [joint] + [j for child in children[joint] for j in _depth_first(child, children)]


def _end_sites(motion: RigidMotion, children, given) -> dict[int, np.ndarray]:
    ends = {}
    offsets = np.asarray(motion.offsets, dtype=np.float64)
    for joint, kids in enumerate(children):
        if kids:
            continue
        if given is not None and joint in given:
            ends[joint] = np.asarray(given[joint], dtype=np.float64)
        else:  # continue the leaf's bone by a third of its length
            bone = offsets[joint]
            ends[joint] = bone / 3.0 if np.linalg.norm(bone) > 1e-9 else np.array([0.0, 0.05, 0.0])
    return ends


def _write_joint(out, joint, motion, children, ends, order, scale, depth) -> None:
    pad = "\t" * depth
    rotation_channels = " ".join(f"{axis}rotation" for axis in order)
    is_root = motion.parents[joint] < 0
    channels = (f"CHANNELS 6 Xposition Yposition Zposition {rotation_channels}" if is_root
                else f"CHANNELS 3 {rotation_channels}")
    offset = np.zeros(3) if is_root else np.asarray(motion.offsets[joint]) * scale
    out.write(f"{pad}{'ROOT' if is_root else 'JOINT'} {motion.names[joint]}\n{pad}{{\n")
    out.write(f"{pad}\tOFFSET {_vector(offset)}\n{pad}\t{channels}\n")
    for child in children[joint]:
        _write_joint(out, child, motion, children, ends, order, scale, depth + 1)
    if joint in ends:
        out.write(f"{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {_vector(ends[joint] * scale)}\n{pad}\t}}\n")
    out.write(f"{pad}}}\n")
