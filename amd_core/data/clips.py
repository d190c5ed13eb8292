"""A labelled source clip, and resampling joint positions to the HumanML3D frame rate."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import InvalidInputError

TARGET_FPS = 20.0  # HumanML3D's frame rate


@dataclass(frozen=True)
class SourceClip:
    """One motion-capture clip to convert: where it is and what its labels say."""

    name: str  # file stem in the output folder, unique within a build
    path: Path
    content: str  # what is done ("walk", "bow"), without any dataset prefix
    style: str  # how it is done ("happy", "elderly")
    source: str  # which dataset it comes from ("bandai-1", "deepmimic")


def resample_positions(positions: np.ndarray, source_fps: float, target_fps: float = TARGET_FPS) -> np.ndarray:
    """Joint positions (F, J, 3) at `source_fps` -> (F', J, 3) at `target_fps`, linearly interpolated.

    Output frame k is at time k / target_fps; the last one is the latest that does not pass the
    clip's end, so no frame is extrapolated. Positions (not rotations) are interpolated: the
    HumanML3D pipeline retargets afterwards, which restores any bone length a blend shortens.
    """
    positions = np.asarray(positions, dtype=np.float64)
    if positions.ndim != 3 or positions.shape[-1] != 3:
        raise InvalidInputError(f"positions must have shape (frames, joints, 3), got {positions.shape}")
    if not (source_fps > 0 and target_fps > 0):
        raise InvalidInputError(f"frame rates must be positive, got {source_fps} and {target_fps}")
    frames = positions.shape[0]
    duration = (frames - 1) / source_fps
    # A frame time printed as 0.0333333 must not lose the last frame to rounding.
    count = int(np.floor(duration * target_fps + 1e-6)) + 1
    source_index = np.arange(count) * (source_fps / target_fps)
    lower = np.minimum(np.floor(source_index + 1e-9).astype(np.int64), frames - 1)
    upper = np.minimum(lower + 1, frames - 1)
    weight = np.clip(source_index - lower, 0.0, 1.0)[:, None, None]
    return positions[lower] * (1.0 - weight) + positions[upper] * weight

