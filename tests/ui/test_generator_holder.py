"""The model's load waits while the window's own imports run (GeneratorHolder's gate)."""

from __future__ import annotations

import threading
import time

from amd_studio.ui.worker import GeneratorHolder


def test_a_held_load_waits_for_the_window_and_then_loads_once():
    loads: list[float] = []
    holder = GeneratorHolder(lambda: loads.append(time.perf_counter()) or "model")
    holder.hold_loading()
    results: list[str] = []
    threads = [threading.Thread(target=lambda: results.append(holder.get())) for _ in range(2)]
    for thread in threads:
        thread.start()
    time.sleep(0.3)
    assert loads == [] and results == []  # an early Generate and a prediction both wait
    released = time.perf_counter()
    holder.allow_loading()
    for thread in threads:
        thread.join(5)
    assert results == ["model", "model"] and len(loads) == 1 and loads[0] >= released


def test_an_unheld_holder_loads_at_once():
    holder = GeneratorHolder(lambda: "model")
    started = time.perf_counter()
    assert holder.get() == "model" and time.perf_counter() - started < 0.5
