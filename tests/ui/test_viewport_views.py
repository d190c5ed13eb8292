"""The viewport a choreographer judges with: front / side / top views on keys, a second camera,
onion skin, the frame counter over the picture, and turntable recordings from the studio."""

from __future__ import annotations

import math

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QDialog, QPushButton
from test_viewport import image_of

from amd_core.timeline import Take, Timeline
from amd_studio.render.turntable import read_frames
from amd_studio.ui import turntable_recorder
from amd_studio.ui.turntable_recorder import TurntableOptions


@pytest.fixture
def studio(make_studio, qtbot, shared_data):
    """Two generated segments (a real walk, 80 + 60 frames), the GL view running."""
    features = np.load(shared_data / "humanml3d_reference" / "new_joint_vecs" / "012314.npy").astype(np.float32)
    timeline = Timeline()
    timeline.add("a person walks forward", frames=80)
    timeline.add("then bows politely", frames=60)
    timeline.add_take(0, Take(features=features[:80], seed=1, prompt="a person walks forward"))
    timeline.add_take(1, Take(features=features[80:140], seed=2, prompt="then bows politely"))
    window = make_studio(timeline)
    view = window.viewport
    qtbot.waitUntil(lambda: view.renderer is not None or view.gl_error is not None, timeout=10_000)
    assert view.renderer is not None, f"no OpenGL 3.3 on this display: {view.gl_error}"
    return window


def press(window, key, modifiers=Qt.KeyboardModifier.ControlModifier) -> None:
    QTest.keyClick(window.timeline_view, key, modifiers)


def test_keys_turn_the_camera_to_front_side_and_top_and_back_to_free(studio):
    window, view = studio, studio.viewport
    free = (view.camera.yaw, view.camera.pitch, view.camera.distance)
    free_picture = image_of(view)
    press(window, Qt.Key.Key_1)
    assert view.view_name == "front" and window.actions_by_name["view_front"].isChecked()
    assert np.dot(view.camera.forward(), [0, 0, -1]) > 0.99  # from the audience's side
    front = image_of(view)
    press(window, Qt.Key.Key_2)
    assert view.view_name == "side" and np.dot(view.camera.forward(), [-1, 0, 0]) > 0.99
    side = image_of(view)
    press(window, Qt.Key.Key_3)
    assert view.view_name == "top" and view.camera.forward()[1] < -0.99
    top = image_of(view)
    for a, b in ((free_picture, front), (front, side), (side, top)):
        assert np.abs(a.astype(int) - b.astype(int)).mean() > 1.0
    # following, the view is framed on the character's root
    root = window.motion.joints[int(view.frame), 0]
    assert np.allclose(view.camera.target[[0, 2]], root[[0, 2]], atol=1e-4)
    press(window, Qt.Key.Key_0)
    assert view.view_name is None and window.actions_by_name["view_free"].isChecked()
    assert np.allclose((view.camera.yaw, view.camera.pitch, view.camera.distance), free)


def test_orbiting_from_a_view_frees_the_camera(studio):
    window, view = studio, studio.viewport
    press(window, Qt.Key.Key_2)
    QTest.mousePress(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, QPoint(100, 100))
    QTest.mouseMove(view, QPoint(150, 100))
    QTest.mouseRelease(view, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, QPoint(150, 100))
    assert view.view_name is None and window.actions_by_name["view_free"].isChecked()
    assert not math.isclose(view.camera.yaw, math.pi / 2)


def test_the_second_camera_shows_another_view_in_a_corner(studio):
    window, view = studio, studio.viewport
    plain = image_of(view)
    window.viewing.second_actions["side"].trigger()
    assert view.second_view == "side"
    assert view.inset_label.visible and view.inset_label.text == "Side"
    with_inset = image_of(view)
    # the view's name is written in the inset's corner, light on a dark box
    x, y, w, h = view.overlay_rects()["secondViewName"]
    assert (with_inset[y : y + h, x : x + w].min(axis=2) > 200).sum() >= 10
    changed = np.abs(with_inset.astype(int) - plain.astype(int)).max(axis=2) > 30
    height, width = changed.shape
    rows, columns = np.nonzero(changed)
    # only the bottom-right corner changes, and it shows a picture of its own
    assert rows.min() > height * 0.55 and columns.min() > width * 0.55
    assert changed[int(height * 0.7) :, int(width * 0.7) :].mean() > 0.2
    window.viewing.second_actions[None].trigger()
    assert view.second_view is None and not view.inset_label.visible
    assert np.abs(image_of(view).astype(int) - plain.astype(int)).max() <= 2


def test_the_frame_counter_shows_the_frame_time_and_segment(studio, qtbot):
    window, view = studio, studio.viewport
    assert view.overlay.visible
    window.playback.seek(30)
    assert view.overlay.text == "frame 30 / 140   1.50 s   segment 1 / 2"
    window.playback.seek(100)
    assert view.overlay.text == "frame 100 / 140   5.00 s   segment 2 / 2"
    x, y, w, h = view.overlay_rects()["frameCounter"]
    with_counter = image_of(view)
    window.actions_by_name["frame_counter"].setChecked(False)
    assert not view.overlay.visible and "frameCounter" not in view.overlay_rects()
    without = image_of(view)
    # drawn over the picture at the top left, light text on a dark box; nothing else changes
    box = np.s_[y : y + h, x : x + w]
    assert (with_counter[box].min(axis=2) > 200).sum() >= 50
    changed = np.abs(with_counter.astype(int) - without.astype(int)).max(axis=2) > 2
    rows, columns = np.nonzero(changed)
    assert rows.min() >= y and rows.max() < y + h and columns.min() >= x and columns.max() < x + w
    window.actions_by_name["frame_counter"].setChecked(True)
    assert view.overlay.visible
    assert np.abs(image_of(view).astype(int) - with_counter.astype(int)).max() <= 2


def test_onion_skin_draws_ghosts_in_the_view_with_their_settings(studio):
    window, view = studio, studio.viewport
    window.playback.seek(40)
    view.set_view("side")  # the walk goes across the picture: the ghosts stand beside the body
    plain = image_of(view)
    window.actions_by_name["onion_skin"].trigger()
    assert view.options.onion_skin
    ghosts = image_of(view)
    difference = np.abs(ghosts.astype(int) - plain.astype(int)).max(axis=2) > 30
    assert difference.mean() > 0.002
    window.viewing.show_onion_settings()
    dialog = window.viewing.onion_dialog
    dialog.before.setValue(0)
    dialog.after.setValue(0)
    assert (view.options.onion_before, view.options.onion_after) == (0, 0)
    assert np.abs(image_of(view).astype(int) - plain.astype(int)).max() <= 2
    assert window.settings.value("view/onion_after") in (0, "0")
    dialog.close()


def choose(monkeypatch, path, size=(320, 240), selected=True):
    def exec_(dialog: TurntableOptions):
        dialog.range.setCurrentIndex(dialog.range.findData(selected))
        dialog.size.setCurrentIndex(turntable_recorder.SIZES.index(size))
        return QDialog.DialogCode.Accepted

    monkeypatch.setattr(TurntableOptions, "exec", exec_)
    monkeypatch.setattr(turntable_recorder.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *args, **kwargs: (str(path), "")))


def test_recording_the_selected_segment_writes_a_turntable(studio, qtbot, monkeypatch, tmp_path):
    window, view = studio, studio.viewport
    window.selection.select(1)
    choose(monkeypatch, tmp_path / "bow")  # no suffix typed: an MP4
    recorder = window.viewing.recorder
    with qtbot.waitSignal(recorder.finished, timeout=120_000) as finished:
        window.actions_by_name["record_turntable"].trigger()
        assert recorder.busy and recorder.progress.isVisible()
    path = tmp_path / "bow.mp4"
    assert finished.args == [path] and not window.errors
    frames = read_frames(path)
    assert frames.shape == (60, 240, 320, 3)  # segment 2's 60 frames
    assert "written to" in window.statusBar().currentMessage()
    assert recorder.progress is None
    # the studio's own view still draws after the headless context came and went
    view.set_view("front")
    assert image_of(view).max() > 150


def test_a_cancelled_recording_writes_nothing(studio, qtbot, tmp_path):
    recorder = studio.viewing.recorder
    job = turntable_recorder.job_for(studio, selected=False)
    assert job.end_frame - job.first_frame == 140
    with qtbot.waitSignal(recorder.finished, timeout=60_000) as finished:
        recorder.record(job, tmp_path / "all.gif", turntable_recorder.TurntableSettings(size=(64, 48)))
        QTest.mouseClick(recorder.progress.findChild(QPushButton), Qt.MouseButton.LeftButton)
    assert finished.args == [None] and list(tmp_path.iterdir()) == []
    assert "cancelled" in studio.statusBar().currentMessage()


def test_recording_without_motion_says_to_generate_first(make_studio, monkeypatch, tmp_path):
    timeline = Timeline()
    timeline.add("a person waves", frames=60)
    window = make_studio(timeline)
    choose(monkeypatch, tmp_path / "x.mp4")
    window.actions_by_name["record_turntable"].trigger()
    assert window.errors and "generate a segment first" in window.errors[-1]
    assert list(tmp_path.iterdir()) == []
