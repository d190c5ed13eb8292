"""`amd-studio [PROJECT]`: the application's entry point."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from amd_core.project import default_autosave_folder, find_recoveries, load_project
from amd_core.resources import bundled_asset
from amd_core.timeline import Timeline

EXAMPLE_PROJECT = bundled_asset("examples", "first_steps.amdproj")
UNTRAINED_NAME = "untrained-default-small"


def keep_gpu_compiler_out() -> None:
    """Let torch load after the window's OpenGL view exists, on the worker thread.

    The studio samples on the CPU, where torch never needs triton (a GPU kernel compiler), but
    torch._dynamo (which text-encoder libraries such as transformers import) imports it when it is
    installed, and triton's bundled LLVM crashes the process once Mesa's software GL (llvmpipe,
    itself LLVM) is initialised. Marked absent, it is never loaded, so the window opens first
    and the model loads behind it. Costs nothing: it imports nothing.
    """
    sys.modules.setdefault("triton", None)  # `import triton` now raises ImportError


def leave_a_core_for_the_interface() -> None:
    """Hand the interpreter lock back to the GUI thread often.

    The worker thread's Python code between model calls holds the interpreter lock; a shorter
    switch interval hands it back to the GUI thread sooner. (The model's own thread count is
    set where it loads, on the worker: `amd_studio.ui.worker.checkpoint_loader`.)
    """
    sys.setswitchinterval(0.001)


def parse_args(argv: list[str] | None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="amd-studio", description="AMD Studio: a timeline of prompts -> 3D motion.")
    parser.add_argument("project", nargs="?", type=Path, help="an .amdproj file to open")
    parser.add_argument("--model", default="default",
                        help="checkpoint name (amd_core/assets/models/, user models folder) or folder; default: default")
    parser.add_argument("--steps", type=int, default=None, help="sampling steps (default: the model's own)")
    parser.add_argument("--autosave-dir", type=Path, default=None, help="where autosaves go")
    return parser.parse_args(argv)


def resolve_model(name: str) -> tuple[str, str | None]:
    """The checkpoint to load, and a note when the requested default is missing.

    Until a trained default is shipped, a freshly initialised checkpoint of the real
    architecture stands in (its motion is noise-like; the status bar says so).
    """
    from amd_core.checkpoint import find_checkpoint, user_models_dir
    from amd_core.errors import CheckpointError

    try:
        find_checkpoint(name)
        return name, None
    except CheckpointError:
        if name != "default":
            raise
    folder = user_models_dir() / UNTRAINED_NAME
    try:
        find_checkpoint(folder)
    except CheckpointError:
        from amd_core.checkpoint import create_untrained_checkpoint  # torch: only for this fallback

        folder.parent.mkdir(parents=True, exist_ok=True)
        create_untrained_checkpoint(folder)
    return str(folder), "No trained default model is installed: using untrained weights of the real architecture."


def initial_timeline(path: Path | None, notes: list[str] | None = None) -> tuple[Timeline, Path | None]:
    """The project to start with; what had to be left out of it is appended to `notes`."""
    if path is not None:
        return load_project(path, notes), path
    if EXAMPLE_PROJECT.exists():
        # The example is opened as a new, untitled project so it is never overwritten.
        return load_project(EXAMPLE_PROJECT, notes), None
    return Timeline(), None


def start(args: argparse.Namespace):
    """The main window for `args`, shown (the QApplication must exist); None when no model loads.

    A project that cannot be opened is reported and an empty, untitled project opens instead,
    so the studio is still there to open another one.
    """
    from PySide6.QtCore import QSettings
    from PySide6.QtWidgets import QMessageBox

    from amd_core.errors import AmdError
    from amd_studio.ui import dialogs
    from amd_studio.ui.main_window import MainWindow
    from amd_studio.ui.worker import GeneratorHolder, checkpoint_loader

    try:
        model, note = resolve_model(args.model)
    except AmdError as error:
        QMessageBox.critical(None, "AMD Studio", str(error))
        return None
    notes: list[str] = []
    problem = None
    try:
        timeline, path = initial_timeline(args.project, notes)
    except AmdError as error:
        problem, timeline, path = error, Timeline(), None
    if note:
        print(f"warning: {note}", file=sys.stderr)
    window = MainWindow(timeline, GeneratorHolder(checkpoint_loader(model, args.steps)), QSettings(),
                        args.autosave_dir or default_autosave_folder(), model_name=Path(model).name,
                        project_path=path, model_note=note)
    if path is not None:
        window.files.add_recent(path)
    window.show()  # the model loads behind it, once it has painted (MainWindow.first_painted)
    if problem is not None:
        dialogs.show_error(window, "Open project", problem)
    else:
        window.files.report_left_out("Open project", args.project or EXAMPLE_PROJECT, notes)
    offer_recovery(window)
    return window


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    keep_gpu_compiler_out()
    leave_a_core_for_the_interface()
    from PySide6.QtGui import QSurfaceFormat
    from PySide6.QtWidgets import QApplication

    from amd_studio.ui.viewport import gl_format

    QSurfaceFormat.setDefaultFormat(gl_format())
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setOrganizationName("AMD Studio")
    app.setApplicationName("AMD Studio")
    window = start(args)
    if window is None:
        return 2
    sys.excepthook = unexpected_error_handler(window, sys.excepthook)
    return app.exec()


def unexpected_error_handler(window, previous):
    """A bug must not cost work: autosave at once, tell the user, keep the studio running."""

    def handle(kind, error, trace):
        previous(kind, error, trace)  # the traceback still goes to the terminal, for a report
        if issubclass(kind, KeyboardInterrupt):
            return
        from amd_studio.ui import dialogs

        saved = None
        try:
            saved = window.files.autosave(force=True)
        except Exception:  # noqa: BLE001 - already handling an error; the message still shows
            pass
        where = f" Your work was autosaved to {saved}." if saved else ""
        dialogs.show_error(window, "Unexpected error",
                           f"{dialogs.describe(error)}\n\nThe studio keeps running.{where}")

    return handle


def offer_recovery(window) -> None:
    """After a crash, offer the newest autosave the crashed session left."""
    from PySide6.QtWidgets import QMessageBox

    recoveries = find_recoveries(window.files.autosave_folder)
    if not recoveries:
        return
    newest = recoveries[0]
    name = newest.original.name if newest.original else "an untitled project"
    answer = QMessageBox.question(
        window, "Recover unsaved work",
        f"AMD Studio did not close cleanly. Recover the autosave of {name}?",
        QMessageBox.StandardButton.Yes | QMessageBox.StandardButton.No,
    )
    if answer == QMessageBox.StandardButton.Yes:
        window.files.open_recovered(newest.autosave, newest.original)


if __name__ == "__main__":
    sys.exit(main())
