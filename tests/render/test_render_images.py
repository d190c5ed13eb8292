"""Pixels of known poses against golden images (see render_golden.py for AMD_UPDATE_GOLDEN),
each with a check of what a user would see in that picture, so that a golden image made
from a broken renderer cannot pass."""

from __future__ import annotations

import numpy as np
from render_golden import assert_matches_golden, bounding_box, changed_pixels, draw_scene, front_left_camera
from render_poses import t_pose, walking_pose

from amd_studio.render.renderer import CONTACT_COLOUR


def contact_coloured(image: np.ndarray) -> np.ndarray:
    """(H, W) bool: the pinkish red of planted feet, unlike any segment colour or the floor."""
    r, g, b = (image[..., i].astype(np.int32) for i in range(3))
    expected = (CONTACT_COLOUR * 255).astype(np.int32)
    return (r > 120) & (g < 0.45 * r) & (b > 0.2 * r) & (np.abs(r - expected[0]) < 110)


def test_t_pose(gl_ctx):
    camera = front_left_camera()
    image = draw_scene(gl_ctx, t_pose()[None], camera)
    empty = draw_scene(gl_ctx, None, camera)
    assert_matches_golden(image, "t_pose")
    # Arms straight out: the figure is about as wide as it is tall (arms down: a third).
    left, top, width, height = bounding_box(changed_pixels(image, empty))
    assert width > 0.8 * height
    # Standing still on the floor, both feet are lit as planted.
    assert contact_coloured(image).sum() > 20


def test_reference_clip_frame_0(gl_ctx, reference_clip):
    joints = reference_clip["joints"]
    camera = front_left_camera()
    image = draw_scene(gl_ctx, joints, camera, frame=0.0)
    assert_matches_golden(image, "reference_012314_frame0")
    # Frame 0 of 012314 has all four foot joints in contact (HumanML3D's own channels say so).
    assert np.all(reference_clip["features"][0, -4:] == 1.0)
    assert contact_coloured(image).sum() > 20
    without = draw_scene(gl_ctx, joints, camera, frame=0.0, contacts=False)
    assert contact_coloured(without).sum() < 3


def test_walking_frame(gl_ctx):
    camera = front_left_camera()
    pose = walking_pose()
    image = draw_scene(gl_ctx, pose[None], camera)
    assert_matches_golden(image, "walking")
    # The soft shadow darkens the floor around the feet, and only there.
    no_shadow = draw_scene(gl_ctx, pose[None], camera, shadow=False)
    darker = (no_shadow.astype(np.int16) - image.astype(np.int16)).min(axis=2) > 4
    assert darker.sum() > 150
    rows = np.flatnonzero(darker.any(axis=1))
    left, top, width, height = bounding_box(changed_pixels(image, draw_scene(gl_ctx, None, camera)))
    assert rows.min() > top + height / 2  # on the floor below the hips, not on the body
