"""The README's screenshot: the studio on the example timeline, generated, under Xvfb.

    .venv/bin/python scripts/screenshot.py [--out docs/screenshot.png] [--model default]
                                           [--clip SOME.bvh] [--frame 150]

Starts a virtual X server (unless a display exists), opens the example timeline, optionally
puts a real BVH clip in front of it as a locked segment, generates every other segment with
the model, moves the playhead and saves a picture of the whole window.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> int:
    parser = argparse.ArgumentParser(description="Take the README screenshot of AMD Studio.")
    parser.add_argument("--out", type=Path, default=REPO / "docs" / "screenshot.png")
    parser.add_argument("--model", default="default")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--clip", type=Path, default=None, help="a BVH clip to start the timeline with")
    parser.add_argument("--frame", type=float, default=None, help="playhead frame (default: middle of segment 2)")
    parser.add_argument("--size", default="1440x960")
    args = parser.parse_args()
    width, height = (int(n) for n in args.size.split("x"))

    display = None
    if not os.environ.get("DISPLAY"):
        from pyvirtualdisplay import Display

        display = Display(size=(width + 100, height + 100), color_depth=24)
        display.start()
    os.environ["QT_QPA_PLATFORM"] = "xcb"
    try:
        return shoot(args, width, height)
    finally:
        from PySide6.QtWidgets import QApplication

        app = QApplication.instance()
        if app is not None:
            app.shutdown()  # before the X server goes, or Qt reports a broken connection
        if display is not None:
            display.stop()


def shoot(args, width: int, height: int) -> int:
    import tempfile

    from PySide6.QtCore import QEventLoop, QSettings, QTimer
    from PySide6.QtGui import QSurfaceFormat
    from PySide6.QtWidgets import QApplication

    from amd_core.project import load_project
    from amd_studio.ui.app import EXAMPLE_PROJECT, keep_gpu_compiler_out, resolve_model
    from amd_studio.ui.main_window import MainWindow
    from amd_studio.ui.viewport import gl_format
    from amd_studio.ui.worker import GeneratorHolder, checkpoint_loader

    keep_gpu_compiler_out()
    QSurfaceFormat.setDefaultFormat(gl_format())
    app = QApplication.instance() or QApplication(sys.argv[:1])

    def wait(milliseconds: int) -> None:
        loop = QEventLoop()
        QTimer.singleShot(milliseconds, loop.quit)
        loop.exec()

    model, note = resolve_model(args.model)
    if note:
        print(note)
    scratch = Path(tempfile.mkdtemp())
    window = MainWindow(load_project(EXAMPLE_PROJECT), GeneratorHolder(checkpoint_loader(model, args.steps)),
                        QSettings(str(scratch / "settings.ini"), QSettings.Format.IniFormat), scratch / "autosave",
                        model_name=Path(model).name)
    window.resize(width, height)
    window.show()
    wait(500)
    if args.clip is not None:
        window.selection.select(None)
        window.files.import_bvh(args.clip)
        window.editor.move(len(window.editor.timeline) - 1, 0)
    loop = QEventLoop()
    window.generation.busy_changed.connect(lambda busy: None if busy else loop.quit())
    window.generation.generate_all()
    loop.exec()
    if getattr(window, "errors", None):
        print("\n".join(window.errors), file=sys.stderr)
    timeline = window.editor.timeline
    second = 1 if len(timeline) > 1 else 0
    frame = args.frame
    if frame is None:
        frame = timeline.start_frames()[second] + timeline[second].display_frames / 2
    window.selection.select(timeline.segment_at_frame(frame))
    window.playback.seek(frame)
    window.viewport.reset_view()
    wait(1500)  # let the camera settle on the character
    args.out.parent.mkdir(parents=True, exist_ok=True)
    # from the screen: the 3D view is a GL window of its own, which a widget grab leaves out
    window.screen().grabWindow(window.winId()).save(str(args.out))
    print(f"wrote {args.out}")
    window.undo_stack.setClean()
    window.close()
    return 0


if __name__ == "__main__":
    sys.exit(main())
