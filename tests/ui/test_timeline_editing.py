"""Editing the timeline with mouse and keyboard, each edit undoable."""

from __future__ import annotations

from PySide6.QtCore import QPoint, Qt
from PySide6.QtTest import QTest

from amd_core.timeline import FPS, Timeline
from amd_studio.ui.timeline_view import RULER_HEIGHT


def three_prompts() -> Timeline:
    timeline = Timeline()
    for prompt, frames in (("a person walks forward", 80), ("then bows politely", 60), ("then waves", 100)):
        timeline.add(prompt, frames=frames)
    return timeline


def prompts(window) -> list[str]:
    return [segment.prompt for segment in window.editor.timeline.segments]


def block_point(window, index: int, where: str = "centre") -> QPoint:
    rect = window.timeline_view.block_rect(index)
    x = rect.center().x() if where == "centre" else rect.right() - 1
    return QPoint(int(x), int(rect.center().y()))


def drag(view, start: QPoint, end: QPoint, steps: int = 6) -> None:
    QTest.mousePress(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, start)
    for step in range(1, steps + 1):
        point = start + (end - start) * (step / steps)
        QTest.mouseMove(view, point)
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, end)


def test_add_segments_and_type_their_prompts_in_place(make_studio, qtbot):
    window = make_studio()
    for prompt in ("a person walks forward", "then jumps", "then sits down"):
        window.actions_by_name["add_segment"].trigger()
        editor = window.timeline_view._prompt_edit
        assert editor is not None and editor.isVisible()
        editor.selectAll()
        QTest.keyClicks(editor, prompt)
        QTest.keyClick(editor, Qt.Key.Key_Return)
    assert prompts(window) == ["a person walks forward", "then jumps", "then sits down"]
    assert window.selection.index == 2
    # every addition and every prompt is one undo step
    for _ in range(2):
        window.undo_stack.undo()
    assert prompts(window) == ["a person walks forward", "then jumps"]
    window.undo_stack.redo()
    assert prompts(window) == ["a person walks forward", "then jumps", "a person walks forward"]
    window.undo_stack.redo()
    assert prompts(window)[2] == "then sits down"


def test_escape_cancels_an_in_place_edit_and_an_empty_prompt_is_refused(make_studio):
    window = make_studio(three_prompts())
    view = window.timeline_view
    QTest.mouseDClick(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, block_point(window, 1))
    editor = view._prompt_edit
    editor.selectAll()
    QTest.keyClicks(editor, "something else")
    QTest.keyClick(editor, Qt.Key.Key_Escape)
    assert prompts(window)[1] == "then bows politely"
    view.open_prompt_editor(1)
    view._prompt_edit.setText("   ")
    QTest.keyClick(view._prompt_edit, Qt.Key.Key_Return)
    assert prompts(window)[1] == "then bows politely"
    assert "needs a prompt" in window.statusBar().currentMessage()


def test_drag_a_block_to_reorder_then_undo_and_redo(make_studio):
    window = make_studio(three_prompts())
    view = window.timeline_view
    end = QPoint(int(view.block_rect(2).right()) - 3, block_point(window, 2).y())
    drag(view, block_point(window, 0), end)
    assert prompts(window) == ["then bows politely", "then waves", "a person walks forward"]
    window.actions_by_name["undo"].trigger()
    assert prompts(window) == ["a person walks forward", "then bows politely", "then waves"]
    window.actions_by_name["redo"].trigger()
    assert prompts(window)[2] == "a person walks forward"


def test_drag_the_right_edge_sets_the_duration(make_studio):
    window = make_studio(three_prompts())
    view = window.timeline_view
    ppf = view.pixels_per_frame()
    start = block_point(window, 0, "edge")
    drag(view, start, start + QPoint(int(round(20 * ppf)), 0))
    frames = window.editor.timeline[0].frames
    assert abs(frames - 100) <= 1  # 80 frames + 20 frames of drag
    assert window.editor.timeline.start_frames()[1] == frames
    window.undo_stack.undo()
    assert window.editor.timeline[0].frames == 80


def test_dragging_the_playhead_on_the_ruler_scrubs(make_studio):
    window = make_studio(three_prompts())
    view = window.timeline_view
    y = RULER_HEIGHT // 2
    drag(view, QPoint(int(view.x_of(10)), y), QPoint(int(view.x_of(150)), y))
    assert abs(window.playback.position - 150) < 2
    assert abs(view.playhead - window.playback.position) < 1e-9
    assert abs(window.plots.playheads[0].value() - window.playback.position / FPS) < 1e-9
    assert window.viewport.frame == window.playback.position
    # keyboard transport
    QTest.keyClick(window.timeline_view, Qt.Key.Key_Home)
    assert window.playback.position == 0
    QTest.keyClick(window.timeline_view, Qt.Key.Key_Right)
    QTest.keyClick(window.timeline_view, Qt.Key.Key_Right)
    assert window.playback.position == 2
    QTest.keyClick(window.timeline_view, Qt.Key.Key_Down)  # next segment
    assert window.playback.position == 80 and window.selection.index == 1
    QTest.keyClick(window.timeline_view, Qt.Key.Key_End)
    assert window.playback.position == window.editor.timeline.total_frames() - 1


def test_space_plays_by_the_wall_clock(make_studio, qtbot):
    window = make_studio(three_prompts())
    import time

    window.playback.seek(0)
    started = time.perf_counter()
    QTest.keyClick(window.timeline_view, Qt.Key.Key_Space)
    assert window.playback.playing
    qtbot.wait(500)
    QTest.keyClick(window.timeline_view, Qt.Key.Key_Space)
    elapsed = time.perf_counter() - started
    assert not window.playback.playing
    # the playhead moved by the wall time it played, at 20 frames a second, never ahead of it
    assert 0 < window.playback.position <= 20 * elapsed + 1e-6
    assert window.playback.position != round(window.playback.position)  # between two frames


def test_inspector_edits_seed_lock_duration_and_prompt(make_studio):
    window = make_studio(three_prompts())
    window.selection.select(1)
    inspector = window.inspector
    assert inspector.title.text() == "Segment 2"
    inspector.seed.setValue(1234)
    inspector.locked.setChecked(True)
    inspector.auto.setChecked(True)
    inspector.prompt.setPlainText("then bows deeply")
    inspector.apply_prompt.click()
    segment = window.editor.timeline[1]
    assert (segment.seed, segment.locked, segment.frames, segment.prompt) == (1234, True, None, "then bows deeply")
    for _ in range(4):
        window.undo_stack.undo()
    segment = window.editor.timeline[1]
    assert (segment.seed, segment.locked, segment.frames, segment.prompt) == (
        window.editor.timeline[1].seed, False, 60, "then bows politely")
    assert inspector.locked.isChecked() is False


def test_duplicate_insert_delete_and_moves_from_the_menu(make_studio):
    window = make_studio(three_prompts())
    window.selection.select(0)
    window.actions_by_name["duplicate_segment"].trigger()
    assert prompts(window) == ["a person walks forward"] * 2 + ["then bows politely", "then waves"]
    window.selection.select(3)
    window.actions_by_name["move_left"].trigger()
    assert prompts(window)[2] == "then waves"
    window.actions_by_name["delete_segment"].trigger()
    assert len(window.editor.timeline) == 3
    window.actions_by_name["insert_segment"].trigger()
    window.timeline_view.close_prompt_editor(commit=False)
    assert len(window.editor.timeline) == 4
    while window.undo_stack.canUndo():
        window.undo_stack.undo()
    assert prompts(window) == ["a person walks forward", "then bows politely", "then waves"]


def test_an_action_without_a_selection_explains_itself(make_studio):
    window = make_studio(Timeline())
    window.actions_by_name["delete_segment"].trigger()
    assert window.errors and "select a segment first" in window.errors[-1]


def test_loop_a_b_segment_and_speed_from_the_keyboard(make_studio):
    window = make_studio(three_prompts())
    view = window.timeline_view
    window.playback.seek(20)
    QTest.keyClick(view, Qt.Key.Key_A, Qt.KeyboardModifier.AltModifier)
    window.playback.seek(60)
    QTest.keyClick(view, Qt.Key.Key_B, Qt.KeyboardModifier.AltModifier)
    assert window.loop_choice.currentText() == "Loop A-B"
    assert view.loop_range == (20.0, 60.0)  # shaded on the ruler
    window.playback.clock.playing = True
    window.playback.clock.advance(3.0)  # 60 frames later, still inside A-B
    assert 20 <= window.playback.position <= 60
    window.playback.clock.playing = False
    window.selection.select(1)
    window.loop_choice.setCurrentIndex(window.loop_choice.findText("Loop segment"))
    assert view.loop_range == (80.0, 140.0)
    QTest.keyClick(view, Qt.Key.Key_L, Qt.KeyboardModifier.ControlModifier)  # cycles on
    assert window.loop_choice.currentText() == "Loop A-B"
    QTest.keyClick(view, Qt.Key.Key_Minus)
    assert window.playback.clock.speed == 0.5
    QTest.keyClick(view, Qt.Key.Key_Equal)
    QTest.keyClick(view, Qt.Key.Key_Equal)
    assert window.playback.clock.speed == 1.5
    QTest.keyClick(view, Qt.Key.Key_1)
    assert window.playback.clock.speed == 1.0


def test_regenerating_after_an_empty_segment_says_what_to_generate_first(make_studio):
    window = make_studio(three_prompts())
    window.selection.select(1)
    window.actions_by_name["regenerate"].trigger()
    assert "segment 1, which has no motion yet: generate segment 1 first" in window.errors[-1]
    assert not window.generation.busy
