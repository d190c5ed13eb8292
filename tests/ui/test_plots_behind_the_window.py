"""The plots panel is prepared behind the window once it has painted: pyqtgraph is imported on
a thread of its own and the graphs are made a piece per turn of the event loop, so the window
keeps answering meanwhile. Behaviour only: the timings are measured by
benchmarks/bench_studio_launch.py."""

from __future__ import annotations

import importlib
import sys
import threading

import pytest
from PySide6.QtCore import QTimer

from amd_studio.ui.plots import MotionPlots


@pytest.fixture
def held_import(monkeypatch):
    """pyqtgraph's import waits until released, as a first import on a busy machine takes its
    time; records on which threads it was imported."""
    started, release, threads = threading.Event(), threading.Event(), []
    real = importlib.import_module

    def import_module(name, *args, **kwargs):
        if name == "pyqtgraph":
            threads.append(threading.current_thread())
            started.set()
            release.wait(30)
        return real(name, *args, **kwargs)

    monkeypatch.setattr(importlib, "import_module", import_module)
    yield started, release, threads
    release.set()


def plots_made(plots: MotionPlots) -> int:
    """How many of the three plots exist yet (-1: not even the graphics view)."""
    graphics = getattr(plots, "graphics", None)
    return -1 if graphics is None else len(graphics.ci.items)


def test_the_graphs_are_made_a_piece_at_a_time_with_the_event_loop_running_in_between(qtbot):
    plots = MotionPlots()
    qtbot.addWidget(plots)
    plots.resize(900, 300)
    with qtbot.waitExposed(plots):
        plots.show()
    seen = []  # what the panel had made at each turn of the event loop
    turns = QTimer()
    turns.setInterval(0)
    turns.timeout.connect(lambda: seen.append(plots_made(plots)))
    turns.start()
    plots.build()
    assert not plots.ready and plots.placeholder.isVisible()  # build returned at once
    qtbot.waitUntil(lambda: plots.ready, timeout=10_000)
    turns.stop()
    # the timer fired before the graphics view existed and after each plot was added: between
    # any two pieces, input and repaints were handled
    assert {-1, 0, 1, 2, 3} <= set(seen)
    assert plots.graphics.isVisible() and plots.placeholder is None


def test_pyqtgraph_is_imported_off_the_interface_thread_which_goes_on_answering(make_studio, qtbot,
                                                                                held_import):
    started, release, threads = held_import
    window = make_studio(wait_for_plots=False)
    qtbot.waitUntil(started.is_set, timeout=10_000)
    assert threads and all(thread is not threading.main_thread() for thread in threads)
    # while it imports, the window takes edits and the plots keep what they are given
    window.timeline_view.setFocus()
    window.actions_by_name["add_segment"].trigger()
    assert len(window.editor.timeline) == 1
    assert not window.plots.ready and window.plots.placeholder.text() == "Drawing the plots…"
    release.set()
    qtbot.waitUntil(lambda: window.plots.ready, timeout=10_000)
    assert len(window.plots._height_curve.getData()[0]) == window.motion.frames > 0


def test_closing_the_window_while_pyqtgraph_is_imported_leaves_no_thread_and_no_error(make_studio, qtbot,
                                                                                       held_import):
    started, release, threads = held_import
    window = make_studio(wait_for_plots=False)
    qtbot.waitUntil(started.is_set, timeout=10_000)
    window.close()
    release.set()  # the import ends after the window has gone
    for thread in threads:
        thread.join(30)
        assert not thread.is_alive()
    qtbot.wait(100)  # the panel would look at the finished import by now: nothing more is made
    assert not window.plots.ready and window.plots.placeholder is not None


def test_without_pyqtgraph_the_studio_opens_says_why_there_are_no_plots_and_loads_its_model(
        make_studio, qtbot, monkeypatch):
    monkeypatch.setitem(sys.modules, "pyqtgraph", None)  # `import pyqtgraph` raises ImportError
    window = make_studio()
    assert window.isVisible() and not window.plots.ready
    assert "pyqtgraph could not be loaded" in window.plots.placeholder.text()
    assert window.plots.placeholder.isVisible()
    qtbot.waitUntil(lambda: window.loaded_model is not None, timeout=60_000)
    window.actions_by_name["add_segment"].trigger()  # the rest of the studio works without plots
    window.playback.seek(10)
    assert len(window.editor.timeline) == 1 and not window.errors
