"""The orbit camera's maths: what the user sees when orbiting, panning, zooming, following."""

from __future__ import annotations

import math

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_studio.render.camera import MAX_DISTANCE, MIN_DISTANCE, PITCH_LIMIT, OrbitCamera

W, H = 640, 360


def to_clip(camera: OrbitCamera, point, aspect=W / H) -> np.ndarray:
    clip = camera.view_projection(aspect) @ np.append(point, 1.0)
    return clip[:3] / clip[3]


def test_view_matrix_puts_the_eye_at_the_origin_looking_down_minus_z():
    camera = OrbitCamera(target=[1.0, 0.5, -2.0], yaw=0.7, pitch=0.3, distance=3.0)
    view = camera.view_matrix()
    eye_in_view = view @ np.append(camera.eye(), 1.0)
    target_in_view = view @ np.append(camera.target, 1.0)
    np.testing.assert_allclose(eye_in_view[:3], 0.0, atol=1e-12)
    np.testing.assert_allclose(target_in_view[:3], [0.0, 0.0, -3.0], atol=1e-12)
    np.testing.assert_allclose(view[:3, :3] @ view[:3, :3].T, np.identity(3), atol=1e-12)


def test_yaw_zero_sees_the_character_from_the_front():
    """HumanML3D clips face +Z: at yaw 0 the eye is on the +Z side, and +X (the character's
    left) appears on the right of the screen, as when facing someone."""
    camera = OrbitCamera(target=[0.0, 1.0, 0.0], yaw=0.0, pitch=0.0, distance=4.0)
    assert camera.eye()[2] == pytest.approx(4.0)
    left_hand = camera.project(np.array([0.5, 1.0, 0.0]), W, H)
    assert left_hand[0] > W / 2


def test_projection_maps_near_and_far_planes_to_the_ndc_depth_range():
    camera = OrbitCamera(near=0.1, far=50.0)
    proj = camera.projection_matrix(16 / 9)
    for depth, expected in ((0.1, -1.0), (50.0, 1.0)):
        clip = proj @ np.array([0.0, 0.0, -depth, 1.0])
        assert clip[2] / clip[3] == pytest.approx(expected)
    # The vertical field of view spans exactly the top and bottom of the screen.
    edge = np.array([0.0, math.tan(math.radians(camera.fov_y_degrees / 2)) * 5.0, -5.0, 1.0])
    clip = proj @ edge
    assert clip[1] / clip[3] == pytest.approx(1.0)


def test_target_projects_to_the_centre_of_the_screen():
    camera = OrbitCamera(target=[0.3, 0.9, 2.0], yaw=1.2, pitch=-0.2, distance=5.0)
    np.testing.assert_allclose(camera.project(camera.target, W, H), [W / 2, H / 2], atol=1e-9)


def test_orbit_keeps_the_distance_and_the_target_and_stops_short_of_the_poles():
    camera = OrbitCamera(target=[0.0, 1.0, 0.0], distance=4.0)
    camera.orbit(0.5, 0.2)
    assert np.linalg.norm(camera.eye() - camera.target) == pytest.approx(4.0)
    np.testing.assert_allclose(camera.target, [0.0, 1.0, 0.0])
    camera.orbit(0.0, 10.0)
    assert camera.pitch == pytest.approx(PITCH_LIMIT)
    assert np.all(np.isfinite(camera.view_matrix()))
    camera.orbit(0.0, -20.0)
    assert camera.pitch == pytest.approx(-PITCH_LIMIT)


def test_pan_moves_the_point_under_the_mouse_with_the_mouse():
    camera = OrbitCamera(target=[0.0, 1.0, 0.0], yaw=0.4, pitch=0.25, distance=3.0)
    grabbed = camera.target.copy()  # the point under the cursor at the screen's centre
    camera.pan(40.0, -25.0, H)
    np.testing.assert_allclose(camera.project(grabbed, W, H), [W / 2 + 40.0, H / 2 - 25.0], atol=1e-6)
    assert camera.distance == pytest.approx(3.0)


def test_zoom_comes_closer_per_wheel_step_within_limits():
    camera = OrbitCamera(distance=5.0)
    camera.zoom(1)
    assert camera.distance == pytest.approx(4.5)
    camera.zoom(-2)
    assert camera.distance == pytest.approx(5.0 / 0.9)
    camera.zoom(500)
    assert camera.distance == pytest.approx(MIN_DISTANCE)
    camera.dolly(1e9)
    assert camera.distance == pytest.approx(MAX_DISTANCE)


def test_follow_chases_the_root_on_the_floor_plane_independently_of_the_frame_rate():
    slow, fast = OrbitCamera(), OrbitCamera()
    root = np.array([2.0, 0.95, -1.0])
    start_height = slow.target[1]
    slow.follow(root, dt=0.2)
    for _ in range(4):
        fast.follow(root, dt=0.05)
    np.testing.assert_allclose(slow.target, fast.target, atol=1e-12)
    assert slow.target[1] == start_height  # height stays: the view doesn't bob with the pelvis
    gap_before = np.linalg.norm(root[[0, 2]])
    gap_after = np.linalg.norm(root[[0, 2]] - slow.target[[0, 2]])
    assert 0.0 < gap_after < gap_before
    for _ in range(100):
        slow.follow(root, dt=0.1)
    np.testing.assert_allclose(slow.target[[0, 2]], root[[0, 2]], atol=1e-6)


def test_follow_halves_the_gap_every_half_life():
    camera = OrbitCamera(target=[0.0, 1.0, 0.0])
    camera.follow(np.array([1.0, 0.0, 0.0]), dt=0.3, half_life=0.3)
    assert camera.target[0] == pytest.approx(0.5)


def test_reset_restores_the_initial_view_after_any_interaction():
    camera = OrbitCamera(target=[0.0, 0.9, 0.0], yaw=0.5, pitch=0.2, distance=4.0)
    before = camera.view_matrix()
    camera.orbit(1.0, 0.4)
    camera.pan(100, 50, H)
    camera.zoom(3)
    camera.follow(np.array([5.0, 0.0, 5.0]), dt=1.0)
    camera.reset()
    np.testing.assert_allclose(camera.view_matrix(), before, atol=1e-12)


def test_screen_ray_through_the_centre_hits_the_target_and_ground_point_round_trips():
    camera = OrbitCamera(target=[0.5, 0.9, -0.5], yaw=2.0, pitch=0.4, distance=4.0)
    origin, direction = camera.screen_ray(W / 2, H / 2, W, H)
    to_target = camera.target - origin
    np.testing.assert_allclose(direction, to_target / np.linalg.norm(to_target), atol=1e-12)
    floor_point = np.array([1.2, 0.0, 0.3])
    x, y = camera.project(floor_point, W, H)
    np.testing.assert_allclose(camera.ground_point(x, y, W, H), floor_point, atol=1e-9)


def test_ground_point_above_the_horizon_is_none():
    camera = OrbitCamera(target=[0.0, 1.0, 0.0], pitch=0.0)
    assert camera.ground_point(W / 2, 0.0, W, H) is None


def test_frame_points_fits_a_pose_in_view():
    points = np.array([[-0.8, 0.0, -0.2], [0.8, 1.7, 0.2]])
    camera = OrbitCamera()
    camera.frame_points(points)
    corners = np.array([[x, y, z] for x in points[:, 0] for y in points[:, 1] for z in points[:, 2]])
    ndc = np.array([to_clip(camera, c, aspect=1.0) for c in corners])
    assert np.all(np.abs(ndc[:, :2]) < 1.0)


def test_bad_camera_input_says_what_is_wrong():
    with pytest.raises(InvalidInputError, match="aspect"):
        OrbitCamera().projection_matrix(0.0)
    with pytest.raises(InvalidInputError, match="near < far"):
        OrbitCamera(near=1.0, far=0.5)
    with pytest.raises(InvalidInputError, match="dolly"):
        OrbitCamera().dolly(-1.0)
    with pytest.raises(InvalidInputError, match="viewport height"):
        OrbitCamera().pan(1, 1, 0)
