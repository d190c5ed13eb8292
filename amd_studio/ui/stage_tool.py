"""Blocking with the mouse on the viewport's floor, for the selected segment.

    Ctrl+click              puts the segment's end mark there (Ctrl+drag moves it)
    Ctrl+Shift+drag         turns the mark to face where the mouse is (from the mark)
    Alt+click               adds a point to the segment's floor path
    Backspace (viewport)    removes the path's last point

Installed as an event filter on the viewport: the presses it takes never reach the camera
(plain drags still orbit and pan). Where the mouse meets the floor comes from the camera's ray
(`OrbitCamera.ground_point`). Every edit goes through the `TimelineEditor`, one undo step per
press-drag-release.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
from PySide6.QtCore import QEvent, QObject, QPointF, Qt

from amd_core.stage import Mark
from amd_studio.ui.selection import Selection
from amd_studio.ui.undo import TimelineEditor

GRAB_PIXELS = 14  # a Ctrl+press this close to the mark (on screen) moves it instead of placing it
GRAB_METRES = 0.3  # ... or this close on the floor
MAX_REACH = 60.0  # metres from the eye: a press near the horizon is no place on the stage
AIM_MIN = 0.05  # metres from the mark before a drag gives it a facing


def facing_towards(origin, point) -> float:
    """The facing (radians, 0 = +Z, growing toward +X) from floor point `origin` to `point`."""
    return math.atan2(point[0] - origin[0], point[1] - origin[1])


class FloorEditing(QObject):
    """Turns modified mouse presses on `viewport` into mark and path edits of the selected segment."""

    MOVE, AIM = "move", "aim"

    def __init__(self, viewport, editor: TimelineEditor, selection: Selection, report=None):
        super().__init__(viewport)
        self.viewport = viewport
        self.editor = editor
        self.selection = selection
        self.report = report or (lambda text: None)  # a line for the status bar
        self.enabled = True
        self._drag: str | None = None
        self._grab_offset = np.zeros(2)
        self._drags = itertools.count()
        self._token = 0
        viewport.installEventFilter(self)

    # ----- geometry
    def floor_point(self, position: QPointF) -> np.ndarray | None:
        """(x, z) where the pixel under `position` (widget pixels) meets the floor, or None."""
        view = self.viewport
        renderer = getattr(view, "renderer", None)
        floor = renderer.options.floor_height if renderer is not None else 0.0
        hit = view.camera.ground_point(position.x(), position.y(), max(view.width(), 1), max(view.height(), 1),
                                       floor)
        if hit is None or np.linalg.norm(hit - view.camera.eye()) > MAX_REACH:
            return None
        return hit[[0, 2]]

    def screen_point(self, x: float, z: float) -> QPointF:
        """The widget pixel showing floor point (x, z) (for tests and grabbing)."""
        view = self.viewport
        floor = view.renderer.options.floor_height if getattr(view, "renderer", None) is not None else 0.0
        column, row = view.camera.project(np.array([x, floor, z]), max(view.width(), 1), max(view.height(), 1))
        return QPointF(float(column), float(row))

    # ----- events
    def eventFilter(self, watched, event) -> bool:
        if watched is not self.viewport or not self.enabled:
            return False
        kind = event.type()
        if kind == QEvent.Type.MouseButtonPress:
            return self._press(event)
        if kind == QEvent.Type.MouseMove and self._drag is not None:
            self._move(event.position())
            return True
        if kind == QEvent.Type.MouseButtonRelease and self._drag is not None:
            self._drag = None
            return True
        if kind == QEvent.Type.KeyPress and event.key() == Qt.Key.Key_Backspace and not event.modifiers():
            self.remove_last_path_point()
            return True
        return False

    def _press(self, event) -> bool:
        if event.button() != Qt.MouseButton.LeftButton:
            return False
        modifiers = event.modifiers()
        ctrl = bool(modifiers & Qt.KeyboardModifier.ControlModifier)
        shift = bool(modifiers & Qt.KeyboardModifier.ShiftModifier)
        alt = bool(modifiers & Qt.KeyboardModifier.AltModifier)
        if not (ctrl or alt) or (ctrl and alt):
            return False  # the camera's: orbit, pan
        self.viewport.setFocus(Qt.FocusReason.MouseFocusReason)
        index = self.selection.index
        if index is None:
            self.report("Select a segment first: marks and paths belong to the selected segment")
            return True
        point = self.floor_point(event.position())
        if point is None:
            self.report("That is above the horizon: click on the floor")
            return True
        if alt:
            self.add_path_point(index, point)
            return True
        self._token = next(self._drags)
        mark = self.editor.timeline[index].mark
        if shift:
            if mark is None:  # no mark yet: this press places it, the drag aims it
                self._set_mark(index, Mark(float(point[0]), float(point[1])))
            self._drag = self.AIM
            return True
        if mark is not None and self._grabs(mark, event.position(), point):
            self._grab_offset = np.array([mark.x, mark.z]) - point
        else:
            self._grab_offset = np.zeros(2)
            facing = None if mark is None else mark.facing
            self._set_mark(index, Mark(float(point[0]), float(point[1]), facing))
        self._drag = self.MOVE
        return True

    def _grabs(self, mark: Mark, position: QPointF, point: np.ndarray) -> bool:
        on_screen = self.screen_point(mark.x, mark.z) - position
        return math.hypot(on_screen.x(), on_screen.y()) <= GRAB_PIXELS or \
            math.dist((mark.x, mark.z), point) <= GRAB_METRES

    def _move(self, position: QPointF) -> None:
        index = self.selection.index
        point = self.floor_point(position)
        if index is None or point is None:
            return
        mark = self.editor.timeline[index].mark
        if self._drag == self.MOVE:
            x, z = point + self._grab_offset
            facing = None if mark is None else mark.facing
            self._set_mark(index, Mark(float(x), float(z), facing))
        elif mark is not None and math.dist((mark.x, mark.z), point) >= AIM_MIN:
            self._set_mark(index, Mark(mark.x, mark.z, facing_towards((mark.x, mark.z), point)))

    def _set_mark(self, index: int, mark: Mark) -> None:
        self.editor.set_mark(index, mark, merge=self._token)

    # ----- paths
    def add_path_point(self, index: int, point) -> None:
        path = self.editor.timeline[index].path + ((float(point[0]), float(point[1])),)
        self.editor.set_path(index, path)
        if len(path) == 1:
            self.report("Path started: Alt+click more points; the segment travels through them")

    def remove_last_path_point(self) -> None:
        index = self.selection.index
        if index is None or not self.editor.timeline[index].path:
            return
        self.editor.set_path(index, self.editor.timeline[index].path[:-1])
