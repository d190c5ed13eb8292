"""Spatial blocking in the studio: the stage, marks and paths wired to a window.

    window.stage = StageControls(window)

Draws the project's stage, every segment's end mark (the selected one bright, the others
dimmed) and the selected segment's floor path on the viewport's floor; lets the mouse place
them there (`stage_tool.FloorEditing`); adds the stage panel to the inspector and a Stage menu;
and warns on a timeline block whose motion leaves the stage or could not reach its mark.
"""

from __future__ import annotations

from PySide6.QtCore import QObject

from amd_core.stage import Stage
from amd_core.timeline import FPS, Timeline
from amd_studio.render.stage_renderable import MarkShape, StageScene
from amd_studio.ui.motion import TimelineMotion
from amd_studio.ui.palette import palette_array
from amd_studio.ui.stage_panel import StagePanel
from amd_studio.ui.stage_tool import FloorEditing

LEAVE_TOLERANCE = 0.02  # metres past the edge before a block warns


def stage_warnings(timeline: Timeline, motion: TimelineMotion, stage: Stage) -> dict[str, tuple[str, ...]]:
    """For each segment (by id) what its block warns about: its root leaving the stage (how far,
    when), and a mark its last generation could not reach."""
    warnings: dict[str, list[str]] = {}
    root = motion.joints[:, 0, :][:, [0, 2]] if motion.frames else None
    for index, segment in enumerate(timeline.segments):
        lines = []
        if root is not None and segment.take is not None and index < len(motion.starts):
            start = motion.starts[index]
            span = slice(start, min(start + segment.take.feature_rows, motion.frames))
            outside = stage.distance_outside(root[span])
            if len(outside) and outside.max() > LEAVE_TOLERANCE:
                first = int((outside > LEAVE_TOLERANCE).argmax())
                lines.append(f"leaves the stage, up to {outside.max():.1f} m past its edge "
                             f"(from {(start + first) / FPS:.1f} s)")
        report = segment.take.stage if segment.take is not None else None
        if report is not None and not report.reachable:
            lines.append(f"could not reach its mark: ended {report.end_error:.1f} m from it")
        if lines:
            warnings[segment.id] = lines
    return {key: tuple(lines) for key, lines in warnings.items()}


class StageControls(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.visible = True
        self.warnings: dict[str, tuple[str, ...]] = {}
        self._timeline: Timeline | None = None
        self.tool = FloorEditing(window.viewport, window.editor, window.selection,
                                 report=lambda text: window.statusBar().showMessage(text, 5000))
        self.panel = StagePanel(window.editor, end_of=self.end_of, warnings_of=self._warnings_of)
        window.inspector.layout().addWidget(self.panel)
        self.panel.show()  # children added to a window already on screen start hidden

        menu = window.menuBar().addMenu("S&tage")
        self.show_action = menu.addAction("Show stage, marks and paths")
        self.show_action.setCheckable(True)
        self.show_action.setChecked(True)
        self.show_action.toggled.connect(self.set_visible)
        menu.addSeparator()
        menu.addAction("Clear the segment's &mark", self.panel.clear_mark)
        menu.addAction("Clear the segment's floor &path", self.panel.clear_path)
        menu.addAction("Remove the path's last point (Backspace in the view)", self.tool.remove_last_path_point)
        help_action = menu.addAction("How to block…")
        help_action.triggered.connect(self._show_help)

        window.selection.changed.connect(self.refresh)
        window.motion_changed.connect(self.refresh)
        self.refresh()

    def _bind(self) -> None:
        """Follow `window.editor.timeline` (again after the document was replaced)."""
        timeline = self.window.editor.timeline
        if timeline is self._timeline:
            return
        if self._timeline is not None:
            self._timeline.changed.disconnect(self.refresh)
        self._timeline = timeline
        timeline.changed.connect(self.refresh)

    def set_visible(self, visible: bool) -> None:
        self.visible = bool(visible)
        self.tool.enabled = self.visible  # hidden marks are not edited blindly
        self.refresh()

    # ----- what the views show
    def refresh(self) -> None:
        self._bind()
        window = self.window
        timeline = window.editor.timeline
        self.warnings = stage_warnings(timeline, window.motion, timeline.settings.stage)
        view = window.timeline_view
        if getattr(view, "block_warnings", None) != self.warnings:
            view.block_warnings = self.warnings
            view.update()
        window.viewport.set_stage_scene(self.scene() if self.visible else None)
        self.panel.show_segment(window.selection.index)

    def scene(self) -> StageScene:
        timeline = self.window.editor.timeline
        selected = self.window.selection.index
        palette = palette_array(len(timeline))
        marks = tuple(
            MarkShape(segment.mark.x, segment.mark.z, segment.mark.facing, tuple(palette[index]), index == selected)
            for index, segment in enumerate(timeline.segments) if segment.mark is not None)
        path, start, colour = (), None, (1.0, 1.0, 1.0)
        if selected is not None and selected < len(timeline):
            path = timeline[selected].path
            start = self.start_of(selected)
            colour = tuple(palette[selected])
        return StageScene(timeline.settings.stage, marks, path, start, colour)

    def start_of(self, index: int) -> tuple[float, float]:
        """Where segment `index` starts on the floor: where the motion before it ends."""
        motion = self.window.motion
        if index == 0 or not motion.frames or index >= len(motion.starts):
            return (0.0, 0.0)
        frame = min(motion.starts[index], motion.frames) - 1
        x, _, z = motion.joints[frame, 0]
        return (float(x), float(z))

    def end_of(self, index: int) -> tuple[float, float] | None:
        """Where segment `index`'s motion ends now (None without one)."""
        timeline = self.window.editor.timeline
        motion = self.window.motion
        if timeline[index].take is None or index >= len(motion.starts):
            return None
        frame = min(motion.starts[index] + timeline[index].take.feature_rows, motion.frames) - 1
        x, _, z = motion.joints[frame, 0]
        return (float(x), float(z))

    def _warnings_of(self, index: int) -> tuple[str, ...]:
        timeline = self.window.editor.timeline
        if not 0 <= index < len(timeline):
            return ()
        return self.warnings.get(timeline[index].id, ())

    def _show_help(self) -> None:
        from PySide6.QtWidgets import QMessageBox

        QMessageBox.information(self.window, "Blocking on the stage", (
            "<p>Marks and paths belong to the selected segment, in metres on the floor (the timeline "
            "starts at 0, 0 facing +z, the front of an unturned stage).</p><table cellspacing=4>"
            "<tr><td><b>Ctrl+click</b></td><td>put the segment's end mark there</td></tr>"
            "<tr><td><b>Ctrl+drag</b></td><td>move the mark</td></tr>"
            "<tr><td><b>Ctrl+Shift+drag</b></td><td>turn the mark to face the mouse</td></tr>"
            "<tr><td><b>Alt+click</b></td><td>add a floor path point</td></tr>"
            "<tr><td><b>Alt+drag</b></td><td>move a path point</td></tr>"
            "<tr><td><b>Alt+Shift+click</b></td><td>remove a path point</td></tr>"
            "<tr><td><b>Backspace</b></td><td>remove the path's last point (in the view)</td></tr>"
            "<tr><td><b>Ctrl+Alt+drag</b></td><td>turn the stage about its centre</td></tr>"
            "</table><p>Then generate: the segment ends on its mark or follows its path, and the "
            "inspector says how close it came.</p>"))
