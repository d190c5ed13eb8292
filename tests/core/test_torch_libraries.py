"""torch's shared libraries load on a side thread without stopping the other Python threads."""

from __future__ import annotations

import subprocess
import sys

# A child process: this one has torch imported already. The main thread ticks every 2 ms
# while a side thread maps torch's libraries; the longest tick is how long it was stopped.
PROBE = """
import sys, threading, time
sys.setswitchinterval(0.001)
from amd_core.torch_libraries import preload_torch_libraries
result = {}
def side():
    started = time.perf_counter()
    result["loaded"] = preload_torch_libraries()
    result["seconds"] = time.perf_counter() - started
thread = threading.Thread(target=side)
longest, last = 0.0, time.perf_counter()
thread.start()
while thread.is_alive():
    time.sleep(0.002)
    now = time.perf_counter()
    longest, last = max(longest, now - last), now
import torch
print(result["loaded"], round(result["seconds"], 3), round(longest, 3), torch.ones(2).sum().item())
"""


def test_the_libraries_map_while_the_main_thread_keeps_running():
    out = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    loaded, seconds, longest, total = out.stdout.split()
    assert loaded == "True"
    assert float(total) == 2.0  # torch works after the preload
    # Mapping takes a few tenths of a second; held under the lock it stops the main thread as
    # long. Released, the main thread waits a small part of it at most.
    assert float(longest) < max(0.5 * float(seconds), 0.1), (seconds, longest)


def test_after_torch_is_imported_it_does_nothing():
    import torch  # noqa: F401

    from amd_core.torch_libraries import preload_torch_libraries

    assert preload_torch_libraries() is False
