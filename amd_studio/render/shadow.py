"""The character's soft shadow: bone footprints drawn from above into a small texture.

A light straight overhead makes a shadow any choreographer reads as "where the body is over
the floor"; drawing it into a 256x256 texture around the character costs a few thousand
pixels per frame, and the floor shader then darkens itself with one texture read.
"""

from __future__ import annotations

import moderngl
import numpy as np

from .geometry import unit_quad_corners
from .programs import ProgramLibrary, set_uniform

SHADOW_TEXTURE_SIZE = 256
SHADOW_HALF_SIZE = 3.0  # metres: the texture covers 6 m x 6 m around the character
# Bones are thin sticks; a body's shadow is wider than its skeleton.
SHADOW_RADIUS_SCALE = 2.2
# The shadow falls along a light steeper than the key light, so it stays near the feet.
SHADOW_SHEAR_SCALE = 0.4


class ShadowCaster:
    def __init__(
        self, ctx: moderngl.Context, programs: ProgramLibrary, bone_count: int, light_dir: np.ndarray
    ):
        self._ctx = ctx
        self._program = programs.get("shadow")
        self.bone_count = bone_count
        self._gl: list = []
        self.texture = self._own(ctx.texture((SHADOW_TEXTURE_SIZE,) * 2, 1, dtype="f1"))
        self.texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.texture.repeat_x = self.texture.repeat_y = False
        self._framebuffer = self._own(ctx.framebuffer(color_attachments=[self.texture]))
        corners = self._own(ctx.buffer(unit_quad_corners().tobytes()))
        self._instances = self._own(ctx.buffer(reserve=bone_count * 7 * 4, dynamic=True))
        self._vao = self._own(
            ctx.vertex_array(
                self._program,
                [
                    (corners, "2f", "in_corner"),
                    (self._instances, "3f 3f 1f/i", "in_start", "in_end", "in_radius"),
                ],
            )
        )
        self._data = np.zeros((bone_count, 7), np.float32)
        self.center = np.zeros(2, np.float32)
        self.half_size = SHADOW_HALF_SIZE
        light_dir = np.asarray(light_dir, np.float64)
        self._shear = (-SHADOW_SHEAR_SCALE * light_dir[[0, 2]] / light_dir[1]).astype(np.float32)
        set_uniform(self._program, "u_shear", self._shear)

    def _own(self, gl_object):
        self._gl.append(gl_object)
        return gl_object

    def render(
        self, starts: np.ndarray, ends: np.ndarray, radii: np.ndarray, center_xz: np.ndarray, floor: float
    ) -> None:
        """Redraw the shadow texture for these bones, around the root at `center_xz`.

        Leaves the shadow framebuffer bound: the caller binds its own target afterwards.
        """
        self._data[:, 0:3] = starts
        self._data[:, 3:6] = ends
        self._data[:, 6] = radii * SHADOW_RADIUS_SCALE
        self._instances.write(self._data.tobytes())
        # The shadow of a standing body falls about a metre's height of shear from the root.
        self.center = (np.asarray(center_xz) + self._shear).astype(np.float32)
        set_uniform(self._program, "u_center", self.center)
        set_uniform(self._program, "u_half_size", float(self.half_size))
        set_uniform(self._program, "u_floor", float(floor))

        self._framebuffer.use()
        self._framebuffer.clear(0.0, 0.0, 0.0, 0.0)
        self._ctx.enable_only(moderngl.BLEND)
        # MAX keeps the darkest bone at each texel, so overlapping limbs don't stack up.
        self._ctx.blend_equation = moderngl.MAX
        self._ctx.blend_func = moderngl.ONE, moderngl.ONE
        self._vao.render(moderngl.TRIANGLE_STRIP, instances=self.bone_count)
        self._ctx.blend_equation = moderngl.FUNC_ADD

    def release(self) -> None:
        for gl_object in reversed(self._gl):
            gl_object.release()
        self._gl.clear()
