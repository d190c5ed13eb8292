"""The timeline's motion as the viewport, the plots and the exporters see it (Qt-free).

Takes of consecutive segments are decoded as one motion (`stitch`), so each segment starts
where and facing how the one before it ended. A segment with no motion yet still occupies
its place on the time line: the pose before it is held there, so playback timing always
matches the blocks the user sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.features import LAYOUT
from amd_core.generation.requests import SegmentResult
from amd_core.generation.stitching import stitch
from amd_core.timeline import Timeline


@dataclass(frozen=True, eq=False)
class TimelineMotion:
    """Per-frame arrays over the whole time line (N = timeline.total_frames())."""

    joints: np.ndarray  # (N, 22, 3) metres
    segment_index: np.ndarray  # (N,) int, the segment each frame belongs to
    contacts: np.ndarray  # (N, 4) bool, joints FOOT_JOINTS touching the ground
    has_motion: np.ndarray  # (N,) bool, False where a segment has no take yet (pose held)
    seams: tuple[int, ...]  # first frame of every segment after the first
    starts: tuple[int, ...]  # first frame of every segment

    @property
    def frames(self) -> int:
        return int(self.joints.shape[0])

    @property
    def empty(self) -> bool:
        return not bool(self.has_motion.any())

    def pose_at(self, frame: float) -> np.ndarray:
        """Joints (22, 3) at a fractional frame, linearly interpolated between 20 fps frames."""
        if self.frames == 0:
            raise ValueError("the timeline has no frames")
        frame = float(np.clip(frame, 0.0, self.frames - 1))
        low = int(np.floor(frame))
        high = min(low + 1, self.frames - 1)
        weight = np.float32(frame - low)
        return (1.0 - weight) * self.joints[low] + weight * self.joints[high]


def rest_pose() -> np.ndarray:
    """The target skeleton standing at the origin, for frames before any motion exists."""
    from amd_core.skeleton import PARENTS, target_offsets

    offsets = target_offsets()
    joints = np.zeros((len(PARENTS), 3), dtype=np.float32)
    for joint, parent in enumerate(PARENTS):
        if parent >= 0:
            joints[joint] = joints[parent] + offsets[joint]
    joints[:, 1] -= joints[:, 1].min()  # feet on the floor
    return joints


def build_motion(timeline: Timeline) -> TimelineMotion:
    segments = timeline.segments
    starts = timeline.start_frames()
    lengths = [segment.display_frames for segment in segments]
    total = sum(lengths)
    segment_index = np.repeat(np.arange(len(segments)), lengths).astype(np.int64)
    joints = np.zeros((total, 22, 3), dtype=np.float32)
    contacts = np.zeros((total, 4), dtype=bool)
    has_motion = np.zeros(total, dtype=bool)

    with_motion = [i for i, segment in enumerate(segments) if segment.take is not None]
    if with_motion:
        results = [
            SegmentResult(
                segment_index=i,
                prompt=segments[i].take.prompt,
                seed=segments[i].take.seed,
                frames=segments[i].take.feature_rows,
                features=segments[i].take.features,
            )
            for i in with_motion
        ]
        stitched = stitch(results)
        cursor = 0
        for i in with_motion:
            rows = segments[i].take.feature_rows
            span = slice(starts[i], starts[i] + rows)
            joints[span] = stitched.joints[cursor : cursor + rows]
            contacts[span] = stitched.features[cursor : cursor + rows, LAYOUT.foot_contact] > 0.5
            has_motion[span] = True
            cursor += rows
    _hold_poses(joints, has_motion)
    seams = tuple(starts[1:])
    return TimelineMotion(joints, segment_index, contacts, has_motion, seams, tuple(starts))


def _hold_poses(joints: np.ndarray, has_motion: np.ndarray) -> None:
    """Fill frames without motion with the last pose before them (or the first after)."""
    if not len(joints):
        return
    if not has_motion.any():
        joints[:] = rest_pose()
        return
    # index of the last frame with motion at or before each frame (-1 before the first)
    indices = np.where(has_motion, np.arange(len(joints)), -1)
    last = np.maximum.accumulate(indices)
    first_with_motion = int(np.argmax(has_motion))
    last[last < 0] = first_with_motion
    joints[:] = joints[last]

