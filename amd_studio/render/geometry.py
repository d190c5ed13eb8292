"""Unit meshes that instancing places, scales and tints, and the ground ribbon of the root path.

Plain numpy: `vertices` is (V, 6) float32 (position xyz, normal xyz), `indices` (T*3,) uint32.
Kept small on purpose: the viewport draws them dozens of times per frame on a software
rasteriser.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError


@dataclass(frozen=True, eq=False)
class Mesh:
    vertices: np.ndarray  # (V, 6) float32: position, normal
    indices: np.ndarray  # (T * 3,) uint32

    @property
    def triangle_count(self) -> int:
        return len(self.indices) // 3


def uv_sphere(segments: int = 14, rings: int = 8) -> Mesh:
    """A unit sphere at the origin; its normals equal its positions."""
    if segments < 3 or rings < 2:
        raise InvalidInputError(f"a sphere needs >= 3 segments and >= 2 rings, got {segments}, {rings}")
    theta = np.linspace(0.0, np.pi, rings + 1)  # from the north pole down
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)  # the seam column is duplicated
    t, p = np.meshgrid(theta, phi, indexing="ij")
    positions = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1)
    positions = positions.reshape(-1, 3)
    indices = _grid_indices(rings, segments)
    return Mesh(
        vertices=np.concatenate([positions, positions], axis=1).astype(np.float32),
        indices=indices,
    )


def open_cylinder(segments: int = 12) -> Mesh:
    """A tube of radius 1 from y=0 to y=1 without caps (the joint spheres close its ends).

    Vertex shaders stretch y along the bone and scale x/z by a radius that tapers from the
    parent's end to the child's end.
    """
    if segments < 3:
        raise InvalidInputError(f"a cylinder needs >= 3 segments, got {segments}")
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    y = np.array([1.0, 0.0])  # top row first keeps the triangles counter-clockwise outside
    yy, pp = np.meshgrid(y, phi, indexing="ij")
    positions = np.stack([np.cos(pp), yy, np.sin(pp)], axis=-1).reshape(-1, 3)
    normals = positions * np.array([1.0, 0.0, 1.0])
    indices = _grid_indices(1, segments)
    return Mesh(
        vertices=np.concatenate([positions, normals], axis=1).astype(np.float32),
        indices=indices,
    )


def unit_quad_corners() -> np.ndarray:
    """The four corners (-1..1)^2 of a quad, in triangle-strip order, (4, 2) float32."""
    return np.array([[-1.0, -1.0], [1.0, -1.0], [-1.0, 1.0], [1.0, 1.0]], dtype=np.float32)


def floor_disc(radii: np.ndarray, segments: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A flat disc of concentric rings: (V, 2) float32 x/z offsets and (T*3,) uint32 indices.

    The floor's fade into the background is computed per vertex on these rings, which spares
    the software rasteriser that work at every pixel.
    """
    radii = np.asarray(radii, dtype=np.float64)
    if radii.ndim != 1 or len(radii) < 2 or radii[0] != 0.0 or np.any(np.diff(radii) <= 0):
        raise InvalidInputError("disc radii must start at 0 and increase")
    phi = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    r, p = np.meshgrid(radii, phi, indexing="ij")
    offsets = np.stack([r * np.cos(p), r * np.sin(p)], axis=-1).reshape(-1, 2)
    return offsets.astype(np.float32), _grid_indices(len(radii) - 1, segments)


def path_ribbon(points_xz: np.ndarray, half_width: float) -> np.ndarray:
    """A flat triangle strip of constant width along a polyline on the floor.

    Returns (2N, 3) float32 rows (x, z, sample index): each point gives a left and a right
    vertex offset perpendicular to the local direction of travel. Where the path stands still
    the last known direction is kept, so a character standing in place draws no spikes.
    """
    points_xz = np.asarray(points_xz, dtype=np.float64)
    if points_xz.ndim != 2 or points_xz.shape[1] != 2 or len(points_xz) == 0:
        raise InvalidInputError(f"path points must be (N, 2) x/z pairs, got {points_xz.shape}")
    tangents = np.gradient(points_xz, axis=0) if len(points_xz) > 1 else np.zeros_like(points_xz)
    lengths = np.linalg.norm(tangents, axis=1)
    moving = lengths > 1e-6
    # Carry the last moving direction forward (and the first one backward) over standstills.
    index = np.where(moving, np.arange(len(points_xz)), -1)
    index = np.maximum.accumulate(index)
    first_moving = int(np.argmax(moving)) if moving.any() else -1
    index = np.where(index < 0, first_moving, index)
    if first_moving < 0:
        directions = np.tile([1.0, 0.0], (len(points_xz), 1))
    else:
        directions = tangents[index] / lengths[index, None]
    normals = np.stack([-directions[:, 1], directions[:, 0]], axis=1) * half_width
    strip = np.empty((2 * len(points_xz), 3), dtype=np.float32)
    strip[0::2, :2] = points_xz + normals
    strip[1::2, :2] = points_xz - normals
    strip[0::2, 2] = strip[1::2, 2] = np.arange(len(points_xz))
    return strip


def _grid_indices(rows: int, columns: int) -> np.ndarray:
    """Two triangles per cell of a (rows+1) x (columns+1) vertex grid, counter-clockwise."""
    r, c = np.meshgrid(np.arange(rows), np.arange(columns), indexing="ij")
    a = r * (columns + 1) + c
    b = a + columns + 1
    quads = np.stack([a, a + 1, b, a + 1, b + 1, b], axis=-1)
    return quads.reshape(-1).astype(np.uint32)
