"""A labelled source clip, and resampling joint positions to the HumanML3D frame rate."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.motion_format import FPS as TARGET_FPS  # HumanML3D's frame rate
from amd_core.resampling import frame_times, resample_linear


@dataclass(frozen=True)
class SourceClip:
    """One motion-capture clip to convert: where it is and what its labels say."""

    name: str  # file stem in the output folder, unique within a build
    path: Path
    content: str  # what is done ("walk", "bow"), without any dataset prefix
    style: str  # how it is done ("happy", "elderly")
    source: str  # which dataset it comes from ("bandai-1", "deepmimic")


def resample_at_times(positions: np.ndarray, times: np.ndarray, target_fps: float = TARGET_FPS) -> np.ndarray:
    """Joint positions (F, J, 3) sampled at increasing `times` (seconds) -> (F', J, 3) at `target_fps`.

    Output frame k is at time times[0] + k / target_fps, linearly interpolated; the last is the
    latest that does not pass the clip's end, so nothing is extrapolated. Positions (not
    rotations) are interpolated: the HumanML3D pipeline retargets afterwards, which restores
    any bone length a blend shortens.
    """
    positions = np.asarray(positions, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[-1] != 3:
        raise InvalidInputError(f"positions must have shape (frames, joints, 3), got {positions.shape}")
    if times.shape != positions.shape[:1] or len(times) < 2 or (np.diff(times) <= 0).any():
        raise InvalidInputError("times must be one increasing time in seconds per frame, at least two")
    if not target_fps > 0:
        raise InvalidInputError(f"the frame rate must be positive, got {target_fps}")
    return resample_linear(positions, times, frame_times(times[0], times[-1], target_fps))


def resample_positions(positions: np.ndarray, source_fps: float, target_fps: float = TARGET_FPS) -> np.ndarray:
    """Joint positions (F, J, 3) at a constant `source_fps` -> (F', J, 3) at `target_fps` (see resample_at_times)."""
    if not source_fps > 0:
        raise InvalidInputError(f"the source frame rate must be positive, got {source_fps}")
    return resample_at_times(positions, np.arange(len(positions)) / source_fps, target_fps)
