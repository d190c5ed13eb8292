"""An orbit camera for the viewport, in plain numpy (no GL, no Qt).

Matrices are row-major 4x4 numpy arrays acting on column vectors (``clip = P @ V @ world``);
`amd_studio.render.programs.write_matrix` turns them into the column-major bytes GLSL reads.
Screen coordinates are pixels with the origin at the top-left corner, y pointing down, as
Qt's mouse events report them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from amd_core.errors import InvalidInputError

WORLD_UP = np.array([0.0, 1.0, 0.0])

# Looking straight down or up makes the view's right vector undefined; stop short of it.
PITCH_LIMIT = math.radians(85.0)
MIN_DISTANCE = 0.25
MAX_DISTANCE = 80.0


@dataclass(eq=False)
class OrbitCamera:
    """Looks at `target` from `distance` metres away, rotated by `yaw` about +Y and `pitch` up.

    yaw 0 places the eye on the +Z side of the target, looking towards -Z: HumanML3D clips start
    facing +Z, so yaw 0 sees the character from the front.
    """

    target: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.9, 0.0]))
    yaw: float = math.radians(30.0)
    pitch: float = math.radians(15.0)
    distance: float = 4.5
    fov_y_degrees: float = 40.0
    near: float = 0.05
    far: float = 200.0

    def __post_init__(self) -> None:
        self.target = np.asarray(self.target, dtype=np.float64).reshape(3).copy()
        if not np.all(np.isfinite(self.target)):
            raise InvalidInputError(f"camera target must be finite, got {self.target.tolist()}")
        if not 1.0 <= self.fov_y_degrees <= 170.0:
            raise InvalidInputError(
                f"field of view must lie in 1..170 degrees, got {self.fov_y_degrees}"
            )
        if not 0.0 < self.near < self.far:
            raise InvalidInputError(
                f"clip planes need 0 < near < far, got near={self.near}, far={self.far}"
            )
        self.pitch = float(np.clip(self.pitch, -PITCH_LIMIT, PITCH_LIMIT))
        self.distance = float(np.clip(self.distance, MIN_DISTANCE, MAX_DISTANCE))
        self._home = (self.target.copy(), self.yaw, self.pitch, self.distance)

    # --- where the camera is ---------------------------------------------------------------

    def eye(self) -> np.ndarray:
        cp = math.cos(self.pitch)
        offset = np.array(
            [cp * math.sin(self.yaw), math.sin(self.pitch), cp * math.cos(self.yaw)]
        )
        return self.target + self.distance * offset

    def forward(self) -> np.ndarray:
        """Unit vector from the eye towards the target."""
        direction = self.target - self.eye()
        return direction / np.linalg.norm(direction)

    def right(self) -> np.ndarray:
        right = np.cross(self.forward(), WORLD_UP)
        return right / np.linalg.norm(right)

    def up(self) -> np.ndarray:
        return np.cross(self.right(), self.forward())

    # --- matrices ---------------------------------------------------------------------------

    def view_matrix(self) -> np.ndarray:
        """World -> eye space: the eye at the origin looking down -Z, +Y up (gluLookAt)."""
        f, r, u, eye = self.forward(), self.right(), self.up(), self.eye()
        view = np.identity(4)
        view[0, :3], view[1, :3], view[2, :3] = r, u, -f
        view[:3, 3] = -view[:3, :3] @ eye
        return view

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """Eye -> clip space, OpenGL conventions (NDC z from -1 at near to +1 at far)."""
        if not (math.isfinite(aspect) and aspect > 0.0):
            raise InvalidInputError(f"aspect ratio must be positive, got {aspect}")
        f = 1.0 / math.tan(math.radians(self.fov_y_degrees) / 2.0)
        n, fa = self.near, self.far
        proj = np.zeros((4, 4))
        proj[0, 0] = f / aspect
        proj[1, 1] = f
        proj[2, 2] = (fa + n) / (n - fa)
        proj[2, 3] = 2.0 * fa * n / (n - fa)
        proj[3, 2] = -1.0
        return proj

    def view_projection(self, aspect: float) -> np.ndarray:
        return self.projection_matrix(aspect) @ self.view_matrix()

    # --- interaction ------------------------------------------------------------------------

    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        """Turn around the target (radians); pitch stops short of straight up or down."""
        self.yaw = float((self.yaw + d_yaw) % (2.0 * math.pi))
        self.pitch = float(np.clip(self.pitch + d_pitch, -PITCH_LIMIT, PITCH_LIMIT))

    def pan(self, dx_pixels: float, dy_pixels: float, viewport_height: int) -> None:
        """Slide the view so that the point at the target's depth follows the mouse."""
        if viewport_height <= 0:
            raise InvalidInputError(f"viewport height must be positive, got {viewport_height}")
        metres_per_pixel = self._metres_per_pixel(viewport_height)
        self.target = (
            self.target
            - self.right() * dx_pixels * metres_per_pixel
            + self.up() * dy_pixels * metres_per_pixel
        )

    def dolly(self, factor: float) -> None:
        """Move towards (factor < 1) or away from (factor > 1) the target."""
        if not (math.isfinite(factor) and factor > 0.0):
            raise InvalidInputError(f"dolly factor must be positive, got {factor}")
        self.distance = float(np.clip(self.distance * factor, MIN_DISTANCE, MAX_DISTANCE))

    def zoom(self, wheel_steps: float) -> None:
        """Mouse-wheel zoom: each step forward comes 10% closer."""
        self.dolly(0.9 ** float(wheel_steps))

    def follow(self, position: np.ndarray, dt: float, half_life: float = 0.3) -> None:
        """Let the target's XZ chase `position` (the character's root), halving the gap every
        `half_life` seconds, so that following is smooth and independent of the frame rate."""
        if dt < 0.0 or half_life <= 0.0:
            raise InvalidInputError(
                f"follow needs dt >= 0 and half_life > 0, got dt={dt}, half_life={half_life}"
            )
        position = np.asarray(position, dtype=np.float64).reshape(3)
        keep = 0.5 ** (dt / half_life)
        self.target[[0, 2]] = keep * self.target[[0, 2]] + (1.0 - keep) * position[[0, 2]]

    def reset(self) -> None:
        """Back to the view the camera was made with."""
        target, self.yaw, self.pitch, self.distance = self._home
        self.target = target.copy()

    def frame_points(self, points: np.ndarray, margin: float = 1.15) -> None:
        """Aim at the bounding sphere of `points` (..., 3) and back off until all of it shows."""
        points = np.asarray(points, dtype=np.float64).reshape(-1, 3)
        if len(points) == 0 or not np.all(np.isfinite(points)):
            raise InvalidInputError("frame_points needs at least one finite (x, y, z) point")
        low, high = points.min(axis=0), points.max(axis=0)
        self.target = (low + high) / 2.0
        radius = max(float(np.linalg.norm(high - low)) / 2.0, 0.1)
        half_fov = math.radians(self.fov_y_degrees) / 2.0
        self.distance = float(
            np.clip(margin * radius / math.sin(half_fov), MIN_DISTANCE, MAX_DISTANCE)
        )

    # --- screen <-> world -------------------------------------------------------------------

    def project(self, points: np.ndarray, width: int, height: int) -> np.ndarray:
        """World points (..., 3) -> pixel coordinates (..., 2), top-left origin."""
        points = np.asarray(points, dtype=np.float64)
        homogeneous = np.concatenate([points, np.ones(points.shape[:-1] + (1,))], axis=-1)
        clip = homogeneous @ self.view_projection(width / height).T
        ndc = clip[..., :2] / clip[..., 3:4]
        return np.stack(
            [(ndc[..., 0] + 1.0) * 0.5 * width, (1.0 - ndc[..., 1]) * 0.5 * height], axis=-1
        )

    def screen_ray(
        self, x: float, y: float, width: int, height: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The ray from the eye through pixel (x, y): (origin, unit direction)."""
        if width <= 0 or height <= 0:
            raise InvalidInputError(f"viewport must be positive, got {width}x{height}")
        ndc_x = 2.0 * x / width - 1.0
        ndc_y = 1.0 - 2.0 * y / height
        tan_half = math.tan(math.radians(self.fov_y_degrees) / 2.0)
        direction = (
            self.forward()
            + self.right() * ndc_x * tan_half * (width / height)
            + self.up() * ndc_y * tan_half
        )
        return self.eye(), direction / np.linalg.norm(direction)

    def ground_point(
        self, x: float, y: float, width: int, height: int, floor_height: float = 0.0
    ) -> np.ndarray | None:
        """Where pixel (x, y) meets the floor plane, or None when it looks above the horizon."""
        origin, direction = self.screen_ray(x, y, width, height)
        if direction[1] >= -1e-9:
            return None
        t = (floor_height - origin[1]) / direction[1]
        return origin + t * direction

    def _metres_per_pixel(self, viewport_height: int) -> float:
        visible_height = 2.0 * self.distance * math.tan(math.radians(self.fov_y_degrees) / 2.0)
        return visible_height / viewport_height
