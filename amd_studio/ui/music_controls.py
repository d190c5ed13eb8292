"""The studio's music: the audio lane, the player and the inspector's music panel, wired to a window.

    window.music = MusicControls(window)

Adds the audio lane under the timeline (same frame axis), the music panel to the inspector, a
Music menu (add or remove the song), and keeps them in step with the document (the song is the
timeline's audio track, `Settings.audio`), the selection and the playback clock. The song is
analysed when it is set or the document is replaced; a song that cannot be read is reported
and the lane stays empty.
"""

from __future__ import annotations

from PySide6.QtCore import QObject
from PySide6.QtWidgets import QFileDialog

from amd_core.audio.loading import SUPPORTED_SUFFIXES
from amd_core.audio.track import SongAnalysis
from amd_core.errors import AmdError
from amd_studio.ui.audio_lane import AudioLane
from amd_studio.ui.audio_player import AudioPlayer
from amd_studio.ui.music_panel import MusicPanel


class MusicControls(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        view = window.timeline_view
        self.lane = AudioLane(view.x_of, view.frame_at)
        view.parentWidget().layout().addWidget(self.lane)
        self.player = AudioPlayer(self)
        self.panel = MusicPanel(window.editor)
        window.inspector.layout().addWidget(self.panel)
        self.lane.show()  # children added to a window already on screen start hidden
        self.panel.show()
        self.song: SongAnalysis | None = None
        self._song_path: str | None = None
        self._timeline = None

        menu = window.menuBar().addMenu("&Music")
        menu.addAction("Add &song…", self.choose_song)
        menu.addAction("&Remove song", lambda: window.editor.set_audio(None))

        self.lane.song_dropped.connect(self.set_song_path)
        self.lane.seek_requested.connect(self._scrub)
        window.playback.position_changed.connect(self._on_position)
        window.playback.playing_changed.connect(self.player.follow_playing)
        window.selection.changed.connect(lambda: self.panel.show_segment(window.selection.index))
        self.panel.show_segment(window.selection.index)
        self.bind_timeline()
        if self.player.problem:
            window.statusBar().showMessage(self.player.problem, 5000)

    def bind_timeline(self) -> None:
        """Follow `window.editor.timeline` (again after the document was replaced)."""
        if self._timeline is not None:
            self._timeline.changed.disconnect(self._on_changed)
        self._timeline = self.window.editor.timeline
        self._timeline.changed.connect(self._on_changed)
        self._on_changed()

    def choose_song(self) -> None:
        pattern = " ".join(f"*{suffix}" for suffix in SUPPORTED_SUFFIXES)
        path, _ = QFileDialog.getOpenFileName(self.window, "Add a song", "", f"Audio ({pattern})")
        if path:
            self.set_song_path(path)

    def set_song_path(self, path: str | None) -> None:
        """Make `path` the timeline's song (undoable); the lane and player follow the document."""
        self.window.editor.set_audio(path)

    def _on_changed(self) -> None:
        if self.window.editor.timeline is not self._timeline:
            self.bind_timeline()
            return
        path = self._timeline.settings.audio
        if path != self._song_path:
            self._load(path)
        self.lane.update()
        self.panel.refresh()

    def _load(self, path: str | None) -> None:
        self._song_path = path
        song = None
        if path is not None:
            try:
                song = SongAnalysis.load(path)
            except AmdError as error:
                self.window.report_error("Song", str(error))
        self.song = song
        self.lane.set_song(song)
        self.panel.set_song(song)
        self.player.set_song(path if song is not None else None)

    def _scrub(self, frame: float) -> None:
        self.window.playback.pause()
        self.window.playback.seek(frame)

    def _on_position(self, frame: float) -> None:
        self.lane.set_playhead(frame)
        self.player.follow_position(frame)
