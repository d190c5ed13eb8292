"""The GL viewport in the window: it draws, and the mouse orbits, pans and zooms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtGui import QWheelEvent
from PySide6.QtTest import QTest

from amd_core.timeline import Timeline
from amd_studio.ui.viewport import ORBIT_RADIANS_PER_PIXEL
from x_input import ALT, BACKSPACE, CONTROL, DIGIT_1, LETTER_O, x_input  # noqa: F401 - x_input: a fixture


@pytest.fixture
def viewport(make_studio, qtbot):
    timeline = Timeline()
    timeline.add("a person walks forward", frames=60)
    window = make_studio(timeline)
    view = window.viewport
    qtbot.waitUntil(lambda: view.renderer is not None or view.gl_error is not None, timeout=10_000)
    assert view.renderer is not None, f"no OpenGL 3.3 on this display: {view.gl_error}"
    return view


def image_of(view) -> np.ndarray:
    image = view.grabFramebuffer().convertToFormat(view.grabFramebuffer().Format.Format_RGB888)
    width, height = image.width(), image.height()
    data = np.frombuffer(image.constBits(), np.uint8, count=image.bytesPerLine() * height)
    return data.reshape(height, image.bytesPerLine())[:, : width * 3].reshape(height, width, 3).copy()


def test_the_skeleton_is_drawn_and_the_view_changes_with_the_mouse(viewport, qtbot):
    view = viewport
    view.set_follow(False)
    before = image_of(view)
    # the rest pose stands in the middle of the view: bright bones over the dark floor
    centre = before[before.shape[0] // 4 : 3 * before.shape[0] // 4, before.shape[1] // 3 : 2 * before.shape[1] // 3]
    assert centre.max() > 150
    yaw, distance = view.camera.yaw, view.camera.distance

    QTest.mousePress(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, QPoint(100, 100))
    QTest.mouseMove(view, QPoint(160, 110))
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, QPoint(160, 110))
    assert not math.isclose(view.camera.yaw, yaw)
    orbited = image_of(view)
    assert np.abs(orbited.astype(int) - before.astype(int)).mean() > 0.5

    target = view.camera.target.copy()
    view.set_follow(True)
    QTest.mousePress(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier, QPoint(100, 100))
    QTest.mouseMove(view, QPoint(140, 100))
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.ShiftModifier, QPoint(140, 100))
    assert not np.allclose(view.camera.target, target)
    # panning away from the character turns following off, in the View menu too
    assert not view.follow and not view.window().follow_action.isChecked()

    window = view.window()
    event = QWheelEvent(QPointF(50, 50), QPointF(view.mapToGlobal(QPoint(50, 50))), QPoint(0, 0), QPoint(0, 240),
                        Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier, Qt.ScrollPhase.NoScrollPhase, False)
    view.wheelEvent(event)
    assert view.camera.distance < distance

    window.actions_by_name["reset_view"].trigger()
    assert math.isclose(view.camera.distance, distance) and math.isclose(view.camera.yaw, yaw)


def test_view_menu_toggles_reach_the_renderer(viewport):
    window = viewport.window()
    window.actions_by_name["show_grid"].setChecked(False)
    assert viewport.renderer.options.grid is False
    window.actions_by_name["show_grid"].setChecked(True)
    assert viewport.renderer.options.grid is True


def test_the_live_preview_is_drawn_while_generating(viewport):
    view = viewport
    view.set_follow(False)
    plain = image_of(view)
    joints = view.window().motion.joints[:40].copy()
    joints[..., 0] += 0.8  # beside the character, so it shows
    view.set_preview(joints, 0)
    with_preview = image_of(view)
    assert view.renderer.has_preview
    assert np.abs(with_preview.astype(int) - plain.astype(int)).mean() > 0.2
    view.set_preview(None)
    image_of(view)
    assert not view.renderer.has_preview


def test_real_clicks_in_the_view_reach_it_and_leave_the_keys_to_the_studio(viewport, qtbot, x_input):
    """Through the X server, as a user's input comes: the view is a GL window of its own, and
    its clicks must still reach the camera and the stage tool, and the keys after them the view
    and the studio's shortcuts."""
    view = viewport
    window = view.window()
    window.follow_action.setChecked(False)
    window.selection.select(0)
    timeline = window.editor.timeline
    yaw = view.camera.yaw
    assert not view.hasFocus()  # the timeline has the keyboard at the start
    start = view.mapToGlobal(QPoint(200, 150))
    x_input.drag((start.x(), start.y()), (start.x() + 80, start.y()))
    # the whole drag orbits the camera (dragging left turns it the other way round)
    turned = yaw - 80 * ORBIT_RADIANS_PER_PIXEL
    qtbot.waitUntil(lambda: abs(math.remainder(view.camera.yaw - turned, math.tau)) < 1e-9, timeout=5_000)
    assert view.hasFocus()  # a click in the view gives it the keyboard, as on any widget
    distance = view.camera.distance
    x_input.wheel_up(start.x(), start.y())
    qtbot.waitUntil(lambda: view.camera.distance < distance, timeout=5_000)


    floor = window.blocking.tool.screen_point(0.5, 1.0)
    spot = view.mapToGlobal(floor.toPoint())
    x_input.click(spot.x(), spot.y(), holding=(ALT,))  # Alt+click: a floor path point there
    qtbot.waitUntil(lambda: len(timeline[0].path) == 1, timeout=5_000)
    assert math.dist(timeline[0].path[0], (0.5, 1.0)) < 0.05

    x_input.key(BACKSPACE)  # the view's own key: takes the point back
    qtbot.waitUntil(lambda: timeline[0].path == (), timeout=5_000)
    x_input.key(DIGIT_1, holding=(CONTROL,))  # the studio's shortcuts: the front view...
    qtbot.waitUntil(lambda: view.view_name == "front", timeout=5_000)
    x_input.key(LETTER_O)  # ... and a plain key's, onion skin
    qtbot.waitUntil(lambda: view.options.onion_skin, timeout=5_000)
