"""Read a BVH file of any skeleton into local rotations, local translations and world positions.

Conventions (those of Blender, MotionBuilder and most readers): a joint's rotation channels,
in the order listed, are intrinsic Euler angles in degrees (`Zrotation Xrotation Yrotation`
means R = Rz @ Rx @ Ry); a position channel *replaces* that component of the joint's OFFSET;
a joint's world transform is its parent's world transform times translate(local) times
rotate(local).
"""

from __future__ import annotations

from types import MappingProxyType

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from amd_core.bvh.parser import POSITION_CHANNELS, ROTATION_CHANNELS, ParsedBvh, parse_bvh_file
from amd_core.errors import InvalidInputError
from amd_core.rotations import qfix, qmul, qrot

Units = Literal["auto", "m", "cm", "mm"]
METRES_PER_UNIT = MappingProxyType({"m": 1.0, "cm": 0.01, "mm": 0.001})


@dataclass(frozen=True, eq=False)
class BvhMotion:
    """A BVH clip in metres, with rotations as w,x,y,z quaternions (sign-continuous over time)."""

    path: Path
    names: tuple[str, ...]
    parents: np.ndarray  # (J,) int, -1 for the root; a parent always precedes its children
    offsets: np.ndarray  # (J, 3) metres, the OFFSET lines
    channels: tuple[tuple[str, ...], ...]
    frame_time: float  # seconds per frame
    local_rotations: np.ndarray  # (F, J, 4) w,x,y,z
    local_translations: np.ndarray  # (F, J, 3) metres: the offset, or the position channels
    positions: np.ndarray  # (F, J, 3) world metres
    global_rotations: np.ndarray  # (F, J, 4) w,x,y,z
    end_site_parents: np.ndarray  # (E,) joint index that carries each End Site
    end_site_offsets: np.ndarray  # (E, 3) metres
    end_site_positions: np.ndarray  # (F, E, 3) world metres
    units: str  # the file's units as read: "m", "cm" or "mm"

    @property
    def fps(self) -> float:
        return 1.0 / self.frame_time

    @property
    def num_frames(self) -> int:
        return int(self.local_rotations.shape[0])

    @property
    def num_joints(self) -> int:
        return len(self.names)

    def index(self, name: str) -> int:
        try:
            return self.names.index(name)
        except ValueError:
            raise InvalidInputError(
                f"{self.path} has no joint {name!r}; its joints are {', '.join(self.names)}"
            ) from None


def read_bvh(path: str | Path, units: Units = "auto") -> BvhMotion:
    """Load a BVH file; malformed files raise `FileFormatError` naming file, line and problem."""
    if units not in ("auto", *METRES_PER_UNIT):
        raise InvalidInputError(f"units must be 'auto', 'm', 'cm' or 'mm', not {units!r}")
    parsed = parse_bvh_file(path)
    if units == "auto":
        units = guess_units(parsed)
    scale = METRES_PER_UNIT[units]
    local_translations = _local_translations(parsed) * scale
    local_rotations = _local_rotations(parsed)
    positions, global_rotations = forward_kinematics(parsed.parents, local_rotations, local_translations)
    end_site_offsets = parsed.end_site_offsets * scale
    end_site_positions = _end_site_positions(
        parsed.end_site_parents, end_site_offsets, positions, global_rotations
    )
    return BvhMotion(
        path=parsed.path,
        names=parsed.names,
        parents=parsed.parents,
        offsets=parsed.offsets * scale,
        channels=parsed.channels,
        frame_time=parsed.frame_time,
        local_rotations=local_rotations,
        local_translations=local_translations,
        positions=positions,
        global_rotations=global_rotations,
        end_site_parents=parsed.end_site_parents,
        end_site_offsets=end_site_offsets,
        end_site_positions=end_site_positions,
        units=units,
    )


def guess_units(parsed: ParsedBvh) -> str:
    """Metres, centimetres or millimetres, from the size of the skeleton in its rest pose.

    The rest pose (OFFSETs and End Sites, no rotation) is measured by its largest extent along
    any axis, which is about a person's height or arm span whichever way the file lays the
    skeleton out. People and creatures captured in metres measure well under 5 units; in
    centimetres, 5 to 500 (Bandai ~170, CMU's 'inch-like' files ~30 are taken as cm); above
    500 the file is in millimetres. Files where every offset is zero are sized by their first
    frame instead.
    """
    extent = _rest_pose_extent(parsed)
    if extent < 1e-9 and len(parsed.values):
        extent = _first_frame_extent(parsed)
    if extent < 5.0:
        return "m"
    if extent <= 500.0:
        return "cm"
    return "mm"


def _rest_pose_extent(parsed: ParsedBvh) -> float:
    rest = np.zeros_like(parsed.offsets)
    for joint, parent in enumerate(parsed.parents):
        rest[joint] = parsed.offsets[joint] + (rest[parent] if parent >= 0 else 0.0)
    points = np.concatenate([rest, rest[parsed.end_site_parents] + parsed.end_site_offsets])
    return float((points.max(axis=0) - points.min(axis=0)).max())


def _first_frame_extent(parsed: ParsedBvh) -> float:
    first = ParsedBvh(**{**parsed.__dict__, "values": parsed.values[:1]})
    positions, rotations = forward_kinematics(
        first.parents, _local_rotations(first), _local_translations(first)
    )
    return float((positions[0].max(axis=0) - positions[0].min(axis=0)).max())


def _local_translations(parsed: ParsedBvh) -> np.ndarray:
    """(F, J, 3): each joint's OFFSET with any position channels written over it."""
    frames = parsed.values.shape[0]
    translations = np.broadcast_to(parsed.offsets, (frames, *parsed.offsets.shape)).copy()
    for joint, channels in enumerate(parsed.channels):
        start = parsed.channel_starts[joint]
        for k, channel in enumerate(channels):
            if channel in POSITION_CHANNELS:
                translations[:, joint, POSITION_CHANNELS.index(channel)] = parsed.values[:, start + k]
    return translations


def _local_rotations(parsed: ParsedBvh) -> np.ndarray:
    """(F, J, 4) w,x,y,z from the Euler channels, for all joints at once.

    Intrinsic angles in channel order compose as q = q_axis1 * q_axis2 * q_axis3. Each joint's
    up to three rotation channels fill three slots (missing slots get angle 0, the identity),
    so one product of three elementary quaternions covers every channel order in the file.
    Built directly rather than through scipy's from_euler, which costs ~1 us per rotation and
    would dominate reading long files; the tests compare the two.
    """
    frames, joints = parsed.values.shape[0], len(parsed.names)
    columns = np.zeros((joints, 3), dtype=np.int64)
    axes = np.zeros((joints, 3), dtype=np.int64)
    present = np.zeros((joints, 3), dtype=bool)
    for joint, channels in enumerate(parsed.channels):
        rotations = [(k, c) for k, c in enumerate(channels) if c in ROTATION_CHANNELS]
        for slot, (k, channel) in enumerate(rotations):
            columns[joint, slot] = parsed.channel_starts[joint] + k
            axes[joint, slot] = "XYZ".index(channel[0])
            present[joint, slot] = True
    half = np.where(present, np.radians(parsed.values[:, columns]) / 2, 0.0)  # (F, J, 3)
    quats = None
    for slot in range(3):
        elementary = np.zeros((frames, joints, 4))
        elementary[..., 0] = np.cos(half[..., slot])
        np.put_along_axis(
            elementary,
            np.broadcast_to(1 + axes[None, :, slot, None], (frames, joints, 1)),
            np.sin(half[..., slot])[..., None],
            axis=-1,
        )
        quats = elementary if quats is None else qmul(quats, elementary)
    return qfix(quats)


def forward_kinematics(
    parents: np.ndarray, local_rotations: np.ndarray, local_translations: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) and rotations (F, J, 4) from per-frame local transforms.

    Joints are visited in file order, where a parent always precedes its children, so one loop
    over joints (vectorised over frames) suffices. Unlike `amd_core.skeleton.forward_kinematics`
    the translations vary per frame: BVH joints with position channels move.
    """
    # Per-joint contiguous (F, 4) and (F, 3) arrays: slicing (F, J, 4) by joint would stride.
    rotations: list[np.ndarray] = []
    positions: list[np.ndarray] = []
    for joint, parent in enumerate(parents):
        local_rotation = np.ascontiguousarray(local_rotations[:, joint])
        local_translation = np.ascontiguousarray(local_translations[:, joint])
        if parent < 0:
            rotations.append(local_rotation)
            positions.append(local_translation)
        else:
            rotations.append(qmul(rotations[parent], local_rotation))
            positions.append(positions[parent] + qrot(rotations[parent], local_translation))
    return np.stack(positions, axis=1), np.stack(rotations, axis=1)


def _end_site_positions(
    parents: np.ndarray, offsets: np.ndarray, positions: np.ndarray, global_rotations: np.ndarray
) -> np.ndarray:
    rotations = global_rotations[:, parents]
    return positions[:, parents] + qrot(rotations, np.broadcast_to(offsets, rotations.shape[:-1] + (3,)))
