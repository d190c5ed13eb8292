"""How long the studio's GUI thread stalls while the model generates (target: under 50 ms).

Opens the main window on a virtual X server, measures the event loop's gaps with a 5 ms
heartbeat while idle (the machine's own noise) and while generating a three-prompt timeline
at several step counts, and prints a table. Run: .venv/bin/python benchmarks/bench_studio_stall.py
[--model NAME] [--steps 10 50]. Without --model it uses the default model, or untrained weights
of the real architecture when no default is installed.
"""

from __future__ import annotations

import argparse
import os
import time

from virtual_display import a_display


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default")
    parser.add_argument("--steps", type=int, nargs="+", default=[10, 50])
    parser.add_argument("--idle-seconds", type=float, default=3.0)
    args = parser.parse_args()

    with a_display():
        run(args)


def run(args) -> None:
    import tempfile

    import numpy as np
    from PySide6.QtCore import QEventLoop, QSettings
    from PySide6.QtGui import QSurfaceFormat
    from PySide6.QtWidgets import QApplication

    from amd_core.timeline import Timeline
    from amd_studio.ui.app import leave_a_core_for_the_interface, keep_gpu_compiler_out, resolve_model
    from amd_studio.ui.main_window import MainWindow
    from amd_studio.ui.viewport import gl_format
    from amd_studio.ui.worker import GeneratorHolder, checkpoint_loader

    keep_gpu_compiler_out()
    leave_a_core_for_the_interface()
    QSurfaceFormat.setDefaultFormat(gl_format())
    app = QApplication.instance() or QApplication([])
    model, note = resolve_model(args.model)
    if note:
        print(note)
    folder = tempfile.mkdtemp()
    rows = []
    runs = [(steps, True) for steps in args.steps] + [(max(args.steps), False)]
    for steps, preview in runs:
        loaded = checkpoint_loader(model, steps)()
        timeline = Timeline()
        for prompt in ("a person walks forward", "then bows politely", "then waves the right hand"):
            timeline.add(prompt, frames=120)
        window = MainWindow(timeline, GeneratorHolder(lambda loaded=loaded: loaded),
                            QSettings(f"{folder}/s.ini", QSettings.Format.IniFormat), f"{folder}/autosave",
                            model_name=loaded.name)
        window.resize(1280, 800)
        window.show()
        wait(app, 1.0)
        meter = window.stall_meter
        if not rows:
            meter.start()
            wait(app, args.idle_seconds)
            meter.stop()
            rows.append(("idle (no generation)", args.idle_seconds, meter.ticks, list(meter.stalls), meter.longest))
        window.actions_by_name["show_preview"].setChecked(preview)
        started = time.perf_counter()
        loop = QEventLoop()
        window.generation.busy_changed.connect(lambda busy: None if busy else loop.quit())
        window.generation.generate_all()
        loop.exec()
        label = f"generate 3 x 6 s, {steps} steps{'' if preview else ', no preview'}"
        rows.append((label, time.perf_counter() - started, meter.ticks,
                     list(meter.stalls), meter.longest))
        window.generation.shutdown()
        window.undo_stack.setClean()  # no "save changes?" question at close
        window.close()
        window.deleteLater()
        wait(app, 0.2)

    load = os.getloadavg()[0]
    print(f"\nGUI thread stalls (5 ms heartbeat); machine load average {load:.1f} on {os.cpu_count()} cores")
    print(f"viewport frame (last paint): {1000 * window.viewport.draw_seconds:.1f} ms")
    print(f"| {'what':40} | {'wall s':>7} | {'ticks':>6} | {'p50 ms':>7} | {'p99 ms':>7} | {'longest ms':>10} |")
    print(f"|{'-' * 42}|{'-' * 9}|{'-' * 8}|{'-' * 9}|{'-' * 9}|{'-' * 12}|")
    for label, wall, ticks, stalls, longest in rows:
        stalls = np.asarray(stalls or [0.0]) * 1000
        print(f"| {label:40} | {wall:7.2f} | {ticks:6d} | {np.percentile(stalls, 50):7.1f} | "
              f"{np.percentile(stalls, 99):7.1f} | {1000 * longest:10.1f} |")


def wait(app, seconds: float) -> None:
    """Run the real event loop for `seconds`."""
    from PySide6.QtCore import QEventLoop, QTimer

    loop = QEventLoop()
    QTimer.singleShot(int(seconds * 1000), loop.quit)
    loop.exec()


if __name__ == "__main__":
    main()
