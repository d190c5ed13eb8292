"""Resample a skeletal motion in time: slerp for joint rotations, linear for the root position."""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.resampling import frame_times, resample_linear, resample_uniform


def resampled_times(frames: int, source_fps: float, target_fps: float) -> np.ndarray:
    """Times (seconds) of the output frames: k / target_fps up to the clip's last frame, never past it."""
    if not (source_fps > 0 and target_fps > 0):
        raise InvalidInputError(f"frame rates must be positive, got {source_fps} and {target_fps}")
    return frame_times(0.0, (frames - 1) / source_fps, target_fps)


def resample_motion(
    local_rotations: np.ndarray, root_positions: np.ndarray, source_fps: float, target_fps: float
) -> tuple[np.ndarray, np.ndarray]:
    """(F, J, 4) w,x,y,z rotations and (F, 3) root positions -> the same at `target_fps`.

    Slerp follows the shortest arc between neighbouring frames, so a joint turning at speed is
    interpolated along its path instead of cutting through the middle as a linear blend would.
    """
    frames, joints = local_rotations.shape[:2]
    if frames == 0:
        raise InvalidInputError("cannot resample a motion with no frames")
    if source_fps == target_fps or frames == 1:
        return local_rotations.copy(), root_positions.copy()
    from scipy.spatial.transform import Rotation, Slerp  # here: scipy.spatial takes long to import

    source_times = np.arange(frames) / source_fps
    times = resampled_times(frames, source_fps, target_fps)
    rotations = np.empty((len(times), joints, 4))
    for joint in range(joints):
        slerp = Slerp(source_times, Rotation.from_quat(local_rotations[:, joint], scalar_first=True))
        rotations[:, joint] = slerp(times).as_quat(scalar_first=True)
    return rotations, resample_linear(root_positions, source_times, times)


def resample_positions(positions: np.ndarray, source_fps: float, target_fps: float) -> np.ndarray:
    """Joint positions (F, J, 3) -> the same at `target_fps`, linearly interpolated in time."""
    return resample_uniform(positions, source_fps, target_fps)


def resample_bvh_positions(motion, target_fps: float) -> np.ndarray:
    """World joint positions (F', J, 3) of a `BvhMotion` at `target_fps`, rigid bones kept.

    Rotations are slerped and local translations blended before forward kinematics, so
    bones keep their lengths and rigid parts (a pelvis, a shoulder girdle) their shape, which
    blending world positions would bend on fast motion.
    """
    from amd_core.bvh.reader import forward_kinematics

    frames, joints = motion.local_rotations.shape[:2]
    rotations, _ = resample_motion(motion.local_rotations, motion.positions[:, 0], motion.fps, target_fps)
    translations = resample_positions(motion.local_translations, motion.fps, target_fps)
    positions, _ = forward_kinematics(motion.parents, rotations, translations)
    return positions
