"""Heavy imports the window needs once it is on screen (pyqtgraph: about half a second of
Python; superqt: a tenth), made behind it.

PySide6 creates its classes on first use, and creating them on two threads at once crashes
it; such libraries touch every class of PySide6's main modules when imported. So those classes
are created first on the GUI thread, a few milliseconds per turn of its event loop, and only
then are the libraries imported on a thread of their own: what is left is Python code, which the
GUI thread (with the studio's short switch interval) runs in between.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Iterator
from types import ModuleType

from amd_studio.ui.piecewise import on_a_thread

# what pyqtgraph and superqt's qtpy import; a module that is missing they do without
QT_MODULES = ("PySide6.QtCore", "PySide6.QtGui", "PySide6.QtWidgets", "PySide6.QtOpenGL", "PySide6.QtSvg",
              "PySide6.QtOpenGLWidgets", "PySide6.QtTest")
PIECE_SECONDS = 0.004  # of class creation per turn of the event loop
WAIT_MS = 10  # between two looks at the import thread


def create_qt_classes(modules=QT_MODULES) -> Iterator[None]:
    """Every class of `modules` created, a few milliseconds' worth per `next`."""
    started = time.perf_counter()
    for name in modules:
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        for attribute in dir(module):
            getattr(module, attribute)  # creates the class on first access
            if time.perf_counter() - started > PIECE_SECONDS:
                yield
                started = time.perf_counter()


def import_behind(names: tuple[str, ...]) -> Iterator[int | None]:
    """A `Piecewise` generator returning the modules `names`, or raising why one failed to import."""
    yield from create_qt_classes()
    outcome = on_a_thread(lambda: [importlib.import_module(name) for name in names],
                          name="import " + ", ".join(names))
    while not outcome.done():
        yield WAIT_MS
    modules: list[ModuleType] = outcome.result()
    return modules
