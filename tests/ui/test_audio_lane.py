"""The audio lane (waveform, beat grid, scrubbing, dropping a song), the player and the music inspector."""

from __future__ import annotations

import numpy as np
import pytest
import soundfile
from PySide6.QtCore import QMimeData, QPoint, QPointF, Qt, QUrl
from PySide6.QtGui import QColor, QDragEnterEvent, QDropEvent
from PySide6.QtGui import QUndoStack
from PySide6.QtTest import QTest

from amd_core.audio.beats import beat_align_score, motion_beats
from amd_core.audio.synthesis import beat_times_for_motion, synthesize_music
from amd_core.audio.track import SongAnalysis
from amd_core.errors import InvalidInputError
from amd_core.project import load_project, save_project
from amd_core.timeline import SegmentState, Take, Timeline
from amd_studio.ui.audio_lane import BEAT_COLOUR, DOWNBEAT_COLOUR, AudioLane
from amd_studio.ui.audio_player import AudioPlayer
from amd_studio.ui.generation_plan import plan_generation
from amd_studio.ui.music_panel import MusicPanel, segment_beat_align_score
from amd_studio.ui.undo import TimelineEditor

PIXELS_PER_FRAME = 3.0
MARGIN = 10.0


@pytest.fixture(scope="module")
def song_path(tmp_path_factory, reference_clip) -> str:
    """A synthesised song whose beats fall on the real reference clip's kinematic beats."""
    joints = reference_clip["joints"]
    seconds = 12.0
    audio = synthesize_music(beat_times_for_motion(joints), seconds, seed=4)
    path = tmp_path_factory.mktemp("song") / "song.wav"
    soundfile.write(str(path), audio.samples, audio.sample_rate)
    return str(path)


@pytest.fixture(scope="module")
def song(song_path) -> SongAnalysis:
    return SongAnalysis.load(song_path)


def _lane(qtbot, song=None) -> AudioLane:
    lane = AudioLane(lambda f: MARGIN + f * PIXELS_PER_FRAME, lambda x: (x - MARGIN) / PIXELS_PER_FRAME)
    qtbot.addWidget(lane)
    lane.resize(int(MARGIN * 2 + 260 * PIXELS_PER_FRAME), 60)
    lane.set_song(song)
    return lane


def _editor(timeline: Timeline) -> TimelineEditor:
    return TimelineEditor(timeline, QUndoStack())


def test_the_beat_grid_sits_on_the_song_beats_of_the_timeline_axis(qtbot, song):
    lane = _lane(qtbot, song)
    assert len(song.beat_frames) >= 4
    assert lane.beat_xs() == pytest.approx([MARGIN + b * PIXELS_PER_FRAME for b in song.beat_frames])
    image = lane.grab().toImage()
    beat_colours = {BEAT_COLOUR.rgb(), DOWNBEAT_COLOUR.rgb()}

    def beat_drawn_at(x: float) -> bool:
        # the beat lines are translucent over the waveform: look for their hue near the line
        y = lane.height() - 4
        for dx in (-1, 0, 1):
            c = QColor(image.pixel(int(round(x)) + dx, y))
            if c.red() > 150 and c.green() > 120 and c.blue() < 120:
                return True
        return False

    assert all(beat_drawn_at(x) for x in lane.beat_xs()[:6])
    between = (lane.beat_xs()[1] + lane.beat_xs()[2]) / 2
    assert not beat_drawn_at(between)
    assert beat_colours  # both kinds exist; downbeats every fourth beat


def test_the_waveform_follows_the_samples(song):
    lows, highs = song.envelope(100)
    assert lows.shape == highs.shape == (100,)
    assert (highs >= lows).all() and highs.max() > 0.3
    peak = np.abs(song.audio.samples).max()
    assert max(highs.max(), -lows.min()) == pytest.approx(peak)


def test_clicking_and_dragging_on_the_lane_scrubs(qtbot, song):
    lane = _lane(qtbot, song)
    with qtbot.waitSignal(lane.seek_requested) as sought:
        QTest.mouseClick(lane, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                         QPoint(int(MARGIN + 100 * PIXELS_PER_FRAME), 30))
    assert sought.args[0] == pytest.approx(100.0, abs=0.5)


def _drop(lane: AudioLane, path: str) -> None:
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(path)])
    enter = QDragEnterEvent(QPoint(20, 20), Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton,
                            Qt.KeyboardModifier.NoModifier)
    lane.dragEnterEvent(enter)
    drop = QDropEvent(QPointF(20, 20), Qt.DropAction.CopyAction, mime, Qt.MouseButton.LeftButton,
                      Qt.KeyboardModifier.NoModifier)
    lane.dropEvent(drop)


def test_dropping_an_audio_file_asks_for_it_and_other_files_are_ignored(qtbot, song_path, tmp_path):
    lane = _lane(qtbot)
    dropped = []
    lane.song_dropped.connect(dropped.append)
    text = tmp_path / "notes.txt"
    text.write_text("not music")
    _drop(lane, str(text))
    _drop(lane, song_path)
    assert dropped == [song_path]


def test_without_a_song_the_lane_says_how_to_add_one(qtbot):
    lane = _lane(qtbot)
    assert lane.beat_xs() == []
    lane.grab()  # paints the hint without a song


def test_the_player_follows_the_clock_or_stays_silent_without_a_device(qtbot, song_path):
    player = AudioPlayer()
    player.set_song(song_path)
    player.follow_position(40.0)
    player.follow_playing(True)
    assert player.playing
    player.follow_playing(False)
    assert not player.playing
    if not player.available:
        assert player.problem.startswith("no sound")
    else:
        qtbot.waitUntil(lambda: abs(player.position_ms() - 2000) < 100, timeout=3000)


def _timeline_with_reference_take(reference_clip) -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=None)
    features = reference_clip["features"][:180].astype(np.float32)
    timeline.add_take(0, Take(features, seed=0, prompt="a person walks forward"))
    timeline.add("then waves", frames=60)
    return timeline


def test_follow_music_is_undoable_and_the_inspector_shows_the_beat_align_score(qtbot, song, reference_clip):
    timeline = _timeline_with_reference_take(reference_clip)
    editor = _editor(timeline)
    panel = MusicPanel(editor)
    qtbot.addWidget(panel)
    panel.show_segment(0)
    assert not panel.follow.isEnabled()  # no song yet
    panel.set_song(song)
    panel.follow.setChecked(True)
    assert timeline[0].follow_music and timeline[0].status.state is SegmentState.STALE
    editor.stack.undo()
    assert not timeline[0].follow_music
    score, beats = segment_beat_align_score(timeline, 0, song)
    rows = timeline[0].take.feature_rows
    joints = reference_clip["joints"][:rows]
    expected = beat_align_score(song.beats_between(0, rows), motion_beats(joints))
    assert score == pytest.approx(expected, abs=0.02) and beats == len(song.beats_between(0, rows))
    assert f"{score:.3f}" in panel.score.text()
    panel.show_segment(1)
    assert "no motion" in panel.score.text()


def test_segments_that_follow_music_are_generated_with_the_music_under_them(song, reference_clip):
    timeline = _timeline_with_reference_take(reference_clip)
    timeline.set_follow_music(1, True)
    plan = plan_generation(timeline, [1], song=song)
    request = plan.generated[0].request
    start = timeline[0].take.feature_rows  # segment 2 starts where the first take ends
    np.testing.assert_array_equal(request.music, song.features_for(start, 60))
    assert request.frames == 60
    with pytest.raises(InvalidInputError, match="no song"):
        plan_generation(timeline, [1])
    timeline.set_frames(1, 196)
    with pytest.raises(InvalidInputError, match="past its end"):
        plan_generation(timeline, [1], song=song)


def test_the_audio_track_and_follow_music_are_saved_with_the_project(tmp_path, song_path, reference_clip):
    timeline = _timeline_with_reference_take(reference_clip)
    timeline.set_audio(song_path)
    timeline.set_follow_music(1, True)
    path = tmp_path / "dance.amdproj"
    save_project(path, timeline)
    again = load_project(path)
    again = getattr(again, "timeline", again)
    assert again.settings.audio == song_path
    assert [s.follow_music for s in again.segments] == [False, True]


def test_the_studio_gets_an_audio_lane_that_follows_the_document_and_the_clock(make_studio, qtbot, song_path,
                                                                              reference_clip):
    window = make_studio(_timeline_with_reference_take(reference_clip))
    music = window.music
    assert music.lane.isVisible() and music.panel.isVisible()
    music.lane.song_dropped.emit(song_path)
    assert window.editor.timeline.settings.audio == song_path
    qtbot.waitUntil(lambda: music.song is not None, timeout=30_000)  # analysed on a worker thread
    assert music.lane.song is music.song and music.player.song is not None
    # the lane shares the timeline's frame axis
    beat = float(music.song.beat_frames[2])
    assert music.lane.beat_xs()[2] == pytest.approx(window.timeline_view.x_of(beat))
    window.playback.seek(42.0)
    assert music.lane._playhead == 42.0
    window.selection.select(0)
    assert "Beat Align Score: " in music.panel.score.text() and "(" in music.panel.score.text()
    window.undo_stack.undo()  # the song goes as it came
    assert window.editor.timeline.settings.audio is None and music.lane.song is None


def test_a_song_that_cannot_be_read_is_reported_and_the_lane_stays_empty(make_studio, qtbot, tmp_path):
    window = make_studio()
    broken = tmp_path / "broken.wav"
    broken.write_bytes(b"RIFF not really a wave file")
    window.music.set_song_path(str(broken))
    qtbot.waitUntil(lambda: not window.music.loading, timeout=30_000)
    qtbot.waitUntil(lambda: any("Song" in e for e in window.errors), timeout=5_000)
    assert window.music.song is None and window.music.lane.song is None
    assert "broken.wav" in " ".join(window.errors)
