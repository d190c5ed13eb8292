"""The audio lane under the timeline: the song's waveform, its beat grid and the playhead.

It shares the timeline view's frame axis (`frame_to_x` / `x_to_frame` of the view it is given),
so a beat line sits exactly above the motion frame it falls on. A click or drag scrubs like
the ruler does; Shift+drag (or a drag on the song's name strip at the top) slides the song along
the timeline, so it starts at an offset (`song_moved`: the new start frame and a token that is
the same for the whole drag, one undo step); dropping an audio file on the lane asks for it to
become the song.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from PySide6.QtCore import QPointF, QRectF, QSize, Qt, Signal
from PySide6.QtGui import QColor, QMouseEvent, QPainter, QPen
from PySide6.QtWidgets import QSizePolicy, QWidget

from amd_core.audio.loading import SUPPORTED_SUFFIXES
from amd_core.audio.track import SongAnalysis

LANE_HEIGHT = 56
WAVE_COLOUR = QColor(90, 170, 220)
BEAT_COLOUR = QColor(240, 200, 80, 150)
DOWNBEAT_COLOUR = QColor(250, 220, 110, 230)
PLAYHEAD_COLOUR = QColor(255, 255, 255)
BACKGROUND = QColor(34, 34, 40)
EMPTY_TEXT = "No song: drop an audio file here (WAV, FLAC, OGG, MP3)"
HANDLE_HEIGHT = 18  # the name strip at the top: dragging it slides the song


class AudioLane(QWidget):
    """Draws a `SongAnalysis` on the frame axis given by `frame_to_x` and `x_to_frame`."""

    seek_requested = Signal(float)
    song_dropped = Signal(str)
    song_moved = Signal(float, object)  # the song's new start frame on the timeline, the drag's token

    def __init__(self, frame_to_x: Callable[[float], float], x_to_frame: Callable[[float], float],
                 parent: QWidget | None = None):
        super().__init__(parent)
        self._frame_to_x = frame_to_x
        self._x_to_frame = x_to_frame
        self._song: SongAnalysis | None = None
        self._playhead = 0.0
        self._start_frame = 0.0  # where the song starts on the timeline
        self._drag: tuple[float, float, object] | None = None  # (press frame, start frame then, token)
        self._envelope: tuple[int, np.ndarray, np.ndarray] | None = None  # (bins, lows, highs)
        self.setAcceptDrops(True)
        self.setMinimumHeight(LANE_HEIGHT)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setToolTip("The song: waveform and beats. Click to scrub; Shift+drag (or drag its name) to move "
                        "the song along the timeline; drop an audio file to replace it.")

    def sizeHint(self) -> QSize:
        return QSize(600, LANE_HEIGHT)

    @property
    def song(self) -> SongAnalysis | None:
        return self._song

    def set_song(self, song: SongAnalysis | None) -> None:
        self._song = song
        self._envelope = None
        self.update()

    @property
    def start_frame(self) -> float:
        return self._start_frame

    def set_start_frame(self, frame: float) -> None:
        """Where the song starts on the timeline (frames; negative: its beginning is before frame 0)."""
        if frame != self._start_frame:
            self._start_frame = float(frame)
            self.update()

    def set_playhead(self, frame: float) -> None:
        if frame != self._playhead:
            self._playhead = float(frame)
            self.update()

    # ----- geometry shared with the timeline
    def beat_xs(self) -> list[float]:
        """x of every beat line, left to right (what paintEvent draws)."""
        if self._song is None:
            return []
        return [self._frame_to_x(float(b) + self._start_frame) for b in self._song.beat_frames]

    def _waveform(self, bins: int) -> tuple[np.ndarray, np.ndarray]:
        # Recomputed only when the lane's width in pixels changes.
        if self._envelope is None or self._envelope[0] != bins:
            lows, highs = self._song.envelope(bins)
            self._envelope = (bins, lows, highs)
        return self._envelope[1], self._envelope[2]

    # ----- input
    def mousePressEvent(self, event: QMouseEvent) -> None:
        if event.button() != Qt.MouseButton.LeftButton:
            return
        moving = (event.modifiers() & Qt.KeyboardModifier.ShiftModifier) or event.position().y() < HANDLE_HEIGHT
        if self._song is not None and moving:
            self._drag = (self._x_to_frame(event.position().x()), self._start_frame, object())
            self.setCursor(Qt.CursorShape.SizeHorCursor)
            return
        self.seek_requested.emit(max(0.0, self._x_to_frame(event.position().x())))

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if not event.buttons() & Qt.MouseButton.LeftButton:
            return
        if self._drag is not None:
            pressed, start, token = self._drag
            moved = round(start + self._x_to_frame(event.position().x()) - pressed)
            if moved != self._start_frame:
                self.song_moved.emit(float(moved), token)
            return
        self.seek_requested.emit(max(0.0, self._x_to_frame(event.position().x())))

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        if self._drag is not None and event.button() == Qt.MouseButton.LeftButton:
            self._drag = None
            self.unsetCursor()

    @staticmethod
    def _audio_path(event) -> str | None:
        urls = event.mimeData().urls() if event.mimeData().hasUrls() else []
        for url in urls:
            path = url.toLocalFile()
            if path and Path(path).suffix.lower() in SUPPORTED_SUFFIXES:
                return path
        return None

    def dragEnterEvent(self, event) -> None:
        if self._audio_path(event):
            event.acceptProposedAction()

    def dropEvent(self, event) -> None:
        path = self._audio_path(event)
        if path:
            event.acceptProposedAction()
            self.song_dropped.emit(path)

    # ----- drawing
    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.fillRect(self.rect(), BACKGROUND)
        if self._song is None:
            painter.setPen(QColor(150, 150, 160))
            painter.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, EMPTY_TEXT)
            painter.end()
            return
        middle, half = self.height() / 2.0, self.height() / 2.0 - 4
        x0 = self._frame_to_x(self._start_frame)
        x1 = self._frame_to_x(self._start_frame + float(self._song.frames))
        bins = max(1, int(x1 - x0))
        lows, highs = self._waveform(bins)
        painter.setPen(QPen(WAVE_COLOUR, 1))
        for k in range(bins):
            x = x0 + k + 0.5
            if x < 0 or x > self.width():
                continue
            painter.drawLine(QPointF(x, middle - highs[k] * half), QPointF(x, middle - lows[k] * half))
        for index, x in enumerate(self.beat_xs()):
            painter.setPen(QPen(DOWNBEAT_COLOUR if index % 4 == 0 else BEAT_COLOUR, 2 if index % 4 == 0 else 1))
            painter.drawLine(QPointF(x, 2), QPointF(x, self.height() - 2))
        painter.setPen(QColor(210, 210, 220))
        name = Path(self._song.path).name if self._song.path else "song"
        offset = f"  starts at {self._start_frame / self._song.fps:+.2f} s" if self._start_frame else ""
        painter.drawText(QRectF(6, 2, self.width() - 12, 16), Qt.AlignmentFlag.AlignLeft,
                         f"{name}  {self._song.tempo_bpm:.0f} bpm  {len(self._song.beat_frames)} beats{offset}")
        x = self._frame_to_x(self._playhead)
        painter.setPen(QPen(PLAYHEAD_COLOUR, 2))
        painter.drawLine(QPointF(x, 0), QPointF(x, self.height()))
        painter.end()
