"""Blocking in the studio: marks and paths placed with the mouse on the viewport's floor and as
numbers in the inspector, undoable; the generation plan passes them on and the take keeps how
close it came; a block whose motion leaves the stage warns."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, Qt
from PySide6.QtTest import QTest

from amd_core.stage import Mark, Stage, StageReport
from amd_core.timeline import SegmentState, Take, Timeline
from amd_studio.ui.generation_plan import plan_generation
from amd_studio.ui.stage_controls import stage_warnings

GENERATION_TIMEOUT_MS = 120_000
CTRL = Qt.KeyboardModifier.ControlModifier
SHIFT = Qt.KeyboardModifier.ShiftModifier
ALT = Qt.KeyboardModifier.AltModifier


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
    window.follow_action.setChecked(False)  # the camera stays put while the marks move
    window.selection.select(0)
    return window


def at(window, x: float, z: float) -> QPoint:
    point = window.blocking.tool.screen_point(x, z)
    return QPoint(round(point.x()), round(point.y()))


def near(mark: Mark, x: float, z: float, tolerance: float = 0.03) -> bool:
    return math.dist((mark.x, mark.z), (x, z)) < tolerance


def image_of(view) -> np.ndarray:
    image = view.grabFramebuffer().convertToFormat(view.grabFramebuffer().Format.Format_RGB888)
    width, height = image.width(), image.height()
    data = np.frombuffer(image.constBits(), np.uint8, count=image.bytesPerLine() * height)
    return data.reshape(height, image.bytesPerLine())[:, : width * 3].reshape(height, width, 3).copy()


def test_ctrl_click_puts_the_mark_on_the_floor_and_ctrl_drag_moves_it(studio):
    window, view = studio, studio.viewport
    timeline = window.editor.timeline
    yaw, target = view.camera.yaw, view.camera.target.copy()
    QTest.mouseClick(view, Qt.MouseButton.LeftButton, CTRL, at(window, 1.0, 1.5))
    assert near(timeline[0].mark, 1.0, 1.5) and timeline[0].mark.facing is None
    assert timeline[1].mark is None  # the selected segment's mark only

    QTest.mousePress(view, Qt.MouseButton.LeftButton, CTRL, at(window, 1.0, 1.5))
    QTest.mouseMove(view, at(window, 1.5, 0.5))
    QTest.mouseMove(view, at(window, 2.0, 0.0))
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, CTRL, at(window, 2.0, 0.0))
    assert near(timeline[0].mark, 2.0, 0.0)
    # the camera did not orbit under the marks' gestures
    assert view.camera.yaw == yaw and np.allclose(view.camera.target, target)
    # the drag is one undo step, the click before it another
    window.undo_stack.undo()
    assert near(timeline[0].mark, 1.0, 1.5)
    window.undo_stack.undo()
    assert timeline[0].mark is None


def test_ctrl_shift_drag_from_the_mark_sets_its_facing(studio):
    window, view = studio, studio.viewport
    timeline = window.editor.timeline
    QTest.mouseClick(view, Qt.MouseButton.LeftButton, CTRL, at(window, 0.5, 1.0))
    QTest.mousePress(view, Qt.MouseButton.LeftButton, CTRL | SHIFT, at(window, 0.5, 1.0))
    QTest.mouseMove(view, at(window, 1.0, 1.0))
    QTest.mouseMove(view, at(window, 1.5, 1.0))  # toward +X: facing 90 degrees
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, CTRL | SHIFT, at(window, 1.5, 1.0))
    mark = timeline[0].mark
    assert near(mark, 0.5, 1.0) and math.degrees(mark.facing) == pytest.approx(90.0, abs=3.0)
    panel = window.blocking.panel
    assert panel.has_facing.isChecked() and panel.facing.value() == pytest.approx(90.0, abs=3.0)
    # moving the mark keeps its facing
    QTest.mousePress(view, Qt.MouseButton.LeftButton, CTRL, at(window, 0.5, 1.0))
    QTest.mouseMove(view, at(window, -0.5, 1.0))
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, CTRL, at(window, -0.5, 1.0))
    assert near(timeline[0].mark, -0.5, 1.0) and timeline[0].mark.facing == mark.facing


def test_alt_click_draws_a_floor_path_and_backspace_takes_points_back(studio):
    window, view = studio, studio.viewport
    timeline = window.editor.timeline
    window.selection.select(1)
    for x, z in ((0.5, 0.5), (1.0, 1.5), (0.0, 2.5)):
        QTest.mouseClick(view, Qt.MouseButton.LeftButton, ALT, at(window, x, z))
    path = timeline[1].path
    assert len(path) == 3 and all(math.dist(p, q) < 0.03 for p, q in zip(path, ((0.5, 0.5), (1.0, 1.5), (0.0, 2.5))))
    panel = window.blocking.panel
    assert panel.path_label.text().startswith("Path: 3 points")
    scene = view._stage_scene
    assert scene.path == path and scene.path_start == (0.0, 0.0)
    QTest.keyClick(view, Qt.Key.Key_Backspace)
    assert len(timeline[1].path) == 2
    panel.clear_path_button.click()
    assert timeline[1].path == ()
    window.undo_stack.undo()
    assert len(timeline[1].path) == 2


def test_the_viewport_draws_the_stage_and_the_marks(studio, qtbot):
    window, view = studio, studio.viewport
    timeline = window.editor.timeline
    view.camera.target[:] = (0.0, 0.0, 1.0)
    view.camera.pitch, view.camera.yaw, view.camera.distance = math.radians(50.0), 0.0, 7.0
    window.editor.set_mark(1, Mark(-1.5, 1.0))
    window.editor.set_mark(0, Mark(1.2, 0.8, math.radians(90.0)))
    scene = view._stage_scene
    assert scene.stage == Stage() and [(m.selected, m.x) for m in scene.marks] == [(True, 1.2), (False, -1.5)]
    with_marks = image_of(view)
    window.blocking.show_action.setChecked(False)
    assert view._stage_scene is None
    without = image_of(view)
    window.blocking.show_action.setChecked(True)

    def changed(x: float, z: float) -> int:
        point = at(window, x, z)
        window_pixels = np.s_[point.y() - 2:point.y() + 3, point.x() - 2:point.x() + 3]
        return int(np.abs(with_marks[window_pixels].astype(int) - without[window_pixels].astype(int)).sum(axis=2).max())

    ratio = view.devicePixelRatioF()
    assert ratio == 1.0  # pixels of the grab are widget pixels here
    assert changed(1.2, 0.8 + 0.14) > 200  # the selected mark's white ring
    assert 40 < changed(-1.5, 1.0 + 0.115) < changed(1.2, 0.8 + 0.14)  # the other one dimmed
    assert changed(0.0, 3.0) > 150  # the front edge of the stage
    # and the screen shows it as the viewport drew it (white, not wrapped to black on its way
    # to the window)
    ring = at(window, 1.2, 0.8 + 0.14)
    spot = view.mapTo(window, ring)
    with qtbot.waitSignal(view.frame_swapped, timeout=5_000):
        view.update()
    composed = window.screen().grabWindow(window.winId()).toImage()
    shown = [composed.pixelColor(spot.x() + dx, spot.y() + dy).lightness() for dx in (-1, 0, 1) for dy in (-1, 0, 1)]
    assert max(shown) > 200
    # selecting the other segment makes its mark the bright one
    window.selection.select(1)
    assert [m.selected for m in view._stage_scene.marks] == [False, True]


def test_the_inspector_edits_the_mark_as_numbers(studio):
    window = studio
    timeline = window.editor.timeline
    panel = window.blocking.panel
    assert not panel.mark_x.isEnabled() and panel.mark_hint.isVisible()
    panel.has_mark.setChecked(True)  # no motion yet: the mark starts at the origin
    assert timeline[0].mark == Mark(0.0, 0.0)
    panel.mark_x.setValue(1.25)
    panel.mark_z.setValue(-2.0)
    panel.has_facing.setChecked(True)
    panel.facing.setValue(-45.0)
    mark = timeline[0].mark
    assert (mark.x, mark.z) == (1.25, -2.0) and math.degrees(mark.facing) == pytest.approx(-45.0)
    # typing in a number box never reaches the window's single-key shortcuts (Backspace, digits)
    panel.mark_x.setFocus()
    panel.mark_x.selectAll()
    QTest.keyClicks(panel.mark_x, "3")
    QTest.keyClick(panel.mark_x, Qt.Key.Key_Return)
    assert timeline[0].mark.x == 3.0 and window.playback.clock.speed == 1.0
    panel.clear_mark_button.click()
    assert timeline[0].mark is None and not panel.has_mark.isChecked()
    window.undo_stack.undo()
    assert timeline[0].mark.x == 3.0
    # the stage's size and place
    panel.stage_width.setValue(10.0)
    panel.stage_z.setValue(1.0)
    assert timeline.settings.stage == Stage(10.0, 6.0, 0.0, 1.0)
    window.undo_stack.undo()
    window.undo_stack.undo()
    assert timeline.settings.stage == Stage()


def test_the_plan_passes_marks_and_paths_to_the_generator():
    timeline = two_segments()
    timeline.set_mark(0, Mark(1.0, 2.0, 0.5))
    timeline.set_path(1, [(1.0, 2.0)])
    plan = plan_generation(timeline, [0, 1])
    first, second = (step.request for step in plan.steps)
    assert first.mark == Mark(1.0, 2.0, 0.5) and first.path is None
    assert second.path is None  # one point is not a path yet
    timeline.set_path(1, [(1.0, 2.0), (0.0, 3.0)])
    assert plan_generation(timeline, [1, 0]).steps[1].request.path == ((1.0, 2.0), (0.0, 3.0))


def test_a_generated_take_keeps_its_stage_report_and_shows_it(studio, qtbot):
    window = studio
    timeline = window.editor.timeline
    window.editor.set_mark(0, Mark(0.5, 1.0))
    window.editor.set_mark(1, Mark(40.0, 0.0))  # 40 m in 3 s: out of reach
    window.generation.generate_all()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert [s.status.state for s in timeline.segments] == [SegmentState.DONE] * 2, window.errors
    reached, missed = timeline[0].take.stage, timeline[1].take.stage
    assert reached.reachable and reached.end_error < 0.25
    assert not missed.reachable and missed.end_error > 20 and "lengthen the segment" in missed.message
    panel = window.blocking.panel
    window.selection.select(1)
    assert "Unreachable" in panel.result.text() and "lengthen the segment" in panel.result.text()
    view = window.timeline_view
    assert any("could not reach its mark" in line for line in view.block_warnings[timeline[1].id])
    assert "could not reach its mark" in view.block_tooltip(1)
    assert not any("could not reach" in line for line in view.block_warnings.get(timeline[0].id, ()))
    window.selection.select(0)
    assert panel.result.text().startswith("Last generation ended 0.")
    # moving the mark afterwards leaves the take and says it is out of date
    window.editor.set_mark(0, Mark(0.0, 1.5))
    assert timeline[0].status.state is SegmentState.STALE and "regenerate" in panel.result.text()


def test_a_mark_moved_while_its_segment_is_generated_leaves_it_stale(studio, qtbot):
    window = studio
    timeline = window.editor.timeline
    window.editor.set_mark(0, Mark(0.5, 1.0))
    window.generation.generate_all()
    window.editor.set_mark(0, Mark(-0.5, 1.0))
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert timeline[0].take is not None and timeline[0].status.state is SegmentState.STALE


def test_a_block_whose_motion_leaves_the_stage_warns(make_studio, shared_data, qtbot):
    features = np.load(shared_data / "humanml3d_reference" / "new_joint_vecs" / "012314.npy").astype(np.float32)
    timeline = Timeline()
    timeline.add("a person walks forward", frames=len(features))
    timeline.add_take(0, Take(features=features, seed=0, prompt="a person walks forward"))
    window = make_studio(timeline)
    view = window.timeline_view
    assert view.block_warnings == {}  # the clip stays on the default 8 x 6 m stage (it goes 2.3 m to the side)
    window.editor.set_stage(Stage(3.0, 3.0))
    qtbot.waitUntil(lambda: bool(view.block_warnings), timeout=5_000)
    (line,) = view.block_warnings[timeline[0].id]
    assert line.startswith("leaves the stage, up to 0.8 m past its edge")
    assert "leaves the stage" in view.block_tooltip(0)
    assert "leaves the stage" in window.blocking.panel.warnings.text()
    window.undo_stack.undo()
    assert view.block_warnings == {}
    # the same check, without a window: a stage 20 m away is left from the first frame
    (line,) = stage_warnings(timeline, window.motion, Stage(1.0, 1.0, 20.0, 0.0))[timeline[0].id]
    assert line.startswith("leaves the stage") and line.endswith("(from 0.0 s)")


def test_marks_and_stage_survive_save_and_open(studio, tmp_path):
    window = studio
    window.editor.set_mark(1, Mark(1.0, -1.0, math.pi))
    window.editor.set_path(1, [(0.0, 0.0), (1.0, -1.0)])
    window.editor.set_stage(Stage(9.0, 7.0))
    path = tmp_path / "blocked.amdproj"
    window.files.save_to(path)
    window.files.open_path(path)
    timeline = window.editor.timeline
    assert timeline[1].mark == Mark(1.0, -1.0, math.pi) and timeline[1].path == ((0.0, 0.0), (1.0, -1.0))
    assert timeline.settings.stage == Stage(9.0, 7.0)
    window.selection.select(1)
    assert window.viewport._stage_scene.marks[0].selected and window.viewport._stage_scene.stage == Stage(9.0, 7.0)


def test_stage_reports_are_summarised():
    report = StageReport(True, 0.12, 8.0)
    assert report.summary() == "ended 0.12 m from its mark, facing off by 8°"
