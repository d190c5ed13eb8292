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
from amd_studio.ui.generation_plan import song_start_frame
from amd_studio.ui.music_panel import MusicPanel


def analyse_song(path: str, token: int) -> tuple[int, str, SongAnalysis | None, str]:
    """Read and analyse one song (on a worker thread): (token, path, analysis or None, problem)."""
    try:
        return token, path, SongAnalysis.load(path), ""
    except AmdError as error:
        return token, path, None, str(error)
    except Exception as error:  # noqa: BLE001 - a decoder failing in an unforeseen way
        return token, path, None, f"{type(error).__name__}: {error}"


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
        # The analysis in flight (superqt's worker) and its token: a newer song, an undo or an
        # opened project abandons it without waiting (librosa cannot be interrupted), and
        # its late result, carrying an old token, is dropped.
        self._analysis = None
        self._token = 0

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
        return self._analysis is not None

    def shutdown(self) -> None:
        """Abandon the analysis in flight: never waited for on the interface thread."""
        self._token += 1
        self._analysis = None

    def _load(self, path: str | None) -> None:
        self._song_path = path
        self._show(None)
        self.shutdown()
        if path is None:
            return
        self.window.statusBar().showMessage(f"Analysing the song {path}…", 5000)
        from superqt.utils import create_worker  # a one-off call with a result: superqt's worker fits

        # a bound slot of this QObject: the result arrives queued, on the GUI thread
        self._analysis = create_worker(analyse_song, path, self._token, _start_thread=False)
        self._analysis.returned.connect(self._on_analysed)
        self._analysis.start()

    def _on_analysed(self, result: tuple[int, str, SongAnalysis | None, str]) -> None:
        token, path, song, problem = result
        if token != self._token:
            return  # replaced, undone or another project opened meanwhile
        self._analysis = None
        if song is not None:
            self._show(song)
        else:
            self._on_failed(path, problem)

    def _on_failed(self, path: str, message: str) -> None:
        if path == self._song_path:
            self.window.report_error("Song", message)

    def _show(self, song: SongAnalysis | None) -> None:
        self.song = song
        self.lane.set_song(song)
        self.panel.set_song(song)
        self.player.set_song(song.path if song is not None else None)
        if song is not None and self.player.problem:  # known once there is a song to play
            self.window.statusBar().showMessage(self.player.problem, 5000)

    def _scrub(self, frame: float) -> None:
        self.window.playback.pause()
        self.window.playback.seek(frame)

    def _on_position(self, frame: float) -> None:
        self.lane.set_playhead(frame)
        self.player.follow_position(frame - self.lane.start_frame)

    def _move_song(self, frame: float, token: object) -> None:
        """The lane's drag: the song starts `frame` frames into the timeline (one undo step per drag)."""
        self.window.editor.set_audio_offset(frame / self._timeline.settings.fps, merge=token)
