"""Whether a motion's legs stride with its travel: the root travel its planted feet imply.

A HumanML3D row carries every joint's velocity (`local_vel`) beside its position (`ric`), and
the root's own velocity apart from both. Decoding reads the positions and the root's velocity
only, so a generated motion can hold a foot still in its velocity channels while the decoded
foot slides, because the legs stride less (or more) than the root travels. On each planted foot
frame (the motion's own contact label) the root's displacement that the foot implies is the
foot's world velocity (its velocity channel) less the change of its offset from the root (its
position channels). `stride_ratio` is that implied travel projected on the root channel's, over
the root channel's travel: 1 when the legs carry the travel (captured motion reads 1 by
construction), 0.6 when they stride six tenths of it, so that a planted foot slides forward.

    report = stride_consistency(features)     # denormalised (F, 263) rows
    report.stride_ratio, report.sliding_positions, report.sliding_velocities
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.features import LAYOUT, features_to_joints, root_trajectory
from amd_core.motion_format import FEATURE_DIM
from amd_core.pose.metrics import SLIDE_SPEED
from amd_core.rotations import qinv, qrot
from amd_core.skeleton import FOOT_JOINTS, NUM_JOINTS


@dataclass(frozen=True)
class StrideConsistency:
    stride_ratio: float              # planted feet's implied root travel / the root channel's (nan: none)
    planted_speed_positions: float   # median decoded speed of a planted foot joint (m/s)
    planted_speed_velocities: float  # median speed its own velocity channel gives it (m/s)
    sliding_positions: float         # share of planted frames decoded faster than SLIDE_SPEED
    sliding_velocities: float        # the same share read from the velocity channels
    planted_frames: int              # planted foot-joint frames measured


def stride_consistency(features: np.ndarray, fps: float = 20.0) -> StrideConsistency:
    """The stride measures of denormalised features (F, 263), planted by their own contacts."""
    features = np.asarray(features, dtype=np.float64)
    if features.ndim != 2 or features.shape[1] != FEATURE_DIM or len(features) < 2:
        raise InvalidInputError(f"stride_consistency needs (frames >= 2, {FEATURE_DIM}) features, got {features.shape}")
    joints = features_to_joints(features)  # joint 0 is the root the decoder integrated
    facing, _ = root_trajectory(features)
    frames = len(features)
    velocity = features[:, LAYOUT.local_vel].reshape(frames, NUM_JOINTS, 3)
    unturn = np.broadcast_to(qinv(facing)[:, None], velocity.shape[:-1] + (4,))
    world_step = qrot(unturn, velocity)[:-1][..., [0, 2]]          # joint displacement t -> t+1
    feet = list(FOOT_JOINTS)
    decoded_step = np.diff(joints[:, feet], axis=0)[..., [0, 2]]   # (F-1, 4, 2)
    offset_change = np.diff(joints[:, feet] - joints[:, :1], axis=0)[..., [0, 2]]
    implied_root = world_step[:, feet] - offset_change             # (F-1, 4, 2)
    root_step = np.diff(joints[:, 0], axis=0)[:, [0, 2]]           # (F-1, 2)
    planted = features[:-1, LAYOUT.foot_contact] > 0.5             # (F-1, 4)
    if not planted.any():
        return StrideConsistency(float("nan"), 0.0, 0.0, 0.0, 0.0, 0)
    from_positions = np.linalg.norm(decoded_step, axis=-1)[planted] * fps
    from_velocities = np.linalg.norm(world_step[:, feet], axis=-1)[planted] * fps
    root_for_foot = np.broadcast_to(root_step[:, None], implied_root.shape)[planted]
    travel = float(np.sum(root_for_foot**2))
    ratio = float(np.sum(implied_root[planted] * root_for_foot) / travel) if travel > 1e-8 else float("nan")
    return StrideConsistency(
        stride_ratio=ratio,
        planted_speed_positions=float(np.median(from_positions)),
        planted_speed_velocities=float(np.median(from_velocities)),
        sliding_positions=float(np.mean(from_positions > SLIDE_SPEED)),
        sliding_velocities=float(np.mean(from_velocities > SLIDE_SPEED)),
        planted_frames=int(planted.sum()),
    )
