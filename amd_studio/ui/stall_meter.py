"""Measures how long the GUI thread goes without processing events (its longest stall).

A QTimer fires every `interval_ms`; any gap between two ticks beyond the interval is time
the event loop was busy elsewhere. The studio shows the longest stall seen while generating.
"""

from __future__ import annotations

import time

from collections.abc import Callable

from PySide6.QtCore import QObject, Qt, QTimer


class StallMeter(QObject):
    def __init__(self, parent: QObject | None = None, interval_ms: int = 5,
                 clock: Callable[[], float] = time.perf_counter):
        super().__init__(parent)
        self.interval = interval_ms / 1000.0
        self.clock = clock  # time.time where the moments are compared across processes
        self._timer = QTimer(self)
        self._timer.setTimerType(Qt.TimerType.PreciseTimer)
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self._tick)
        self._last = 0.0
        self.longest = 0.0  # seconds
        self.ticks = 0
        self.stalls: list[float] = []  # every gap beyond the interval, for percentiles
        self.tick_times: list[float] = []  # when each of them ended, on `clock`

    @property
    def running(self) -> bool:
        return self._timer.isActive()

    def start(self) -> None:
        self.longest, self.ticks, self.stalls, self.tick_times = 0.0, 0, [], []
        self._last = self.clock()
        self._timer.start()

    def stop(self) -> float:
        """Stops measuring and returns the longest stall in seconds."""
        self._timer.stop()
        return self.longest

    def _tick(self) -> None:
        now = self.clock()
        stall = now - self._last - self.interval
        self.longest = max(self.longest, stall)
        self.stalls.append(stall)
        self.tick_times.append(now)
        self._last = now
        self.ticks += 1
