"""The 3D viewport: a widget showing the Qt-free `SkeletonRenderer` on a GL window of its own.

Left drag orbits, middle drag (or Shift+left) pans, the wheel zooms. With "follow" on, the
camera target chases the character's root smoothly (frame-rate independent). `set_view` turns
the camera to a front, side or top view that frames the character (orbiting makes it free
again); `set_second_view` adds a small inset with another of them, following the character.
A frame counter is drawn over the picture. The scene is drawn on a `SceneSurface` (a
QOpenGLWindow embedded with `createWindowContainer`, so no other widget's repaint goes through
OpenGL); its renderer lives on that window's context, wrapped by moderngl, and is released
before the context goes. Mouse input reaches the widget's own handlers (and event filters)
whether it comes from the surface or is sent to the widget.
"""

from __future__ import annotations

import math
import time

import numpy as np
from PySide6.QtCore import QPointF, Qt, Signal
from PySide6.QtGui import QImage, QMouseEvent, QSurfaceFormat, QWheelEvent
from PySide6.QtWidgets import QVBoxLayout, QWidget

from amd_studio.render.camera import OrbitCamera
from amd_studio.render.camera_presets import aim_preset, preset, preset_camera
from amd_studio.render.overlay_images import PlacedImage
from amd_studio.render.renderer import RenderOptions
from amd_studio.ui.motion import TimelineMotion
from amd_studio.ui.palette import palette_array
from amd_studio.ui.viewport_overlay import OverlayText, frame_counter_text
from amd_studio.ui.viewport_surface import SceneSurface

ORBIT_RADIANS_PER_PIXEL = 0.008
# A move of the playhead by more than this many frames at once is a jump (Home, End, a segment
# jump, a click on the ruler): a followed character is then framed at once, not chased.
JUMP_FRAMES = 10
INSET_FRACTION = 0.34  # the second view's width and height, as a fraction of the main view's
INSET_MARGIN = 10  # pixels between the inset and the view's edges
INSET_NAME_OFFSET = 4  # pixels from the inset's top-left corner to its view name
INSET_BORDER = (0.55, 0.58, 0.62)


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


class Viewport(QWidget):
    gl_failed = Signal(str)
    view_changed = Signal(object)  # the preset's name ("front", "side", "top") or None: free
    frame_swapped = Signal()  # a frame of the view is on screen

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setMinimumSize(320, 240)
        self.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        self.setAccessibleName("Viewport")
        self.surface = SceneSurface(self, gl_format())
        self.surface.frameSwapped.connect(self.frame_swapped)
        self.surface_container = QWidget.createWindowContainer(self.surface, self)
        self.surface_container.setFocusPolicy(Qt.FocusPolicy.NoFocus)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.surface_container)
        self.camera = OrbitCamera()
        self.follow = True
        self.frame = 0.0
        self._jumped = False
        self.ctx = None
        self.renderer = None
        self.options = RenderOptions()  # the View menu's toggles; the renderer draws with them
        self.view_name: str | None = None  # the preset the camera shows, None: orbiting freely
        self._free_camera: tuple | None = None  # the orbit view to go back to from a preset
        self.second_view: str | None = None  # the inset's preset, None: no inset
        self.overlay = OverlayText("frameCounter")
        self.inset_label = OverlayText("secondViewName", visible=False)
        self._overlay_images = None  # amd_studio.render.overlay_images.OverlayImages, with the renderer
        self.gl_error: str | None = None
        self.draw_seconds = 0.0  # time of the last frame drawn, for the status bar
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

    def update(self, *_area) -> None:
        """Draw the view again (on the next frame of its surface). The widget itself has
        nothing to paint: a repaint of it would only cost the window a flush."""
        self.surface.update()

    # ----- data from the window
    def set_motion(self, motion: TimelineMotion) -> None:
        self._motion, self._motion_dirty = motion, True
        self._show_counter()
        self.update()

    def set_preview(self, joints: np.ndarray | None, start_frame: int = 0) -> None:
        self._preview, self._preview_start, self._preview_dirty = joints, start_frame, True
        self.update()

    def set_stage_scene(self, scene) -> None:
        """The stage, marks and path to draw on the floor (a StageScene, None for none)."""
        if scene != self._stage_scene:
            self._stage_scene = scene
            self.update()

    @property
    def stage_scene(self):
        return self._stage_scene

    def set_frame(self, frame: float) -> None:
        if abs(float(frame) - self.frame) > JUMP_FRAMES:
            self._jumped = True
        self.frame = float(frame)
        self._show_counter()
        self.update()

    def set_follow(self, follow: bool) -> None:
        self.follow = bool(follow)
        self.update()

    def reset_view(self) -> None:
        self._set_view_name(None)
        self._free_camera = None
        self.camera.reset()
        if self._motion is not None and self._motion.frames:
            pose = self._motion.pose_at(self.frame)
            self.camera.target[[0, 2]] = pose[0, [0, 2]]
        self.update()

    # ----- views
    def set_view(self, name: str | None) -> None:
        """Turn to the named preset, framing the character at the playhead (and at its root
        when following); None goes back to the orbit view the user had before the presets."""
        if name is None:
            if self._free_camera is not None:
                target, self.camera.yaw, self.camera.pitch, self.camera.distance = self._free_camera
                self.camera.target = target.copy()
                self._free_camera = None
            self._set_view_name(None)
            self.update()
            return
        preset(name)  # an unknown name is refused before anything moves
        if self.view_name is None:
            camera = self.camera
            self._free_camera = (camera.target.copy(), camera.yaw, camera.pitch, camera.distance)
        pose = self._pose_at_playhead()
        aim_preset(self.camera, name, pose, self._aspect(), pose[0, [0, 2]] if self.follow else None)
        self._set_view_name(name)
        self.update()

    def set_second_view(self, name: str | None) -> None:
        """Show another preset in an inset at the bottom right (None: no inset)."""
        if name is not None:
            self.inset_label.set_text(preset(name).title)
        self.second_view = name
        self.inset_label.visible = name is not None
        self.update()

    def set_overlay_visible(self, visible: bool) -> None:
        self.overlay.visible = bool(visible)
        self.update()

    def _set_view_name(self, name: str | None) -> None:
        if name != self.view_name:
            self.view_name = name
            self.view_changed.emit(name)

    def _pose_at_playhead(self) -> np.ndarray:
        from amd_studio.ui.motion import rest_pose

        if self._motion is not None and self._motion.frames:
            return self._motion.pose_at(self.frame)
        return rest_pose()

    def _aspect(self) -> float:
        return max(self.width(), 1) / max(self.height(), 1)

    def inset_rect(self) -> tuple[int, int, int, int]:
        """The inset's (x, y, width, height) in device pixels, y from the bottom (GL's way)."""
        ratio = self.devicePixelRatioF()
        width, height = max(int(self.width() * ratio), 1), max(int(self.height() * ratio), 1)
        margin = int(INSET_MARGIN * ratio)
        inset_w, inset_h = max(int(width * INSET_FRACTION), 16), max(int(height * INSET_FRACTION), 16)
        return width - inset_w - margin, margin, inset_w, inset_h

    def overlay_rects(self) -> dict[str, tuple[int, int, int, int]]:
        """Where the text shown over the view lies: (x, y, width, height) in logical pixels,
        y from the top, for each overlay that shows."""
        rects = {}
        if self.overlay.visible:
            rects[self.overlay.name] = (INSET_MARGIN, INSET_MARGIN, *self.overlay.size())
        if self.inset_label.visible and self.second_view is not None:
            x, y, w, h = self.inset_rect()
            ratio = self.devicePixelRatioF()
            top = self.height() - int((y + h) / ratio)
            rects[self.inset_label.name] = (int(x / ratio) + INSET_NAME_OFFSET, top + INSET_NAME_OFFSET,
                                            *self.inset_label.size())
        return rects

    def _placed_overlays(self, ratio: float) -> list[PlacedImage]:
        rects = self.overlay_rects()
        return [PlacedImage(text.name, text.pixels(ratio), round(rects[text.name][0] * ratio),
                            round(rects[text.name][1] * ratio))
                for text in (self.overlay, self.inset_label) if text.name in rects]

    def _show_counter(self) -> None:
        self.overlay.set_text(frame_counter_text(self.frame, self._motion))

    # ----- GL life (called by the surface with its context current)
    def initialize_gl(self) -> None:
        import moderngl

        from amd_studio.render.overlay_images import OverlayImages
        from amd_studio.render.renderer import SkeletonRenderer

        try:
            self.ctx = moderngl.create_context()
            self.renderer = SkeletonRenderer(self.ctx, options=self.options)
            self._overlay_images = OverlayImages(self.ctx)
        except Exception as error:  # noqa: BLE001 - no usable GL: the rest of the studio still works
            if self.renderer is not None:
                self.renderer.release()
            self.gl_error = f"The 3D view is unavailable: {error}"
            self.renderer = None
            self.gl_failed.emit(self.gl_error)
            return
        self._motion_dirty = self._preview_dirty = True
        self.surface.context().aboutToBeDestroyed.connect(self.release_gl)

    def release_gl(self) -> None:
        """Free the renderer's GL objects while the surface's context is still there."""
        if self.renderer is None:
            return
        self.surface.makeCurrent()
        self.renderer.release()
        self.renderer = None
        if self._overlay_images is not None:
            self._overlay_images.release()
            self._overlay_images = None
        self.surface.doneCurrent()

    def paint_gl(self, framebuffer_id: int) -> None:
        """A frame on screen, into the surface's framebuffer."""
        if self.renderer is None:
            return
        width, height = self._device_size()
        self._draw(self.ctx.detect_framebuffer(framebuffer_id), width, height)

    def grabFramebuffer(self) -> QImage:
        """The view drawn afresh as it would show now (the text over it included), as an RGB
        image in device pixels; an empty image while GL has not started."""
        from amd_studio.render.headless import OffscreenTarget

        if self.renderer is None:
            return QImage()
        width, height = self._device_size()
        self.surface.makeCurrent()
        target = OffscreenTarget(self.ctx, width, height)
        try:
            self._draw(target.framebuffer, width, height)
            pixels = target.read_rgb()
        finally:
            target.release()
            self.surface.doneCurrent()
        image = QImage(pixels.data, width, height, 3 * width, QImage.Format.Format_RGB888).copy()
        image.setDevicePixelRatio(self.devicePixelRatioF())
        return image

    def _device_size(self) -> tuple[int, int]:
        ratio = self.devicePixelRatioF()
        return max(int(self.width() * ratio), 1), max(int(self.height() * ratio), 1)

    def _draw(self, target, width: int, height: int) -> None:
        now = time.perf_counter()
        dt, self._last_paint = min(now - self._last_paint, 0.25), now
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
        renderer.draw(self.frame, self.camera, width, height, target)
        if self.second_view is not None:
            self._draw_inset(target)
        self._overlay_images.draw(target, width, height, self._placed_overlays(self.devicePixelRatioF()))
        self.draw_seconds = time.perf_counter() - now

    def _draw_inset(self, target) -> None:
        """The second view in its corner, framed on the character and following its root."""
        x, y, w, h = self.inset_rect()
        target.clear(*INSET_BORDER, 1.0, viewport=(x - 2, y - 2, w + 4, h + 4))
        pose = self._pose_at_playhead()
        camera = preset_camera(self.second_view, pose, w / h, pose[0, [0, 2]])
        self.renderer.draw(self.frame, camera, w, h, target, origin=(x, y))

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
            self._set_view_name(None)  # orbiting away from a preset: the camera is free again
            self._free_camera = None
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
