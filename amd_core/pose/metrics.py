"""Measures of what a pose track does to the body: foot sliding, jerk, bone lengths."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.skeleton import PARENTS, bone_lengths

SLIDE_SPEED = 0.25  # m/s: a toe in contact moving faster than this slides visibly
TOES = (10, 11)
TOE_COLUMNS = (1, 3)  # their columns among the contacts of FOOT_JOINTS (7, 10, 8, 11)


@dataclass(frozen=True)
class Sliding:
    share: float  # fraction of contact frames whose toe moves faster than SLIDE_SPEED
    median_speed: float  # m/s, toe speed over the contact frames
    frames: int  # contact frames measured


def toe_sliding(joints: np.ndarray, contacts: np.ndarray, fps: float = 20.0) -> Sliding:
    """Toe speed on the frames where its contact is on (frame i to i+1, as HumanML3D's rule)."""
    joints = np.asarray(joints, dtype=np.float64)
    if len(joints) < 2:
        return Sliding(0.0, 0.0, 0)
    speed = np.linalg.norm(np.diff(joints[:, list(TOES)], axis=0), axis=-1) * fps
    speed = np.concatenate([speed, speed[-1:]], axis=0)
    on = np.asarray(contacts, dtype=bool)[:, list(TOE_COLUMNS)]
    values = speed[on]
    if not len(values):
        return Sliding(0.0, 0.0, 0)
    return Sliding(float((values > SLIDE_SPEED).mean()), float(np.median(values)), int(len(values)))


def jerk(joints: np.ndarray, fps: float = 20.0) -> np.ndarray:
    """Jerk magnitude (F-3, J) in m/s^3 by third differences."""
    joints = np.asarray(joints, dtype=np.float64)
    if len(joints) < 4:
        return np.zeros((0, joints.shape[1]))
    return np.linalg.norm(np.diff(joints, 3, axis=0), axis=-1) * fps**3


def peak_jerk(joints: np.ndarray, fps: float = 20.0) -> float:
    """FlowMDM's Peak Jerk: the largest over time of the mean jerk over the joints (m/s^3)."""
    values = jerk(joints, fps)
    return float(values.mean(axis=1).max()) if len(values) else 0.0


def bone_length_spread(joints: np.ndarray) -> float:
    """Largest change of any bone's length over the motion (metres)."""
    lengths = bone_lengths(np.asarray(joints, dtype=np.float64), PARENTS)
    return float(np.ptp(lengths, axis=0).max())
