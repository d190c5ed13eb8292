"""The stage part of the inspector: the selected segment's end mark as numbers, its floor path,
how close its last generation came (or why it could not), and the stage's size and place.

Coordinates are the motion's world (`amd_core.stage`): metres, the timeline starts at the origin
facing +Z, +X on the dancer's left; facing in degrees, 0 toward +Z, 90 toward +X. The stage's
turn uses the same degrees for the way its front edge faces (0: toward +Z).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace

from PySide6.QtCore import QEvent, QObject, Qt
from PySide6.QtWidgets import (
    QCheckBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from amd_core.errors import AmdError
from amd_core.stage import Mark
from amd_core.timeline import SegmentState
from amd_studio.ui.undo import TimelineEditor

NO_MARK = "No mark: Ctrl+click the floor, or tick it to start from where the segment ends"
PATH_HINT = ("Alt+click the floor to add points, Alt+drag one to move it, Alt+Shift+click one to remove it; "
             "Backspace in the view removes the last")
WARNING_STYLE = "color: #e0a030"


class _KeysStayInBoxes(QObject):
    """Keys a number box uses (digits, arrows, Backspace, ...) go to it, not to the window's
    single-key shortcuts."""

    def eventFilter(self, watched, event) -> bool:
        if event.type() == QEvent.Type.ShortcutOverride:
            if not event.modifiers() & (Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.AltModifier):
                event.accept()
                return True
        return False


def _number_box(low: float, high: float, suffix: str, decimals: int = 2, step: float = 0.1) -> QDoubleSpinBox:
    box = QDoubleSpinBox()
    box.setRange(low, high)
    box.setDecimals(decimals)
    box.setSingleStep(step)
    box.setSuffix(suffix)
    box.setKeyboardTracking(False)
    return box


class StagePanel(QWidget):
    """Takes the editor; `show_segment(index)` follows the selection, `refresh()` the document.

    `end_of` (index -> (x, z) or None) says where a segment's motion ends now, where ticking
    "End mark" puts the mark; `warnings_of` (index -> lines) what the timeline warns about it.
    """

    def __init__(self, editor: TimelineEditor, parent: QWidget | None = None,
                 end_of: Callable[[int], tuple[float, float] | None] | None = None,
                 warnings_of: Callable[[int], tuple[str, ...]] | None = None):
        super().__init__(parent)
        self.editor = editor
        self.end_of = end_of or (lambda index: None)
        self.warnings_of = warnings_of or (lambda index: ())
        self._index: int | None = None
        self._updating = False
        self._keys = _KeysStayInBoxes(self)

        self.has_mark = QCheckBox("End mark")
        self.has_mark.setToolTip("Where the segment should end on the stage")
        self.mark_x = _number_box(-100.0, 100.0, " m")
        self.mark_x.setToolTip("x: metres toward the dancer's left at the start (+X)")
        self.mark_z = _number_box(-100.0, 100.0, " m")
        self.mark_z.setToolTip("z: metres toward +Z, where the dancer faces at the start")
        self.has_facing = QCheckBox("Facing")
        self.has_facing.setToolTip("Which way the dancer faces at the end (Ctrl+Shift+drag from the mark)")
        self.facing = _number_box(-180.0, 180.0, "°", decimals=0, step=15.0)
        self.facing.setWrapping(True)
        self.facing.setToolTip("Degrees: 0 faces +Z (the way the dancer faces at the start), 90 the dancer's "
                               "left (+X), 180 the other way")
        self.clear_mark_button = QPushButton("Clear mark")
        self.mark_hint = QLabel(NO_MARK)
        self.mark_hint.setWordWrap(True)
        self.path_label = QLabel()
        self.path_label.setWordWrap(True)
        self.clear_path_button = QPushButton("Clear path")
        self.result = QLabel()
        self.result.setWordWrap(True)
        self.result.setObjectName("stageResult")
        self.warnings = QLabel()
        self.warnings.setWordWrap(True)
        self.warnings.setStyleSheet(WARNING_STYLE)

        self.stage_width = _number_box(0.5, 200.0, " m", step=0.5)
        self.stage_depth = _number_box(0.5, 200.0, " m", step=0.5)
        self.stage_x = _number_box(-100.0, 100.0, " m", step=0.5)
        self.stage_z = _number_box(-100.0, 100.0, " m", step=0.5)
        self.stage_rotation = _number_box(-180.0, 180.0, "°", decimals=0, step=15.0)
        self.stage_rotation.setWrapping(True)
        self.stage_width.setToolTip("Across (along x when the stage is not turned)")
        self.stage_depth.setToolTip("From the back to the front edge (along z when the stage is not turned)")
        self.stage_x.setToolTip("The stage's centre; 0, 0 is where the timeline starts")
        self.stage_z.setToolTip("The stage's centre")
        self.stage_rotation.setToolTip(
            "Which way the front edge faces, in degrees: 0 toward +z (where the dancer faces at the start), "
            "90 toward +x; Ctrl+Alt+drag in the view turns it")

        mark_row = QHBoxLayout()
        for label, box in (("x", self.mark_x), ("z", self.mark_z)):
            mark_row.addWidget(QLabel(label))
            mark_row.addWidget(box, 1)
        facing_row = QHBoxLayout()
        facing_row.addWidget(self.has_facing)
        facing_row.addWidget(self.facing, 1)
        facing_row.addWidget(self.clear_mark_button)
        path_row = QHBoxLayout()
        path_row.addWidget(self.path_label, 1)
        path_row.addWidget(self.clear_path_button)
        blocking = QGroupBox("Blocking")
        blocking_layout = QVBoxLayout(blocking)
        blocking_layout.addWidget(self.has_mark)
        blocking_layout.addLayout(mark_row)
        blocking_layout.addLayout(facing_row)
        blocking_layout.addWidget(self.mark_hint)
        blocking_layout.addLayout(path_row)
        blocking_layout.addWidget(self.result)
        blocking_layout.addWidget(self.warnings)

        stage_box = QGroupBox("Stage")
        stage_form = QFormLayout(stage_box)
        size_row = QHBoxLayout()
        size_row.addWidget(self.stage_width, 1)
        size_row.addWidget(QLabel("×"))
        size_row.addWidget(self.stage_depth, 1)
        centre_row = QHBoxLayout()
        centre_row.addWidget(self.stage_x, 1)
        centre_row.addWidget(self.stage_z, 1)
        stage_form.addRow("Size", size_row)
        stage_form.addRow("Centre", centre_row)
        stage_form.addRow("Front faces", self.stage_rotation)

        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(blocking)
        layout.addWidget(stage_box)

        for box in (self.mark_x, self.mark_z, self.facing, self.stage_width, self.stage_depth,
                    self.stage_x, self.stage_z, self.stage_rotation):
            box.installEventFilter(self._keys)
        self.has_mark.toggled.connect(self._on_has_mark)
        self.has_facing.toggled.connect(lambda _checked: self._commit_mark("facing"))
        self.mark_x.valueChanged.connect(lambda _value: self._commit_mark("x"))
        self.mark_z.valueChanged.connect(lambda _value: self._commit_mark("z"))
        self.facing.valueChanged.connect(lambda _value: self._commit_mark("facing"))
        self.clear_mark_button.clicked.connect(self.clear_mark)
        self.clear_path_button.clicked.connect(self.clear_path)
        for name, box in (("width", self.stage_width), ("depth", self.stage_depth), ("x", self.stage_x),
                          ("z", self.stage_z), ("rotation", self.stage_rotation)):
            box.valueChanged.connect(lambda value, name=name: self._commit_stage(name, value))
        self.refresh()

    # ----- following the document
    def show_segment(self, index: int | None) -> None:
        self._index = index
        self.refresh()

    def _segment(self):
        timeline = self.editor.timeline
        if self._index is None or not 0 <= self._index < len(timeline):
            return None, None
        return self._index, timeline[self._index]

    def refresh(self) -> None:
        index, segment = self._segment()
        self._updating = True
        try:
            stage = self.editor.timeline.settings.stage
            for box, value in ((self.stage_width, stage.width), (self.stage_depth, stage.depth),
                               (self.stage_x, stage.x), (self.stage_z, stage.z),
                               (self.stage_rotation, stage.rotation)):
                box.setValue(value)
            mark = segment.mark if segment is not None else None
            self.has_mark.setEnabled(segment is not None)
            self.has_mark.setChecked(mark is not None)
            for widget in (self.mark_x, self.mark_z, self.has_facing, self.clear_mark_button):
                widget.setEnabled(mark is not None)
            self.facing.setEnabled(mark is not None and mark.facing is not None)
            if mark is not None:
                self.mark_x.setValue(mark.x)
                self.mark_z.setValue(mark.z)
                self.has_facing.setChecked(mark.facing is not None)
                # ticking "Facing" on a mark without one starts facing the front (0)
                facing = 0.0 if mark.facing is None else math.degrees(math.remainder(mark.facing, 2 * math.pi))
                self.facing.setValue(round(facing))
            else:  # nothing to show: not another segment's numbers
                self.mark_x.setValue(0.0)
                self.mark_z.setValue(0.0)
                self.facing.setValue(0.0)
                self.has_facing.setChecked(False)
            self.mark_hint.setVisible(segment is not None and mark is None)
            points = len(segment.path) if segment is not None else 0
            self.clear_path_button.setEnabled(points > 0)
            if segment is None:
                self.path_label.setText("")
            elif points == 0:
                self.path_label.setText(f"No floor path. {PATH_HINT}")
            elif points == 1:
                self.path_label.setText(f"Path: 1 point (joined from where the segment starts). {PATH_HINT}")
            else:
                self.path_label.setText(f"Path: {points} points. {PATH_HINT}")
            self.result.setText(self._result_text(segment))
            self.result.setStyleSheet(WARNING_STYLE if self._result_warns(segment) else "")
            warnings = self.warnings_of(index) if index is not None else ()
            self.warnings.setText("\n".join(f"⚠ {line}" for line in warnings))
            self.warnings.setVisible(bool(warnings))
        finally:
            self._updating = False

    @staticmethod
    def _result_warns(segment) -> bool:
        report = None if segment is None or segment.take is None else segment.take.stage
        return report is not None and not report.reachable

    @staticmethod
    def _result_text(segment) -> str:
        """What the last generation of the segment's shown take achieved on the stage."""
        if segment is None:
            return ""
        take = segment.take
        aimed = segment.mark is not None or len(segment.path) >= 2
        if take is None:
            return "Generate to reach the mark" if aimed else ""
        report = take.stage
        if report is None:
            return "This take was made without a mark or path: regenerate to reach them" if aimed else ""
        text = f"Last generation {report.summary()}"
        if not report.reachable and not report.message:
            text += " (the mark was out of reach)"
        if segment.status.state is SegmentState.STALE:
            text += ". Since changed: regenerate to apply"
        return text

    # ----- edits
    def _on_has_mark(self, checked: bool) -> None:
        index, segment = self._segment()
        if self._updating or segment is None:
            return
        if not checked:
            self.clear_mark()
            return
        end = self.end_of(index) or (0.0, 0.0)
        self._apply(lambda: self.editor.set_mark(index, Mark(float(end[0]), float(end[1]))))

    def _commit_mark(self, field: str) -> None:
        index, segment = self._segment()
        if self._updating or segment is None or segment.mark is None:
            return
        facing = None
        if self.has_facing.isChecked():
            facing = math.radians(self.facing.value())
        mark = Mark(self.mark_x.value(), self.mark_z.value(), facing)
        self._apply(lambda: self.editor.set_mark(index, mark, merge=("box", field)))

    def clear_mark(self) -> None:
        index, segment = self._segment()
        if segment is not None and segment.mark is not None:
            self._apply(lambda: self.editor.set_mark(index, None))
        self.refresh()

    def clear_path(self) -> None:
        index, segment = self._segment()
        if segment is not None and segment.path:
            self._apply(lambda: self.editor.set_path(index, ()))

    def _commit_stage(self, field: str, value: float) -> None:
        if self._updating:
            return
        # only the box edited: the others show rounded values (a 37.5° turn read from a file as 38°)
        self._apply(lambda: self.editor.set_stage(replace(self.editor.timeline.settings.stage, **{field: value}),
                                                  merge=field))

    def _apply(self, edit) -> None:
        try:
            edit()
        except AmdError as error:
            window = self.window()
            if hasattr(window, "statusBar"):
                window.statusBar().showMessage(str(error), 8000)
        self.refresh()
