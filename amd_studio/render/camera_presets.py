"""Fixed views a choreographer judges a phrase from: front, side and top (plain numpy).

The front is the audience's side: the motion starts facing +Z and the stage's front edge is
on +Z, so the front view looks from +Z toward -Z. The side view looks from +X (the dancer's
left at the start). The top view looks down with the audience at the bottom of the picture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError

from .camera import MAX_DISTANCE, MIN_DISTANCE, PITCH_LIMIT, OrbitCamera


@dataclass(frozen=True)
class ViewPreset:
    name: str
    title: str
    yaw: float  # radians, as OrbitCamera's
    pitch: float
    margin: float  # how much room around the character the view leaves


PRESETS: dict[str, ViewPreset] = {
    preset.name: preset
    for preset in (
        ViewPreset("front", "Front", 0.0, math.radians(6.0), 1.25),
        ViewPreset("side", "Side", math.radians(90.0), math.radians(6.0), 1.25),
        # the floor around the dancer matters from above: more room than the other two
        ViewPreset("top", "Top", 0.0, PITCH_LIMIT, 1.8),
    )
}


def preset(name: str) -> ViewPreset:
    try:
        return PRESETS[name]
    except KeyError:
        raise InvalidInputError(
            f"no view named {name!r}: choose one of {', '.join(PRESETS)}"
        ) from None


def aim_preset(camera: OrbitCamera, name: str, pose: np.ndarray, aspect: float = 4.0 / 3.0,
               centre_xz: np.ndarray | None = None) -> None:
    """Turn `camera` to the preset and frame `pose` (J, 3) (or any points (..., 3)) in it.

    `centre_xz` puts the target's floor position there (the root, for a camera that follows
    it) instead of the points' middle; the distance still fits every point.
    """
    chosen = preset(name)
    points = np.asarray(pose, dtype=np.float64).reshape(-1, 3)
    if len(points) == 0 or not np.all(np.isfinite(points)):
        raise InvalidInputError("a view preset needs at least one finite (x, y, z) point to frame")
    if not (math.isfinite(aspect) and aspect > 0.0):
        raise InvalidInputError(f"aspect ratio must be positive, got {aspect}")
    low, high = points.min(axis=0), points.max(axis=0)
    target = (low + high) / 2.0
    if centre_xz is not None:
        target[[0, 2]] = np.asarray(centre_xz, dtype=np.float64).reshape(2)
    radius = max(float(np.linalg.norm(points - target, axis=1).max()), 0.1)
    # the narrower of the two fields of view decides: a tall, narrow view backs off further
    half_fov = math.radians(camera.fov_y_degrees) / 2.0
    half_fov = min(half_fov, math.atan(math.tan(half_fov) * aspect))
    camera.target = target
    camera.yaw, camera.pitch = chosen.yaw, chosen.pitch
    camera.distance = float(
        np.clip(chosen.margin * radius / math.sin(half_fov), MIN_DISTANCE, MAX_DISTANCE)
    )


def preset_camera(name: str, pose: np.ndarray, aspect: float = 4.0 / 3.0,
                  centre_xz: np.ndarray | None = None) -> OrbitCamera:
    """A new camera looking at `pose` from the named preset."""
    camera = OrbitCamera()
    aim_preset(camera, name, pose, aspect, centre_xz)
    return camera
