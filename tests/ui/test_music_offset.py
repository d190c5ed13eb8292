"""The song at an offset on the audio lane (dragged, undoable, saved), Follow music only with a music
model, and the song's excerpt exported as WAV beside the motion."""

from __future__ import annotations

import wave

import numpy as np
import pytest
import soundfile
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QUndoStack
from PySide6.QtTest import QTest

from amd_core.audio.synthesis import synthesize_music
from amd_core.audio.track import SongAnalysis
from amd_core.errors import InvalidInputError
from amd_core.project import load_project, save_project
from amd_core.timeline import Take, Timeline
from amd_studio.ui.audio_lane import AudioLane
from amd_studio.ui.generation_plan import beats_for, music_for
from amd_studio.ui.music_panel import MusicPanel
from amd_studio.ui.undo import TimelineEditor

PIXELS_PER_FRAME = 3.0
MARGIN = 10.0


@pytest.fixture(scope="module")
def song_path(tmp_path_factory) -> str:
    audio = synthesize_music(np.arange(0.25, 14.0, 0.5), 14.0, seed=5)
    path = tmp_path_factory.mktemp("song") / "song.wav"
    soundfile.write(str(path), audio.samples, audio.sample_rate)
    return str(path)


@pytest.fixture(scope="module")
def song(song_path) -> SongAnalysis:
    return SongAnalysis.load(song_path)


def _timeline(reference_clip) -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=None)
    timeline.add_take(0, Take(reference_clip["features"][:100].astype(np.float32), seed=0,
                              prompt="a person walks forward"))
    timeline.add("then waves", frames=60)
    return timeline


def _lane(qtbot, song) -> AudioLane:
    lane = AudioLane(lambda f: MARGIN + f * PIXELS_PER_FRAME, lambda x: (x - MARGIN) / PIXELS_PER_FRAME)
    qtbot.addWidget(lane)
    lane.resize(int(MARGIN * 2 + 300 * PIXELS_PER_FRAME), 60)
    lane.set_song(song)
    lane.show()
    return lane


def _x(frame: float) -> int:
    return int(MARGIN + frame * PIXELS_PER_FRAME)


def test_shift_dragging_the_lane_moves_the_song_and_a_plain_drag_still_scrubs(qtbot, song):
    lane = _lane(qtbot, song)
    moves = []
    lane.song_moved.connect(lambda frame, token: moves.append((frame, token)))
    shift = Qt.KeyboardModifier.ShiftModifier
    QTest.mousePress(lane, Qt.MouseButton.LeftButton, shift, QPoint(_x(50), 40))
    QTest.mouseMove(lane, QPoint(_x(60), 40))
    QTest.mouseMove(lane, QPoint(_x(70), 40))
    QTest.mouseRelease(lane, Qt.MouseButton.LeftButton, shift, QPoint(_x(70), 40))
    assert [frame for frame, _ in moves] == [pytest.approx(10.0), pytest.approx(20.0)]
    assert moves[0][1] is moves[1][1]  # one drag, one token: one undo step
    lane.set_start_frame(20.0)
    first_beat = float(song.beat_frames[0])
    assert lane.beat_xs()[0] == pytest.approx(MARGIN + (first_beat + 20.0) * PIXELS_PER_FRAME)
    with qtbot.waitSignal(lane.seek_requested) as sought:  # without Shift, below the name: scrubbing
        QTest.mouseClick(lane, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, QPoint(_x(100), 40))
    assert sought.args[0] == pytest.approx(100.0, abs=0.5)


def test_the_offset_is_one_undo_step_per_drag_and_saved_with_the_project(tmp_path, reference_clip, song_path):
    timeline = _timeline(reference_clip)
    stack = QUndoStack()
    editor = TimelineEditor(timeline, stack)
    editor.set_audio(song_path)
    token = object()
    for seconds in (0.5, 1.0, 1.5):
        editor.set_audio_offset(seconds, merge=token)
    assert timeline.settings.audio_offset == 1.5
    save_project(tmp_path / "moved.amdproj", timeline)
    again = load_project(tmp_path / "moved.amdproj")
    assert getattr(again, "timeline", again).settings.audio_offset == 1.5
    stack.undo()
    assert timeline.settings.audio_offset == 0.0 and timeline.settings.audio == song_path
    with pytest.raises(InvalidInputError, match="number of seconds"):
        timeline.set_audio_offset(float("nan"))


def test_segments_follow_the_song_where_it_sits_on_the_timeline(reference_clip, song):
    timeline = _timeline(reference_clip)
    timeline.set_follow_music(1, True)
    start = timeline.start_frames()[1]  # 100
    timeline.set_audio_offset(-1.0)  # the song's first second is before the timeline
    np.testing.assert_array_equal(music_for(timeline, 1, song), song.features_for(start + 20, 60))
    assert beats_for(timeline, 1, song) == tuple(song.beats_between(start + 20, start + 80))
    timeline.set_audio_offset(6.0)  # the song starts after the segment does
    with pytest.raises(InvalidInputError, match="before the song does"):
        music_for(timeline, 1, song)


def test_follow_music_is_offered_only_with_a_model_that_can_follow_music(qtbot, reference_clip, song):
    timeline = _timeline(reference_clip)
    panel = MusicPanel(TimelineEditor(timeline, QUndoStack()))
    qtbot.addWidget(panel)
    panel.show()
    panel.set_song(song)
    panel.show_segment(1)
    panel.set_model("default")  # the shipped text model
    assert not panel.follow.isVisible()
    assert panel.no_music_model.isVisible() and "--model dance" in panel.no_music_model.text()
    panel.set_model("dance")
    assert panel.follow.isVisible() and panel.follow.isEnabled() and not panel.no_music_model.isVisible()


def test_exporting_writes_the_song_under_the_exported_range_beside_the_motion(make_studio, qtbot, tmp_path,
                                                                            reference_clip, song_path):
    timeline = _timeline(reference_clip)
    timeline.delete(1)  # one segment with motion
    window = make_studio(timeline)
    window.music.set_song_path(song_path)
    qtbot.waitUntil(lambda: window.music.song is not None, timeout=30_000)
    window.editor.set_audio_offset(-2.0)  # frame 0 of the timeline is second 2 of the song
    bvh = window.files.export(tmp_path / "take.bvh")
    assert bvh is not None and (tmp_path / "take.wav").is_file(), window.errors
    with wave.open(str(tmp_path / "take.wav")) as handle:
        rate, count = handle.getframerate(), handle.getnframes()
        pcm = np.frombuffer(handle.readframes(count), dtype="<i2") / 32767.0
    song = window.music.song.audio
    assert rate == song.sample_rate and count == pytest.approx(window.motion.frames / 20 * rate, abs=2)
    expected = song.samples[2 * rate:2 * rate + count]
    np.testing.assert_allclose(pcm[:len(expected)], expected, atol=1e-4)
    assert "take.wav" in window.statusBar().currentMessage()
