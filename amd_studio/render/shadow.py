"""The character's soft shadow: bone footprints drawn from above into a small texture, then
multiplied onto the floor.

A light nearly overhead makes a shadow any choreographer reads as "where the body is over the
floor". The texture covers only the square around the footprints, so both passes touch few
pixels; the floor itself never samples it.
"""

from __future__ import annotations

import moderngl
import numpy as np

from .framebuffers import unbind_before_release
from .geometry import unit_quad_corners
from .programs import ProgramLibrary, set_uniform, write_matrix

SHADOW_TEXTURE_SIZE = 256
# Bones are thin sticks; a body's shadow is wider than its skeleton.
SHADOW_RADIUS_SCALE = 2.2
# The shadow falls along a light steeper than the key light, so it stays near the feet.
SHADOW_SHEAR_SCALE = 0.4
# Room around the footprints for the blur (shadow.vert widens high bones by up to ~0.3 m).
SHADOW_MARGIN = 0.45
MIN_SHADOW_HALF_SIZE = 0.6


class ShadowCaster:
    def __init__(
        self, ctx: moderngl.Context, programs: ProgramLibrary, bone_count: int, light_dir: np.ndarray
    ):
        self._ctx = ctx
        self._caster = programs.get("shadow")
        self._receiver = programs.get("floor_shadow")
        self.bone_count = bone_count
        self._gl: list = []
        self.texture = self._own(ctx.texture((SHADOW_TEXTURE_SIZE,) * 2, 1, dtype="f1"))
        self.texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.texture.repeat_x = self.texture.repeat_y = False
        self._framebuffer = self._own(ctx.framebuffer(color_attachments=[self.texture]))
        corners = self._own(ctx.buffer(unit_quad_corners().tobytes()))
        self._instances = self._own(ctx.buffer(reserve=bone_count * 7 * 4, dynamic=True))
        self._caster_vao = self._own(
            ctx.vertex_array(
                self._caster,
                [
                    (corners, "2f", "in_corner"),
                    (self._instances, "3f 3f 1f/i", "in_start", "in_end", "in_radius"),
                ],
            )
        )
        self._receiver_vao = self._own(ctx.vertex_array(self._receiver, [(corners, "2f", "in_corner")]))
        self._data = np.zeros((bone_count, 7), np.float32)
        light_dir = np.asarray(light_dir, np.float64)
        self._shear = (-SHADOW_SHEAR_SCALE * light_dir[[0, 2]] / light_dir[1]).astype(np.float32)
        set_uniform(self._caster, "u_shear", self._shear)
        set_uniform(self._receiver, "u_shadow", 0)
        self.center = np.zeros(2, np.float32)
        self.half_size = MIN_SHADOW_HALF_SIZE

    def _own(self, gl_object):
        self._gl.append(gl_object)
        return gl_object

    def cast(self, starts: np.ndarray, ends: np.ndarray, radii: np.ndarray, floor: float) -> None:
        """Redraw the shadow texture for these bones (B, 3), (B, 3), (B,).

        Leaves the shadow framebuffer bound: the caller binds its own target afterwards.
        """
        ends_xyz = np.concatenate([starts, ends], axis=0)
        footprints = ends_xyz[:, [0, 2]] + self._shear * (ends_xyz[:, 1:2] - floor)
        low, high = footprints.min(axis=0), footprints.max(axis=0)
        self.center = ((low + high) / 2.0).astype(np.float32)
        self.half_size = max(float(np.max(high - low)) / 2.0 + SHADOW_MARGIN, MIN_SHADOW_HALF_SIZE)

        self._data[:, 0:3] = starts
        self._data[:, 3:6] = ends
        self._data[:, 6] = radii * SHADOW_RADIUS_SCALE
        self._instances.write(self._data.tobytes())
        set_uniform(self._caster, "u_center", self.center)
        set_uniform(self._caster, "u_half_size", self.half_size)
        set_uniform(self._caster, "u_floor", float(floor))

        self._framebuffer.use()
        self._framebuffer.clear(0.0, 0.0, 0.0, 0.0)
        self._ctx.enable_only(moderngl.BLEND)
        # MAX keeps the darkest bone at each texel, so overlapping limbs don't stack up.
        self._ctx.blend_equation = moderngl.MAX
        self._ctx.blend_func = moderngl.ONE, moderngl.ONE
        self._caster_vao.render(moderngl.TRIANGLE_STRIP, instances=self.bone_count)
        self._ctx.blend_equation = moderngl.FUNC_ADD

    def receive(self, view_proj: np.ndarray, floor: float) -> None:
        """Darken the floor under the last cast shadow (the caller's target is bound)."""
        set_uniform(self._receiver, "u_center", self.center)
        set_uniform(self._receiver, "u_half_size", self.half_size)
        set_uniform(self._receiver, "u_floor", float(floor))
        write_matrix(self._receiver, "u_view_proj", view_proj)
        self.texture.use(location=0)
        self._ctx.enable_only(moderngl.DEPTH_TEST | moderngl.BLEND)
        self._ctx.blend_func = moderngl.ZERO, moderngl.SRC_COLOR
        self._receiver_vao.render(moderngl.TRIANGLE_STRIP)

    def release(self) -> None:
        unbind_before_release(self._ctx, self._framebuffer)
        for gl_object in reversed(self._gl):
            gl_object.release()
        self._gl.clear()
