"""The floor: a grid around the camera's target that fades into the background."""

from __future__ import annotations

import moderngl
import numpy as np

from .geometry import floor_disc
from .programs import ProgramLibrary, set_uniform, write_matrix

# Ring radii (metres) of the floor disc: dense where the fade happens, nothing past its end.
FLOOR_RING_RADII = (0.0, 2.0, 4.0, 6.0, 7.0, 8.5, 10.0, 12.0, 14.0, 16.5, 19.0, 22.0)
FADE_RANGE = (7.0, 22.0)  # metres from the camera's target: full floor -> background
MINOR_LINE_RANGE = (4.0, 10.0)  # metres: the 25 cm lines fade out before they alias
GROUND_COLOUR = (0.25, 0.26, 0.28)
LINE_COLOUR = (0.55, 0.57, 0.60)


class GroundRenderable:
    def __init__(self, ctx: moderngl.Context, programs: ProgramLibrary):
        self._program = programs.get("ground")
        offsets, indices = floor_disc(np.array(FLOOR_RING_RADII))
        self._vertices = ctx.buffer(offsets.tobytes())
        self._indices = ctx.buffer(indices.tobytes())
        self._vao = ctx.vertex_array(
            self._program, [(self._vertices, "2f", "in_offset")], self._indices, index_element_size=4
        )
        set_uniform(self._program, "u_ground_color", np.array(GROUND_COLOUR, np.float32))
        set_uniform(self._program, "u_line_color", np.array(LINE_COLOUR, np.float32))
        set_uniform(self._program, "u_fade_range", np.array(FADE_RANGE, np.float32))
        set_uniform(self._program, "u_minor_range", np.array(MINOR_LINE_RANGE, np.float32))

    def render(
        self, view_proj: np.ndarray, center_xz: np.ndarray, floor: float, background: np.ndarray, grid: bool
    ) -> None:
        program = self._program
        write_matrix(program, "u_view_proj", view_proj)
        set_uniform(program, "u_center", np.asarray(center_xz, np.float32))
        set_uniform(program, "u_floor", float(floor))
        set_uniform(program, "u_background", np.asarray(background, np.float32))
        set_uniform(program, "u_grid_on", 1.0 if grid else 0.0)
        self._vao.render(moderngl.TRIANGLES)

    def release(self) -> None:
        self._vao.release()
        self._indices.release()
        self._vertices.release()
