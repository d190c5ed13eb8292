"""The stage layer: the stage rectangle and its front edge, end marks with their facing, the
selected segment's floor path; a golden image and checks of what each puts where."""

from __future__ import annotations

import math

import numpy as np
from render_golden import SIZE, assert_matches_golden, changed_pixels

from amd_core.stage import Stage
from amd_studio.render.camera import OrbitCamera
from amd_studio.render.headless import OffscreenTarget
from amd_studio.render.renderer import RenderOptions, SkeletonRenderer
from amd_studio.render.stage_renderable import (
    FRONT_COLOUR,
    MarkShape,
    StageScene,
    facing_vector,
    path_curve,
    stage_triangles,
)

SELECTED = MarkShape(1.5, 1.0, math.radians(90.0), (0.35, 0.75, 0.95), selected=True)
OTHER = MarkShape(-2.0, -1.0, None, (0.95, 0.45, 0.35))
PATH = ((0.0, 0.0), (1.2, -0.8), (1.5, 1.0))


def audience_camera() -> OrbitCamera:
    """From the audience (the +Z side), above, seeing the whole default 8 x 6 m stage."""
    return OrbitCamera(target=[0.0, 0.0, 0.3], yaw=0.0, pitch=math.radians(55.0), distance=11.5)


def close_camera() -> OrbitCamera:
    """Nearer, over both marks."""
    return OrbitCamera(target=[-0.25, 0.0, 0.3], yaw=0.0, pitch=math.radians(60.0), distance=5.0)


def draw(ctx, scene: StageScene | None, camera: OrbitCamera | None = None, **options) -> np.ndarray:
    renderer = SkeletonRenderer(ctx, options=RenderOptions(**options))
    target = OffscreenTarget(ctx, *SIZE)
    try:
        renderer.set_stage_scene(scene)
        renderer.draw(0.0, camera or audience_camera(), *SIZE, target.framebuffer)
        return target.read_rgb()
    finally:
        target.release()
        renderer.release()


def pixel(image: np.ndarray, x: float, z: float, camera: OrbitCamera | None = None) -> np.ndarray:
    column, row = (camera or audience_camera()).project(np.array([x, 0.0, z]), *SIZE).round().astype(int)
    return image[row, column].astype(int)


def gain(image: np.ndarray, empty: np.ndarray, x: float, z: float, camera: OrbitCamera | None = None) -> int:
    """How much the scene changed the pixels around floor point (x, z): the largest change in the
    5 x 5 pixels around it (thin lines fall between pixel centres)."""
    column, row = (camera or audience_camera()).project(np.array([x, 0.0, z]), *SIZE).round().astype(int)
    window = np.s_[max(row - 2, 0):row + 3, max(column - 2, 0):column + 3]
    return int(np.abs(image[window].astype(int) - empty[window].astype(int)).sum(axis=2).max())


def scene() -> StageScene:
    return StageScene(Stage(), (OTHER, SELECTED), PATH, (0.0, 0.0), (0.35, 0.75, 0.95))


def test_the_geometry_lies_where_the_document_says():
    vertices = stage_triangles(StageScene(Stage(4.0, 2.0, 1.0, -1.0)))
    assert vertices.shape[1] == 7 and len(vertices) % 3 == 0
    # the stage fill spans x 1 +- 2 and z -1 +- 1; the wide warm edge is the front one (z = 0)
    front = vertices[np.all(np.isclose(vertices[:, 3:6], FRONT_COLOUR[:3]), axis=1)]
    edge = front[np.abs(front[:, 1]) < 0.1]
    assert len(edge) == 6 and np.ptp(edge[:, 0]) > 4.0
    assert front[:, 1].min() > -0.1  # the arrows toward the audience are in front of it, not behind
    # a mark's facing arrow points along its facing (90 degrees: +X)
    arrow_tip = stage_triangles(StageScene(marks=(SELECTED,)))[:, :2]
    far = arrow_tip[np.argmax(np.linalg.norm(arrow_tip - [SELECTED.x, SELECTED.z], axis=1))]
    np.testing.assert_allclose((far - [SELECTED.x, SELECTED.z]) / np.linalg.norm(far - [SELECTED.x, SELECTED.z]),
                               facing_vector(SELECTED.facing), atol=1e-6)
    # the path is joined from where the segment starts, through every clicked point
    curve = path_curve(PATH[1:], start=(0.0, 0.0))
    assert np.allclose(curve[0], [0, 0]) and np.allclose(curve[-1], PATH[-1])
    assert np.linalg.norm(curve - PATH[1], axis=1).min() < 0.03
    assert len(path_curve([(1.0, 1.0)])) == 0


def test_stage_marks_and_path(gl_ctx):
    image = draw(gl_ctx, scene())
    empty = draw(gl_ctx, None)
    assert_matches_golden(image, "stage_marks")
    # the front edge is warm (orange) where the stage meets the audience, the back edge is not
    front = pixel(image, 0.7, 3.0)
    assert front[0] > 170 and front[0] > front[1] > front[2] + 40
    back = pixel(image, 0.7, -3.0)
    assert abs(back[0] - back[2]) < 40 and back.sum() > pixel(empty, 0.7, -3.0).sum() + 60
    # the path runs on the floor from the start through its points
    curve = path_curve(PATH[1:], start=(0.0, 0.0))
    assert min(gain(image, empty, *point) for point in curve[20:180:20]) > 150


def test_the_selected_mark_is_bright_with_its_facing_and_the_others_dimmed(gl_ctx):
    camera = close_camera()
    image = draw(gl_ctx, scene(), camera)
    empty = draw(gl_ctx, None, camera)
    at = lambda picture, x, z: pixel(picture, x, z, camera)  # noqa: E731
    ring = at(image, SELECTED.x, SELECTED.z + 0.14)
    assert ring.min() > 190  # white
    assert at(image, SELECTED.x + 0.24, SELECTED.z).min() > 170  # the arrow points to +X (90 degrees)
    assert at(image, SELECTED.x - 0.24, SELECTED.z).min() < 150  # and not the other way
    other_gain = gain(image, empty, OTHER.x, OTHER.z + 0.115, camera)
    selected_gain = gain(image, empty, SELECTED.x, SELECTED.z + 0.14, camera)
    assert 60 < other_gain < 0.7 * selected_gain


def test_the_stage_layer_can_be_hidden_and_cleared(gl_ctx):
    empty = draw(gl_ctx, None)
    assert not changed_pixels(draw(gl_ctx, scene(), stage=False), empty, threshold=2).any()
    renderer = SkeletonRenderer(gl_ctx)
    target = OffscreenTarget(gl_ctx, *SIZE)
    try:
        renderer.set_stage_scene(scene())
        renderer.draw(0.0, audience_camera(), *SIZE, target.framebuffer)
        renderer.set_stage_scene(StageScene())  # nothing to draw: the old triangles must not stay
        renderer.draw(0.0, audience_camera(), *SIZE, target.framebuffer)
        assert not changed_pixels(target.read_rgb(), empty, threshold=2).any()
        assert renderer.stage_scene == StageScene()
    finally:
        target.release()
        renderer.release()


def test_translucent_layers_leave_the_target_opaque(gl_ctx):
    # a Qt widget composes its framebuffer as premultiplied colour: an alpha below 1 under a
    # white ring would show it black in the window
    renderer = SkeletonRenderer(gl_ctx)
    target = OffscreenTarget(gl_ctx, *SIZE)
    try:
        renderer.set_stage_scene(scene())
        renderer.set_preview(np.tile([[0.0, 1.0, 1.0]], (22, 1))[None].astype(np.float32)
                             + np.linspace(0, 0.5, 22)[None, :, None].astype(np.float32))
        renderer.draw(0.0, audience_camera(), *SIZE, target.framebuffer)
        alpha = np.frombuffer(target.framebuffer.read(components=4, alignment=1), np.uint8)[3::4]
        assert alpha.min() == 255
    finally:
        target.release()
        renderer.release()


def test_a_turned_stage_draws_its_front_edge_where_it_faces(gl_ctx):
    # 6 x 4 m, its front edge turned to face +x: the edge at x = 2 from z = -3 to 3, the back at x = -2
    turned = StageScene(Stage(6.0, 4.0, rotation=90.0))
    image = draw(gl_ctx, turned)
    empty = draw(gl_ctx, None)
    front = pixel(image, 2.0, 0.7)
    assert front[0] > 170 and front[0] > front[1] > front[2] + 40  # warm: the front
    for x, z in ((-2.0, 0.7), (0.7, 3.0)):  # the back edge and a side edge: cool, but drawn
        edge = pixel(image, x, z)
        assert abs(edge[0] - edge[2]) < 40 and gain(image, empty, x, z) > 60
    # where an unturned stage's front edge would be (z = 2) is now inside: only the faint fill
    assert gain(image, empty, 0.7, 2.0) < 40
    # the arrows toward the audience point past the new front, along +x
    arrow = pixel(image, 2.25, 0.0)
    assert arrow[0] > 150 and arrow[0] > arrow[2] + 40
    assert gain(image, empty, 0.0, 2.25) < 40
