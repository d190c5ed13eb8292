"""The timeline's motion as the viewport, the plots and the exporters see it (Qt-free).

Takes of consecutive segments are decoded as one motion (`stitch`), so each segment starts
where and facing how the one before it ended, and then posed once (`amd_core.pose`): solved
onto the target skeleton's fixed bones, feet locked on contact when the project says so. The
viewport, the plots and every export show that one motion. A segment with no motion yet
still occupies its place on the time line: the pose before it is held there, so playback
timing always matches the blocks the user sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.generation.requests import SegmentResult
from amd_core.generation.stitching import stitch
from amd_core.pose import RigidMotion
from amd_core.pose.pipeline import SolveCache, posed_motion
from amd_core.skeleton import JOINT_NAMES, PARENTS, target_offsets
from amd_core.timeline import Timeline


@dataclass(frozen=True, eq=False)
class TimelineMotion:
    """Per-frame arrays over the whole time line (N = timeline.total_frames())."""

    joints: np.ndarray  # (N, 22, 3) metres: forward kinematics of `rigid`
    segment_index: np.ndarray  # (N,) int, the segment each frame belongs to
    contacts: np.ndarray  # (N, 4) bool, joints FOOT_JOINTS touching the ground (what foot lock holds)
    has_motion: np.ndarray  # (N,) bool, False where a segment has no take yet (pose held)
    seams: tuple[int, ...]  # first frame of every segment after the first
    starts: tuple[int, ...]  # first frame of every segment
    rigid: RigidMotion | None = None  # (N frames) the same motion as rotations on fixed bones
    foot_lock: bool = True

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
    offsets = target_offsets()
    joints = np.zeros((len(PARENTS), 3), dtype=np.float32)
    for joint, parent in enumerate(PARENTS):
        if parent >= 0:
            joints[joint] = joints[parent] + offsets[joint]
    joints[:, 1] -= joints[:, 1].min()  # feet on the floor
    return joints


def build_motion(timeline: Timeline, cache: SolveCache | None = None, foot_lock: bool | None = None) -> TimelineMotion:
    """The posed motion of the timeline's takes; `cache` keeps unchanged segments' solves.

    The feet are locked as the project's settings say, or as `foot_lock` says when given.
    """
    segments = timeline.segments
    starts = timeline.start_frames()
    lengths = [segment.display_frames for segment in segments]
    total = sum(lengths)
    foot_lock = timeline.settings.foot_lock if foot_lock is None else bool(foot_lock)
    segment_index = np.repeat(np.arange(len(segments)), lengths).astype(np.int64)
    joints = np.zeros((total, 22, 3), dtype=np.float32)
    contacts = np.zeros((total, 4), dtype=bool)
    has_motion = np.zeros(total, dtype=bool)
    rotations = np.zeros((total, 22, 4))
    rotations[..., 0] = 1.0
    roots = np.zeros((total, 3))
    offsets = target_offsets()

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
        posed = posed_motion(stitched.joints, stitched.features, stitched.seam_frames, foot_lock=foot_lock,
                             cache=cache)
        shown = posed.joints().astype(np.float32)
        offsets = np.asarray(posed.motion.offsets)
        cursor = 0
        for i in with_motion:
            rows = segments[i].take.feature_rows
            span, source = slice(starts[i], starts[i] + rows), slice(cursor, cursor + rows)
            joints[span] = shown[source]
            contacts[span] = posed.contacts[source]
            rotations[span] = posed.motion.local_rotations[source]
            roots[span] = posed.motion.root_positions[source]
            has_motion[span] = True
            cursor += rows
    if total and not has_motion.any():
        joints[:] = rest_pose()
        roots[:] = rest_pose()[0]
    elif total:
        held = _held_frames(has_motion)
        joints, rotations, roots = joints[held], rotations[held], roots[held]
    rigid = RigidMotion(JOINT_NAMES, PARENTS, offsets, rotations, roots)
    seams = tuple(starts[1:])
    return TimelineMotion(joints, segment_index, contacts, has_motion, seams, tuple(starts), rigid, foot_lock)


def _held_frames(has_motion: np.ndarray) -> np.ndarray:
    """For every frame, the frame whose pose it shows: itself, or the last with motion before it
    (the first with motion, before any)."""
    indices = np.where(has_motion, np.arange(len(has_motion)), -1)
    last = np.maximum.accumulate(indices)
    last[last < 0] = int(np.argmax(has_motion))
    return last
