"""Editing the blocking after it is drawn: path points dragged and removed in the viewport, the
stage turned (in the inspector and with Ctrl+Alt+drag), and the marks and paths shown on the
timeline's blocks."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QImage
from PySide6.QtTest import QTest

from amd_core.stage import Mark, Stage
from amd_core.timeline import Timeline
from amd_studio.ui import timeline_blocking

ALT = Qt.KeyboardModifier.AltModifier
SHIFT = Qt.KeyboardModifier.ShiftModifier
CTRL = Qt.KeyboardModifier.ControlModifier
LEFT = Qt.MouseButton.LeftButton
POINTS = ((0.5, 0.5), (1.0, 1.5), (0.0, 2.5))


def two_segments() -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=60)
    timeline.add("a person waves the right hand", frames=60)
    return timeline


@pytest.fixture
def studio(make_studio, qtbot):
    window = make_studio(two_segments())
    view = window.viewport
    qtbot.waitUntil(lambda: view.renderer is not None or view.gl_error is not None, timeout=10_000)
    assert view.renderer is not None, f"no OpenGL 3.3 on this display: {view.gl_error}"
    window.follow_action.setChecked(False)  # the camera stays put while the points move
    view.camera.target[:] = (0.0, 0.0, 1.0)
    view.camera.pitch, view.camera.yaw, view.camera.distance = math.radians(55.0), 0.0, 7.0
    window.selection.select(0)
    return window


def at(window, x: float, z: float) -> QPoint:
    point = window.blocking.tool.screen_point(x, z)
    return QPoint(round(point.x()), round(point.y()))


def drag(window, modifiers, start: tuple[float, float], *steps: tuple[float, float]) -> None:
    view = window.viewport
    QTest.mousePress(view, LEFT, modifiers, at(window, *start))
    for step in steps:
        QTest.mouseMove(view, at(window, *step))
    QTest.mouseRelease(view, LEFT, modifiers, at(window, *steps[-1]))


def close(points, expected, tolerance: float = 0.03) -> bool:
    return len(points) == len(expected) and all(math.dist(p, q) < tolerance for p, q in zip(points, expected))


def test_alt_drag_on_a_path_point_moves_it_in_one_undo_step(studio):
    window = studio
    timeline = window.editor.timeline
    timeline.set_path(0, POINTS)
    # a press a few pixels off the point still grabs it: the point keeps where it was grabbed
    press = at(window, *POINTS[1]) + QPoint(4, -3)
    QTest.mousePress(window.viewport, LEFT, ALT, press)
    QTest.mouseMove(window.viewport, at(window, 1.5, 1.0) + QPoint(4, -3))
    QTest.mouseMove(window.viewport, at(window, 2.0, 0.5) + QPoint(4, -3))
    QTest.mouseRelease(window.viewport, LEFT, ALT, at(window, 2.0, 0.5) + QPoint(4, -3))
    assert close(timeline[0].path, (POINTS[0], (2.0, 0.5), POINTS[2]))  # moved, no point added
    assert window.viewport._stage_scene.path == timeline[0].path  # drawn where it went
    window.undo_stack.undo()  # the whole drag at once
    assert timeline[0].path == POINTS


def test_alt_click_away_from_the_points_still_adds_one_and_dragging_places_it(studio):
    window = studio
    timeline = window.editor.timeline
    timeline.set_path(0, POINTS[:2])
    QTest.mouseClick(window.viewport, LEFT, ALT, at(window, -1.0, 2.0))
    assert close(timeline[0].path, POINTS[:2] + ((-1.0, 2.0),))
    drag(window, ALT, (-1.5, 0.0), (-1.2, 0.3), (-1.0, 0.5))  # a new point, dragged to where it goes
    assert close(timeline[0].path, POINTS[:2] + ((-1.0, 2.0), (-1.0, 0.5)))
    window.undo_stack.undo()
    assert len(timeline[0].path) == 3


def test_alt_shift_click_on_a_path_point_removes_it(studio):
    window = studio
    timeline = window.editor.timeline
    timeline.set_path(0, POINTS)
    QTest.mouseClick(window.viewport, LEFT, ALT | SHIFT, at(window, *POINTS[1]))
    assert timeline[0].path == (POINTS[0], POINTS[2])
    assert window.blocking.panel.path_label.text().startswith("Path: 2 points")
    # away from every point nothing goes, and the status bar says how to remove one
    QTest.mouseClick(window.viewport, LEFT, ALT | SHIFT, at(window, -2.0, 0.0))
    assert timeline[0].path == (POINTS[0], POINTS[2])
    assert "Alt+Shift+click on a point" in window.statusBar().currentMessage()
    window.undo_stack.undo()
    assert timeline[0].path == POINTS


def test_the_stage_panel_turns_the_stage_undoably(studio):
    window = studio
    timeline = window.editor.timeline
    panel = window.blocking.panel
    panel.stage_rotation.setValue(90.0)
    stage = timeline.settings.stage
    assert stage == Stage(rotation=90.0)
    # the viewport draws it turned, and the timeline's warnings measure against the turned stage
    assert window.viewport._stage_scene.stage.rotation == 90.0
    np.testing.assert_allclose(stage.front_centre(), [3.0, 0.0], atol=1e-9)
    window.undo_stack.undo()
    assert timeline.settings.stage == Stage() and panel.stage_rotation.value() == 0.0
    # a turned stage opened from a file shows its turn in the panel
    window.editor.set_stage(Stage(5.0, 4.0, rotation=-45.0))
    assert panel.stage_rotation.value() == -45.0


def test_ctrl_alt_drag_turns_the_stage_about_its_centre(studio):
    window = studio
    timeline = window.editor.timeline
    window.selection.select(None)  # the stage belongs to no segment
    # from in front of the centre (bearing 0) round to its +x side (bearing 90)
    drag(window, CTRL | ALT, (0.0, 2.0), (1.0, 1.7), (2.0, 0.0))
    stage = timeline.settings.stage
    assert stage.rotation == pytest.approx(90.0, abs=2.0) and stage.rotation == round(stage.rotation)
    assert (stage.width, stage.depth, stage.x, stage.z) == (8.0, 6.0, 0.0, 0.0)  # only turned
    assert window.blocking.panel.stage_rotation.value() == stage.rotation
    window.undo_stack.undo()
    assert timeline.settings.stage == Stage()


def grab(view) -> np.ndarray:
    image = view.grab().toImage().convertToFormat(QImage.Format.Format_RGB888)
    width, height = image.width(), image.height()
    data = np.frombuffer(image.constBits(), np.uint8, count=image.bytesPerLine() * height)
    return data.reshape(height, image.bytesPerLine())[:, : width * 3].reshape(height, width, 3).astype(int)


def test_timeline_blocks_show_a_pin_for_a_mark_and_a_glyph_for_a_path(studio):
    window = studio
    timeline = window.editor.timeline
    view = window.timeline_view
    window.selection.select(None)
    before = grab(view)
    window.editor.set_mark(0, Mark(1.5, 3.0, math.radians(90.0)))
    window.editor.set_path(1, [(0.0, 0.0), (1.0, 1.0), (2.0, 1.0), (3.0, 2.5)])
    after = grab(view)

    def painted(index: int, kind: str) -> np.ndarray:
        (box,) = [box for name, box in timeline_blocking.glyph_rects(view.block_rect(index), timeline[index], False)
                  if name == kind]
        rect = box.toAlignedRect()
        return np.s_[rect.top():rect.bottom() + 1, rect.left():rect.right() + 1]

    pin, path = painted(0, "mark"), painted(1, "path")
    for spot in (pin, path):
        # white on the block where it was the block's colour, with its dark outline
        assert (after[spot].min(axis=2) > 235).sum() >= 6 and (before[spot].min(axis=2) > 235).sum() == 0
        assert after[spot].max(axis=2).min() < 60
    assert [kind for kind, _ in timeline_blocking.glyph_rects(view.block_rect(0), timeline[0], False)] == ["mark"]
    assert timeline_blocking.glyph_rects(view.block_rect(1), timeline[1], False)[0][0] == "path"

    assert "ends at x 1.5, z 3.0 m, facing 90°" in view.block_tooltip(0).splitlines()
    length = view.block_tooltip(1).splitlines()[2]
    assert length.startswith("follows a 4-point path (") and length.endswith(" m)")
    # the smooth curve through the points: no shorter than the straight lines between them (4.2 m)
    assert 4.2 <= float(length.split("(")[1].split()[0]) < 4.9
    # cleared: the pin goes and the tooltip no longer says where the segment ends
    window.editor.set_mark(0, None)
    assert np.abs(grab(view)[pin] - before[pin]).max() < 8
    assert "ends at" not in view.block_tooltip(0)
    window.editor.set_mark(0, Mark(-2.0, 0.3))
    assert "ends at x -2.0, z 0.3 m" in view.block_tooltip(0)  # no facing, none said


def test_a_narrow_block_keeps_its_number_before_its_glyphs(studio):
    window = studio
    timeline = window.editor.timeline
    window.editor.set_mark(0, Mark(1.0, 1.0))
    window.editor.set_path(0, [(0.0, 0.0), (1.0, 1.0)])
    view = window.timeline_view
    wide = timeline_blocking.glyph_rects(view.block_rect(0), timeline[0], False)
    assert [kind for kind, _ in wide] == ["mark", "path"]
    narrow = view.block_rect(0)
    narrow.setWidth(44)
    assert [kind for kind, _ in timeline_blocking.glyph_rects(narrow, timeline[0], False)] == ["mark"]
    narrow.setWidth(34)
    assert timeline_blocking.glyph_rects(narrow, timeline[0], False) == []
    assert view.block_title(0).startswith("1  ")


def test_a_warned_block_keeps_its_title_readable_next_to_its_signs(studio):
    window = studio
    timeline = window.editor.timeline
    view = window.timeline_view
    window.selection.select(None)
    window.editor.set_mark(0, Mark(1.0, 1.0))
    view.block_warnings = {timeline[0].id: ("leaves the stage, up to 0.8 m past its edge (from 1.0 s)",)}
    view.repaint()
    # the title is drawn after the warning sign, in the block's own light text, not the sign's ink
    rect = view.label_rect(view.block_rect(0)).toAlignedRect()
    title = grab(view)[rect.top():rect.top() + 14, rect.left():rect.left() + 80]
    assert title.min(axis=2).max() > 200
    glyphs = timeline_blocking.glyph_rects(view.block_rect(0), timeline[0], True)
    assert [kind for kind, _ in glyphs] == ["mark"] and glyphs[0][1].right() < view.block_rect(0).right() - 18
    assert view.block_tooltip(0).splitlines()[2:] == [
        "ends at x 1.0, z 1.0 m", "⚠ leaves the stage, up to 0.8 m past its edge (from 1.0 s)"]


def test_a_stage_box_changes_only_its_own_number(studio):
    window = studio
    # a turn finer than the box shows (whole degrees) is kept when another number is edited
    window.editor.set_stage(Stage(8.0, 6.0, 0.25, 0.0, rotation=37.5))
    panel = window.blocking.panel
    assert panel.stage_rotation.value() == 38.0
    panel.stage_width.setValue(9.0)
    assert window.editor.timeline.settings.stage == Stage(9.0, 6.0, 0.25, 0.0, rotation=37.5)
