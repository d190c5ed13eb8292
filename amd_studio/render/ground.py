"""The floor: a grid that fades into the background, darkened by the character's shadow."""

from __future__ import annotations

import moderngl
import numpy as np

from .geometry import unit_quad_corners
from .programs import ProgramLibrary, set_uniform, write_matrix

GROUND_HALF_SIZE = 40.0  # metres around the camera's target; the fade hides the edge
FADE_RANGE = (7.0, 22.0)  # metres from the camera's target: full grid -> background
GROUND_COLOUR = (0.25, 0.26, 0.28)
LINE_COLOUR = (0.55, 0.57, 0.60)


class GroundRenderable:
    def __init__(self, ctx: moderngl.Context, programs: ProgramLibrary):
        self._program = programs.get("ground")
        self._corners = ctx.buffer(unit_quad_corners().tobytes())
        self._vao = ctx.vertex_array(self._program, [(self._corners, "2f", "in_corner")])
        set_uniform(self._program, "u_ground_color", np.array(GROUND_COLOUR, np.float32))
        set_uniform(self._program, "u_line_color", np.array(LINE_COLOUR, np.float32))
        set_uniform(self._program, "u_half_size", GROUND_HALF_SIZE)
        set_uniform(self._program, "u_fade_range", np.array(FADE_RANGE, np.float32))
        set_uniform(self._program, "u_shadow", 0)

    def render(
        self,
        view_proj: np.ndarray,
        center_xz: np.ndarray,
        floor: float,
        background: np.ndarray,
        grid: bool,
        shadow_texture: moderngl.Texture | None,
        shadow_center: np.ndarray,
        shadow_half_size: float,
    ) -> None:
        program = self._program
        write_matrix(program, "u_view_proj", view_proj)
        set_uniform(program, "u_center", np.asarray(center_xz, np.float32))
        set_uniform(program, "u_fade_center", np.asarray(center_xz, np.float32))
        set_uniform(program, "u_floor", float(floor))
        set_uniform(program, "u_background", np.asarray(background, np.float32))
        set_uniform(program, "u_grid_on", 1.0 if grid else 0.0)
        set_uniform(program, "u_shadow_on", 1.0 if shadow_texture is not None else 0.0)
        if shadow_texture is not None:
            shadow_texture.use(location=0)
            set_uniform(program, "u_shadow_center", np.asarray(shadow_center, np.float32))
            set_uniform(program, "u_shadow_half_size", float(shadow_half_size))
        self._vao.render(moderngl.TRIANGLE_STRIP)

    def release(self) -> None:
        self._vao.release()
        self._corners.release()
