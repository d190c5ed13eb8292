"""A vertex buffer that grows to fit what is drawn next: one per renderable whose shape changes."""

from __future__ import annotations

import moderngl
import numpy as np


class VertexStream:
    """Vertices of one layout (`layout`: moderngl's format and the attribute names) in one buffer.

    A new motion or scene usually has a new length: the buffer is reused while it still fits
    and replaced by a larger one only when it does not.
    """

    def __init__(self, ctx: moderngl.Context, program: moderngl.Program, layout: tuple[str, ...],
                 reserve_bytes: int):
        self._ctx = ctx
        self._program = program
        self._layout = layout
        self._reserve = reserve_bytes
        self._buffer: moderngl.Buffer | None = None
        self._vao: moderngl.VertexArray | None = None
        self.count = 0

    def upload(self, vertices: np.ndarray) -> None:
        data = np.ascontiguousarray(vertices, np.float32).tobytes()
        if self._buffer is None or self._buffer.size < max(len(data), 1):
            self._release_gl()
            self._buffer = self._ctx.buffer(reserve=max(len(data), self._reserve), dynamic=True)
            self._vao = self._ctx.vertex_array(self._program, [(self._buffer, *self._layout)])
        if data:
            self._buffer.write(data)
        self.count = len(vertices)

    def render(self, mode: int) -> None:
        self._vao.render(mode, vertices=self.count)

    def _release_gl(self) -> None:
        if self._vao is not None:
            self._vao.release()
        if self._buffer is not None:
            self._buffer.release()
        self._vao = self._buffer = None

    def release(self) -> None:
        self._release_gl()
        self.count = 0
