"""The renderer's behaviour on a headless context: what each feature puts on screen, the
interpolated playhead, the preview skeleton, GL hygiene (no errors, no leaked objects)."""

from __future__ import annotations

import gc

import numpy as np
import pytest
from render_golden import SIZE, bounding_box, changed_pixels, draw_scene, front_left_camera
from render_poses import t_pose, walking_pose

from amd_core.errors import InvalidInputError
from amd_studio.render.camera import OrbitCamera
from amd_studio.render.headless import OffscreenTarget, load_png, render_image, render_to_png
from amd_studio.render.programs import ShaderError
from amd_studio.render.renderer import RendererReleasedError, SkeletonRenderer

NO_CONTACTS = np.zeros((1, 4), bool)


def walk_cycle(frames: int = 40) -> np.ndarray:
    """The walking pose carried forward along +Z and swaying sideways, 20 fps."""
    pose = walking_pose()
    t = np.arange(frames) / 20.0
    offsets = np.stack([0.3 * np.sin(2.0 * t), np.zeros_like(t), 1.2 * t], axis=1)
    return (pose[None] + offsets[:, None, :]).astype(np.float32)


def mean_colour(image: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return image[mask].astype(np.float64).mean(axis=0)


def test_the_current_segment_colour_tints_the_bones(gl_ctx):
    camera = front_left_camera()
    joints = np.stack([t_pose(), t_pose()])
    palette = np.array([[0.1, 0.8, 0.2], [0.2, 0.3, 0.95]])
    segments = np.array([0, 1])
    empty = draw_scene(gl_ctx, None, camera)
    coloured = dict(segment_index=segments, palette=palette, contacts=False)
    green = draw_scene(gl_ctx, joints, camera, frame=0.0, **coloured)
    blue = draw_scene(gl_ctx, joints, camera, frame=1.0, **coloured)
    body = changed_pixels(green, empty)
    r, g, b = mean_colour(green, body)
    assert g > r + 20 and g > b + 20
    r, g, b = mean_colour(blue, changed_pixels(blue, empty))
    assert b > r + 20 and b > g + 10


def test_between_two_frames_the_display_is_the_interpolated_pose(gl_ctx):
    camera = front_left_camera()
    a, b = t_pose(), walking_pose()
    halfway = draw_scene(
        gl_ctx, np.stack([a, b]), camera, frame=0.25, contact_flags=np.zeros((2, 4), bool), root_path=False
    )
    blended = draw_scene(
        gl_ctx, (0.75 * a + 0.25 * b)[None], camera, contact_flags=NO_CONTACTS, root_path=False
    )
    start = draw_scene(gl_ctx, a[None], camera, contact_flags=NO_CONTACTS, root_path=False)
    assert changed_pixels(halfway, blended, threshold=2).sum() == 0
    assert changed_pixels(halfway, start).sum() > 50


def test_planted_feet_get_rings_and_lifted_feet_do_not(gl_ctx):
    camera = front_left_camera()
    pose = t_pose()[None]
    planted = draw_scene(gl_ctx, pose, camera, contact_flags=np.ones((1, 4), bool))
    lifted = draw_scene(gl_ctx, pose, camera, contact_flags=NO_CONTACTS)
    left_foot_only = draw_scene(gl_ctx, pose, camera, contact_flags=np.array([[True, True, False, False]]))
    changed = changed_pixels(planted, lifted)
    left_changed = changed_pixels(left_foot_only, lifted)
    assert changed.sum() > 40
    assert 0 < left_changed.sum() < changed.sum()
    # The character's left foot is on the right of the picture when seen from the front.
    assert np.flatnonzero(left_changed.any(axis=0)).mean() > np.flatnonzero(changed.any(axis=0)).mean()


def test_root_path_is_drawn_on_the_floor_bright_where_the_character_has_been(gl_ctx):
    # From the side and above, so the whole walk (2.3 m along +Z) lies across the picture.
    camera = OrbitCamera(target=[0.0, 0.4, 1.2], yaw=np.radians(90.0), pitch=np.radians(40.0), distance=4.0)
    joints = walk_cycle(40)
    with_path = draw_scene(gl_ctx, joints, camera, frame=20.0)
    without = draw_scene(gl_ctx, joints, camera, frame=20.0, root_path=False)
    path = changed_pixels(with_path, without, threshold=12)
    assert path.sum() > 40
    # Travelled (frames 0..20) against still to come (20..39): project both halves' roots.
    past = camera.project(joints[5:15, 0] * [1.0, 0.0, 1.0], *SIZE).astype(int)
    future = camera.project(joints[26:36, 0] * [1.0, 0.0, 1.0], *SIZE).astype(int)
    gain = lambda pts: np.mean([np.abs(with_path[y, x].astype(int) - without[y, x]).sum() for x, y in pts])
    assert gain(past) > 2.0 * gain(future) > 0.0


def test_preview_skeleton_shows_over_the_motion_and_clears_without_a_trace(gl_ctx):
    camera = front_left_camera()
    motion = t_pose()[None]
    renderer = SkeletonRenderer(gl_ctx)
    target = OffscreenTarget(gl_ctx, *SIZE)
    try:
        renderer.set_motion(motion)
        renderer.draw(0.0, camera, *SIZE, target.framebuffer)
        plain = target.read_rgb()
        renderer.set_preview(walk_cycle(10) + np.array([0.6, 0.0, 0.0], np.float32), start_frame=0)
        renderer.draw(0.0, camera, *SIZE, target.framebuffer)
        ghost = target.read_rgb()
        renderer.clear_preview()
        renderer.draw(0.0, camera, *SIZE, target.framebuffer)
        cleared = target.read_rgb()
    finally:
        target.release()
        renderer.release()
    added = changed_pixels(ghost, plain)
    assert added.sum() > 100
    colour = mean_colour(ghost, added)
    # Translucent grey-white: unsaturated, unlike the segment colours of the motion itself.
    assert colour.max() - colour.min() < 0.2 * colour.max()
    body = mean_colour(plain, changed_pixels(plain, draw_scene(gl_ctx, None, camera)))
    assert body.max() - body.min() > 0.3 * body.max()
    np.testing.assert_array_equal(cleared, plain)


def test_preview_frames_line_up_with_the_playhead_from_start_frame(gl_ctx):
    camera = front_left_camera(distance=4.5)
    preview = walk_cycle(20)
    at_start = draw_scene(gl_ctx, None, camera, preview=preview, frame=0.0)
    renderer = SkeletonRenderer(gl_ctx)
    target = OffscreenTarget(gl_ctx, *SIZE)
    try:
        renderer.set_preview(preview, start_frame=30)
        renderer.draw(30.0, camera, *SIZE, target.framebuffer)
        shifted = target.read_rgb()
        renderer.draw(45.0, camera, *SIZE, target.framebuffer)
        later = target.read_rgb()
    finally:
        target.release()
        renderer.release()
    np.testing.assert_array_equal(shifted, at_start)
    assert changed_pixels(later, shifted).sum() > 50


def test_no_gl_objects_leak_over_repeated_loads_and_releases(gl_ctx):
    camera = front_left_camera()
    target = OffscreenTarget(gl_ctx, 64, 48)
    for cycle in range(4):
        renderer = SkeletonRenderer(gl_ctx)
        for frames in (5, 40, 12, 80):  # the path's buffer grows and shrinks
            renderer.set_motion(walk_cycle(frames))
            renderer.set_preview(walk_cycle(frames // 2 + 1))
            renderer.draw(frames / 3.0, camera, 64, 48, target.framebuffer)
        renderer.clear_preview()
        renderer.clear_motion()
        renderer.draw(0.0, camera, 64, 48, target.framebuffer)
        renderer.release()
        renderer.release()  # twice is harmless
        del renderer
    target.release()
    del target
    gc.collect()
    dropped = list(gl_ctx.objects)
    leaked = [type(obj).__name__ for obj in dropped if "Invalid" not in type(obj).__name__]
    assert not leaked, f"GL objects never released: {leaked}"
    assert len(dropped) > 4 * 30  # every buffer, array, program and texture came back released
    assert gl_ctx.error == "GL_NO_ERROR"


def test_a_released_renderer_says_so_and_bad_viewports_are_refused(gl_ctx):
    renderer = SkeletonRenderer(gl_ctx)
    with pytest.raises(InvalidInputError, match="at least 1x1"):
        renderer.draw(0.0, front_left_camera(), 0, 240)
    renderer.release()
    with pytest.raises(RendererReleasedError, match="create a new SkeletonRenderer"):
        renderer.draw(0.0, front_left_camera(), 320, 240)
    with pytest.raises(RendererReleasedError):
        renderer.set_motion(t_pose()[None])


def test_a_missing_shader_folder_names_the_folder(gl_ctx, tmp_path):
    with pytest.raises(ShaderError, match=str(tmp_path / "nowhere")):
        SkeletonRenderer(gl_ctx, tmp_path / "nowhere")


def test_a_shader_that_does_not_compile_names_its_file(gl_ctx, tmp_path):
    from amd_studio.render.programs import default_shader_dir

    for source in default_shader_dir().iterdir():
        (tmp_path / source.name).write_text(source.read_text())
    (tmp_path / "ground.frag").write_text("#version 330 core\nvoid main() { this is not glsl }\n")
    with pytest.raises(ShaderError, match="ground.frag"):
        SkeletonRenderer(gl_ctx, tmp_path)


def test_multisampling_smooths_edges_without_moving_anything(gl_ctx):
    camera = front_left_camera()
    pose = t_pose()[None]
    plain = draw_scene(gl_ctx, pose, camera)
    smooth = draw_scene(gl_ctx, pose, camera, samples=4)
    difference = changed_pixels(smooth, plain, threshold=8)
    assert 0 < difference.sum() < 0.1 * difference.size
    empty = draw_scene(gl_ctx, None, camera)
    box_plain = bounding_box(changed_pixels(plain, empty))
    box_smooth = bounding_box(changed_pixels(smooth, empty))
    assert np.max(np.abs(np.subtract(box_plain, box_smooth))) <= 2


def test_render_to_png_writes_the_image_the_renderer_draws(tmp_path):
    """render_to_png makes its own EGL context, as the command line and README tooling do."""
    joints = walk_cycle(10)
    path = render_to_png(joints, 4.5, tmp_path / "shot.png", size=(160, 120))
    image = load_png(path)
    assert image.shape == (120, 160, 3)
    np.testing.assert_array_equal(image, render_image(joints, 4.5, size=(160, 120)))
    assert changed_pixels(image, render_image(joints, 0.0, size=(160, 120))).sum() > 20
