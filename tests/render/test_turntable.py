"""Turntable recordings: the file holds every frame at the asked size, and the camera goes
round the character (an arm held out to one side shows on the other side half-way)."""

from __future__ import annotations

import numpy as np
import pytest
from render_poses import Z, axis_angle, pose_from_rotations

from amd_core.errors import InvalidInputError
from amd_studio.render.turntable import TurntableSettings, read_frames, record_turntable, turntable_cameras

SIZE = (320, 240)


def left_arm_out(frames: int) -> np.ndarray:
    """Standing still with only the left arm held out sideways: it tells the sides apart."""
    pose = pose_from_rotations({"l_collar": axis_angle(Z, 90.0)})
    return np.repeat(pose[None], frames, axis=0)


def arm_side(image: np.ndarray) -> float:
    """Where the bright body pixels of the upper half lie, from -1 (left edge) to +1 (right)."""
    upper = image[: image.shape[0] // 2].max(axis=2) > 150
    columns = np.nonzero(upper)[1]
    assert len(columns) > 20, "no body in the upper half of the picture"
    return float(columns.mean() / image.shape[1] * 2.0 - 1.0)


@pytest.mark.parametrize("suffix", [".mp4", ".gif"])
def test_the_recording_has_every_frame_at_its_size_and_turns_round(tmp_path, suffix):
    frames = 40
    path = record_turntable(left_arm_out(frames), tmp_path / f"turn{suffix}", settings=TurntableSettings(size=SIZE))
    assert path == tmp_path / f"turn{suffix}" and path.stat().st_size > 1000
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no partial file left beside it
    images = read_frames(path)
    assert images.shape == (frames, SIZE[1], SIZE[0], 3)
    # from the front the dancer's left arm is on the picture's right; from behind, on its left
    first, middle = arm_side(images[0]), arm_side(images[frames // 2])
    assert first > 0.05 and middle < -0.05
    # a quarter turn looks from the side: the arm points at (or away from) the camera
    assert abs(arm_side(images[frames // 4])) < abs(first)
    # it comes back round: the last frame is nearly the first again
    assert arm_side(images[-1]) > 0.05


def test_the_frame_rate_sets_the_number_of_frames(tmp_path):
    path = record_turntable(left_arm_out(20), tmp_path / "fast.gif", settings=TurntableSettings(size=(64, 48), fps=10))
    assert read_frames(path).shape[0] == 10


def test_the_camera_orbits_once_at_a_fixed_distance_following_the_root():
    joints = left_arm_out(30).copy()
    joints[:, :, 2] += np.linspace(0.0, 3.0, 30)[:, None]  # slides 3 m toward +Z
    cameras = turntable_cameras(joints, TurntableSettings(start_yaw_degrees=0.0))
    yaws = np.unwrap([camera.yaw for camera in cameras])
    assert np.allclose(np.diff(yaws), 2 * np.pi / 30)
    assert len({round(camera.distance, 6) for camera in cameras}) == 1
    assert cameras[0].target[2] < 1.0 < 2.0 < cameras[-1].target[2]


def test_a_cancelled_recording_leaves_nothing(tmp_path):
    calls = []
    path = record_turntable(left_arm_out(30), tmp_path / "stop.mp4", settings=TurntableSettings(size=(64, 48)),
                            progress=lambda done, total: calls.append((done, total)),
                            should_stop=lambda: len(calls) >= 5)
    assert path is None and calls[-1] == (5, 30)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("name, settings, message", [
    ("turn.avi", TurntableSettings(), "as .mp4 or .gif"),
    ("turn.mp4", TurntableSettings(size=(321, 240)), "even width and height"),
    ("turn.gif", TurntableSettings(size=(8, 8)), "16..3840 pixels"),
    ("turn.gif", TurntableSettings(size=None), "width, height"),
])
def test_bad_requests_say_what_to_change(tmp_path, name, settings, message):
    with pytest.raises(InvalidInputError, match=message):
        record_turntable(left_arm_out(10), tmp_path / name, settings=settings)
    assert list(tmp_path.iterdir()) == []


def test_a_gif_longer_than_it_holds_asks_for_an_mp4(tmp_path):
    with pytest.raises(InvalidInputError, match="record an MP4"):
        record_turntable(np.zeros((20 * 31, 22, 3), np.float32), tmp_path / "long.gif")
