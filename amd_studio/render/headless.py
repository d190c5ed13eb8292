"""Rendering without a window: an EGL context, an offscreen framebuffer, images and PNG files.

Used by the tests, the README's screenshots and the command line. Note for processes that
also run Qt: an EGL standalone context made before Qt's first GL surface makes that surface
fail, so headless rendering belongs in its own process there.
"""

from __future__ import annotations

from pathlib import Path

import moderngl
import numpy as np

from amd_core.errors import AmdError, InvalidInputError

from .camera import OrbitCamera
from .framebuffers import unbind_before_release
from .renderer import RenderOptions, SkeletonRenderer

DEFAULT_SIZE = (320, 240)


class HeadlessContextError(AmdError):
    """No offscreen OpenGL 3.3 context could be made on this machine."""


def create_headless_context() -> moderngl.Context:
    """An OpenGL 3.3 core context on EGL (Mesa's llvmpipe works without a GPU or a display)."""
    try:
        return moderngl.create_standalone_context(backend="egl", require=330)
    except Exception as error:  # glcontext reports missing libraries with bare Exceptions
        raise HeadlessContextError(
            f"could not create an EGL OpenGL 3.3 context ({error}); on Debian install "
            "libegl1, libgl1 and libgl1-mesa-dri (scripts/setup_env.sh does)"
        ) from error


class OffscreenTarget:
    """A colour + depth framebuffer of a fixed size, optionally multisampled, read back as RGB."""

    def __init__(self, ctx: moderngl.Context, width: int, height: int, samples: int = 0):
        if width <= 0 or height <= 0:
            raise InvalidInputError(f"image size must be positive, got {width}x{height}")
        if samples not in (0, 2, 4, 8) or samples > ctx.max_samples:
            raise InvalidInputError(
                f"samples must be 0, 2, 4 or 8 and at most {ctx.max_samples} here, got {samples}"
            )
        self.ctx, self.width, self.height, self.samples = ctx, width, height, samples
        self._gl: list = []
        size = (width, height)
        self.framebuffer = self._framebuffer(size, samples)
        # Multisampled pixels cannot be read directly: they are resolved into a plain copy.
        self._resolved = self._framebuffer(size, 0) if samples else self.framebuffer

    def _framebuffer(self, size: tuple[int, int], samples: int) -> moderngl.Framebuffer:
        colour = self.ctx.renderbuffer(size, 4, samples=samples)
        depth = self.ctx.depth_renderbuffer(size, samples=samples)
        framebuffer = self.ctx.framebuffer(color_attachments=[colour], depth_attachment=depth)
        self._gl += [framebuffer, depth, colour]
        return framebuffer

    def read_rgb(self) -> np.ndarray:
        """(height, width, 3) uint8, the top row first (as image files store it)."""
        if self.samples:
            self.ctx.copy_framebuffer(self._resolved, self.framebuffer)
        raw = self._resolved.read(components=3, alignment=1)
        image = np.frombuffer(raw, np.uint8).reshape(self.height, self.width, 3)
        return np.ascontiguousarray(image[::-1])

    def release(self) -> None:
        unbind_before_release(self.ctx, self.framebuffer, self._resolved)
        for gl_object in self._gl:
            gl_object.release()
        self._gl.clear()


def save_png(image: np.ndarray, path: Path | str) -> Path:
    from PIL import Image

    image = np.asarray(image)
    if image.ndim != 3 or image.shape[2] not in (3, 4) or image.dtype != np.uint8:
        raise InvalidInputError(f"an image must be (H, W, 3 or 4) uint8, got {image.dtype} {image.shape}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(image).save(path)
    return path


def load_png(path: Path | str) -> np.ndarray:
    """(H, W, 3) uint8 pixels of a PNG file."""
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def camera_for_pose(pose: np.ndarray, yaw_degrees: float = 30.0, pitch_degrees: float = 12.0) -> OrbitCamera:
    """A view from the front-left that fits a pose (J, 3) in the picture."""
    camera = OrbitCamera(yaw=np.radians(yaw_degrees), pitch=np.radians(pitch_degrees))
    camera.frame_points(pose, margin=1.25)
    return camera


def render_image(
    joints: np.ndarray,
    frame: float = 0.0,
    size: tuple[int, int] = DEFAULT_SIZE,
    camera: OrbitCamera | None = None,
    segment_index: np.ndarray | None = None,
    palette: np.ndarray | None = None,
    contacts: np.ndarray | None = None,
    options: RenderOptions | None = None,
    samples: int = 0,
    shader_dir=None,
) -> np.ndarray:
    """One frame of a motion (N, 22, 3) as an (H, W, 3) uint8 image, on a fresh EGL context."""
    joints = np.asarray(joints)
    if joints.ndim == 2:
        joints = joints[None]  # a single pose
    width, height = (int(v) for v in size)
    ctx = create_headless_context()
    try:
        renderer = SkeletonRenderer(ctx, shader_dir, options=options)
        target = OffscreenTarget(ctx, width, height, samples)
        try:
            renderer.set_motion(joints, segment_index, palette, contacts)
            if camera is None:
                camera = camera_for_pose(renderer.pose_at(frame))
            renderer.draw(frame, camera, width, height, target.framebuffer)
            return target.read_rgb()
        finally:
            target.release()
            renderer.release()
    finally:
        ctx.release()


def render_to_png(
    joints: np.ndarray,
    frame: float,
    path: Path | str,
    size: tuple[int, int] = DEFAULT_SIZE,
    **kwargs,
) -> Path:
    """Render one frame (see `render_image` for the keyword arguments) and save it as PNG."""
    return save_png(render_image(joints, frame, size, **kwargs), path)
