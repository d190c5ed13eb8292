"""A motion as the viewport shows it: validated arrays and lookups at fractional frames.

The playhead moves in continuous time while motions are sampled at 20 fps; positions between
two frames are linearly interpolated so playback at 0.25x speed is smooth. Discrete per-frame
facts (the segment, the foot contacts) are taken from the nearest frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.skeleton import FOOT_JOINTS

from .foot_contacts import detect_foot_contacts

# Distinct, readable on a dark floor, and kind to the common colour blindnesses (Okabe-Ito).
DEFAULT_PALETTE = np.array(
    [
        [0.90, 0.62, 0.00],
        [0.34, 0.71, 0.91],
        [0.00, 0.62, 0.45],
        [0.94, 0.89, 0.26],
        [0.00, 0.45, 0.70],
        [0.84, 0.37, 0.00],
        [0.80, 0.47, 0.65],
    ],
    dtype=np.float32,
)


@dataclass(frozen=True, eq=False)
class DisplayMotion:
    joints: np.ndarray  # (N, J, 3) float32, metres, Y up
    segment_index: np.ndarray  # (N,) int64, indexes palette
    palette: np.ndarray  # (S, 3) float32 in 0..1
    contacts: np.ndarray  # (N, len(FOOT_JOINTS)) bool

    @classmethod
    def build(
        cls,
        joints: np.ndarray,
        segment_index: np.ndarray | None = None,
        palette: np.ndarray | None = None,
        contacts: np.ndarray | None = None,
        joint_count: int = 22,
        floor_height: float = 0.0,
    ) -> "DisplayMotion":
        """Check every array and fill the optional ones (one segment, the default palette,
        contacts detected from the joints)."""
        joints = np.asarray(joints)
        if joints.ndim != 3 or joints.shape[1:] != (joint_count, 3) or len(joints) == 0:
            raise InvalidInputError(
                f"joints must be (frames, {joint_count}, 3) metres, got shape {joints.shape}"
            )
        if not np.all(np.isfinite(joints)):
            bad = int(np.argwhere(~np.isfinite(joints))[0, 0])
            raise InvalidInputError(f"joints contain NaN or infinity (first at frame {bad})")
        joints = np.ascontiguousarray(joints, dtype=np.float32)
        frames = len(joints)

        palette = DEFAULT_PALETTE if palette is None else np.asarray(palette, dtype=np.float32)
        if palette.ndim != 2 or palette.shape[1] != 3 or len(palette) == 0:
            raise InvalidInputError(f"palette must be (segments, 3) RGB rows, got {palette.shape}")
        if not np.all((palette >= 0.0) & (palette <= 1.0)):
            raise InvalidInputError("palette colours must lie in 0..1 (RGB fractions, not 0..255)")

        if segment_index is None:
            segment_index = np.zeros(frames, dtype=np.int64)
        segment_index = np.asarray(segment_index)
        if segment_index.shape != (frames,) or not np.issubdtype(segment_index.dtype, np.integer):
            raise InvalidInputError(
                f"segment_index must be ({frames},) integers, one per frame, got "
                f"{segment_index.dtype} {segment_index.shape}"
            )
        if segment_index.min() < 0 or segment_index.max() >= len(palette):
            raise InvalidInputError(
                f"segment_index runs {segment_index.min()}..{segment_index.max()} but the palette "
                f"has {len(palette)} colours: pass one colour per segment"
            )

        if contacts is None:
            contacts = detect_foot_contacts(joints, floor_height=floor_height)
        contacts = np.asarray(contacts)
        if contacts.shape != (frames, len(FOOT_JOINTS)) or contacts.dtype != np.bool_:
            raise InvalidInputError(
                f"contacts must be ({frames}, {len(FOOT_JOINTS)}) bool (left ankle, left foot, "
                f"right ankle, right foot), got {contacts.dtype} {contacts.shape}"
            )
        return cls(joints, segment_index.astype(np.int64), palette, contacts.copy())

    @property
    def frame_count(self) -> int:
        return len(self.joints)

    def pose_at(self, frame: float) -> np.ndarray:
        """(J, 3) positions at a fractional frame, clamped to the motion's span."""
        low, high, weight = self._bracket(frame)
        return (1.0 - weight) * self.joints[low] + weight * self.joints[high]

    def nearest_frame(self, frame: float) -> int:
        return int(np.clip(np.floor(float(frame) + 0.5), 0, self.frame_count - 1))

    def segment_colour_at(self, frame: float) -> np.ndarray:
        return self.palette[self.segment_index[self.nearest_frame(frame)]]

    def contacts_at(self, frame: float) -> np.ndarray:
        return self.contacts[self.nearest_frame(frame)]

    def _bracket(self, frame: float) -> tuple[int, int, float]:
        frame = float(frame)
        if not np.isfinite(frame):
            raise InvalidInputError(f"frame must be a finite number, got {frame}")
        frame = min(max(frame, 0.0), self.frame_count - 1.0)
        low = int(np.floor(frame))
        high = min(low + 1, self.frame_count - 1)
        return low, high, frame - low
