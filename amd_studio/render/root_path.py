"""The root's path on the floor: a ribbon coloured by segment, bright up to the playhead."""

from __future__ import annotations

import moderngl
import numpy as np

from .geometry import path_ribbon
from .vertex_stream import VertexStream
from .programs import ProgramLibrary, set_uniform, write_matrix

PATH_HALF_WIDTH = 0.012  # metres


class RootPathRenderable:
    """Holds one path; `set_path` stores it and `render` uploads it the first time it draws."""

    def __init__(self, ctx: moderngl.Context, programs: ProgramLibrary):
        self._program = programs.get("path")
        self._vertices = VertexStream(ctx, self._program, ("3f 3f", "in_strip", "in_color"), reserve_bytes=24)
        self._pending: np.ndarray | None = None

    def set_path(self, points_xz: np.ndarray, colours: np.ndarray) -> None:
        """Root positions (N, 2) on the floor and the colour (N, 3) of each frame's segment."""
        strip = path_ribbon(points_xz, PATH_HALF_WIDTH)
        self._pending = np.concatenate(
            [strip, np.repeat(np.asarray(colours, np.float32), 2, axis=0)], axis=1
        )

    def clear(self) -> None:
        self._pending = np.zeros((0, 6), np.float32)

    def render(self, view_proj: np.ndarray, floor: float, frame: float) -> None:
        if self._pending is not None:
            self._vertices.upload(self._pending)
            self._pending = None
        if self._vertices.count < 4:
            return
        write_matrix(self._program, "u_view_proj", view_proj)
        set_uniform(self._program, "u_floor", float(floor))
        set_uniform(self._program, "u_frame", float(frame))
        self._vertices.render(moderngl.TRIANGLE_STRIP)

    def release(self) -> None:
        self._vertices.release()
