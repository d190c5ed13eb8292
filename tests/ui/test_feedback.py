"""What the studio shows the user at once: durations, prompts, seeds, takes, plots, the camera."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import Qt
from PySide6.QtTest import QTest

from amd_core.timeline import FPS, Take, Timeline


def take_of(rows: int, seed: int = 0, step: float = 0.0) -> Take:
    features = np.zeros((rows, 263), np.float32)
    features[:, 2] = step  # forward root speed per frame
    features[:, 3] = 0.9
    return Take(features=features, seed=seed, prompt="a person walks forward")


def generated_pair() -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=80)
    timeline.add("then bows politely", frames=60)
    timeline.add_take(0, take_of(80, seed=0))
    timeline.add_take(1, take_of(60, seed=1))
    return timeline


# ----- durations
def test_a_duration_change_shows_at_once_in_the_inspector_and_on_the_block(make_studio):
    window = make_studio(generated_pair())
    inspector = window.inspector
    window.selection.select(0)
    inspector.frames.setValue(120)  # as the spin box does after typing and Enter
    assert window.editor.timeline[0].frames == 120
    assert inspector.seconds.text().startswith("6.00 s")
    assert "regenerate" in inspector.seconds.text()  # the take (4 s) is not yet that long
    assert "6.0 s" in window.timeline_view.block_details(0)


def test_the_duration_range_is_shown_and_out_of_range_input_is_refused_with_a_message(make_studio):
    window = make_studio(generated_pair())
    inspector = window.inspector
    window.selection.select(0)
    assert "40" in inspector.frames_range.text() and "196" in inspector.frames_range.text()
    for typed in ("1", "9999"):
        inspector.frames.lineEdit().selectAll()
        QTest.keyClicks(inspector.frames, typed)
        QTest.keyClick(inspector.frames, Qt.Key.Key_Return)
        assert window.editor.timeline[0].frames == 80, typed  # refused, not clamped or reverted silently
        assert "40..196" in window.statusBar().currentMessage()
        assert inspector.frames.value() == 80


def test_down_in_the_duration_box_stays_in_the_box(make_studio):
    window = make_studio(generated_pair())
    window.selection.select(0)
    box = window.inspector.frames
    box.setFocus()
    QTest.keyClick(box, Qt.Key.Key_Down)
    assert window.selection.index == 0  # not "next segment"
    assert window.editor.timeline[0].frames == 79


# ----- prompts
def test_an_in_place_edit_shows_in_the_inspector(make_studio):
    window = make_studio(generated_pair())
    window.selection.select(1)
    window.inspector.prompt.setFocus()
    window.actions_by_name["edit_prompt"].trigger()
    editor = window.timeline_view._prompt_edit
    editor.selectAll()
    QTest.keyClicks(editor, "then jumps")
    QTest.keyClick(editor, Qt.Key.Key_Return)
    assert window.editor.timeline[1].prompt == "then jumps"
    assert window.inspector.prompt.toPlainText() == "then jumps"
    window.inspector.apply_prompt.click()  # applying what it shows changes nothing back
    assert window.editor.timeline[1].prompt == "then jumps"


def test_unapplied_inspector_text_is_applied_when_another_segment_is_selected(make_studio):
    window = make_studio(generated_pair())
    window.selection.select(0)
    window.inspector.prompt.setPlainText("a person runs in a circle")
    window.selection.select(1)
    assert window.editor.timeline[0].prompt == "a person runs in a circle"
    assert "segment 1" in window.statusBar().currentMessage()
    assert window.inspector.prompt.toPlainText() == "then bows politely"
    window.undo_stack.undo()  # one undo step, like Apply
    assert window.editor.timeline[0].prompt == "a person walks forward"


# ----- seeds, takes, predictions
def test_the_seed_field_follows_the_take(make_studio):
    timeline = generated_pair()
    timeline.add_take(1, take_of(60, seed=77))
    window = make_studio(timeline)
    window.selection.select(1)
    window.actions_by_name["previous_take"].trigger()
    assert window.editor.timeline[1].active_take == 0
    assert window.inspector.seed.value() == 1 == window.editor.timeline[1].seed
    window.actions_by_name["next_take"].trigger()
    assert window.inspector.seed.value() == 77 == window.editor.timeline[1].seed


def test_a_fixed_length_segment_does_not_promise_a_prediction(make_studio):
    window = make_studio(generated_pair())
    window.selection.select(0)
    assert "predicted when generated" not in window.inspector.chart.message()
    window.editor.set_frames(0, None)  # auto again: now it will be predicted
    assert "predicted when generated" in window.inspector.chart.message()


# ----- plots
def test_the_plots_are_tall_enough_and_resizable_against_the_timeline(make_studio, qtbot):
    window = make_studio(generated_pair())
    window.resize(1300, 900)
    qtbot.waitUntil(lambda: window.height() == 900)
    assert window.plots.height() >= 150
    # three plots of one height, each tall enough for its axis label and ticks
    heights = [plot.height() for plot in window.plots.plots]
    assert min(heights) >= 45 and max(heights) - min(heights) < 10, heights
    # a taller bottom panel (its edge against the viewport) gives the height to the plots
    before, dock = window.plots.height(), window.timeline_dock.height()
    window.resizeDocks([window.timeline_dock], [dock + 120], Qt.Orientation.Vertical)
    qtbot.waitUntil(lambda: window.timeline_dock.height() > dock + 20)
    assert window.plots.height() - before == window.timeline_dock.height() - dock
    # and the handle between plots and timeline shares it out
    splitter = window.bottom_splitter
    assert splitter.indexOf(window.plots) == 0 and splitter.orientation() == Qt.Orientation.Vertical
    plots, timeline = splitter.sizes()
    shift = plots - window.plots.minimumHeight()
    assert shift > 0
    splitter.setSizes([plots - shift, timeline + shift])
    assert window.plots.height() == plots - shift and splitter.widget(1).height() == timeline + shift


# ----- following the character
@pytest.mark.parametrize("jump", ["go_end", "next_segment", "ruler"])
def test_follow_keeps_the_character_in_view_after_a_jump(make_studio, qtbot, jump):
    timeline = Timeline()
    timeline.add("a person walks forward", frames=196)
    timeline.add("a person walks forward", frames=196)
    timeline.add_take(0, take_of(196, seed=0, step=0.05))  # 10 m in 10 s
    timeline.add_take(1, take_of(196, seed=1, step=0.05))
    window = make_studio(timeline)
    view = window.viewport
    qtbot.waitUntil(lambda: view.renderer is not None or view.gl_error is not None, timeout=10_000)
    assert view.renderer is not None, view.gl_error
    view.grabFramebuffer()  # a frame at the start
    if jump == "ruler":
        window.timeline_view.seek_requested.emit(300.0)
    else:
        window.actions_by_name[jump].trigger()
    view.grabFramebuffer()  # the very next frame
    root = window.motion.pose_at(window.playback.position)[0]
    gap = np.linalg.norm(view.camera.target[[0, 2]] - root[[0, 2]])
    assert gap < 0.5, f"the camera looks {gap:.1f} m away from the character"


# ----- prompts with emoji
def test_emoji_in_a_prompt_have_a_font_to_be_drawn_with(make_studio):
    from PySide6.QtGui import QFont, QFontDatabase, QRawFont

    window = make_studio(generated_pair())
    window.editor.set_prompt(0, "a person dances 💃 then bows 🙇")
    assert window.inspector.prompt.toPlainText() == "a person dances 💃 then bows 🙇"
    families = [family for family in QFontDatabase.families() if "emoji" in family.lower()]
    assert families, "no emoji font: install fonts-noto-color-emoji (scripts/setup_env.sh does)"
    raw = QRawFont.fromFont(QFont(families[0]))
    assert raw.supportsCharacter(0x1F483) and raw.supportsCharacter(0x1F647)
