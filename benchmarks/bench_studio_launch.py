"""Launch to window: seconds from `amd-studio` starting to its main window's first paint.

Starts the studio as a user would (its real entry point, `amd_studio.ui.app.main`, in a fresh
Python process with the bundled example project and the default model) on a virtual X
server, a few times, and prints a table: when the window first painted and, with
--wait-model, when the model was ready behind it. The clock starts just before the process is
spawned, so interpreter start-up and every import count. The studio's own modules are
byte-compiled first, as an install leaves them (a launch that compiles them from source costs
a few tenths of a second more). The machine's load average is printed with the table, and the
CPU seconds each launch used, which a loaded machine inflates less than the wall-clock figures:
compare runs made together.

    .venv/bin/python benchmarks/bench_studio_launch.py [--runs 3] [--model default] [--wait-model]
"""

from __future__ import annotations

import argparse
import compileall
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CHILD_FLAG = "--child"


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == CHILD_FLAG:
        child(sys.argv[2:])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--model", default="default")
    parser.add_argument("--wait-model", action="store_true", help="also time the model loading behind the window")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds one launch may take")
    args = parser.parse_args()
    compile_the_studio()

    from pyvirtualdisplay import Display

    display = None
    if not os.environ.get("DISPLAY"):
        display = Display(size=(1600, 1000), color_depth=24)
        display.start()
    try:
        rows = [launch(args) for _ in range(args.runs)]
    finally:
        if display is not None:
            display.stop()
    report(rows, args.wait_model)


def compile_the_studio() -> None:
    """Byte-code for the packages the launches import, where it is missing or stale."""
    import amd_core
    import amd_studio

    for package in (amd_core, amd_studio):
        for folder in package.__path__:
            compileall.compile_dir(folder, quiet=1)


def child_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def launch(args) -> dict:
    """One launch in a fresh process and a fresh settings folder; its timings in seconds."""
    with tempfile.TemporaryDirectory() as folder:
        env = dict(os.environ, QT_QPA_PLATFORM="xcb", XDG_CONFIG_HOME=folder, HF_HUB_OFFLINE="1")
        command = [sys.executable, __file__, CHILD_FLAG, "--model", args.model,
                   "--autosave-dir", str(Path(folder) / "autosave")]
        if args.wait_model:
            command.append("--wait-model")
        cpu = child_cpu_seconds()
        started = time.time()
        done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=args.timeout)
        cpu = child_cpu_seconds() - cpu
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    if done.returncode != 0 or not lines:
        raise SystemExit(f"the studio did not start (exit {done.returncode}):\n{done.stderr[-3000:]}")
    times = json.loads(lines[-1])
    return {**{name: value - started for name, value in times.items()}, "cpu s": cpu}


def child(argv: list[str]) -> None:
    """The studio's own entry point, with a watch on its main window's first paint."""
    wait_model = "--wait-model" in argv
    argv = [a for a in argv if a != "--wait-model"]
    from amd_studio.ui import app

    original_start = app.start
    times: dict[str, float] = {}

    def start(args):
        window = original_start(args)
        times["window created"] = time.time()
        watch(window, times, wait_model)
        return window

    app.start = start
    app.main(argv)


def watch(window, times: dict[str, float], wait_model: bool) -> None:
    from PySide6.QtCore import QEvent, QObject, QTimer

    def finish() -> None:
        print(json.dumps(times), flush=True)
        os._exit(0)  # the measurement is over: no close prompts, no waiting for threads

    class FirstPaint(QObject):
        def eventFilter(self, watched, event) -> bool:  # noqa: N802 - Qt's name
            if event.type() == QEvent.Type.Paint and "first paint" not in times:
                # stamped once the paint event is handled: the window is on screen then
                QTimer.singleShot(0, painted)
            return False

    def painted() -> None:
        times["first paint"] = time.time()
        if not wait_model or window.loaded_model is not None:
            finish()

    def model_ready(_loaded) -> None:
        times["model ready"] = time.time()
        if "first paint" in times:
            finish()

    window.watcher = FirstPaint(window)
    window.installEventFilter(window.watcher)
    if wait_model:
        window.generation.model_ready.connect(model_ready)


def report(rows: list[dict], wait_model: bool) -> None:
    columns = ["window created", "first paint"] + (["model ready"] if wait_model else []) + ["cpu s"]
    load = os.getloadavg()[0]
    print(f"\nLaunch of amd-studio to its first paint (s after the process was spawned); "
          f"load average {load:.1f} on {os.cpu_count()} cores")
    print("| run | " + " | ".join(f"{c:>14}" for c in columns) + " |")
    print("|-----|" + "|".join("-" * 16 for _ in columns) + "|")
    for number, row in enumerate(rows, 1):
        print(f"| {number:3d} | " + " | ".join(f"{row.get(c, float('nan')):14.2f}" for c in columns) + " |")
    best = min(row["first paint"] for row in rows)
    median = sorted(row["first paint"] for row in rows)[len(rows) // 2]
    print(f"first paint: best {best:.2f} s, median {median:.2f} s "
          f"(cpu s counts the whole process, up to its exit{' once the model was ready' if wait_model else ''})")


if __name__ == "__main__":
    main()
