"""BVH reading and writing speed, and the writer's round-trip error, as tables.

    .venv/bin/python benchmarks/bench_bvh.py [--data ../shared/data] [--frames 30000]

Reads every Bandai-Namco clip, a long synthetic file (the Bandai skeleton, frames repeated),
and writes and re-reads SMPL-22 clips, printing seconds and millimetres.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from amd_core.bvh import read_bvh, write_bvh
from amd_core.skeleton import JOINT_NAMES

DEFAULT_DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"


def _table(title: str, header: tuple[str, ...], rows: list[tuple]) -> None:
    print(f"\n{title}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join(" --- " for _ in header) + "|")
    for row in rows:
        print("| " + " | ".join(str(c) for c in row) + " |")


def bench_read_bandai(data: Path) -> None:
    files = sorted((data / "bandai").glob("*/data/*.bvh"))
    start, cpu = time.perf_counter(), time.process_time()
    frames = sum(read_bvh(path).num_frames for path in files)
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    megabytes = sum(p.stat().st_size for p in files) / 1e6
    _table("Reading every Bandai-Namco clip", ("files", "frames", "MB", "wall s", "CPU s", "ms per file"),
           [(len(files), frames, f"{megabytes:.0f}", f"{seconds:.2f}", f"{cpu:.2f}",
             f"{1000 * seconds / len(files):.1f}")])


def bench_read_long(data: Path, frames: int, folder: Path) -> None:
    source = next(iter(sorted((data / "bandai").glob("*/data/*.bvh"))))
    text = source.read_text()
    header, body = text.split("Frame Time:")
    lines = body.splitlines()
    frame_time, rows = lines[0], [line for line in lines[1:] if line.strip()]
    repeated = [rows[i % len(rows)] for i in range(frames)]
    header = header.replace(header[header.index("Frames:"):], f"Frames: {frames}\n")
    path = folder / "long.bvh"
    path.write_text(header + "Frame Time:" + frame_time + "\n" + "\n".join(repeated) + "\n")
    timings = [_timed(lambda: read_bvh(path)) for _ in range(3)]
    cpu = time.process_time()
    read_bvh(path)
    cpu = time.process_time() - cpu
    _table("Reading one long file (22 joints x 6 channels)", ("frames", "MB", "wall s (best of 3)", "CPU s"),
           [(frames, f"{path.stat().st_size / 1e6:.1f}", f"{min(timings):.2f}", f"{cpu:.2f}")])


def bench_write(data: Path, folder: Path) -> None:
    joints = np.load(data / "humanml3d_reference" / "new_joints" / "012314.npy").astype(np.float64)
    long = np.concatenate([joints, joints[::-1]] * 15)  # 5100 frames, continuous at the joins
    rows = []
    for clip, name in ((joints, "reference clip"), (long, "reference x30, mirrored in time")):
        for fps in (20, 60):
            path = folder / "out.bvh"
            seconds = _timed(lambda: write_bvh(path, clip, fps=fps))
            motion = read_bvh(path)
            positions = motion.positions[:, [motion.names.index(n) for n in JOINT_NAMES]]
            step = fps // 20
            error = np.linalg.norm(positions[::step] - clip, axis=-1).max() * 1000
            rows.append((name, len(clip), fps, f"{seconds:.3f}", f"{error:.4f}"))
    _table("Writing SMPL-22 BVH (rotations solved from positions)",
           ("clip", "frames", "fps", "seconds", "max round-trip error (mm)"), rows)


def _timed(function) -> float:
    start = time.perf_counter()
    function()
    return time.perf_counter() - start


def main() -> None:
    # CPU seconds are printed beside wall seconds: on a shared machine the wall clock also
    # counts other programs' time.
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--frames", type=int, default=30000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        bench_read_bandai(args.data)
        bench_read_long(args.data, args.frames, Path(folder))
        bench_write(args.data, Path(folder))


if __name__ == "__main__":
    main()
