"""Front, side and top views: each looks from its side and keeps the whole character in view."""

from __future__ import annotations

import numpy as np
import pytest
from render_poses import t_pose

from amd_core.errors import InvalidInputError
from amd_studio.render.camera_presets import PRESETS, aim_preset, preset_camera


@pytest.mark.parametrize("name, looking", [("front", [0, 0, -1]), ("side", [-1, 0, 0]), ("top", [0, -1, 0])])
def test_each_view_looks_from_its_side_and_frames_the_pose(name, looking):
    pose = t_pose() + np.array([2.0, 0.0, -1.0], np.float32)
    camera = preset_camera(name, pose, aspect=4 / 3)
    assert np.dot(camera.forward(), looking) > 0.99
    pixels = camera.project(pose, 400, 300)
    assert (pixels >= 0).all() and (pixels[:, 0] <= 400).all() and (pixels[:, 1] <= 300).all()
    # framed, not lost in the distance: the pose spans a good part of the picture
    extent = (pixels.max(axis=0) - pixels.min(axis=0)).max()
    assert extent > 100


def test_the_top_view_puts_the_audience_at_the_bottom():
    camera = preset_camera("top", t_pose())
    front, back = camera.project(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, -1.0]]), 400, 300)
    assert front[1] > back[1]  # +z (downstage) lower in the picture


def test_a_followed_view_centres_on_the_root():
    pose = t_pose()
    camera = preset_camera("front", pose)
    aim_preset(camera, "side", pose, centre_xz=np.array([0.4, -0.2]))
    assert np.allclose(camera.target[[0, 2]], [0.4, -0.2])
    assert np.isclose(camera.yaw, PRESETS["side"].yaw)


def test_an_unknown_view_names_the_known_ones():
    with pytest.raises(InvalidInputError, match="front, side, top"):
        preset_camera("back", t_pose())


def test_a_second_view_draws_only_inside_its_rectangle(gl_ctx):
    from amd_studio.render.headless import OffscreenTarget
    from amd_studio.render.renderer import RenderOptions, SkeletonRenderer

    renderer = SkeletonRenderer(gl_ctx, options=RenderOptions(background=(0.0, 0.0, 0.0)))
    target = OffscreenTarget(gl_ctx, 200, 100)
    try:
        renderer.set_motion(t_pose()[None])
        renderer.draw(0.0, preset_camera("front", t_pose(), 2.0), 200, 100, target.framebuffer)
        main = target.read_rgb()
        renderer.options.background = (1.0, 1.0, 1.0)
        # lower-left corner at (140, 60) in GL's bottom-up pixels: the top-right of the picture
        renderer.draw(0.0, preset_camera("side", t_pose(), 1.5), 60, 40, target.framebuffer, origin=(140, 60))
        both = target.read_rgb()
    finally:
        target.release()
        renderer.release()
    inset = np.zeros(both.shape[:2], bool)
    inset[0:40, 140:200] = True
    assert np.array_equal(both[~inset], main[~inset])
    assert (both[inset].min(axis=1) > 200).mean() > 0.3  # its own (white) background
