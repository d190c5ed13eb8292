"""Rings on the floor under the feet that are planted, one instanced draw for all feet."""

from __future__ import annotations

import moderngl
import numpy as np

from .geometry import unit_quad_corners
from .programs import ProgramLibrary, set_uniform, write_matrix

RING_RADIUS = 0.075  # metres


class ContactRingsRenderable:
    def __init__(self, ctx: moderngl.Context, programs: ProgramLibrary, foot_count: int, colour):
        self._program = programs.get("contact_ring")
        self.foot_count = foot_count
        self._corners = ctx.buffer(unit_quad_corners().tobytes())
        self._instances = ctx.buffer(reserve=foot_count * 3 * 4, dynamic=True)
        self._vao = ctx.vertex_array(
            self._program,
            [(self._corners, "2f", "in_corner"), (self._instances, "3f/i", "in_foot")],
        )
        self._data = np.zeros((foot_count, 3), np.float32)
        set_uniform(self._program, "u_color", np.asarray(colour, np.float32))
        set_uniform(self._program, "u_radius", RING_RADIUS)

    def render(
        self, view_proj: np.ndarray, floor: float, feet: np.ndarray, in_contact: np.ndarray
    ) -> None:
        """Feet positions (K, 3) and their contact flags (K,)."""
        if not np.any(in_contact):
            return
        self._data[:, 0] = feet[:, 0]
        self._data[:, 1] = feet[:, 2]
        self._data[:, 2] = in_contact
        self._instances.write(self._data.tobytes())
        write_matrix(self._program, "u_view_proj", view_proj)
        set_uniform(self._program, "u_floor", float(floor))
        self._vao.render(moderngl.TRIANGLE_STRIP, instances=self.foot_count)

    def release(self) -> None:
        self._vao.release()
        self._instances.release()
        self._corners.release()
