"""The stage a piece is blocked on: marks and paths on its floor.

Coordinates are the motion's world, the frame the stitched `.npy` joints use: the timeline
starts at the origin facing +Z, Y up, +X on the dancer's left at the start; metres. Facing is
an angle about +Y in radians, 0 facing +Z, growing towards +X (a left turn), as
`amd_core.data.transitions.facing_angle` measures it from hips and shoulders. No torch here:
a project with marks opens without the model libraries.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError

PATH_SAMPLES = 200


@dataclass(frozen=True)
class Mark:
    """Where a segment should end: floor position (x, z) in metres, and optionally its facing."""

    x: float
    z: float
    facing: float | None = None

    def __post_init__(self) -> None:
        values = [self.x, self.z] + ([] if self.facing is None else [self.facing])
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in values):
            raise InvalidInputError(f"a mark needs finite numbers for x, z (and facing), got {self}")

    @classmethod
    def parse(cls, text: str) -> "Mark | None":
        """'X,Z' or 'X,Z,FACING_DEGREES' (as `amd generate --to` takes them); '-' for no mark."""
        text = text.strip()
        if text in ("-", ""):
            return None
        parts = text.split(",")
        try:
            numbers = [float(p) for p in parts]
        except ValueError:
            numbers = []
        if len(numbers) not in (2, 3):
            raise InvalidInputError(
                f"the mark {text!r} must be X,Z or X,Z,FACING in metres and degrees (e.g. 2,3 or 2,3,90), or - for none")
        return cls(numbers[0], numbers[1], None if len(numbers) == 2 else math.radians(numbers[2]))

    def to_json(self) -> dict:
        return {"x": self.x, "z": self.z, "facing": self.facing}

    @classmethod
    def from_json(cls, data: dict) -> "Mark":
        return cls(float(data["x"]), float(data["z"]), None if data.get("facing") is None else float(data["facing"]))


def smooth_path(points: Sequence[Sequence[float]], samples: int = PATH_SAMPLES) -> np.ndarray:
    """A smooth floor curve (samples, 2) through clicked points (K, 2), evenly spaced by arc length."""
    from scipy.interpolate import make_interp_spline

    points = np.asarray(points, dtype=np.float64)
    if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2 or not np.isfinite(points).all():
        raise InvalidInputError("a floor path needs at least two (x, z) points in metres")
    keep = np.concatenate([[True], np.linalg.norm(np.diff(points, axis=0), axis=-1) > 1e-6])
    points = points[keep]
    if len(points) < 2:
        raise InvalidInputError("a floor path needs at least two distinct points")
    chord = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=-1))])
    curve = make_interp_spline(chord, points, k=min(3, len(points) - 1))
    dense = curve(np.linspace(0.0, chord[-1], samples * 4))
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=-1))])
    return np.stack([np.interp(np.linspace(0.0, arc[-1], samples), arc, dense[:, i]) for i in range(2)], axis=-1)
