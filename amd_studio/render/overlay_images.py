"""Images laid over a drawn scene at pixel positions: the text the viewport shows over its
picture (the frame counter, the inset's view name), drawn in GL so that it is part of the
frame itself (nothing composes widgets over the viewport's native GL window).

The images come as premultiplied RGBA arrays, first row at the top; each keeps its texture
until a different array is handed in under its name.
"""

from __future__ import annotations

from dataclasses import dataclass

import moderngl
import numpy as np

from amd_core.errors import InvalidInputError

from .geometry import unit_quad_corners
from .programs import ProgramLibrary, set_uniform

# Premultiplied colour over what is there; the target's alpha stays as it is.
PREMULTIPLIED_OVER = (moderngl.ONE, moderngl.ONE_MINUS_SRC_ALPHA, moderngl.ZERO, moderngl.ONE)


@dataclass(frozen=True)
class PlacedImage:
    """An image (H, W, 4) uint8, premultiplied, with its top-left corner at pixel (x, y) of the
    target, y counted from the top."""

    name: str
    pixels: np.ndarray
    x: int
    y: int


class OverlayImages:
    def __init__(self, ctx: moderngl.Context, shader_dir=None):
        self.ctx = ctx
        self._programs = ProgramLibrary(ctx, shader_dir)
        self._program = self._programs.get("overlay_image")
        self._corners = ctx.buffer(unit_quad_corners().tobytes())
        self._vao = ctx.vertex_array(self._program, [(self._corners, "2f", "in_corner")])
        self._textures: dict[str, tuple[np.ndarray, moderngl.Texture]] = {}

    def draw(self, target: moderngl.Framebuffer, width: int, height: int, images: list[PlacedImage]) -> None:
        """Blend `images` over the width x height pixels of `target`, in order."""
        if not images:
            return
        target.use()
        target.viewport = (0, 0, int(width), int(height))
        self.ctx.enable_only(moderngl.BLEND)
        self.ctx.blend_func = PREMULTIPLIED_OVER
        set_uniform(self._program, "u_target", np.array([width, height], np.float32))
        set_uniform(self._program, "u_image", 0)
        for image in images:
            rows, columns = image.pixels.shape[:2]
            self._texture(image).use(0)
            set_uniform(self._program, "u_rect", np.array([image.x, image.y, columns, rows], np.float32))
            self._vao.render(moderngl.TRIANGLE_STRIP)
        self.ctx.enable_only(moderngl.NOTHING)

    def _texture(self, image: PlacedImage) -> moderngl.Texture:
        pixels = image.pixels
        if pixels.ndim != 3 or pixels.shape[2] != 4 or pixels.dtype != np.uint8:
            raise InvalidInputError(f"an overlay image must be (H, W, 4) uint8, got {pixels.dtype} {pixels.shape}")
        kept = self._textures.get(image.name)
        if kept is not None and kept[0] is pixels:
            return kept[1]  # the same image as last frame: no upload
        if kept is not None:
            kept[1].release()
        texture = self.ctx.texture((pixels.shape[1], pixels.shape[0]), 4, np.ascontiguousarray(pixels).tobytes())
        texture.filter = (moderngl.NEAREST, moderngl.NEAREST)  # drawn at whole pixels, one texel each
        self._textures[image.name] = (pixels, texture)
        return texture

    def release(self) -> None:
        """Free every GL object (the context must be current); safe to call twice."""
        for _pixels, texture in self._textures.values():
            texture.release()
        self._textures.clear()
        if self._vao is not None:
            self._vao.release()
            self._corners.release()
            self._programs.release()
            self._vao = None
