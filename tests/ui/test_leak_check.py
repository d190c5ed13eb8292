"""The leak check itself: it sees a window left open and a thread left running."""

from __future__ import annotations

from PySide6.QtCore import QThread
from PySide6.QtWidgets import QWidget

from studio_fixtures import leaks, widget_addresses


def test_the_leak_check_sees_open_windows_and_running_threads(qapp):
    before = widget_addresses()
    window = QWidget()
    window.show()
    thread = QThread()
    thread.setObjectName("forgotten")
    thread.start()
    try:
        widgets, threads = leaks(before)
        assert widgets == ["QWidget"] and "forgotten" in threads
    finally:
        thread.quit()
        thread.wait()
        window.close()
        window.deleteLater()
    assert leaks(before) == ([], [])
