"""Viewport speed: frames per second of the skeleton renderer on a headless EGL context.

Plays the reference clip (../shared/data/humanml3d_reference, 012314) at half-frame steps so
that every frame interpolates and re-uploads its pose, finishing each frame as a window's
buffer swap would. Prints one row per feature setting at 1280x720 and 640x360: frames per
second by the wall clock, and the CPU time per frame of the whole process (the Python side
plus Mesa's rasteriser threads), which other programs on the machine do not inflate. On a
software rasteriser the wall-clock figure depends on how busy the cores are: the load
average is printed with the table.

    .venv/bin/python benchmarks/bench_render.py [--frames 240] [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from amd_studio.render.headless import OffscreenTarget, camera_for_pose, create_headless_context
from amd_studio.render.renderer import RenderOptions, SkeletonRenderer

REPO_ROOT = Path(__file__).resolve().parents[1]
SIZES = ((1280, 720), (640, 360))
ALL_OFF = dict(grid=False, shadow=False, root_path=False, contacts=False, preview=False)
SETTINGS = {
    "everything on (default)": ({}, 0),
    "no shadow": ({"shadow": False}, 0),
    "no grid": ({"grid": False}, 0),
    "no root path": ({"root_path": False}, 0),
    "no contact highlights": ({"contacts": False}, 0),
    "no preview skeleton": ({"preview": False}, 0),
    "skeleton and floor only": (ALL_OFF, 0),
    "everything on, MSAA 4x": ({}, 4),
}


def measure(renderer, target, camera, width, height, frames: int) -> tuple[float, float]:
    """(frames per second by the wall clock, CPU milliseconds per frame)."""
    count = renderer.frame_count
    for i in range(10):  # warm up: shader variants, first uploads
        renderer.draw(i * 0.5 % (count - 1), camera, width, height, target.framebuffer)
    renderer.ctx.finish()
    start, cpu_start = time.perf_counter(), time.process_time()
    for i in range(frames):
        renderer.draw(i * 0.5 % (count - 1), camera, width, height, target.framebuffer)
        renderer.ctx.finish()
    wall, cpu = time.perf_counter() - start, time.process_time() - cpu_start
    return frames / wall, 1000.0 * cpu / frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=240, help="frames timed per row")
    parser.add_argument("--data", type=Path, default=REPO_ROOT / ".." / "shared" / "data")
    args = parser.parse_args()
    clip = args.data / "humanml3d_reference" / "new_joints" / "012314.npy"
    if not clip.is_file():
        raise SystemExit(f"{clip} is missing: pass --data with the folder holding humanml3d_reference/")
    joints = np.load(clip)
    segments = (np.arange(len(joints)) * 3 // len(joints)).astype(np.int64)

    ctx = create_headless_context()
    renderer = SkeletonRenderer(ctx)
    renderer.set_motion(joints, segments)
    renderer.set_preview(joints[::-1].copy())
    camera = camera_for_pose(joints[0])
    load = ", ".join(f"{value:.1f}" for value in os.getloadavg())
    print(f"renderer: {ctx.info['GL_RENDERER']}; {os.cpu_count()} cores, load average {load}")
    print(f"{args.frames} frames per row, ctx.finish() after each; fps by the wall clock, CPU ms per frame")
    print()
    print("| setting | " + " | ".join(f"{w}x{h} fps | CPU ms" for w, h in SIZES) + " |")
    print("| --- | " + " | ".join("---: | ---:" for _ in SIZES) + " |")
    for name, (changes, samples) in SETTINGS.items():
        renderer.options = dataclasses.replace(RenderOptions(), **changes)
        cells = []
        for width, height in SIZES:
            target = OffscreenTarget(ctx, width, height, samples)
            fps, cpu_ms = measure(renderer, target, camera, width, height, args.frames)
            target.release()
            cells.append(f"{fps:5.0f} | {cpu_ms:5.1f}")
        print(f"| {name} | " + " | ".join(cells) + " |")
    error = ctx.error
    if error != "GL_NO_ERROR":
        raise SystemExit(f"OpenGL reported {error}")
    renderer.release()
    ctx.release()


if __name__ == "__main__":
    main()
