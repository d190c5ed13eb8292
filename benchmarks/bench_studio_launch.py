"""Launch to window: seconds from `amd-studio` starting to its main window's first paint.

Starts the studio as a user would (its real entry point, `amd_studio.ui.app.main`, in a fresh
Python process with the bundled example project and the default model) on a virtual X
server, a few times, and prints a table: when the window first painted, when its plots panel
showed its graphs (made after the first paint) and, with --wait-model, when the model was ready
behind them; and the longest time the GUI thread went without handling events (a 5 ms
heartbeat, as the studio's StallMeter keeps) from the first paint until the plots showed and,
with --wait-model, from then until the model was ready: a click or a key in such a gap waits.
The clock starts just before the process is spawned, so interpreter start-up and every import
count. The studio's own modules are byte-compiled first, as an install leaves them (a launch
that compiles them from source costs a few tenths of a second more). The machine's load
average is printed with the table, and the CPU seconds each launch used, which a loaded
machine inflates less than the wall-clock figures: compare runs made together.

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

from virtual_display import a_display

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

    with a_display():
        rows = [launch(args) for _ in range(args.runs)]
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
    # moments are made relative to the spawn; the gaps are durations already
    return {**{name: value if name.startswith("longest") else value - started for name, value in times.items()},
            "cpu s": cpu}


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


def longest_between(meter, start: float, end: float) -> float:
    """The longest gap of `meter` (a StallMeter on time.time) after the one `start` fell in, up to
    the one `end` fell in (the first tick after a moment ends the gap it fell in); the gap going
    on now counts as one ending now."""
    now = time.time()
    after = [*meter.tick_times, now]
    gaps = [*meter.stalls, now - (meter.tick_times[-1] if meter.tick_times else now) - meter.interval]
    first = next((n for n, when in enumerate(after) if when > start), len(after))
    last = next(n for n, when in enumerate(after) if when >= end)
    return max(gaps[first:last + 1], default=0.0)


def watch(window, times: dict[str, float], wait_model: bool) -> None:
    from PySide6.QtCore import QEvent, QObject, QTimer

    from amd_studio.ui.stall_meter import StallMeter

    heartbeat = StallMeter(clock=time.time)  # a 5 ms tick, as the studio's own meter

    def finish_when_all_done() -> None:
        if "first paint" not in times or "plots shown" not in times:
            return
        if wait_model and "model ready" not in times:
            return
        times["longest gap to plots"] = longest_between(heartbeat, 0.0, times["plots shown"])
        if wait_model:  # while the model loads on its thread, once the plots are there
            times["longest gap to model"] = longest_between(heartbeat, times["plots shown"], times["model ready"])
        print(json.dumps(times), flush=True)
        os._exit(0)  # the measurement is over: no close prompts, no waiting for threads

    class Painted(QObject):
        """Stamps `name` once `widget` has handled its first paint (it is on screen then)."""

        def __init__(self, widget, name: str):
            super().__init__(widget)
            self.name = name
            self.seen = False
            widget.installEventFilter(self)

        def eventFilter(self, watched, event) -> bool:  # noqa: N802 - Qt's name
            if event.type() == QEvent.Type.Paint and not self.seen:
                self.seen = True
                QTimer.singleShot(0, self.stamp)  # once this paint event is handled
            return False

        def stamp(self) -> None:
            times[self.name] = time.time()
            if self.name == "first paint":
                heartbeat.start()
            finish_when_all_done()

    def plots_built() -> None:
        window.plots_painted = Painted(window.plots.graphics.viewport(), "plots shown")

    def model_ready(_loaded) -> None:
        times["model ready"] = time.time()
        finish_when_all_done()

    window.watcher = Painted(window, "first paint")
    window.plots.built.connect(plots_built)
    if wait_model:
        window.generation.model_ready.connect(model_ready)


def report(rows: list[dict], wait_model: bool) -> None:
    columns = ["window created", "first paint", "plots shown"] + (["model ready"] if wait_model else []) + ["cpu s"]
    gaps = ["longest gap to plots"] + (["longest gap to model"] if wait_model else [])  # see `watch`
    load = os.getloadavg()[0]
    print(f"\nLaunch of amd-studio to its first paint (s after the process was spawned) and the interface "
          f"thread's longest gap after it (ms); load average {load:.1f} on {os.cpu_count()} cores")
    names = columns + [name.replace("longest ", "") + " ms" for name in gaps]
    print("| run | " + " | ".join(f"{c:>14}" for c in names) + " |")
    print("|-----|" + "|".join("-" * 16 for _ in names) + "|")
    for number, row in enumerate(rows, 1):
        cells = [f"{row.get(c, float('nan')):14.2f}" for c in columns]
        cells += [f"{1000 * row.get(g, float('nan')):14.0f}" for g in gaps]
        print(f"| {number:3d} | " + " | ".join(cells) + " |")
    for name in ("first paint", "plots shown"):
        values = sorted(row[name] for row in rows)
        print(f"{name}: best {values[0]:.2f} s, median {values[len(values) // 2]:.2f} s")
    for name in gaps:
        values = sorted(1000 * row[name] for row in rows)
        print(f"{name}: best {values[0]:.0f} ms, median {values[len(values) // 2]:.0f} ms, "
              f"worst {values[-1]:.0f} ms")
    print("(gap to plots: from the first paint until the plots showed"
          + ("; gap to model: from then until the model was ready" if wait_model else "")
          + f"; cpu s counts the whole process, up to its exit{' once the model was ready' if wait_model else ''})")


if __name__ == "__main__":
    main()
