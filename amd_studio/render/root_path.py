"""The root's path on the floor: a ribbon coloured by segment, bright up to the playhead."""

from __future__ import annotations

import moderngl
import numpy as np

from .geometry import path_ribbon
from .programs import ProgramLibrary, set_uniform, write_matrix

PATH_HALF_WIDTH = 0.012  # metres


class RootPathRenderable:
    """Holds one path; `set_path` stores it and `render` uploads it the first time it draws."""

    def __init__(self, ctx: moderngl.Context, programs: ProgramLibrary):
        self._ctx = ctx
        self._program = programs.get("path")
        self._buffer: moderngl.Buffer | None = None
        self._vao: moderngl.VertexArray | None = None
        self._pending: np.ndarray | None = None
        self._vertex_count = 0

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
            self._upload(self._pending)
            self._pending = None
        if self._vertex_count < 4:
            return
        write_matrix(self._program, "u_view_proj", view_proj)
        set_uniform(self._program, "u_floor", float(floor))
        set_uniform(self._program, "u_frame", float(frame))
        self._vao.render(moderngl.TRIANGLE_STRIP, vertices=self._vertex_count)

    def _upload(self, vertices: np.ndarray) -> None:
        data = np.ascontiguousarray(vertices, np.float32).tobytes()
        # A new motion usually has a new length; reuse the buffer only when it still fits.
        if self._buffer is None or self._buffer.size < max(len(data), 1):
            self._release_gl()
            self._buffer = self._ctx.buffer(reserve=max(len(data), 24), dynamic=True)
            self._vao = self._ctx.vertex_array(
                self._program, [(self._buffer, "3f 3f", "in_strip", "in_color")]
            )
        if data:
            self._buffer.write(data)
        self._vertex_count = len(vertices)

    def _release_gl(self) -> None:
        if self._vao is not None:
            self._vao.release()
        if self._buffer is not None:
            self._buffer.release()
        self._vao = self._buffer = None

    def release(self) -> None:
        self._release_gl()
        self._vertex_count = 0
