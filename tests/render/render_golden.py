"""Golden-image comparison for the renderer's tests, and small helpers to draw test scenes.

Regenerate the golden images after an intended change of the picture with

    AMD_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/render

then look at tests/render/golden/*.png before committing them. On a mismatch the wrong image
and a diff are written under test-artifacts/render/ and the failure message says where.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from amd_studio.render.camera import OrbitCamera
from amd_studio.render.headless import OffscreenTarget, load_png, save_png
from amd_studio.render.renderer import RenderOptions, SkeletonRenderer

REPO_ROOT = Path(__file__).resolve().parents[2]
GOLDEN_DIR = Path(__file__).resolve().parent / "golden"
ARTIFACTS_DIR = REPO_ROOT / "test-artifacts" / "render"
SIZE = (320, 240)
# Another Mesa build may round a few edge pixels differently; a changed picture moves many.
CHANNEL_TOLERANCE = 16
MAX_FRACTION_OFF = 0.003
MAX_MEAN_DIFFERENCE = 0.5


def front_left_camera(target_height: float = 0.8, distance: float = 2.7) -> OrbitCamera:
    return OrbitCamera(
        target=[0.0, target_height, 0.0], yaw=np.radians(30.0), pitch=np.radians(12.0), distance=distance
    )


def draw_scene(
    ctx,
    joints: np.ndarray | None,
    camera: OrbitCamera,
    frame: float = 0.0,
    size: tuple[int, int] = SIZE,
    samples: int = 0,
    preview: np.ndarray | None = None,
    segment_index=None,
    palette=None,
    contact_flags=None,
    **options,
) -> np.ndarray:
    """Draw one frame with a fresh renderer on `ctx` and return its (H, W, 3) pixels;
    `options` are RenderOptions fields (grid=False, contacts=False, ...)."""
    renderer = SkeletonRenderer(ctx, options=RenderOptions(**options))
    target = OffscreenTarget(ctx, *size, samples=samples)
    try:
        if joints is not None:
            renderer.set_motion(joints, segment_index, palette, contact_flags)
        if preview is not None:
            renderer.set_preview(preview)
        renderer.draw(frame, camera, *size, target.framebuffer)
        return target.read_rgb()
    finally:
        target.release()
        renderer.release()


def changed_pixels(image: np.ndarray, reference: np.ndarray, threshold: int = 30) -> np.ndarray:
    """(H, W) bool: where any channel differs by more than `threshold`."""
    return np.abs(image.astype(np.int16) - reference.astype(np.int16)).max(axis=2) > threshold


def bounding_box(mask: np.ndarray) -> tuple[int, int, int, int]:
    """(left, top, width, height) of the True pixels."""
    rows, columns = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    assert len(rows), "nothing was drawn where something was expected"
    return int(columns[0]), int(rows[0]), int(columns[-1] - columns[0] + 1), int(rows[-1] - rows[0] + 1)


def assert_matches_golden(image: np.ndarray, name: str) -> None:
    golden_path = GOLDEN_DIR / f"{name}.png"
    if os.environ.get("AMD_UPDATE_GOLDEN") == "1":
        save_png(image, golden_path)
        return
    if not golden_path.is_file():
        actual = save_png(image, ARTIFACTS_DIR / f"{name}-actual.png")
        pytest.fail(
            f"no golden image {golden_path}; this run's image is {actual}. Create the golden "
            "images with AMD_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/render"
        )
    golden = load_png(golden_path)
    if golden.shape != image.shape:
        actual = save_png(image, ARTIFACTS_DIR / f"{name}-actual.png")
        pytest.fail(f"{name}: image is {image.shape}, golden {golden_path} is {golden.shape}; saved {actual}")
    difference = np.abs(image.astype(np.int16) - golden.astype(np.int16))
    off = difference.max(axis=2) > CHANNEL_TOLERANCE
    fraction, mean = float(off.mean()), float(difference.mean())
    if fraction > MAX_FRACTION_OFF or mean > MAX_MEAN_DIFFERENCE:
        actual = save_png(image, ARTIFACTS_DIR / f"{name}-actual.png")
        # The diff: differences amplified 4x, pixels beyond the tolerance in pure red.
        diff_image = np.clip(difference * 4, 0, 255).astype(np.uint8)
        diff_image[off] = (255, 0, 0)
        diff = save_png(diff_image, ARTIFACTS_DIR / f"{name}-diff.png")
        pytest.fail(
            f"{name} differs from {golden_path}: {fraction:.2%} of pixels beyond {CHANNEL_TOLERANCE} "
            f"(allowed {MAX_FRACTION_OFF:.2%}), mean difference {mean:.2f} (allowed "
            f"{MAX_MEAN_DIFFERENCE}). Wrong image: {actual}; diff: {diff}"
        )
