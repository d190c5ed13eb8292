"""Sound for the timeline's song, kept in step with the playback clock.

    player = AudioPlayer(parent)
    player.set_song(path)                               # None: no song, nothing plays
    driver.position_changed.connect(player.follow_position)
    driver.playing_changed.connect(player.follow_playing)

The playback clock stays the master (it drives the viewport): the player starts from the
clock's position, and while playing it is moved back only when it drifts by more than
`MAX_DRIFT_MS`, since seeking an audio stream on every tick would stutter. QtMultimedia's
player (a tenth of a second or more to start its backend) is made for the first song, not
with the window. Without an audio device (a headless machine, Xvfb) or without QtMultimedia's
backend, `available` is False once a song is set, `problem` says why, and the studio carries
on in silence.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject, QUrl

from amd_core.timeline import FPS

MAX_DRIFT_MS = 80


class AudioPlayer(QObject):
    def __init__(self, parent: QObject | None = None, fps: float = FPS):
        super().__init__(parent)
        self.fps = float(fps)
        self._player = None
        self._output = None
        self._song: Path | None = None
        self._playing = False
        self._started = False
        self._volume = 1.0
        self.problem = ""

    def _start(self) -> None:
        """QtMultimedia's player and output, once (for the first song)."""
        if self._started:
            return
        self._started = True
        try:
            from PySide6.QtMultimedia import QAudioOutput, QMediaDevices, QMediaPlayer
        except ImportError as error:  # the multimedia backend's libraries are missing
            self.problem = f"no sound: QtMultimedia cannot load ({error})"
            return
        if not QMediaDevices.audioOutputs():
            self.problem = "no sound: this machine has no audio output device"
        self._output = QAudioOutput(self)
        self._output.setVolume(self._volume)
        self._player = QMediaPlayer(self)
        self._player.setAudioOutput(self._output)

    @property
    def available(self) -> bool:
        """True when a song can be heard (a backend and an output device exist)."""
        return self._player is not None and not self.problem

    @property
    def song(self) -> Path | None:
        return self._song

    @property
    def playing(self) -> bool:
        return self._playing

    def set_song(self, path: str | Path | None) -> None:
        self._song = Path(path) if path is not None else None
        self._playing = False
        if self._song is not None:
            self._start()
        if self._player is None:
            return
        self._player.stop()
        self._player.setSource(QUrl.fromLocalFile(str(self._song)) if self._song else QUrl())

    def set_volume(self, volume: float) -> None:
        self._volume = max(0.0, min(1.0, float(volume)))
        if self._output is not None:
            self._output.setVolume(self._volume)

    def position_ms(self) -> int:
        return int(self._player.position()) if self._player is not None else 0

    def follow_playing(self, playing: bool) -> None:
        self._playing = bool(playing) and self._song is not None
        if self._player is None or self._song is None:
            return
        if self._playing:
            self._player.play()
        else:
            self._player.pause()

    def follow_position(self, frame: float) -> None:
        """Where the clock is (frames); the sound is moved there when it has drifted away."""
        if self._player is None or self._song is None:
            return
        target = int(round(frame / self.fps * 1000.0))
        if not self._playing or abs(self.position_ms() - target) > MAX_DRIFT_MS:
            self._player.setPosition(target)
