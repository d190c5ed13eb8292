"""Viewport speed: frames per second of the skeleton renderer on a headless EGL context.

Plays the reference clip (../shared/data/humanml3d_reference, 012314) at half-frame steps so
that every frame interpolates and re-uploads its pose, finishing each frame as a window's
buffer swap would. Prints one row per feature setting at 1280x720 and 640x360.

    .venv/bin/python benchmarks/bench_render.py [--frames 240] [--data ../shared/data]
"""

from __future__ import annotations

import argparse
import dataclasses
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


def frames_per_second(renderer, target, camera, width, height, frames: int) -> float:
    count = renderer.frame_count
    for i in range(10):  # warm up: shader compilation, first uploads
        renderer.draw(i * 0.5 % (count - 1), camera, width, height, target.framebuffer)
    renderer.ctx.finish()
    start = time.perf_counter()
    for i in range(frames):
        renderer.draw(i * 0.5 % (count - 1), camera, width, height, target.framebuffer)
        renderer.ctx.finish()
    return frames / (time.perf_counter() - start)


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
    print(f"renderer: {ctx.info['GL_RENDERER']}; {args.frames} frames per row, ctx.finish() each frame")
    print()
    print("| setting | " + " | ".join(f"{w}x{h} fps (ms)" for w, h in SIZES) + " |")
    print("| --- | " + " | ".join("---:" for _ in SIZES) + " |")
    for name, (changes, samples) in SETTINGS.items():
        renderer.options = dataclasses.replace(RenderOptions(), **changes)
        cells = []
        for width, height in SIZES:
            target = OffscreenTarget(ctx, width, height, samples)
            fps = frames_per_second(renderer, target, camera, width, height, args.frames)
            target.release()
            cells.append(f"{fps:6.0f} ({1000.0 / fps:5.2f})")
        print(f"| {name} | " + " | ".join(cells) + " |")
    assert ctx.error == "GL_NO_ERROR", ctx.error
    renderer.release()
    ctx.release()


if __name__ == "__main__":
    main()
