"""Work done on the GUI thread a piece at a time, with the event loop running in between.

The work is a generator: each `yield` ends a piece, and the next piece runs once the events
that came meanwhile (a click, a key, a repaint) have been handled, so none of them waits for
more than one piece. A piece that waits for a thread (`on_a_thread`) yields a number of
milliseconds instead: the next piece then comes that much later, so that the waiting costs
the GUI thread a few microseconds a look instead of spinning.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from concurrent.futures import Future
from typing import Any

from PySide6.QtCore import QObject, QTimer, Signal

from amd_studio.ui.worker import yield_to_the_interface


class Piecewise(QObject):
    finished = Signal()  # the last piece is done (not emitted when stopped)

    def __init__(self, work: Iterator[int | None], parent: QObject):
        super().__init__(parent)
        self._work: Iterator[int | None] | None = work
        self._timer = QTimer(self)  # a child: a deleted parent leaves nothing to fire
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._next_piece)

    @property
    def running(self) -> bool:
        return self._work is not None

    def start(self) -> None:
        self._timer.start(0)

    def stop(self) -> None:
        """Make no more pieces (a thread a piece waits for ends by itself, its outcome unused)."""
        self._timer.stop()
        self._work = None

    def _next_piece(self) -> None:
        if self._work is None:
            return
        try:
            wait_ms = next(self._work)
        except StopIteration:
            self._work = None
            self.finished.emit()
            return
        self._timer.start(wait_ms or 0)


def on_a_thread(function: Callable[[], Any], name: str) -> Future:
    """`function()` on a Python thread of its own; its result or error in the returned future.

    The thread touches no Qt object (the GUI thread looks at the future), so a widget closed
    or deleted meanwhile has nothing to race with; and it is not a daemon, so an interpreter
    exiting meanwhile waits for it instead of tearing it down halfway through an import.
    """
    outcome: Future = Future()

    def run() -> None:
        yield_to_the_interface()  # the GUI thread is scheduled first when both want a core
        try:
            outcome.set_result(function())
        except BaseException as error:  # noqa: BLE001 - handed over in the future
            outcome.set_exception(error)

    threading.Thread(target=run, name=name).start()
    return outcome
