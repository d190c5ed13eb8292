"""Joining two different clips with a smooth transition, for cross-action pairs.

Bandai clips each show one action, but the autoregressive model must learn to go from one
action into another ("walks forward", then "bows"). A joined motion is made the way game
engines join animations (motion-graph cut points, then inertialization):

1. **Where to cut.** Among the last frames of the first clip and the first frames of the
   second (up to `search` frames each, never cutting a segment below its minimum length),
   pick the pair of frames whose poses match best: joint positions relative to the root in
   the root's facing frame, plus their velocities (so a left foot swinging forward is not
   joined to a left foot planted).
2. **Align.** The second clip is turned about the vertical axis and moved on the ground so
   its cut frame stands where the first clip's cut frame stands and faces the same way
   (or, with `align_heading=False`, only moved: a cycle repeated after itself keeps its
   course instead of turning by however much the actor's facing drifted over one cycle).
   Heights are left alone: both clips are already on the floor.
3. **Blend.** From the cut on, the joined motion plays the second clip, each bone turned by
   an offset rotation that starts as the difference between the two poses (so the first
   frame after the cut continues the first clip's pose *and* velocity) and decays to nothing
   along a cubic Hermite curve over 0.4 s (8 frames at 20 fps), or longer, up to 1.5 s, when
   the poses are far apart: long enough that the offset adds to no joint more than a third of
   the peak joint speed of the slower clip (and never more than 2 m/s), so an elderly actor's
   hand comes down from overhead into a bow as slowly as that actor moves. Root height and
   root velocity on the ground get the same decaying offset.

Why offsets, not a cross-fade of the two clips: a bone whose two directions pass through
opposite (an arm swinging from down to up) has no "shorter way" between them, and a
cross-fade would flip it across within a frame; cross-faded positions would even shrink it
through zero length. An offset is fixed at the cut, so it decays continuously whatever the
clips do.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.skeleton import PARENTS, facing_directions

BLEND_FRAMES = 8  # 0.4 s: the shortest transition
LONGEST_BLEND_FRAMES = 30  # 1.5 s, for poses far apart (arms overhead into a slow bow)
BLEND_SPEED = 2.0 / 20  # metres per frame the decaying offset may add to a joint at most (2 m/s)
SPEED_SHARE = 0.35  # ... and at most about a third of the slower clip's peak joint speed
SEARCH_FRAMES = 20
GROUND = np.array([1.0, 0.0, 1.0])
_PARENTS = np.asarray(PARENTS)


def facing_angle(joints: np.ndarray) -> np.ndarray:
    """Heading (F,) in radians about +Y, 0 facing +Z, increasing towards +X, from hips and shoulders."""
    forward = facing_directions(joints)
    return np.arctan2(forward[:, 0], forward[:, 2])


def turn_about_y(points: np.ndarray, angle, centre: np.ndarray | None = None) -> np.ndarray:
    """Points (..., 3) turned by `angle` (a scalar, or one per leading frame) about the vertical
    line through `centre`; a heading h becomes h + angle."""
    centre = np.zeros(3) if centre is None else centre * GROUND
    angle = np.asarray(angle, dtype=np.float64)
    while angle.ndim and angle.ndim < points.ndim - 1:
        angle = angle[..., None]
    cos, sin = np.cos(angle), np.sin(angle)
    shifted = points - centre
    turned = shifted.copy()
    turned[..., 0] = cos * shifted[..., 0] + sin * shifted[..., 2]
    turned[..., 2] = -sin * shifted[..., 0] + cos * shifted[..., 2]
    return turned + centre


def root_relative_poses(joints: np.ndarray) -> np.ndarray:
    """Joints (F, 22, 3) relative to the root on the ground, turned to face +Z: what a pose looks like."""
    local = joints - joints[:, :1] * GROUND
    return turn_about_y(local, -facing_angle(joints))


def bones_of(poses: np.ndarray) -> np.ndarray:
    """Bone vectors (..., 21, 3), parent -> joint, of poses (..., 22, 3)."""
    return poses[..., 1:, :] - poses[..., _PARENTS[1:], :]


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.maximum(np.linalg.norm(v, axis=-1, keepdims=True), 1e-12)


def rotation_between(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) (axis times angle) turning directions u onto v along the shorter arc."""
    u, v = _unit(u), _unit(v)
    cross = np.cross(u, v)
    sin = np.linalg.norm(cross, axis=-1, keepdims=True)
    cos = np.sum(u * v, axis=-1, keepdims=True)
    # Opposite directions: any axis across u will do; the offset is fixed once chosen.
    across = np.cross(u, np.array([0.0, 1.0, 0.0]))
    across = np.where(np.linalg.norm(across, axis=-1, keepdims=True) < 1e-6, np.cross(u, np.array([1.0, 0.0, 0.0])), across)
    axis = np.where(sin > 1e-9, cross / np.maximum(sin, 1e-12), _unit(across))
    return axis * np.arctan2(sin, cos)


def rotate(vectors: np.ndarray, rotation: np.ndarray) -> np.ndarray:
    """Vectors (..., 3) turned by rotation vectors (..., 3) (Rodrigues' formula)."""
    angle = np.linalg.norm(rotation, axis=-1, keepdims=True)
    axis = rotation / np.maximum(angle, 1e-12)
    cos, sin = np.cos(angle), np.sin(angle)
    return vectors * cos + np.cross(axis, vectors) * sin + axis * np.sum(axis * vectors, axis=-1, keepdims=True) * (1 - cos)


def hermite_decay(frames: int, total: int) -> tuple[np.ndarray, np.ndarray]:
    """Weights (h0, h1) at frames 0..frames-1 of a decay over `total` frames: offset(t) =
    h0 * offset(0) + h1 * offset_velocity(0), reaching zero with zero velocity at `total`."""
    s = np.minimum(np.arange(frames) / total, 1.0)
    return 2 * s**3 - 3 * s**2 + 1, (s**3 - 2 * s**2 + s) * total


def blend_length(pose_a: np.ndarray, pose_b: np.ndarray, shortest: int, longest: int, speed: float) -> int:
    """Frames needed so the decaying offset moves no joint faster than `speed` (metres per frame).

    The Hermite decay's steepest rate is 1.5 / n per frame, and a joint turning half a circle
    about its parent travels pi/2 times the straight distance between its two positions.
    """
    distance = float(np.linalg.norm(pose_a - pose_b, axis=-1).max()) * np.pi / 2
    return int(np.clip(np.ceil(1.5 * distance / speed), shortest, longest))


def _peak_speed(joints: np.ndarray) -> float:
    """The fastest any joint of a clip moves, in metres per frame (the 99th percentile: a glitch is no peak)."""
    return float(np.percentile(np.linalg.norm(joints[1:] - joints[:-1], axis=-1).max(axis=-1), 99))


@dataclass(frozen=True)
class Transition:
    """A joined motion, the frame where the second clip takes over, and how it was made."""

    joints: np.ndarray  # (F, 22, 3)
    seam: int  # first frame of the second segment: the cut
    first_cut: int  # frame of the first clip the cut replaces
    second_cut: int  # frame of the second clip played at the seam
    blend: int  # frames over which the offset decays


def best_cut(first: np.ndarray, second: np.ndarray, search: int, first_from: int, second_keep: int) -> tuple[int, int]:
    """Frames (i of `first`, j of `second`) whose poses and pose velocities match best.

    i >= `first_from` leaves a frame after it (for its velocity); at least `second_keep`
    frames of `second` remain from j on.
    """
    last_i = len(first) - 2
    first_i = max(first_from, last_i - search + 1)
    last_j = min(search - 1, len(second) - second_keep, len(second) - 2)
    if first_i > last_i or last_j < 0:
        raise InvalidInputError(
            f"motions of {len(first)} and {len(second)} frames are too short for a cut that keeps "
            f"{first_from} frames before it and {second_keep} from it on"
        )
    poses_a = root_relative_poses(first[first_i:last_i + 2])
    poses_b = root_relative_poses(second[: last_j + 2])
    vel_a = poses_a[1:] - poses_a[:-1]
    vel_b = poses_b[1:] - poses_b[:-1]
    # Pose distance in metres^2 plus velocity distance in (metres per frame)^2 weighted so that a
    # 1 cm/frame difference counts like a 3 cm pose difference: poses matter most.
    pose_cost = ((poses_a[:-1, None] - poses_b[None, :-1]) ** 2).sum(axis=(-1, -2))
    velocity_cost = ((vel_a[:, None] - vel_b[None, :]) ** 2).sum(axis=(-1, -2)) * 10.0
    i, j = np.unravel_index(int(np.argmin(pose_cost + velocity_cost)), pose_cost.shape)
    return first_i + int(i), int(j)


def join(
    first: np.ndarray,
    second: np.ndarray,
    blend: int = BLEND_FRAMES,
    longest_blend: int = LONGEST_BLEND_FRAMES,
    search: int = SEARCH_FRAMES,
    before: int = 0,
    after: int = 0,
    blend_speed: float = BLEND_SPEED,
    align_heading: bool = True,
) -> Transition:
    """One motion going from `first` into `second` (both (F, 22, 3) joints); see the module docstring.

    At least `before` frames come before the seam and `after` velocity rows (frames - 1) from it on.
    """
    first = np.asarray(first, dtype=np.float64)
    second = np.asarray(second, dtype=np.float64)
    if first.ndim != 3 or second.ndim != 3 or first.shape[1:] != (len(PARENTS), 3) or second.shape[1:] != (len(PARENTS), 3):
        raise InvalidInputError(f"both motions must be (frames, {len(PARENTS)}, 3) joints, got {first.shape} and {second.shape}")
    if not 1 <= blend <= longest_blend:
        raise InvalidInputError(f"blend lengths must satisfy 1 <= {blend} <= {longest_blend}")
    i, j = best_cut(first, second, max(search, 1), max(before, 1), after + 1)
    turn = float(facing_angle(first[i:i + 1])[0] - facing_angle(second[j:j + 1])[0]) if align_heading else 0.0
    placed = turn_about_y(second[j:], turn, second[j, 0])
    placed = placed + (first[i, 0] - placed[0, 0]) * GROUND

    local_a = first[i:i + 2] - first[i:i + 2, :1] * GROUND
    local_b = placed - placed[:, :1] * GROUND
    peak = min(_peak_speed(first), _peak_speed(second))
    speed = float(np.clip(SPEED_SHARE * peak, 0.1 * blend_speed, blend_speed))
    frames = blend_length(local_a[0], local_b[0], blend, longest_blend, speed)
    h0, h1 = hermite_decay(len(placed), frames)

    # Bone offsets at the cut and their rate of change, so the first frame after it keeps the
    # first clip's velocity. Near-opposite bones get no rate: their next-frame offset may have
    # chosen the other way round.
    bones_a, bones_b = bones_of(local_a), bones_of(local_b[:2])
    offset = rotation_between(bones_b[0], bones_a[0])
    offset_next = rotation_between(bones_b[1], bones_a[1])
    steady = (np.linalg.norm(offset, axis=-1, keepdims=True) < 2.5) & (np.linalg.norm(offset_next, axis=-1, keepdims=True) < 2.5)
    offset_rate = np.where(steady, offset_next - offset, 0.0)
    bone_offsets = h0[:, None, None] * offset + h1[:, None, None] * offset_rate
    bones = rotate(bones_of(local_b), bone_offsets)

    height = first[i, 0, 1] - placed[0, 0, 1]
    height_rate = (first[i + 1, 0, 1] - first[i, 0, 1]) - (placed[1, 0, 1] - placed[0, 0, 1])
    step_a = (first[i + 1, 0] - first[i, 0]) * GROUND
    steps_b = (placed[1:, 0] - placed[:-1, 0]) * GROUND
    steps = steps_b + h0[:-1, None] * (step_a - steps_b[0])
    root = np.empty((len(placed), 3))
    root[:, [0, 2]] = first[i, 0, [0, 2]] + np.concatenate([np.zeros((1, 3)), np.cumsum(steps, axis=0)])[:, [0, 2]]
    root[:, 1] = placed[:, 0, 1] + h0 * height + h1 * height_rate

    out = np.empty_like(placed)
    out[:, 0] = root
    for joint in range(1, len(PARENTS)):  # parents come before their children
        out[:, joint] = out[:, _PARENTS[joint]] + bones[:, joint - 1]
    joined = np.concatenate([first[:i], out], axis=0)
    return Transition(joined, i, i, j, frames)
