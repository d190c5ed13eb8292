"""Segments -> one continuous motion.

Features hold the root's motion as velocities in its own facing frame, so concatenating the
segments' rows and decoding once integrates the root path and the facing across every seam:
segment i+1 starts where segment i ends, turned the way it ended. Decoding each segment alone
and placing them end to end would restart every segment at the origin facing +Z.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.features import FEATURE_DIM, features_to_joints
from amd_core.generation.requests import SegmentResult


@dataclass(frozen=True, eq=False)
class StitchedMotion:
    """A whole timeline: joints (N, 22, 3) metres, features (N, 263), segment of each frame."""

    joints: np.ndarray
    features: np.ndarray
    segment_of_frame: np.ndarray  # (N,) int: index into the results that made each frame
    seam_frames: tuple[int, ...]  # first frame of every segment after the first

    @property
    def frames(self) -> int:
        return int(self.joints.shape[0])


def stitch(results: Sequence[SegmentResult]) -> StitchedMotion:
    """Decode consecutive segments as one motion; the results must be in timeline order."""
    if not results:
        raise InvalidInputError("nothing to stitch: generate at least one segment first")
    for result in results:
        if result.features.ndim != 2 or result.features.shape[1] != FEATURE_DIM:
            raise InvalidInputError(
                f"segment {result.segment_index} has features of shape {result.features.shape}, "
                f"expected (frames, {FEATURE_DIM})"
            )
    features = np.concatenate([np.asarray(r.features, dtype=np.float32) for r in results], axis=0)
    lengths = np.array([r.features.shape[0] for r in results])
    segment_of_frame = np.repeat(np.array([r.segment_index for r in results]), lengths)
    seams = tuple(int(x) for x in np.cumsum(lengths)[:-1])
    joints = features_to_joints(features).astype(np.float32)
    return StitchedMotion(joints, features, segment_of_frame, seams)
