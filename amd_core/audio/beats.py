"""Motion beats and the Beat Align Score (Bailando's definition)."""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError


def motion_beats(joints: np.ndarray, smoothing_sigma: float = 5.0) -> np.ndarray:
    """Frames where the mean joint speed has a local minimum after Gaussian smoothing."""
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or len(joints) < 3:
        raise InvalidInputError(f"joints must have shape (frames >= 3, J, 3), got {joints.shape}")
    speed = np.linalg.norm(joints[1:] - joints[:-1], axis=-1).mean(axis=-1)
    # imported here: the studio opens without scipy
    from scipy.ndimage import gaussian_filter1d

    speed = gaussian_filter1d(speed, smoothing_sigma)
    # strict local minima, the ends excluded: scipy.signal.argrelextrema(speed, np.less), without
    # scipy.signal's second of imports
    return np.flatnonzero((speed[1:-1] < speed[:-2]) & (speed[1:-1] < speed[2:])) + 1


def beat_align_score(music_beat_frames: np.ndarray, motion_beat_frames: np.ndarray) -> float:
    """Mean over music beats of exp(-d^2 / 18), d in frames to the nearest motion beat."""
    music = np.asarray(music_beat_frames, dtype=np.float64)
    motion = np.asarray(motion_beat_frames, dtype=np.float64)
    if music.size == 0:
        raise InvalidInputError("the music has no beats to align to")
    if motion.size == 0:
        return 0.0
    distance = np.abs(music[:, None] - motion[None, :]).min(axis=1)
    return float(np.mean(np.exp(-(distance**2) / 18.0)))
