"""The stage on the floor: its rectangle and front edge, the segments' end marks (discs with a
facing arrow) and the selected segment's floor path.

Everything is flat coloured triangles on the floor plane, built in numpy by `stage_triangles`
(testable without GL) and drawn in one call. Coordinates are the motion's world (metres, x/z),
the frame `amd_core.stage` uses.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import moderngl
import numpy as np

from amd_core.errors import AmdError
from amd_core.stage import Stage, smooth_path

from .geometry import path_ribbon
from .vertex_stream import VertexStream
from .programs import ProgramLibrary, set_uniform, write_matrix

EDGE_HALF_WIDTH = 0.018  # metres: the stage's side and back edges
FRONT_HALF_WIDTH = 0.04  # the front edge, wider and warm so it reads as the front
EDGE_COLOUR = (0.72, 0.76, 0.84, 0.8)
FRONT_COLOUR = (0.98, 0.74, 0.28, 0.95)
FILL_COLOUR = (0.55, 0.62, 0.78, 0.07)  # a faint tint: on the stage or off it
AUDIENCE_ARROWS = 3  # small arrows outside the front edge, pointing at the audience
MARK_RADIUS = 0.16
OTHER_MARK_RADIUS = 0.13
DIMMED = 0.55  # alpha factor of the marks of the segments not selected
PATH_HALF_WIDTH = 0.02
POINT_RADIUS = 0.05
DISC_SEGMENTS = 28
LIFT_FILL, LIFT_EDGES, LIFT_PATH, LIFT_MARKS = 0.001, 0.002, 0.004, 0.006


@dataclass(frozen=True)
class MarkShape:
    """One segment's end mark as drawn: where, its facing (radians, 0 = +Z, None: any), its colour."""

    x: float
    z: float
    facing: float | None = None
    colour: tuple[float, float, float] = (1.0, 1.0, 1.0)
    selected: bool = False


@dataclass(frozen=True)
class StageScene:
    """What the stage layer shows. `path` are the selected segment's clicked floor points, drawn
    as the smooth curve the root follows from `path_start` (where that segment starts)."""

    stage: Stage | None = None
    marks: tuple[MarkShape, ...] = ()
    path: tuple[tuple[float, float], ...] = ()
    path_start: tuple[float, float] | None = None
    path_colour: tuple[float, float, float] = (1.0, 1.0, 1.0)


def _rgba(colour, alpha: float = 1.0) -> np.ndarray:
    colour = tuple(float(c) for c in colour)
    return np.array(colour[:3] + ((colour[3] if len(colour) > 3 else 1.0) * alpha,), np.float32)


def _triangles(points_xz: np.ndarray, lift: float, colour: np.ndarray) -> np.ndarray:
    """(T*3, 2) x/z corners -> (T*3, 7) rows x, z, lift, r, g, b, a."""
    points_xz = np.asarray(points_xz, np.float32).reshape(-1, 2)
    rows = np.empty((len(points_xz), 7), np.float32)
    rows[:, :2] = points_xz
    rows[:, 2] = lift
    rows[:, 3:] = colour
    return rows


def _strip_to_triangles(strip: np.ndarray) -> np.ndarray:
    """A triangle strip (V, 2) as separate triangles ((V-2)*3, 2)."""
    count = len(strip) - 2
    if count <= 0:
        return np.zeros((0, 2), np.float32)
    index = np.arange(count)[:, None] + np.array([0, 1, 2])
    return strip[index.reshape(-1)]


def _quad_segment(a, b, half_width: float) -> np.ndarray:
    """Two triangles covering the segment a -> b (x/z), `half_width` to each side."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    direction = b - a
    direction /= max(np.linalg.norm(direction), 1e-9)
    normal = np.array([-direction[1], direction[0]]) * half_width
    # lengthened by the half width so that the corners of a rectangle close
    a, b = a - direction * half_width, b + direction * half_width
    return np.array([a + normal, a - normal, b + normal, a - normal, b - normal, b + normal])


def _disc(centre, radius: float, inner: float = 0.0) -> np.ndarray:
    """Triangles of a disc (inner 0) or a ring from `inner` to `radius`."""
    angles = np.linspace(0.0, 2.0 * math.pi, DISC_SEGMENTS + 1)
    circle = np.stack([np.sin(angles), np.cos(angles)], axis=-1)
    centre = np.asarray(centre, np.float64)
    outer_ring = centre + radius * circle
    if inner <= 0.0:
        fan = np.stack([np.broadcast_to(centre, outer_ring[:-1].shape), outer_ring[:-1], outer_ring[1:]], axis=1)
        return fan.reshape(-1, 2)
    inner_ring = centre + inner * circle
    quads = np.stack([inner_ring[:-1], outer_ring[:-1], outer_ring[1:],
                      inner_ring[:-1], outer_ring[1:], inner_ring[1:]], axis=1)
    return quads.reshape(-1, 2)


def facing_vector(facing: float) -> np.ndarray:
    """The floor direction (x, z) of a facing angle: 0 along +Z, growing toward +X."""
    return np.array([math.sin(facing), math.cos(facing)])


def _arrow(centre, facing: float, start: float, length: float, half_width: float) -> np.ndarray:
    """A shaft from `start` to `start + length` metres from `centre` along `facing`, with a head."""
    direction = facing_vector(facing)
    side = np.array([direction[1], -direction[0]])
    centre = np.asarray(centre, np.float64)
    head = 2.6 * half_width
    shaft_end = start + length - 1.8 * head
    a, b = centre + direction * start, centre + direction * shaft_end
    shaft = np.array([a + side * half_width, a - side * half_width, b + side * half_width,
                      a - side * half_width, b - side * half_width, b + side * half_width])
    tip = centre + direction * (start + length)
    tip_triangle = np.array([b + side * head, b - side * head, tip])
    return np.concatenate([shaft, tip_triangle])


def stage_outline(stage: Stage) -> np.ndarray:
    """The stage's fill, edges (the front one wide and warm) and the arrows toward the audience."""
    corners = stage.corners()  # front +across, front -across, back -across, back +across
    parts = [_triangles(np.array([corners[0], corners[1], corners[2], corners[0], corners[2], corners[3]]),
                        LIFT_FILL, _rgba(FILL_COLOUR))]
    for a, b in ((corners[1], corners[2]), (corners[2], corners[3]), (corners[3], corners[0])):
        parts.append(_triangles(_quad_segment(a, b, EDGE_HALF_WIDTH), LIFT_EDGES, _rgba(EDGE_COLOUR)))
    parts.append(_triangles(_quad_segment(corners[0], corners[1], FRONT_HALF_WIDTH), LIFT_EDGES,
                            _rgba(FRONT_COLOUR)))
    size = min(0.25, 0.06 * stage.width)
    across, front = stage.across_direction, stage.front_direction
    for n in range(AUDIENCE_ARROWS):
        base = (stage.front_centre() + front * (FRONT_HALF_WIDTH + 0.12)
                + across * (n - (AUDIENCE_ARROWS - 1) / 2) * stage.width / (AUDIENCE_ARROWS + 1))
        parts.append(_triangles(np.array([base - across * size, base + across * size, base + front * size]),
                                LIFT_EDGES, _rgba(FRONT_COLOUR, 0.8)))
    return np.concatenate(parts)


def mark_triangles(mark: MarkShape) -> np.ndarray:
    """A disc with a bright ring, and an arrow for its facing when it has one."""
    radius = MARK_RADIUS if mark.selected else OTHER_MARK_RADIUS
    alpha = 1.0 if mark.selected else DIMMED
    centre = (mark.x, mark.z)
    ring = (1.0, 1.0, 1.0) if mark.selected else mark.colour
    parts = [_triangles(_disc(centre, radius), LIFT_MARKS, _rgba(mark.colour, 0.45 * alpha)),
             _triangles(_disc(centre, radius, 0.78 * radius), LIFT_MARKS, _rgba(ring, 0.95 * alpha))]
    if mark.facing is not None:
        parts.append(_triangles(_arrow(centre, mark.facing, 0.5 * radius, 2.0 * radius, 0.16 * radius),
                                LIFT_MARKS, _rgba(ring, 0.95 * alpha)))
    return np.concatenate(parts)


def path_curve(points, start=None) -> np.ndarray:
    """The smooth floor curve (N, 2) the root follows: from `start` (when it is not the first
    point already) through the clicked points, as the generator joins it; (0, 2) under two points."""
    points = [tuple(p) for p in points]
    if start is not None and (not points or math.dist(points[0], start) > 0.05):
        points = [tuple(start)] + points
    if len(points) < 2:
        return np.zeros((0, 2))
    return smooth_path(points)


def path_triangles(scene: StageScene) -> np.ndarray:
    parts = []
    colour = _rgba(scene.path_colour, 0.9)
    curve = path_curve(scene.path, scene.path_start) if scene.path else np.zeros((0, 2))
    if len(curve) >= 2:
        strip = path_ribbon(curve, PATH_HALF_WIDTH)[:, :2]
        parts.append(_triangles(_strip_to_triangles(strip), LIFT_PATH, colour))
    for point in scene.path:
        parts.append(_triangles(_disc(point, POINT_RADIUS), LIFT_PATH, _rgba((1.0, 1.0, 1.0), 0.9)))
    return np.concatenate(parts) if parts else np.zeros((0, 7), np.float32)


def stage_triangles(scene: StageScene) -> np.ndarray:
    """Every triangle of the scene, (V, 7) float32 rows x, z, lift, r, g, b, a, in drawing order:
    the stage, the path, the dimmed marks, the selected mark last (on top)."""
    parts = []
    if scene.stage is not None:
        parts.append(stage_outline(scene.stage))
    parts.append(path_triangles(scene))
    for mark in sorted(scene.marks, key=lambda m: m.selected):
        parts.append(mark_triangles(mark))
    vertices = np.concatenate(parts) if parts else np.zeros((0, 7), np.float32)
    if not np.isfinite(vertices).all():
        raise AmdError("the stage scene holds a point that is not finite")
    return vertices.astype(np.float32)


class StageRenderable:
    """Holds one `StageScene`; `set_scene` stores it, `render` uploads it when it changed."""

    def __init__(self, ctx: moderngl.Context, programs: ProgramLibrary):
        self._program = programs.get("stage")
        self._vertices = VertexStream(ctx, self._program, ("3f 4f", "in_vertex", "in_color"), reserve_bytes=28 * 3)
        self._pending: np.ndarray | None = None
        self.scene: StageScene | None = None

    def set_scene(self, scene: StageScene | None) -> None:
        if scene == self.scene:
            return
        self.scene = scene
        self._pending = stage_triangles(scene) if scene is not None else np.zeros((0, 7), np.float32)

    def render(self, view_proj: np.ndarray, floor: float) -> None:
        if self._pending is not None:
            self._vertices.upload(self._pending)
            self._pending = None
        if self._vertices.count < 3:
            return
        write_matrix(self._program, "u_view_proj", view_proj)
        set_uniform(self._program, "u_floor", float(floor))
        self._vertices.render(moderngl.TRIANGLES)

    def release(self) -> None:
        self._vertices.release()
