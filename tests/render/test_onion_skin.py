"""Onion skin: ghost poses every N frames around the playhead, past ones blue and future ones
orange, fainter the farther they are in time; nothing of them when it is off."""

from __future__ import annotations

import numpy as np
import pytest
from render_poses import walking_pose

from amd_core.errors import InvalidInputError
from amd_studio.render.camera import OrbitCamera
from amd_studio.render.headless import render_image
from amd_studio.render.onion_skin import ghosts
from amd_studio.render.renderer import RenderOptions

SIZE = (480, 240)
FRAMES = 60
STEP = 0.05  # metres per frame toward +x: the ghosts stand apart from the front


def sidestep() -> np.ndarray:
    offsets = np.zeros((FRAMES, 1, 3), np.float32)
    offsets[:, 0, 0] = STEP * np.arange(FRAMES)
    return walking_pose()[None] + offsets


CAMERA = dict(target=[STEP * 30, 0.9, 0.0], yaw=0.0, pitch=np.radians(8.0), distance=6.5)


def draw(**options) -> np.ndarray:
    base = dict(grid=False, shadow=False, root_path=False, contacts=False)
    return render_image(sidestep(), frame=30.0, size=SIZE, camera=OrbitCamera(**CAMERA),
                        options=RenderOptions(**base, **options))


def column_of(frame: int) -> int:
    """The picture column where the pose of `frame` stands."""
    camera = OrbitCamera(**CAMERA)
    return int(camera.project(sidestep()[frame, 0], *SIZE)[0])


def ghost_strength(image: np.ndarray, plain: np.ndarray, frame: int) -> float:
    """How much the picture changed in a band around the pose of `frame`."""
    centre = column_of(frame)
    band = slice(centre - 12, centre + 12)
    return float(np.abs(image[:, band].astype(int) - plain[:, band].astype(int)).sum())


def bluish(image: np.ndarray) -> np.ndarray:
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return (b > r + 25) & (b > 80)


def orangeish(image: np.ndarray) -> np.ndarray:
    r, g, b = (image[..., k].astype(int) for k in range(3))
    return (r > b + 40) & (r > 90)


def test_ghosts_show_the_poses_before_and_after_and_fade_with_time():
    plain = draw(onion_skin=False)
    onion = draw(onion_skin=True)  # every 10 frames, 3 before and 3 after (59 is the last frame)
    main = column_of(30)
    left, right = slice(0, main - 25), slice(main + 25, SIZE[0])
    # past poses stand to the left (smaller x), in blue; future ones to the right, in orange
    assert bluish(onion[:, left]).sum() > 100 and orangeish(onion[:, right]).sum() > 100
    assert bluish(plain[:, left]).sum() == 0 and orangeish(plain[:, right]).sum() == 0
    assert bluish(onion[:, right]).sum() < 10 and orangeish(onion[:, left]).sum() < 10
    strengths = [ghost_strength(onion, plain, frame) for frame in (20, 10, 0)]
    assert strengths[0] > strengths[1] > strengths[2] > 0
    assert ghost_strength(onion, plain, 40) > ghost_strength(onion, plain, 50) > 0
    # the body at the playhead is drawn as before
    assert np.array_equal(onion[:, main - 8 : main + 8], plain[:, main - 8 : main + 8])


def test_spacing_and_counts_choose_the_ghosts():
    plain = draw(onion_skin=False)
    one_before = draw(onion_skin=True, onion_every=5, onion_before=1, onion_after=0)
    main = column_of(30)
    assert orangeish(one_before[:, main + 25 :]).sum() == 0
    assert ghost_strength(one_before, plain, 25) > 0
    assert ghost_strength(one_before, plain, 15) == 0 and ghost_strength(one_before, plain, 10) == 0


def test_ghosts_stay_inside_the_motion():
    frames = [ghost.frame for ghost in ghosts(5.0, 40, every=10, before=3, after=3)]
    assert sorted(frames) == [15.0, 25.0, 35.0]
    alphas = [ghost.alpha for ghost in ghosts(20.0, 41, every=10, before=2, after=0)]
    assert alphas[0] < alphas[1]  # farthest in time first, and faintest


@pytest.mark.parametrize("every, before, after", [(0, 3, 3), (10, -1, 3), (10, 3, 99)])
def test_bad_settings_are_refused(every, before, after):
    with pytest.raises(InvalidInputError, match="onion skin"):
        ghosts(10.0, 100, every, before, after)
