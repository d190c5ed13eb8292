"""Turntable recordings: the motion plays while the camera orbits once around the character,
written as MP4 (imageio-ffmpeg) or GIF (Pillow). No Qt: the studio and the command line share it.

    record_turntable(joints, "walk.mp4")          # one EGL context, one renderer, every frame

Frames are drawn by the headless renderer (`headless.py`) on a context made by the thread
that records. The file is written under a temporary name beside the destination and renamed
when complete, so a cancelled or failed recording never leaves half a file behind.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Generator, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import AmdError, InvalidInputError
from amd_core.motion_format import FPS

from .camera import MAX_DISTANCE, MIN_DISTANCE, OrbitCamera
from .headless import OffscreenTarget, create_headless_context
from .renderer import RenderOptions, SkeletonRenderer

FORMATS = {".mp4": "MP4 video", ".gif": "GIF animation"}
MAX_GIF_SECONDS = 30  # every GIF frame is held until the file is written: longer ones go to MP4
MAX_SIDE = 3840
FOLLOW_SMOOTHING_SECONDS = 0.5  # the camera follows the root's drift, not its sway
MARGIN = 1.2


class EncoderUnavailableError(AmdError):
    """The video encoder (imageio with imageio-ffmpeg) is not installed or has no ffmpeg."""


@dataclass(frozen=True)
class TurntableSettings:
    size: tuple[int, int] = (640, 480)
    fps: float = float(FPS)  # the motion's own rate: the file plays in real time
    turns: float = 1.0  # orbits over the whole recording
    start_yaw_degrees: float = 0.0  # 0: from the front (the audience's side, +Z)
    pitch_degrees: float = 12.0

    def check(self, suffix: str) -> None:
        if not (isinstance(self.size, tuple) and len(self.size) == 2):
            raise InvalidInputError(f"a turntable's size is (width, height) in pixels, got {self.size!r}")
        width, height = self.size
        if not all(isinstance(v, (int, np.integer)) and 16 <= v <= MAX_SIDE for v in (width, height)):
            raise InvalidInputError(f"a turntable's size must be 16..{MAX_SIDE} pixels a side, got {width}x{height}")
        if suffix == ".mp4" and (width % 2 or height % 2):
            raise InvalidInputError(
                f"an MP4 needs an even width and height (its colour is stored at half size), got "
                f"{width}x{height}: use {width + width % 2}x{height + height % 2}"
            )
        if not (math.isfinite(self.fps) and 1.0 <= self.fps <= 60.0):
            raise InvalidInputError(f"a turntable's frame rate must be 1..60 fps, got {self.fps}")
        if not (math.isfinite(self.turns) and 0.0 < abs(self.turns) <= 10.0):
            raise InvalidInputError(f"a turntable turns 0..10 times (not 0), got {self.turns}")
        if not (math.isfinite(self.pitch_degrees) and -80.0 <= self.pitch_degrees <= 80.0):
            raise InvalidInputError(f"the camera's height angle must be -80..80 degrees, got {self.pitch_degrees}")


def output_format(path: Path | str) -> str:
    """The file's suffix when it is one the recorder writes (".mp4" or ".gif")."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise InvalidInputError(
            f"{Path(path).name}: a turntable is written as .mp4 or .gif; name the file with one of them"
        )
    return suffix


def output_frame_count(motion_frames: int, fps: float) -> int:
    """How many frames a recording of `motion_frames` frames (at 20 fps) has at `fps`."""
    return max(1, int(round(motion_frames * fps / FPS)))


def turntable_cameras(joints: np.ndarray, settings: TurntableSettings = TurntableSettings()) -> list[OrbitCamera]:
    """One camera per output frame: orbiting `settings.turns` times at a fixed distance that
    fits every pose, aimed at the root's smoothed floor position."""
    from scipy.ndimage import gaussian_filter1d

    joints = _checked_joints(joints)
    count = output_frame_count(len(joints), settings.fps)
    motion_frames = np.arange(count) * (FPS / settings.fps)
    root = joints[:, 0, :][:, [0, 2]].astype(np.float64)
    if len(root) > 1:
        root = gaussian_filter1d(root, FOLLOW_SMOOTHING_SECONDS * FPS, axis=0, mode="nearest")
    centres = np.stack([np.interp(motion_frames, np.arange(len(root)), root[:, k]) for k in (0, 1)], axis=1)
    height = float(joints[..., 1].min() + joints[..., 1].max()) / 2.0
    # The radius that holds every pose around its own (smoothed) centre, from any side.
    offsets = joints.astype(np.float64) - np.concatenate(
        [root[:, :1], np.full((len(root), 1), height), root[:, 1:]], axis=1)[:, None, :]
    radius = max(float(np.linalg.norm(offsets, axis=2).max()), 0.1)
    width, image_height = settings.size
    half_fov = math.radians(OrbitCamera.fov_y_degrees) / 2.0
    half_fov = min(half_fov, math.atan(math.tan(half_fov) * width / image_height))
    distance = float(np.clip(MARGIN * radius / math.sin(half_fov), MIN_DISTANCE, MAX_DISTANCE))
    start = math.radians(settings.start_yaw_degrees)
    return [
        OrbitCamera(
            target=[x, height, z],
            yaw=start + 2.0 * math.pi * settings.turns * i / count,
            pitch=math.radians(settings.pitch_degrees),
            distance=distance,
        )
        for i, (x, z) in enumerate(centres)
    ]


def turntable_frames(
    joints: np.ndarray,
    segment_index: np.ndarray | None = None,
    palette: np.ndarray | None = None,
    contacts: np.ndarray | None = None,
    options: RenderOptions | None = None,
    stage_scene=None,
    settings: TurntableSettings = TurntableSettings(),
) -> Iterator[np.ndarray]:
    """The recording's images, (H, W, 3) uint8 each, drawn on a fresh EGL context that this
    generator makes and releases (close it on the thread that iterated it)."""
    joints = _checked_joints(joints)
    cameras = turntable_cameras(joints, settings)
    width, height = settings.size
    ctx = create_headless_context()
    try:
        renderer = SkeletonRenderer(ctx, options=options)
        target = OffscreenTarget(ctx, width, height)
        try:
            renderer.set_motion(joints, segment_index, palette, contacts)
            if stage_scene is not None:
                renderer.set_stage_scene(stage_scene)
            for i, camera in enumerate(cameras):
                renderer.draw(i * FPS / settings.fps, camera, width, height, target.framebuffer)
                yield target.read_rgb()
        finally:
            target.release()
            renderer.release()
    finally:
        ctx.release()


def recording(
    joints: np.ndarray,
    path: Path | str,
    segment_index: np.ndarray | None = None,
    palette: np.ndarray | None = None,
    contacts: np.ndarray | None = None,
    options: RenderOptions | None = None,
    stage_scene=None,
    settings: TurntableSettings = TurntableSettings(),
    should_stop: Callable[[], bool] | None = None,
) -> Generator[tuple[int, int], None, Path | None]:
    """Record step by step: yields (frames done, frames in all) after each frame and returns
    the written path, or None when `should_stop()` said to stop (nothing is left on disk)."""
    path = Path(path)
    suffix = output_format(path)
    settings.check(suffix)
    joints = _checked_joints(joints)
    count = output_frame_count(len(joints), settings.fps)
    if suffix == ".gif" and count / settings.fps > MAX_GIF_SECONDS:
        raise InvalidInputError(
            f"a GIF holds up to {MAX_GIF_SECONDS} s and this recording is {count / settings.fps:.0f} s: "
            "record an MP4, or fewer segments"
        )
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.stem}.partial{suffix}")
    writer = _Mp4Writer(partial, settings.fps) if suffix == ".mp4" else _GifWriter(partial, settings.fps)
    frames = turntable_frames(joints, segment_index, palette, contacts, options, stage_scene, settings)
    complete = False
    try:
        for done, image in enumerate(frames, start=1):
            writer.add(image)
            if should_stop is not None and should_stop():
                return None
            yield done, count
        writer.finish()
        os.replace(partial, path)
        complete = True
        return path
    finally:
        frames.close()  # releases the GL context on this thread
        writer.abandon()
        if not complete:
            partial.unlink(missing_ok=True)


def record_turntable(joints: np.ndarray, path: Path | str, progress: Callable[[int, int], None] | None = None,
                     should_stop: Callable[[], bool] | None = None, **kwargs) -> Path | None:
    """`recording` run to its end; `progress(done, total)` after each frame."""
    steps = recording(joints, path, should_stop=should_stop, **kwargs)
    while True:
        try:
            done, total = next(steps)
        except StopIteration as finished:
            return finished.value
        if progress is not None:
            progress(done, total)


def read_frames(path: Path | str) -> np.ndarray:
    """Every frame of a recording, (F, H, W, 3) uint8 (for checking what was written)."""
    imageio = _imageio()
    path = Path(path)
    if output_format(path) == ".gif":
        from PIL import Image, ImageSequence

        with Image.open(path) as image:
            return np.stack([np.asarray(frame.convert("RGB")) for frame in ImageSequence.Iterator(image)])
    reader = imageio.v2.get_reader(path, format="FFMPEG")
    try:
        return np.stack([np.asarray(frame)[..., :3] for frame in reader])
    finally:
        reader.close()


def _checked_joints(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints)
    if joints.ndim != 3 or joints.shape[2] != 3 or len(joints) == 0:
        raise InvalidInputError(f"a turntable needs joints (frames, joints, 3), got shape {joints.shape}")
    if not np.all(np.isfinite(joints)):
        raise InvalidInputError("the motion holds NaN or infinity: it cannot be recorded")
    return joints


def _imageio():
    try:
        import imageio
        import imageio_ffmpeg

        imageio_ffmpeg.get_ffmpeg_exe()
    except (ImportError, RuntimeError) as error:
        raise EncoderUnavailableError(
            f"recording needs imageio and imageio-ffmpeg ({error}): pip install imageio imageio-ffmpeg"
        ) from error
    return imageio


class _Mp4Writer:
    """H.264 frames streamed to ffmpeg as they come."""

    def __init__(self, path: Path, fps: float):
        self._writer = _imageio().v2.get_writer(
            path, format="FFMPEG", mode="I", fps=fps, codec="libx264", quality=8,
            pixelformat="yuv420p", macro_block_size=1, ffmpeg_log_level="error",
        )  # fmt: skip

    def add(self, image: np.ndarray) -> None:
        self._writer.append_data(image)

    def finish(self) -> None:
        writer, self._writer = self._writer, None
        writer.close()

    def abandon(self) -> None:
        if self._writer is not None:
            writer, self._writer = self._writer, None
            writer.close()


class _GifWriter:
    """Frames kept as 256-colour images (a quarter of RGB's memory), written by Pillow at the end."""

    def __init__(self, path: Path, fps: float):
        self._path, self._fps = path, fps
        self._frames: list = []

    def add(self, image: np.ndarray) -> None:
        from PIL import Image

        self._frames.append(Image.fromarray(image).quantize(colors=255, method=Image.Quantize.FASTOCTREE))

    def finish(self) -> None:
        first, *rest = self._frames
        # GIF delays are counted in hundredths of a second
        delay = max(2, round(100.0 / self._fps)) * 10
        first.save(self._path, format="GIF", save_all=True, append_images=rest, duration=delay, loop=0,
                   disposal=1, optimize=False)
        self._frames.clear()

    def abandon(self) -> None:
        self._frames.clear()
