"""Images laid over the drawn scene (the viewport's text): at the pixels asked for, the right
way up, blended as premultiplied colour, replaced when a new one comes under the same name."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_studio.render.headless import OffscreenTarget
from amd_studio.render.overlay_images import OverlayImages, PlacedImage

WIDTH, HEIGHT = 64, 48
GREY = 0.2


@pytest.fixture
def overlays(gl_ctx):
    drawer = OverlayImages(gl_ctx)
    yield drawer
    drawer.release()


def drawn(ctx, overlays: OverlayImages, images: list[PlacedImage]) -> np.ndarray:
    target = OffscreenTarget(ctx, WIDTH, HEIGHT)
    try:
        target.framebuffer.use()
        target.framebuffer.clear(GREY, GREY, GREY, 1.0)
        overlays.draw(target.framebuffer, WIDTH, HEIGHT, images)
        return target.read_rgb()
    finally:
        target.release()


def two_rows(width: int, alpha: int) -> np.ndarray:
    """A white top row over a black bottom row, `alpha` opaque, premultiplied."""
    pixels = np.zeros((2, width, 4), np.uint8)
    pixels[0, :, :3] = alpha
    pixels[:, :, 3] = alpha
    return pixels


def test_an_image_lands_on_its_pixels_the_right_way_up(gl_ctx, overlays):
    image = drawn(gl_ctx, overlays, [PlacedImage("text", two_rows(5, 255), x=10, y=3)])
    grey = round(GREY * 255)
    assert (image[3, 10:15] == 255).all() and (image[4, 10:15] == 0).all()  # y counts from the top
    untouched = np.ones((HEIGHT, WIDTH), bool)
    untouched[3:5, 10:15] = False
    assert np.abs(image[untouched].astype(int) - grey).max() <= 1


def test_translucent_pixels_blend_over_the_scene(gl_ctx, overlays):
    image = drawn(gl_ctx, overlays, [PlacedImage("text", two_rows(4, 128), x=0, y=0)])
    grey = GREY * 255
    # premultiplied: colour + (1 - alpha) * what was there
    assert image[0, 0, 0] == pytest.approx(128 + (1 - 128 / 255) * grey, abs=2)
    assert image[1, 0, 0] == pytest.approx((1 - 128 / 255) * grey, abs=2)


def test_a_new_image_under_a_name_replaces_the_old_one(gl_ctx, overlays):
    drawn(gl_ctx, overlays, [PlacedImage("text", two_rows(3, 255), 0, 0)])
    image = drawn(gl_ctx, overlays, [PlacedImage("text", two_rows(6, 255), 0, 0)])
    assert (image[0, :6] == 255).all() and (image[1, :6] == 0).all()
    with pytest.raises(InvalidInputError, match=r"\(H, W, 4\) uint8"):
        drawn(gl_ctx, overlays, [PlacedImage("text", np.zeros((2, 2, 3), np.uint8), 0, 0)])
