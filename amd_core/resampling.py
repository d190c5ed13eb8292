"""Resampling a motion in time: one linear interpolation of per-frame values (scipy.interpolate).

Every linear resampler of the project (BVH clips, dataset clips, AIST++ dances) goes through
`resample_linear`; rotations are slerped where they are resampled (`amd_core.bvh.resample`).

    resample_uniform(positions, 30, 20)          # (F, ...) at 30 fps -> at 20 fps
    resample_linear(values, times, frame_times(times[0], times[-1], 20))
"""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError


def frame_times(start: float, end: float, fps: float) -> np.ndarray:
    """Times (seconds) of frames at `fps` from `start` up to `end`, never past it.

    The last frame is the latest that does not pass `end`; a tolerance of 1e-6 frames keeps a
    clip whose length is printed rounded (9.95 s at 20 fps, 0.0333333 s frames) from losing it.
    """
    if not fps > 0:
        raise InvalidInputError(f"the frame rate must be positive, got {fps}")
    if end < start:
        raise InvalidInputError(f"a time span must not end ({end}) before it starts ({start})")
    count = int(np.floor((end - start) * fps + 1e-6)) + 1
    return np.minimum(start + np.arange(count) / fps, end)


def resample_linear(values: np.ndarray, times: np.ndarray, wanted: np.ndarray) -> np.ndarray:
    """`values` (F, ...) sampled at increasing `times` -> values (len(wanted), ...) at `wanted`.

    Linear between neighbouring samples; times outside [times[0], times[-1]] take the end values
    (nothing is extrapolated). float64 out.
    """
    from scipy.interpolate import make_interp_spline

    values = np.asarray(values, dtype=np.float64)
    times = np.asarray(times, dtype=np.float64)
    wanted = np.asarray(wanted, dtype=np.float64)
    if times.ndim != 1 or len(times) != len(values) or len(times) == 0:
        raise InvalidInputError(f"one time per frame is needed: {len(times)} times for {len(values)} frames")
    if len(times) == 1:
        return np.repeat(values, len(wanted), axis=0)
    if (np.diff(times) <= 0).any():
        raise InvalidInputError("the frame times must increase")
    line = make_interp_spline(times, values, k=1, axis=0)
    return np.asarray(line(np.clip(wanted, times[0], times[-1])))


def resample_uniform(values: np.ndarray, source_fps: float, target_fps: float) -> np.ndarray:
    """`values` (F, ...) at a constant `source_fps` -> the same span at `target_fps`."""
    if not (source_fps > 0 and target_fps > 0):
        raise InvalidInputError(f"frame rates must be positive, got {source_fps} and {target_fps}")
    values = np.asarray(values)
    if len(values) == 0:
        raise InvalidInputError("cannot resample a motion with no frames")
    times = np.arange(len(values)) / source_fps
    return resample_linear(values, times, frame_times(0.0, float(times[-1]), target_fps))
