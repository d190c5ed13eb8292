"""Playback: a wall-clock-driven playhead with speed, loop modes and stepping.

`PlaybackClock` is the plain logic (testable without a timer); `PlaybackDriver` ticks it
from a QTimer with the elapsed wall time, so playback speed does not depend on how often
the timer fires or how long a frame took to draw.
"""

from __future__ import annotations

import enum
import time

from PySide6.QtCore import QObject, Qt, QTimer, Signal

from amd_core.errors import InvalidInputError
from amd_core.timeline import FPS

SPEEDS = (0.25, 0.5, 1.0, 1.5, 2.0)


class LoopMode(enum.Enum):
    OFF = "off"
    ALL = "all"
    SEGMENT = "segment"
    RANGE = "a-b"


class PlaybackClock:
    """Playhead position in (fractional) frames over a timeline of `length` frames."""

    def __init__(self, fps: float = FPS):
        self.fps = fps
        self.length = 0
        self.position = 0.0
        self.playing = False
        self.speed = 1.0
        self.loop = LoopMode.ALL
        self.range_a: float | None = None
        self.range_b: float | None = None
        # (start, end) frames of the segment under the playhead, for LoopMode.SEGMENT
        self.segment_span: tuple[int, int] | None = None

    @property
    def last_frame(self) -> float:
        return float(max(self.length - 1, 0))

    def set_length(self, length: int) -> None:
        self.length = max(int(length), 0)
        self.position = min(self.position, self.last_frame)

    def set_speed(self, speed: float) -> None:
        if not 0.25 <= speed <= 2.0:
            raise InvalidInputError(f"playback speed must lie in 0.25x..2x, got {speed}x")
        self.speed = float(speed)

    def seek(self, frame: float) -> float:
        self.position = float(min(max(frame, 0.0), self.last_frame))
        return self.position

    def step(self, frames: int) -> float:
        """Move by whole frames (Left/Right), landing on a frame even from between two."""
        base = round(self.position) if abs(self.position - round(self.position)) < 1e-6 else (
            int(self.position) if frames > 0 else int(self.position) + 1
        )
        return self.seek(base + frames)

    def loop_span(self) -> tuple[float, float]:
        if self.loop is LoopMode.SEGMENT and self.segment_span is not None:
            start, end = self.segment_span
            return float(start), float(max(end - 1, start))
        if self.loop is LoopMode.RANGE and self.range_a is not None and self.range_b is not None:
            low, high = sorted((self.range_a, self.range_b))
            return low, high
        return 0.0, self.last_frame

    def advance(self, seconds: float) -> float:
        """Play forward by `seconds` of wall time; stops at the end unless looping."""
        if not self.playing or self.length < 2:
            return self.position
        start, end = self.loop_span()
        position = self.position + seconds * self.fps * self.speed
        if self.loop is LoopMode.OFF:
            if position >= self.last_frame:
                position, self.playing = self.last_frame, False
        elif end > start:
            if self.position < start - 1e-6 or self.position > end + 1e-6:
                # started outside the loop range: enter it
                position = start if self.position > end else position
            elif position > end:
                position = start + (position - end) % (end - start)
        else:
            position = start
        self.position = float(min(max(position, 0.0), self.last_frame))
        return self.position


class PlaybackDriver(QObject):
    """Ticks a `PlaybackClock` from the wall clock and tells the views where the playhead is."""

    position_changed = Signal(float)
    playing_changed = Signal(bool)

    def __init__(self, parent: QObject | None = None, interval_ms: int = 8):
        super().__init__(parent)
        self.clock = PlaybackClock()
        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self._tick)
        self._last = time.perf_counter()

    @property
    def position(self) -> float:
        return self.clock.position

    @property
    def playing(self) -> bool:
        return self.clock.playing

    def set_length(self, length: int) -> None:
        before = self.clock.position
        self.clock.set_length(length)
        if self.clock.position != before:
            self.position_changed.emit(self.clock.position)

    def play(self) -> None:
        if self.clock.length < 2 or self.clock.playing:
            return
        if self.clock.loop is LoopMode.OFF and self.clock.position >= self.clock.last_frame:
            self.clock.seek(0.0)
        self.clock.playing = True
        self._last = time.perf_counter()
        self._timer.start()
        self.playing_changed.emit(True)

    def pause(self) -> None:
        if not self.clock.playing:
            return
        self.clock.playing = False
        self._timer.stop()
        self.playing_changed.emit(False)

    def toggle(self) -> None:
        self.pause() if self.clock.playing else self.play()

    def seek(self, frame: float) -> None:
        self.position_changed.emit(self.clock.seek(frame))

    def step(self, frames: int) -> None:
        self.pause()
        self.position_changed.emit(self.clock.step(frames))

    def _tick(self) -> None:
        now = time.perf_counter()
        elapsed, self._last = now - self._last, now
        self.position_changed.emit(self.clock.advance(elapsed))
        if not self.clock.playing:
            self._timer.stop()
            self.playing_changed.emit(False)
