"""How clean the join between two segments is, and how physically plausible the feet are.

  jerk_magnitude(joints, fps)            (F-3,) mean over joints of |d^3 x / dt^3|, m/s^3
  seam_jerk_curve(joints, seam, window)  jerk around the seam, offsets -window..window
  foot_skating(joints, contacts)         contact-labelled feet that slide on the ground
  ground_penetration(joints)             how far the body sinks below the floor (y = 0)
  SeamSummary.of(motions)                all of the above over a set of two-segment motions

Jerk at frame t uses frames t..t+3, so the curve's offset 0 is the jerk of the four frames
around the seam (seam-2 .. seam+1): a discontinuity at the seam shows up as a peak there.
Real transitions (two consecutive segments of one capture) give the reference the generated
seams are measured against.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.skeleton import FOOT_JOINTS, NUM_JOINTS

from amd_core.motion_format import FPS
SEAM_WINDOW = 10                # frames either side of the seam (half a second)
SKATE_DISTANCE = 0.025          # metres a contact-labelled foot may slide in one frame
PENETRATION_TOLERANCE = 0.02    # metres below the floor that count as sinking


def _check_joints(joints) -> np.ndarray:
    values = np.asarray(joints, dtype=np.float64)
    if values.ndim != 3 or values.shape[1:] != (NUM_JOINTS, 3):
        raise InvalidInputError(f"joints must be (F, {NUM_JOINTS}, 3) positions in metres, got shape {values.shape}")
    if not np.isfinite(values).all():
        raise InvalidInputError("joints contain NaN or infinite values")
    return values


def jerk_magnitude(joints, fps: float = FPS) -> np.ndarray:
    """Per-frame jerk (F-3,): the third finite difference of positions, norm per joint, mean over joints."""
    values = _check_joints(joints)
    if values.shape[0] < 4:
        raise InvalidInputError(f"jerk needs at least 4 frames, got {values.shape[0]}")
    third = values[3:] - 3.0 * values[2:-1] + 3.0 * values[1:-2] - values[:-3]
    return np.linalg.norm(third, axis=-1).mean(-1) * fps**3


def seam_jerk_curve(joints, seam: int, window: int = SEAM_WINDOW, fps: float = FPS) -> np.ndarray:
    """Jerk at offsets -window..window (2*window+1 values) around `seam`, the first frame of segment 2."""
    values = _check_joints(joints)
    # Jerk index k covers frames k..k+3; centring on the seam puts frames seam-2..seam+1 at offset 0.
    centre = seam - 2
    if centre - window < 0 or centre + window > values.shape[0] - 4:
        raise InvalidInputError(
            f"a seam at frame {seam} with a window of {window} frames needs frames {seam - 2 - window}.."
            f"{seam + 1 + window}, but the motion has {values.shape[0]} frames; use a smaller window")
    jerk = jerk_magnitude(values, fps)
    return jerk[centre - window : centre + window + 1]


@dataclass(frozen=True)
class FootSkating:
    """Over contact-labelled foot frames: the share that slid more than SKATE_DISTANCE, and mean speed."""

    ratio: float          # share of contact foot-frames sliding more than the threshold
    mean_speed: float     # mean horizontal speed of contact-labelled feet, m/s
    contact_frames: int   # foot-frames labelled in contact


def foot_skating(
    joints, contacts, fps: float = FPS, distance: float = SKATE_DISTANCE
) -> FootSkating:
    """Horizontal slide of the feet (joints 7, 10, 8, 11) on frames their contact label is set.

    `contacts` is (F, 4) in the order of FOOT_JOINTS (the features' last four channels, > 0.5
    meaning contact); the slide of frame t is the foot's XZ displacement from t to t+1.
    """
    values = _check_joints(joints)
    labels = np.asarray(contacts, dtype=np.float64)
    if labels.shape != (values.shape[0], len(FOOT_JOINTS)):
        raise InvalidInputError(
            f"contacts must be ({values.shape[0]}, {len(FOOT_JOINTS)}) for {values.shape[0]} frames, got {labels.shape}")
    feet = values[:, list(FOOT_JOINTS)][..., [0, 2]]
    slide = np.linalg.norm(feet[1:] - feet[:-1], axis=-1)          # (F-1, 4)
    in_contact = labels[:-1] > 0.5
    count = int(in_contact.sum())
    if count == 0:
        return FootSkating(0.0, 0.0, 0)
    return FootSkating(
        float((slide[in_contact] > distance).mean()), float(slide[in_contact].mean() * fps), count)


@dataclass(frozen=True)
class GroundPenetration:
    """The lowest joint below the floor: mean depth over frames, deepest frame, share of sinking frames."""

    mean_depth: float     # metres, mean over frames of max(0, -lowest y)
    max_depth: float      # metres
    ratio: float          # share of frames sinking more than PENETRATION_TOLERANCE


def ground_penetration(joints, tolerance: float = PENETRATION_TOLERANCE) -> GroundPenetration:
    values = _check_joints(joints)
    depth = np.maximum(-values[..., 1].min(axis=1), 0.0)
    return GroundPenetration(float(depth.mean()), float(depth.max()), float((depth > tolerance).mean()))


@dataclass(frozen=True)
class TwoSegmentMotion:
    """A motion made of two segments: joints (F, 22, 3), foot contacts (F, 4), first frame of segment 2."""

    joints: np.ndarray
    contacts: np.ndarray
    seam: int


@dataclass(frozen=True)
class SeamSummary:
    """Seam and foot metrics over a set of two-segment motions."""

    peak_jerk: float              # mean over motions of the largest jerk in the seam window, m/s^3
    peak_jerk_std: float
    peak_jerk_ci95: float         # half-width of the 95% interval of that mean
    jerk_curve: np.ndarray        # (2*window+1,) mean jerk at each offset from the seam
    skating_ratio: float
    skating_speed: float          # m/s
    penetration_mean: float       # metres
    penetration_max: float
    penetration_ratio: float
    motions: int

    @classmethod
    def of(cls, motions: Sequence[TwoSegmentMotion], window: int = SEAM_WINDOW, fps: float = FPS) -> "SeamSummary":
        if not motions:
            raise InvalidInputError("no motions to measure the seams of")
        curves = np.stack([seam_jerk_curve(m.joints, m.seam, window, fps) for m in motions])
        peaks = curves.max(axis=1)
        skating = [foot_skating(m.joints, m.contacts, fps) for m in motions]
        contact_frames = sum(s.contact_frames for s in skating)
        weights = np.array([s.contact_frames for s in skating], dtype=np.float64)
        # Pool skating over every contact foot-frame, so short contacts weigh what they are.
        ratio = float(np.dot(weights, [s.ratio for s in skating]) / contact_frames) if contact_frames else 0.0
        speed = float(np.dot(weights, [s.mean_speed for s in skating]) / contact_frames) if contact_frames else 0.0
        sinking = [ground_penetration(m.joints) for m in motions]
        return cls(
            peak_jerk=float(peaks.mean()),
            peak_jerk_std=float(peaks.std()),
            peak_jerk_ci95=float(1.96 * peaks.std() / np.sqrt(len(peaks))),
            jerk_curve=curves.mean(axis=0),
            skating_ratio=ratio,
            skating_speed=speed,
            penetration_mean=float(np.mean([p.mean_depth for p in sinking])),
            penetration_max=float(np.max([p.max_depth for p in sinking])),
            penetration_ratio=float(np.mean([p.ratio for p in sinking])),
            motions=len(motions),
        )

    def to_dict(self) -> dict:
        return {
            "peak_jerk": self.peak_jerk, "peak_jerk_std": self.peak_jerk_std, "peak_jerk_ci95": self.peak_jerk_ci95,
            "jerk_curve": [float(v) for v in self.jerk_curve],
            "skating_ratio": self.skating_ratio, "skating_speed": self.skating_speed,
            "penetration_mean": self.penetration_mean, "penetration_max": self.penetration_max,
            "penetration_ratio": self.penetration_ratio, "motions": self.motions,
        }
