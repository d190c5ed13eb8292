"""A virtual X server for the studio benchmarks, unless a display is already there."""

from __future__ import annotations

import os
import sys
from contextlib import contextmanager


@contextmanager
def a_display(width: int = 1600, height: int = 1000):
    """Within this block Qt has an X display (Xvfb started here when DISPLAY is unset)."""
    display = None
    if not os.environ.get("DISPLAY"):
        from pyvirtualdisplay import Display

        display = Display(size=(width, height), color_depth=24)
        display.start()
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb")
    try:
        yield
    finally:
        if display is not None:
            if "PySide6.QtWidgets" in sys.modules:  # Qt leaves before its X server, or it reports a broken connection
                from PySide6.QtWidgets import QApplication

                app = QApplication.instance()
                if app is not None:
                    app.shutdown()
            display.stop()
