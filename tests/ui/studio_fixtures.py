"""Fixtures of the studio's tests: Qt on Xvfb, a real (tiny, untrained) model, leak checks."""

from __future__ import annotations

import gc
import os
from pathlib import Path

import pytest

from amd_studio.ui.app import keep_gpu_compiler_out

# At collection, before any test makes a GL context (these or the renderer's): triton's LLVM,
# loaded with the text encoder, crashes the process once Mesa's llvmpipe is initialised; the
# studio keeps it out, as its entry point does.
keep_gpu_compiler_out()

SAMPLING_STEPS = 4


@pytest.fixture(scope="session", autouse=True)
def qt_platform():
    """xcb on the virtual X server pytest-xvfb started, so the GL viewport runs for real;
    without a display, Qt's offscreen platform still runs everything but the GL view.

    A fixture, not module code: this conftest may be imported before pytest-xvfb starts.
    """
    os.environ.setdefault("QT_QPA_PLATFORM", "xcb" if os.environ.get("DISPLAY") else "offscreen")
    os.environ.setdefault("HF_HUB_OFFLINE", "1")


@pytest.fixture(scope="session")
def tiny_checkpoint(tmp_path_factory) -> Path:
    """A freshly initialised checkpoint of the real AMD architecture (the default preset)."""
    from amd_core.checkpoint import create_untrained_checkpoint

    folder = tmp_path_factory.mktemp("models") / "tiny-untrained"
    create_untrained_checkpoint(folder, seed=0)
    return folder


@pytest.fixture(scope="session")
def loaded_model(tiny_checkpoint):
    """The checkpoint loaded once per session (the text encoder takes seconds to load)."""
    import torch

    from amd_studio.ui.worker import checkpoint_loader

    torch.set_num_threads(1)  # the test machine's two cores are shared with the GUI thread
    return checkpoint_loader(str(tiny_checkpoint), SAMPLING_STEPS)()


def widget_addresses() -> set[int]:
    """The C++ addresses of today's top-level widgets (Python wrappers' ids get reused)."""
    import shiboken6
    from PySide6.QtWidgets import QApplication

    return {shiboken6.getCppPointer(widget)[0] for widget in QApplication.topLevelWidgets()}


def leaks(before: set[int]) -> tuple[list[str], list[str]]:
    """Names of visible top-level widgets not in `before`, and of QThreads still running."""
    import shiboken6

    from PySide6.QtCore import QCoreApplication, QEvent, QThread
    from PySide6.QtWidgets import QApplication

    for _ in range(3):
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
        QCoreApplication.processEvents()
    gc.collect()
    widgets = [type(w).__name__ for w in QApplication.topLevelWidgets()
               if shiboken6.getCppPointer(w)[0] not in before and w.isVisible()]
    threads = [t.objectName() or "QThread" for t in gc.get_objects()
               if issubclass(type(t), QThread) and t.isRunning()]
    return widgets, threads


@pytest.fixture
def no_leaks(qapp):
    """Fails the test when a window, widget or QThread it made is still alive afterwards."""
    before = widget_addresses()
    yield
    widgets, threads = leaks(before)
    assert not widgets, f"widgets left open after the test: {widgets}"
    assert not threads, f"threads left running after the test: {threads}"


@pytest.fixture
def make_studio(qtbot, no_leaks, loaded_model, tmp_path, monkeypatch):
    """Builds main windows on a given timeline; closes them (and joins their threads) after."""
    from PySide6.QtCore import QSettings

    from amd_core.timeline import Timeline
    from amd_studio.ui import dialogs, file_actions
    from amd_studio.ui.main_window import MainWindow
    from amd_studio.ui.worker import GeneratorHolder

    errors: list[str] = []
    # Message boxes would wait for a click: record what they would say instead.
    monkeypatch.setattr(dialogs, "show_error", lambda parent, title, error: errors.append(f"{title}: {error}"))
    monkeypatch.setattr(file_actions, "ask_save_changes", lambda parent: "discard")
    windows = []

    def make(timeline: Timeline | None = None, project_path: Path | None = None, holder=None,
             wait_for_plots: bool = True):
        settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
        window = MainWindow(
            timeline if timeline is not None else Timeline(),
            holder or GeneratorHolder(lambda: loaded_model),
            settings,
            tmp_path / "autosave",
            model_name=loaded_model.name,
            project_path=project_path,
        )
        window.errors = errors
        window.resize(1100, 720)
        with qtbot.waitExposed(window):
            window.show()
        with qtbot.waitActive(window):  # keyboard shortcuts go to the active window
            window.activateWindow()
        if wait_for_plots:  # built once the window has painted (or, without pyqtgraph, said why not)
            qtbot.waitUntil(lambda: window.plots.ready or window.plots.problem is not None, timeout=10_000)
        windows.append(window)
        return window

    yield make
    for window in windows:
        window.generation.shutdown()
        window.close()
        window.deleteLater()
