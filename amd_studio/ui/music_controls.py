"""The studio's music: the audio lane, the player and the inspector's music panel, wired to a window.

    window.music = MusicControls(window)

Adds the audio lane under the timeline (same frame axis), the music panel to the inspector, a
Music menu (add or remove the song), and keeps them in step with the document (the song is the
timeline's audio track, `Settings.audio`), the selection and the playback clock. The song is
analysed when it is set or the document is replaced; a song that cannot be read is reported
and the lane stays empty.
"""

from __future__ import annotations

from PySide6.QtCore import QObject, Signal, Slot
from PySide6.QtWidgets import QFileDialog

from amd_core.audio.loading import SUPPORTED_SUFFIXES
from amd_core.audio.track import SongAnalysis
from amd_core.errors import AmdError
from amd_studio.ui.audio_lane import AudioLane
from amd_studio.ui.audio_player import AudioPlayer
from amd_studio.ui.generation_plan import song_start_frame
from amd_studio.ui.music_panel import MusicPanel
from amd_studio.ui.worker import WorkerThread


class SongLoader(QObject):
    """Reads and analyses one song off the GUI thread; reports by queued signals."""

    loaded = Signal(str, object)  # path, SongAnalysis
    failed = Signal(str, str)  # path, message
    finished = Signal(bool)

    def __init__(self, path: str):
        super().__init__()
        self.path = path

    def cancel(self) -> None:
        """Nothing to interrupt inside librosa: the result of a replaced song is ignored."""

    @Slot()
    def run(self) -> None:
        try:
            self.loaded.emit(self.path, SongAnalysis.load(self.path))
        except AmdError as error:
            self.failed.emit(self.path, str(error))
        except Exception as error:  # noqa: BLE001 - a decoder failing in an unforeseen way
            self.failed.emit(self.path, f"{type(error).__name__}: {error}")
        finally:
            self.finished.emit(False)


class MusicControls(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        view = window.timeline_view
        self.lane = AudioLane(view.x_of, view.frame_at)
        view.view_changed.connect(self.lane.update)  # zoomed or scrolled: the beats move with the blocks
        view.parentWidget().layout().addWidget(self.lane)
        self.player = AudioPlayer(self)
        self.panel = MusicPanel(window.editor)
        self.panel.set_model(getattr(window, "model_name", "default"))
        window.inspector.layout().addWidget(self.panel)
        self.lane.show()  # children added to a window already on screen start hidden
        self.panel.show()
        self.song: SongAnalysis | None = None
        self._song_path: str | None = None
        self._timeline = None
        self._loading: WorkerThread | None = None

        menu = window.menuBar().addMenu("&Music")
        menu.addAction("Add &song…", self.choose_song)
        menu.addAction("&Remove song", lambda: window.editor.set_audio(None))

        self.lane.song_dropped.connect(self.set_song_path)
        self.lane.song_moved.connect(self._move_song)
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
        self.lane.set_start_frame(song_start_frame(self._timeline))
        path = self._timeline.settings.audio
        if path != self._song_path:
            self._load(path)
        self.lane.update()
        self.panel.refresh()

    @property
    def loading(self) -> bool:
        return self._loading is not None and self._loading.running

    def shutdown(self) -> None:
        if self._loading is not None:
            self._loading.stop()
            self._loading = None

    def _load(self, path: str | None) -> None:
        self._song_path = path
        self._show(None)
        self.shutdown()
        if path is None:
            return
        self.window.statusBar().showMessage(f"Analysing the song {path}…", 5000)
        loader = SongLoader(path)
        loader.loaded.connect(self._on_loaded)
        loader.failed.connect(self._on_failed)
        self._loading = WorkerThread(loader, self)
        self._loading.thread.setObjectName("song analysis")
        self._loading.start()

    def _on_loaded(self, path: str, song: SongAnalysis) -> None:
        if path == self._song_path:  # not replaced while it was being analysed
            self._show(song)

    def _on_failed(self, path: str, message: str) -> None:
        if path == self._song_path:
            self.window.report_error("Song", message)

    def _show(self, song: SongAnalysis | None) -> None:
        self.song = song
        self.lane.set_song(song)
        self.panel.set_song(song)
        self.player.set_song(song.path if song is not None else None)

    def _scrub(self, frame: float) -> None:
        self.window.playback.pause()
        self.window.playback.seek(frame)

    def _on_position(self, frame: float) -> None:
        self.lane.set_playhead(frame)
        self.player.follow_position(frame - self.lane.start_frame)

    def _move_song(self, frame: float, token: object) -> None:
        """The lane's drag: the song starts `frame` frames into the timeline (one undo step per drag)."""
        self.window.editor.set_audio_offset(frame / self._timeline.settings.fps, merge=token)
