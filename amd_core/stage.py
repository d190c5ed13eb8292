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


def path_length(points: Sequence[Sequence[float]]) -> float:
    """Metres along the smooth curve through floor points (K, 2); 0 under two distinct points."""
    if len(points) < 2:
        return 0.0
    try:
        curve = smooth_path(points)
    except InvalidInputError:
        return 0.0
    return float(np.linalg.norm(np.diff(curve, axis=0), axis=-1).sum())


DEFAULT_STAGE_WIDTH = 8.0   # metres across (along X, unturned)
DEFAULT_STAGE_DEPTH = 6.0   # metres from the back to the front edge (along Z, unturned)


@dataclass(frozen=True)
class Stage:
    """The floor a piece is blocked on: a rectangle `width` across and `depth` deep, centred on
    (x, z), its front edge (downstage, toward the audience) facing `rotation` degrees about +Y:
    0 toward +Z (the side the dancer faces where the timeline starts), 90 toward +X, the same
    way marks' facings turn. By default centred where the timeline starts, unturned.

    Its own frame ("across", "toward the front") is the world's (X, Z) turned by `rotation`;
    marks and paths stay in the world's coordinates whichever way the stage is turned."""

    width: float = DEFAULT_STAGE_WIDTH
    depth: float = DEFAULT_STAGE_DEPTH
    x: float = 0.0
    z: float = 0.0
    rotation: float = 0.0  # degrees, kept in (-180, 180]

    def __post_init__(self) -> None:
        values = (self.width, self.depth, self.x, self.z, self.rotation)
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in values):
            raise InvalidInputError(f"a stage needs finite numbers for its size, centre and turn, got {self}")
        if not (0.5 <= self.width <= 200.0 and 0.5 <= self.depth <= 200.0):
            raise InvalidInputError(
                f"a stage is 0.5 to 200 m wide and deep, got {self.width:g} x {self.depth:g} m")
        for name in ("width", "depth", "x", "z"):
            object.__setattr__(self, name, float(getattr(self, name)))
        turn = math.remainder(float(self.rotation), 360.0)
        object.__setattr__(self, "rotation", 180.0 if turn == -180.0 else turn + 0.0)  # +0.0: no -0.0

    @property
    def front_direction(self) -> np.ndarray:
        """The floor direction (x, z) the front edge faces, toward the audience."""
        turn = math.radians(self.rotation)
        return np.array([math.sin(turn), math.cos(turn)])

    @property
    def across_direction(self) -> np.ndarray:
        """The floor direction (x, z) of the stage's width: +X when unturned."""
        turn = math.radians(self.rotation)
        return np.array([math.cos(turn), -math.sin(turn)])

    def front_centre(self) -> np.ndarray:
        """(x, z) of the middle of the front edge (downstage centre)."""
        return np.array([self.x, self.z]) + self.front_direction * (self.depth / 2.0)

    def to_stage_frame(self, points: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
        """World floor points (N, 2) as (across, toward the front) metres from the stage's centre."""
        offsets = np.asarray(points, dtype=np.float64).reshape(-1, 2) - [self.x, self.z]
        return np.stack([offsets @ self.across_direction, offsets @ self.front_direction], axis=-1)

    def corners(self) -> np.ndarray:
        """(4, 2) world x/z corners, the front edge's two first: (+across, front), (-across, front),
        (-across, back), (+across, back); unturned, +across is +X and the front +Z."""
        hw, hd = self.width / 2.0, self.depth / 2.0
        local = np.array([[hw, hd], [-hw, hd], [-hw, -hd], [hw, -hd]])
        return [self.x, self.z] + local[:, :1] * self.across_direction + local[:, 1:] * self.front_direction

    def distance_outside(self, points: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
        """How far (metres) each floor point (N, 2) lies outside the rectangle; 0 on or inside it."""
        local = self.to_stage_frame(points)
        dx = np.maximum(np.abs(local[:, 0]) - self.width / 2.0, 0.0)
        dz = np.maximum(np.abs(local[:, 1]) - self.depth / 2.0, 0.0)
        return np.hypot(dx, dz)

    def to_json(self) -> dict:
        result = {"width": self.width, "depth": self.depth, "x": self.x, "z": self.z, "front": "+z"}
        if self.rotation:
            # a studio from before turned stages refuses a front other than "+z" instead of
            # showing this stage unturned (amd_core.project's versioning)
            result["rotation"] = self.rotation
            result["front"] = f"turned {self.rotation:g}° from +z toward +x"
        return result

    @classmethod
    def from_json(cls, data: dict) -> "Stage":
        default = cls()
        return cls(float(data.get("width", default.width)), float(data.get("depth", default.depth)),
                   float(data.get("x", default.x)), float(data.get("z", default.z)),
                   float(data.get("rotation", default.rotation)))


@dataclass(frozen=True)
class StageReport:
    """How close a generated segment came to its mark or path (the generator's
    `result.extra["stage"]`), kept with the take it describes."""

    reachable: bool = True
    end_error: float = 0.0  # metres between where the segment ends and its mark (or path end)
    facing_error_degrees: float | None = None
    path_deviation: float | None = None  # mean metres from the path
    message: str = ""  # why the mark was not reachable, when it was not

    @classmethod
    def from_dict(cls, data: dict | None) -> "StageReport | None":
        if not data:
            return None
        optional = {key: None if data.get(key) is None else float(data[key])
                    for key in ("facing_error_degrees", "path_deviation")}
        return cls(bool(data.get("reachable", True)), float(data.get("end_error", 0.0)),
                   message=str(data.get("message") or ""), **optional)

    def to_json(self) -> dict:
        result: dict = {"reachable": self.reachable, "end_error": self.end_error}
        if self.facing_error_degrees is not None:
            result["facing_error_degrees"] = self.facing_error_degrees
        if self.path_deviation is not None:
            result["path_deviation"] = self.path_deviation
        if self.message:
            result["message"] = self.message
        return result

    def summary(self) -> str:
        """One line for the inspector: the errors, and the warning when the mark was out of reach."""
        goal = "the end of its path" if self.path_deviation is not None else "its mark"
        parts = [f"ended {self.end_error:.2f} m from {goal}"]
        if self.facing_error_degrees is not None:
            parts.append(f"facing off by {self.facing_error_degrees:.0f}°")
        if self.path_deviation is not None:
            parts.append(f"{self.path_deviation:.2f} m from its path on average")
        text = ", ".join(parts)
        return f"{text}. Unreachable: {self.message}" if not self.reachable and self.message else text


def clean_path(points: Sequence[Sequence[float]] | None) -> tuple[tuple[float, float], ...]:
    """Floor path points as a tuple of (x, z) floats; refuses what is not finite pairs."""
    if points is None:
        return ()
    array = np.asarray(points, dtype=np.float64)
    if array.size == 0:
        return ()
    if array.ndim != 2 or array.shape[1] != 2 or not np.isfinite(array).all():
        raise InvalidInputError("a floor path is a list of finite (x, z) points in metres")
    return tuple((float(x), float(z)) for x, z in array)
