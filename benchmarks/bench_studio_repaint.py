"""What a repaint of the studio's widgets costs the GUI thread with the 3D view on screen.

Opens the main window (1280x800) on a virtual X server and times, from Qt's own event
dispatch, every repaint of the main window (its UpdateRequest: painting the dirty widgets and
flushing them to the screen) and every frame of the 3D view, while (1) a label's text changes
30 times a second and nothing else moves, and (2) playback runs, the view drawing every frame.
Prints a table. Run: .venv/bin/python benchmarks/bench_studio_repaint.py [--seconds 3]

With the view's GL in a window of its own, a widget's repaint is flushed as plain pixels;
were it a QOpenGLWidget, Qt would compose the whole window through OpenGL for every repaint.
"""

from __future__ import annotations

import argparse
import os
import time

from virtual_display import a_display


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0, help="how long each case runs")
    args = parser.parse_args()

    with a_display():
        run(args)


def timing_application():
    """A QApplication that records how long each UpdateRequest takes, per receiver."""
    from PySide6.QtCore import QEvent
    from PySide6.QtWidgets import QApplication

    class TimingApplication(QApplication):
        def __init__(self, argv):
            super().__init__(argv)
            self.durations: dict[int, list[float]] = {}
            self.recording = False

        def notify(self, receiver, event):
            if not self.recording or event.type() != QEvent.Type.UpdateRequest:
                return super().notify(receiver, event)
            started = time.perf_counter()
            try:
                return super().notify(receiver, event)
            finally:
                self.durations.setdefault(id(receiver), []).append(time.perf_counter() - started)

    return TimingApplication([])


def run(args) -> None:
    import tempfile

    import numpy as np
    from PySide6.QtCore import QSettings, QTimer
    from PySide6.QtGui import QSurfaceFormat

    from amd_core.motion_format import FEATURE_DIM
    from amd_core.timeline import Take, Timeline
    from amd_studio.ui.app import keep_gpu_compiler_out, resolve_model
    from amd_studio.ui.main_window import MainWindow
    from amd_studio.ui.viewport import gl_format
    from amd_studio.ui.worker import GeneratorHolder, checkpoint_loader

    keep_gpu_compiler_out()
    QSurfaceFormat.setDefaultFormat(gl_format())
    app = timing_application()
    model, note = resolve_model("default")
    if note:
        print(note)
    loaded = checkpoint_loader(model, 10)()
    folder = tempfile.mkdtemp()
    timeline = Timeline()
    timeline.add("a person walks forward", frames=120)
    features = np.zeros((120, FEATURE_DIM), np.float32)
    features[:, 2], features[:, 3] = 0.05, 0.9  # root speed forward per frame, root height: a glide
    timeline.add_take(0, Take(features=features, seed=0, prompt="a person walks forward"))
    window = MainWindow(timeline, GeneratorHolder(lambda: loaded),
                        QSettings(f"{folder}/s.ini", QSettings.Format.IniFormat), f"{folder}/autosave",
                        model_name=loaded.name)
    window.resize(1280, 800)
    window.show()
    while not window.plots.ready:  # built just after the first paint
        wait(0.1)
    wait(0.5)
    view = window.viewport
    surface = getattr(view, "surface", None)  # the view's own GL window, where it has one

    def measure(label: str, action) -> tuple:
        app.durations = {}
        app.recording = True
        action()
        app.recording = False
        flushes = np.asarray(app.durations.get(id(window), [0.0])) * 1000
        frames = np.asarray(app.durations.get(id(surface), [])) * 1000 if surface is not None else np.zeros(0)
        return label, flushes, frames

    def label_changes() -> None:
        ticks = [0]

        def tick():
            ticks[0] += 1
            window.time_label.setText(f"tick {ticks[0]}")

        timer = QTimer()
        timer.timeout.connect(tick)
        timer.start(33)
        wait(args.seconds)
        timer.stop()

    def playing() -> None:
        window.playback.play()
        wait(args.seconds)
        window.playback.pause()

    rows = [measure("a label changes 30 times a second", label_changes),
            measure("playing (the view draws every frame)", playing)]
    window.undo_stack.setClean()
    window.generation.shutdown()
    window.close()

    print(f"\nStudio repaints at 1280x800; machine load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print(f"| {'what':38} | {'window repaints':>15} | {'median ms':>9} | {'max ms':>7} | "
          f"{'view frames':>11} | {'median ms':>9} |")
    print(f"|{'-' * 40}|{'-' * 17}|{'-' * 11}|{'-' * 9}|{'-' * 13}|{'-' * 11}|")
    for label, flushes, frames in rows:
        frame_median = f"{np.median(frames):9.2f}" if len(frames) else f"{'in them':>9}"
        print(f"| {label:38} | {len(flushes):15d} | {np.median(flushes):9.2f} | {flushes.max():7.1f} | "
              f"{len(frames):11d} | {frame_median} |")


def wait(seconds: float) -> None:
    """Run the real event loop for `seconds`."""
    from PySide6.QtCore import QEventLoop, QTimer

    loop = QEventLoop()
    QTimer.singleShot(int(seconds * 1000), loop.quit)
    loop.exec()


if __name__ == "__main__":
    main()
