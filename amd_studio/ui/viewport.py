"""The 3D viewport: a QOpenGLWidget hosting the Qt-free `SkeletonRenderer`.

Left drag orbits, middle drag (or Shift+left) pans, the wheel zooms. With "follow" on, the
camera target chases the character's root smoothly (frame-rate independent). The renderer
lives on Qt's GL context, wrapped by moderngl, and is released before that context goes.
"""

from __future__ import annotations

import math
import time

import numpy as np
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtGui import QMouseEvent, QSurfaceFormat, QWheelEvent
from PySide6.QtOpenGLWidgets import QOpenGLWidget
from PySide6.QtWidgets import QWidget

from amd_studio.render.camera import OrbitCamera
from amd_studio.ui.motion import TimelineMotion
from amd_studio.ui.palette import palette_array

ORBIT_RADIANS_PER_PIXEL = 0.008
# A move of the playhead by more than this many frames at once is a jump (Home, End, a segment
# jump, a click on the ruler): a followed character is then framed at once, not chased.
JUMP_FRAMES = 10


def gl_format() -> QSurfaceFormat:
    """OpenGL 3.3 core with depth, what the renderer's shaders need.

    No multisampling: the grid and bones are anti-aliased in their shaders, and 4x MSAA costs
    about 2.4 times the CPU per frame on a software rasteriser.
    """
    surface = QSurfaceFormat()
    surface.setVersion(3, 3)
    surface.setProfile(QSurfaceFormat.OpenGLContextProfile.CoreProfile)
    surface.setDepthBufferSize(24)
    return surface


class Viewport(QOpenGLWidget):
    gl_failed = Signal(str)

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setFormat(gl_format())
        self.setMinimumSize(320, 240)
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        self.setAccessibleName("Viewport")
        self.camera = OrbitCamera()
        self.follow = True
        self.frame = 0.0
        self._jumped = False
        self.ctx = None
        self.renderer = None
        self.gl_error: str | None = None
        self.draw_seconds = 0.0  # time of the last paintGL, for the status bar
        self._motion: TimelineMotion | None = None
        self._motion_dirty = False
        self._preview: np.ndarray | None = None
        self._preview_start = 0
        self._preview_dirty = False
        self._stage_scene = None  # amd_studio.render.stage_renderable.StageScene, or None
        self._drag_from: QPointF | None = None
        self._drag_button = Qt.MouseButton.NoButton
        self._drag_pans = False
        self._last_paint = time.perf_counter()

    # ----- data from the window
    def set_motion(self, motion: TimelineMotion) -> None:
        self._motion, self._motion_dirty = motion, True
        self.update()

    def set_preview(self, joints: np.ndarray | None, start_frame: int = 0) -> None:
        self._preview, self._preview_start, self._preview_dirty = joints, start_frame, True
        self.update()

    def set_stage_scene(self, scene) -> None:
        """The stage, marks and path to draw on the floor (a StageScene, None for none)."""
        if scene != self._stage_scene:
            self._stage_scene = scene
            self.update()

    def set_frame(self, frame: float) -> None:
        if abs(float(frame) - self.frame) > JUMP_FRAMES:
            self._jumped = True
        self.frame = float(frame)
        self.update()

    def set_follow(self, follow: bool) -> None:
        self.follow = bool(follow)
        self.update()

    def reset_view(self) -> None:
        self.camera.reset()
        if self._motion is not None and self._motion.frames:
            pose = self._motion.pose_at(self.frame)
            self.camera.target[[0, 2]] = pose[0, [0, 2]]
        self.update()

    # ----- GL life
    def initializeGL(self) -> None:
        import moderngl

        from amd_studio.render.renderer import SkeletonRenderer

        try:
            self.ctx = moderngl.create_context()
            self.renderer = SkeletonRenderer(self.ctx)
        except Exception as error:  # noqa: BLE001 - no usable GL: the rest of the studio still works
            self.gl_error = f"The 3D view is unavailable: {error}"
            self.renderer = None
            self.gl_failed.emit(self.gl_error)
            return
        self._motion_dirty = self._preview_dirty = True
        context = self.context()
        context.aboutToBeDestroyed.connect(self.release_gl)

    def release_gl(self) -> None:
        """Free the renderer's GL objects while Qt's context is still there."""
        if self.renderer is None:
            return
        self.makeCurrent()
        self.renderer.release()
        self.renderer = None
        self.doneCurrent()

    def paintGL(self) -> None:
        now = time.perf_counter()
        dt, self._last_paint = min(now - self._last_paint, 0.25), now
        if self.renderer is None:
            return
        renderer = self.renderer
        if self._motion_dirty:
            self._motion_dirty = False
            motion = self._motion
            # with no motion yet the rest pose stands there, so the view is never empty
            if motion is not None and motion.frames:
                count = int(motion.segment_index.max()) + 1 if len(motion.segment_index) else 1
                renderer.set_motion(motion.joints, motion.segment_index, palette_array(count), motion.contacts)
            else:
                renderer.clear_motion()
        if self._preview_dirty:
            self._preview_dirty = False
            if self._preview is None:
                renderer.clear_preview()
            else:
                renderer.set_preview(self._preview, self._preview_start)
        renderer.set_stage_scene(self._stage_scene)  # uploaded only when it changed
        if self.follow:
            root = renderer.root_position(self.frame)
            if root is None and self._preview is not None:
                root = self._preview[min(max(int(self.frame) - self._preview_start, 0), len(self._preview) - 1), 0]
            if root is not None:
                # after a jump the character is framed at once; while playing it is chased smoothly
                self.camera.follow(root, 1e9 if self._jumped else dt)
        self._jumped = False
        ratio = self.devicePixelRatioF()
        width, height = max(int(self.width() * ratio), 1), max(int(self.height() * ratio), 1)
        target = self.ctx.detect_framebuffer(self.defaultFramebufferObject())
        renderer.draw(self.frame, self.camera, width, height, target)
        self.draw_seconds = time.perf_counter() - now

    # ----- mouse
    def mousePressEvent(self, event: QMouseEvent) -> None:
        self._drag_from = event.position()
        self._drag_button = event.button()
        # decided at the press, so releasing Shift mid-drag does not switch to orbiting
        self._drag_pans = event.button() == Qt.MouseButton.MiddleButton or (
            event.button() == Qt.MouseButton.LeftButton
            and bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
        )

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        if self._drag_from is None:
            return
        delta = event.position() - self._drag_from
        self._drag_from = event.position()
        if self._drag_pans:
            self.follow_off_for_pan()
            self.camera.pan(delta.x(), delta.y(), max(self.height(), 1))
        elif self._drag_button == Qt.MouseButton.LeftButton:
            self.camera.orbit(-delta.x() * ORBIT_RADIANS_PER_PIXEL, delta.y() * ORBIT_RADIANS_PER_PIXEL)
        self.update()

    def follow_off_for_pan(self) -> None:
        # panning away from the character while it is being followed would be undone at once
        if self.follow:
            self.follow = False
            window = self.window()
            action = getattr(window, "follow_action", None)
            if action is not None:
                action.setChecked(False)

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        self._drag_from = None
        self._drag_button = Qt.MouseButton.NoButton

    def wheelEvent(self, event: QWheelEvent) -> None:
        steps = event.angleDelta().y() / 120.0
        if not math.isclose(steps, 0.0):
            self.camera.zoom(steps)
            self.update()
