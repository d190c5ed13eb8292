"""A timeline for whole routines: zoom and scroll, readable labels, ranges that act as one,
and a playhead that leaves no marks behind."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QEvent, QObject, QPoint, QPointF, Qt
from PySide6.QtGui import QHelpEvent, QImage, QPainter, QWheelEvent
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QApplication, QDialog, QToolTip

from amd_core.bvh import read_bvh
from amd_core.timeline import Take, Timeline
from amd_studio.ui import file_actions
from amd_studio.ui.file_actions import ExportOptions
from amd_studio.ui.timeline_view import BLOCK_TOP, PLAYHEAD_COLOUR, RULER_HEIGHT

GENERATION_TIMEOUT_MS = 120_000
ACTIONS = ("walks forward and looks around", "waves with the right hand above the head",
           "turns to the left and steps back", "bows politely to the audience",
           "jumps up with both feet", "crouches down low and stands up again")


def routine(count: int = 36, frames: int = 100) -> Timeline:
    """A 3-minute routine: 36 segments of 5 s."""
    timeline = Timeline()
    for index in range(count):
        timeline.add(f"a person {ACTIONS[index % len(ACTIONS)]}", frames=frames)
    return timeline


def take_of(rows: int, seed: int) -> Take:
    """A plain motion: walking on the spot with a constant root step (enough to decode)."""
    features = np.zeros((rows, 263), np.float32)
    features[:, 2] = 0.02
    features[:, 3] = 0.9
    return Take(features=features, seed=seed, prompt="a person walks forward")


def with_motion(lengths) -> Timeline:
    timeline = Timeline()
    for index, rows in enumerate(lengths):
        timeline.add(f"a person {ACTIONS[index % len(ACTIONS)]}", frames=rows)
        timeline.add_take(index, take_of(rows, seed=index))
    return timeline


def prompts(window) -> list[str]:
    return [segment.prompt for segment in window.editor.timeline.segments]


def centre(view, index: int) -> QPoint:
    rect = view.block_rect(index)
    return QPoint(int(rect.center().x()), int(rect.center().y()))


def click(view, index: int, shift: bool = False) -> None:
    modifier = Qt.KeyboardModifier.ShiftModifier if shift else Qt.KeyboardModifier.NoModifier
    QTest.mouseClick(view, Qt.MouseButton.LeftButton, modifier, centre(view, index))


def wheel(view, x: float, notches: float, ctrl: bool) -> None:
    position = QPointF(x, BLOCK_TOP + 20)
    modifiers = Qt.KeyboardModifier.ControlModifier if ctrl else Qt.KeyboardModifier.NoModifier
    event = QWheelEvent(position, QPointF(view.mapToGlobal(position.toPoint())), QPoint(0, 0),
                        QPoint(0, int(120 * notches)), Qt.MouseButton.NoButton, modifiers,
                        Qt.ScrollPhase.NoScrollPhase, False)
    QApplication.sendEvent(view, event)


# ----- labels and zoom on a 3-minute routine
def test_every_block_of_a_36_segment_routine_shows_its_number_and_its_prompt_on_hover(make_studio, qtbot):
    window = make_studio(routine())
    view = window.timeline_view
    assert window.editor.timeline.total_frames() == 3600  # 3 minutes at 20 fps
    assert view.block_rect(35).right() <= view.width()  # opened fitted: the whole routine in view
    for index, segment in enumerate(window.editor.timeline.segments):
        title = view.block_title(index)
        # the number always, never "1…" for block 12; then as much of the prompt as fits
        assert title.split()[0] == str(index + 1), title
        assert segment.prompt.startswith(title[len(str(index + 1)):].strip().rstrip("…"))
    # hovering a narrow block tells its full prompt and its status
    QApplication.sendEvent(view, QHelpEvent(QEvent.Type.ToolTip, centre(view, 12), view.mapToGlobal(centre(view, 12))))
    qtbot.waitUntil(QToolTip.isVisible)
    tip = QToolTip.text()
    assert window.editor.timeline[12].prompt in tip and "empty" in tip and "5.0 s" in tip
    QToolTip.hideText()


def test_a_block_half_zoomed_shows_its_number_and_the_start_of_its_prompt_elided(make_studio):
    window = make_studio(routine())
    view = window.timeline_view
    view.zoom_at(view.block_rect(12).center().x(), 120 / view.block_rect(12).width())
    title = view.block_title(12)
    prompt = window.editor.timeline[12].prompt
    assert title.startswith("13  a person") and title.endswith("…") and len(title) < len(prompt)


def test_zoom_to_selection_then_fit_all(make_studio):
    window = make_studio(routine())
    view = window.timeline_view
    click(view, 20)
    window.actions_by_name["zoom_to_selection"].trigger()
    assert not window.errors
    rect = view.block_rect(20)
    assert rect.left() >= 0 and rect.right() <= view.width()
    assert rect.width() > 0.8 * view.width()
    assert view.block_title(20) == f"21  {window.editor.timeline[20].prompt}"  # all of it is readable
    assert view.scrollbar.isVisible()
    window.actions_by_name["fit_timeline"].trigger()
    assert view.block_rect(0).left() >= 0 and view.block_rect(35).right() <= view.width()
    assert not view.scrollbar.isVisible()
    window.selection.select(None)
    window.actions_by_name["zoom_to_selection"].trigger()
    assert "select a segment" in window.errors[-1]


def test_ctrl_wheel_zooms_around_the_mouse_and_the_wheel_or_scroll_bar_scrolls(make_studio):
    window = make_studio(routine())
    view = window.timeline_view
    x = view.block_rect(30).center().x()
    frame = view.frame_at(x)
    scale = view.pixels_per_frame()
    wheel(view, x, 3, ctrl=True)
    assert abs(view.pixels_per_frame() - scale * 1.25**3) < 1e-6
    assert abs(view.frame_at(x) - frame) < 0.5  # the frame under the mouse stayed under it
    assert view.scrollbar.isVisible()
    low, high = view.visible_frames()
    wheel(view, x, -2, ctrl=False)  # the plain wheel scrolls a zoomed-in view
    assert view.visible_frames()[0] > low
    view.scrollbar.setValue(0)  # and so does the scroll bar
    assert view.visible_frames()[0] == 0
    assert view.block_rect(0).left() > 0
    wheel(view, x, -20, ctrl=True)  # zooming out stops at the whole timeline
    assert view.block_rect(35).right() <= view.width() and not view.scrollbar.isVisible()


# ----- following the playhead
def test_the_view_follows_the_playhead_while_playing_but_not_against_a_hand_scroll(make_studio, qtbot):
    window = make_studio(with_motion([100] * 6))
    view = window.timeline_view
    window.selection.select(0)
    view.zoom_to_selection()
    low, high = view.visible_frames()
    assert high < 160
    window.playback.play()
    window.playback.seek(high - 2)
    qtbot.waitUntil(lambda: view.visible_frames()[0] > high - 20, timeout=5000)  # playing on turned the page
    assert view.visible_frames()[0] <= window.playback.position <= view.visible_frames()[1]
    # scrolled by hand while playing: the view stays where the user put it
    view.scrollbar.setValue(view.scrollbar.maximum())
    held = view.visible_frames()
    qtbot.wait(150)
    assert window.playback.playing and view.visible_frames() == held
    window.playback.pause()
    # paused: a hand scroll stays, whatever redraws the playhead where it is
    view.scrollbar.setValue(0)
    window._on_position(window.playback.position)
    window.refresh_motion(force=True)
    assert view.visible_frames()[0] == 0
    # a jump (End) brings the view to the playhead
    window.actions_by_name["go_end"].trigger()
    assert view.visible_frames()[0] <= window.playback.position <= view.visible_frames()[1]


# ----- ranges
def test_shift_click_selects_a_range_and_a_click_selects_one(make_studio):
    window = make_studio(routine(8))
    view = window.timeline_view
    click(view, 2)
    click(view, 5, shift=True)
    assert window.selection.indices == [2, 3, 4, 5] and window.selection.index == 2
    click(view, 0, shift=True)  # extends from the first one clicked, either way
    assert window.selection.indices == [0, 1, 2]
    click(view, 1)
    assert window.selection.indices == [1]


def test_delete_a_range_is_one_undo_step(make_studio):
    window = make_studio(routine(6))
    before = prompts(window)
    window.selection.select_range(1, 3)
    window.actions_by_name["delete_segment"].trigger()
    assert prompts(window) == [before[0], before[4], before[5]]
    assert window.undo_stack.undoText() == "Delete 3 segments"
    window.undo_stack.undo()
    assert prompts(window) == before


def test_lock_and_unlock_a_range_as_one(make_studio):
    window = make_studio(routine(6))
    window.editor.set_locked(2, True)
    window.selection.select_range(1, 3)
    window.actions_by_name["toggle_lock"].trigger()
    assert [s.locked for s in window.editor.timeline.segments] == [False, True, True, True, False, False]
    window.actions_by_name["toggle_lock"].trigger()  # all locked: unlocks them all
    assert not any(s.locked for s in window.editor.timeline.segments)
    window.undo_stack.undo()
    window.undo_stack.undo()
    assert [s.locked for s in window.editor.timeline.segments] == [False, False, True, False, False, False]


def test_drag_a_range_or_move_it_by_keys_as_one_undo_step(make_studio):
    window = make_studio(routine(5))
    view = window.timeline_view
    before = prompts(window)
    click(view, 1)
    click(view, 2, shift=True)
    start, end = centre(view, 1), QPoint(int(view.block_rect(4).right()) - 3, centre(view, 4).y())
    QTest.mousePress(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, start)
    for step in range(1, 7):
        QTest.mouseMove(view, start + (end - start) * (step / 6))
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, end)
    assert prompts(window) == [before[0], before[3], before[4], before[1], before[2]]
    assert window.selection.indices == [3, 4]  # the range moved with its segments
    assert window.undo_stack.undoText() == "Move 2 segments"
    window.undo_stack.undo()
    assert prompts(window) == before
    window.selection.select_range(1, 2)
    window.actions_by_name["move_left"].trigger()
    assert prompts(window) == [before[1], before[2], before[0], before[3], before[4]]
    window.undo_stack.undo()
    assert prompts(window) == before
    window.selection.select_range(3, 4)
    window.actions_by_name["move_right"].trigger()  # already at the end: nothing moves
    assert prompts(window) == before


def test_export_a_range_of_segments(make_studio, monkeypatch, tmp_path):
    window = make_studio(with_motion([40, 50, 60, 70]))
    window.selection.select_range(1, 2)
    labels = []

    def exec_(dialog: ExportOptions):
        labels.append(dialog.range.itemText(1))
        dialog.range.setCurrentIndex(1)
        return QDialog.DialogCode.Accepted

    monkeypatch.setattr(ExportOptions, "exec", exec_)
    monkeypatch.setattr(file_actions.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *args, **kwargs: (str(tmp_path / "range.bvh"), "")))
    window.actions_by_name["export_selected_bvh"].trigger()
    assert not window.errors
    assert labels == ["Selected segments 2-3"]
    assert read_bvh(tmp_path / "range.bvh", units="m").num_frames == 110  # 50 + 60 frames


def test_regenerate_a_range_in_order_each_on_the_one_before(make_studio, qtbot):
    window = make_studio(with_motion([40, 40, 40, 40]))
    plans = []
    run = window.generation._run
    window.generation._run = lambda plan: (plans.append(plan), run(plan))
    window.selection.select_range(1, 2)
    window.actions_by_name["regenerate"].trigger()
    assert not window.errors
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert [(step.index, step.generates) for step in plans[0].steps] == [(0, False), (1, True), (2, True)]
    assert [len(s.takes) for s in window.editor.timeline.segments] == [1, 2, 2, 1]
    window.editor.set_locked_range(1, 2, True)
    window.actions_by_name["regenerate"].trigger()
    assert "all locked" in window.errors[-1]


# ----- the ruler keeps no trace of the playhead
class PaintedRegions(QObject):
    """Records the rectangles a widget repaints (what its window's backing store redraws)."""

    def __init__(self):
        super().__init__()
        self.rects = []

    def eventFilter(self, watched, event) -> bool:
        if event.type() == QEvent.Type.Paint:
            self.rects.extend(event.region())
        return False


def is_playhead_red(colour) -> bool:
    return colour.red() - max(colour.green(), colour.blue()) > 40


def test_moving_the_playhead_leaves_no_red_on_the_ruler(make_studio, qtbot):
    window = make_studio(with_motion([100] * 6))
    view = window.timeline_view
    window.playback.seek(150)
    qtbot.wait(50)
    old_x = round(view.x_of(150))
    screen = view.grab().toImage()  # what the window shows now
    assert any(is_playhead_red(screen.pixelColor(x, 2)) for x in range(old_x - 6, old_x + 7))
    painted = PaintedRegions()
    view.installEventFilter(painted)
    window.playback.seek(400)
    qtbot.waitUntil(lambda: bool(painted.rects))
    view.removeEventFilter(painted)
    area = sum(rect.width() * rect.height() for rect in painted.rects)
    assert area < view.width() * view.height() / 4  # a partial repaint, as on screen
    # the screen after the move: the old picture with the repainted rectangles drawn anew
    after = QImage(screen)
    painter = QPainter(after)
    for rect in painted.rects:
        painter.drawImage(rect.topLeft(), view.grab(rect).toImage())
    painter.end()
    stale = [(x, y) for x in range(max(old_x - 12, 0), old_x + 13) for y in range(RULER_HEIGHT)
             if is_playhead_red(after.pixelColor(x, y))]
    assert stale == []
    new_x = round(view.x_of(400))
    assert after.pixelColor(new_x, 2) == view.grab().toImage().pixelColor(new_x, 2)
    assert PLAYHEAD_COLOUR.red() - PLAYHEAD_COLOUR.green() > 40  # the colour the test looks for
