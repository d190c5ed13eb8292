"""Blocking with the mouse on the viewport's floor, for the selected segment.

    Ctrl+click              puts the segment's end mark there (Ctrl+drag moves it)
    Ctrl+Shift+drag         turns the mark to face where the mouse is (from the mark)
    Alt+click               adds a point to the end of the segment's floor path
    Alt+drag on a point     moves that path point (a drag from elsewhere moves the new point)
    Alt+Shift+click         on a path point removes it
    Backspace (viewport)    removes the path's last point
    Ctrl+Alt+drag           turns the stage about its centre, in whole degrees (no segment needed)

Installed as an event filter on the viewport: the presses it takes never reach the camera
(plain drags still orbit and pan). Where the mouse meets the floor comes from the camera's ray
(`OrbitCamera.ground_point`). Every edit goes through the `TimelineEditor`, one undo step per
press-drag-release.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import replace

import numpy as np
from PySide6.QtCore import QEvent, QObject, QPointF, Qt

from amd_core.stage import Mark
from amd_studio.ui.selection import Selection
from amd_studio.ui.undo import TimelineEditor

GRAB_PIXELS = 14  # a Ctrl+press this close to the mark (on screen) moves it instead of placing it
GRAB_METRES = 0.3  # ... or this close on the floor
# An Alt+press this close to a path point (on screen) grabs it; on screen only, so that points
# can be clicked close together on the floor when zoomed in.
POINT_GRAB_PIXELS = 10
MAX_REACH = 60.0  # metres from the eye: a press near the horizon is no place on the stage
AIM_MIN = 0.05  # metres from the mark before a drag gives it a facing


def facing_towards(origin, point) -> float:
    """The facing (radians, 0 = +Z, growing toward +X) from floor point `origin` to `point`."""
    return math.atan2(point[0] - origin[0], point[1] - origin[1])


class FloorEditing(QObject):
    """Turns modified mouse presses on `viewport` into mark and path edits of the selected segment."""

    MOVE, AIM, POINT, TURN = "move", "aim", "point", "turn"

    def __init__(self, viewport, editor: TimelineEditor, selection: Selection, report=None):
        super().__init__(viewport)
        self.viewport = viewport
        self.editor = editor
        self.selection = selection
        self.report = report or (lambda text: None)  # a line for the status bar
        self.enabled = True
        self._drag: str | None = None
        self._grab_offset = np.zeros(2)
        self._point = -1  # the path point a POINT drag moves
        self._turn_from = (0.0, 0.0)  # a TURN drag: the stage's rotation and the mouse's bearing at the press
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
        if not (ctrl or alt):
            return False  # the camera's: orbit, pan
        self.viewport.setFocus(Qt.FocusReason.MouseFocusReason)
        self._token = next(self._drags)
        if ctrl and alt:
            return self._start_turn(event.position())
        index = self.selection.index
        if index is None:
            self.report("Select a segment first: marks and paths belong to the selected segment")
            return True
        point = self.floor_point(event.position())
        if point is None:
            self.report("That is above the horizon: click on the floor")
            return True
        if alt:
            self._press_path(index, event.position(), point, remove=shift)
            return True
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
        if point is None:
            return
        if self._drag == self.TURN:
            self._turn_to(point)
            return
        if index is None:
            return
        if self._drag == self.POINT:
            self._move_path_point(index, point + self._grab_offset)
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
    def path_point_at(self, index: int, position: QPointF) -> int | None:
        """The segment's path point drawn within `POINT_GRAB_PIXELS` of `position` (the nearest), or None."""
        best, best_distance = None, POINT_GRAB_PIXELS
        for number, (x, z) in enumerate(self.editor.timeline[index].path):
            offset = self.screen_point(x, z) - position
            distance = math.hypot(offset.x(), offset.y())
            if distance <= best_distance:
                best, best_distance = number, distance
        return best

    def _press_path(self, index: int, position: QPointF, point: np.ndarray, remove: bool) -> None:
        grabbed = self.path_point_at(index, position)
        if remove:
            if grabbed is None:
                self.report("No path point there: Alt+Shift+click on a point to remove it")
            else:
                self.remove_path_point(index, grabbed)
            return
        if grabbed is None:  # a new point at the end; dragging on moves it
            self.add_path_point(index, point)
            grabbed = len(self.editor.timeline[index].path) - 1
        x, z = self.editor.timeline[index].path[grabbed]
        self._point, self._grab_offset = grabbed, np.array([x, z]) - point
        self._drag = self.POINT

    def _move_path_point(self, index: int, point: np.ndarray) -> None:
        path = list(self.editor.timeline[index].path)
        if not 0 <= self._point < len(path):
            return  # the path changed under the drag (an undo)
        path[self._point] = (float(point[0]), float(point[1]))
        self.editor.set_path(index, path, merge=self._token)

    def add_path_point(self, index: int, point) -> None:
        path = self.editor.timeline[index].path + ((float(point[0]), float(point[1])),)
        self.editor.set_path(index, path, merge=self._token)
        if len(path) == 1:
            self.report("Path started: Alt+click more points (Alt+drag one to move it); "
                        "the segment travels through them")

    def remove_path_point(self, index: int, number: int) -> None:
        path = self.editor.timeline[index].path
        self.editor.set_path(index, path[:number] + path[number + 1:])

    def remove_last_path_point(self) -> None:
        index = self.selection.index
        if index is None or not self.editor.timeline[index].path:
            return
        self.editor.set_path(index, self.editor.timeline[index].path[:-1])

    # ----- the stage's turn
    def _start_turn(self, position: QPointF) -> bool:
        point = self.floor_point(position)
        if point is None:
            self.report("That is above the horizon: Ctrl+Alt+drag on the floor to turn the stage")
            return True
        stage = self.editor.timeline.settings.stage
        if math.dist((stage.x, stage.z), point) < AIM_MIN:
            self.report("Ctrl+Alt+drag from away from the stage's centre: it turns about its centre")
            return True
        self._turn_from = (stage.rotation, math.degrees(facing_towards((stage.x, stage.z), point)))
        self._drag = self.TURN
        return True

    def _turn_to(self, point: np.ndarray) -> None:
        stage = self.editor.timeline.settings.stage
        if math.dist((stage.x, stage.z), point) < AIM_MIN:
            return  # over the centre the bearing jumps about
        rotation, bearing = self._turn_from
        turned = round(rotation + math.degrees(facing_towards((stage.x, stage.z), point)) - bearing)
        if turned != stage.rotation:
            self.editor.set_stage(replace(stage, rotation=turned), merge=("turn", self._token))
