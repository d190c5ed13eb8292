"""A dance from the command line: seconds of `amd generate --music SONG ...`, start to finish.

    .venv/bin/python benchmarks/bench_dance_cli.py --song SONG [--start 30] [--seconds 20] [--runs 3]

Runs the real entry point (`amd generate --music SONG --start S --seconds N --out FILE.bvh
--no-progress`, the shipped music model) in a fresh process a few times and prints a table:
wall-clock seconds, CPU seconds of the process and its children (the song's analysis runs in a
child while the model loads), and the Beat Align Score the command printed (the same motion
every run, from the same seed). Interpreter start-up, every import, the song's decoding and
analysis, sampling, posing and the BVH and WAV writing all count. The load average is printed
with the table: on a loaded machine the wall clock grows most, so compare runs made together.
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--song", required=True, type=Path, help="a WAV, FLAC, OGG or MP3 file")
    parser.add_argument("--start", type=float, default=30.0)
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--timeout", type=float, default=300.0, help="seconds one run may take")
    args = parser.parse_args()
    if not args.song.is_file():
        parser.error(f"--song {args.song}: no such file")
    rows = [run_once(args) for _ in range(args.runs)]
    load = os.getloadavg()[0]
    print(f"\namd generate --music {args.song.name} --start {args.start:g} --seconds {args.seconds:g}; "
          f"load average {load:.1f} on {os.cpu_count()} cores")
    print("| run | wall s | cpu s | printed |")
    print("|-----|--------|-------|---------|")
    for number, (wall, cpu, said) in enumerate(rows, 1):
        print(f"| {number:3d} | {wall:6.2f} | {cpu:5.2f} | {said} |")
    walls = sorted(row[0] for row in rows)
    print(f"wall: best {walls[0]:.2f} s, median {walls[len(walls) // 2]:.2f} s")


def run_once(args) -> tuple[float, float, str]:
    """One run in a fresh process: (wall s, cpu s, the Beat Align line it printed)."""
    amd = Path(sys.executable).with_name("amd")
    with tempfile.TemporaryDirectory() as folder:
        command = [str(amd), "generate", "--music", str(args.song), "--start", str(args.start),
                   "--seconds", str(args.seconds), "--out", str(Path(folder) / "dance.bvh"), "--no-progress"]
        before = cpu_seconds()
        started = time.perf_counter()
        done = subprocess.run(command, capture_output=True, text=True, timeout=args.timeout)
        wall = time.perf_counter() - started
        cpu = cpu_seconds() - before
    if done.returncode != 0:
        raise SystemExit(f"amd generate failed (exit {done.returncode}):\n{done.stderr[-3000:]}")
    said = [line for line in done.stdout.splitlines() if "Beat Align Score" in line]
    return wall, cpu, said[-1].split("; ")[-1] if said else "(no score printed)"


def cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


if __name__ == "__main__":
    main()
