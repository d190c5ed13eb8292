"""The inspector: everything about the selected segment, editable, plus its takes."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QRectF, QSize, Qt
from PySide6.QtGui import QColor, QPainter
from PySide6.QtWidgets import (
    QCheckBox,
    QFormLayout,
    QHBoxLayout,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPlainTextEdit,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from amd_core.errors import AmdError
from amd_core.timeline import FPS, MAX_FRAMES, MIN_FRAMES, Segment
from amd_studio.ui.selection import Selection
from amd_studio.ui.undo import TimelineEditor


class DurationChart(QWidget):
    """The duration predictor's distribution as bars, the chosen length highlighted."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.distribution: tuple[tuple[int, float], ...] = ()
        self.chosen: int | None = None
        self.setMinimumHeight(44)

    def sizeHint(self) -> QSize:
        return QSize(220, 48)

    def set_distribution(self, distribution, chosen: int | None) -> None:
        self.distribution, self.chosen = tuple(distribution), chosen
        self.update()

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor(36, 37, 40))
        if not self.distribution:
            painter.setPen(QColor(150, 150, 150))
            painter.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, "predicted when generated")
            return
        frames = np.array([f for f, _ in self.distribution], dtype=float)
        probabilities = np.array([p for _, p in self.distribution], dtype=float)
        peak = max(probabilities.max(), 1e-9)
        width = self.width() / len(frames)
        for position, (count, probability) in enumerate(zip(frames, probabilities)):
            height = (self.height() - 4) * probability / peak
            colour = QColor(255, 190, 70) if self.chosen is not None and abs(count - self.chosen) < 2 \
                else QColor(110, 160, 220)
            painter.fillRect(QRectF(position * width, self.height() - height, max(width - 1, 1), height), colour)
        painter.end()


class Inspector(QWidget):
    def __init__(self, editor: TimelineEditor, selection: Selection, parent: QWidget | None = None):
        super().__init__(parent)
        self.editor = editor
        self.selection = selection
        self._updating = False
        self._connected = None

        self.title = QLabel("No segment selected")
        self.title.setObjectName("inspectorTitle")
        self.prompt = QPlainTextEdit()
        self.prompt.setObjectName("inspectorPrompt")
        self.prompt.setPlaceholderText("Describe the motion, e.g. 'a person walks forward'")
        self.prompt.setFixedHeight(64)
        self.apply_prompt = QPushButton("Apply prompt")
        self.apply_prompt.clicked.connect(self._commit_prompt)
        self.auto = QCheckBox("auto (duration predictor)")
        self.frames = QSpinBox()
        self.frames.setRange(MIN_FRAMES, MAX_FRAMES)
        self.frames.setSuffix(" frames")
        self.frames.setKeyboardTracking(False)
        self.seconds = QLabel()
        self.predicted = QLabel()
        self.chart = DurationChart()
        self.seed = QSpinBox()
        self.seed.setRange(0, 2**31 - 1)
        self.seed.setKeyboardTracking(False)
        self.locked = QCheckBox("locked (never regenerated; the next segment continues from it)")
        self.status = QLabel()
        self.status.setWordWrap(True)
        self.takes = QListWidget()
        self.takes.setObjectName("inspectorTakes")
        self.source = QLabel()
        self.source.setWordWrap(True)

        frames_row = QHBoxLayout()
        frames_row.addWidget(self.frames)
        frames_row.addWidget(self.seconds)
        form = QFormLayout()
        form.addRow("Duration", self.auto)
        form.addRow("", frames_row)
        form.addRow("Predicted", self.predicted)
        form.addRow("", self.chart)
        form.addRow("Seed", self.seed)
        form.addRow("", self.locked)
        form.addRow("Status", self.status)
        layout = QVBoxLayout(self)
        layout.addWidget(self.title)
        layout.addWidget(self.prompt)
        layout.addWidget(self.apply_prompt)
        layout.addLayout(form)
        layout.addWidget(QLabel("Takes (click to use one)"))
        layout.addWidget(self.takes, 1)
        layout.addWidget(self.source)

        self.auto.toggled.connect(self._commit_frames)
        self.frames.valueChanged.connect(self._commit_frames)
        self.seed.valueChanged.connect(self._commit_seed)
        self.locked.toggled.connect(self._commit_locked)
        self.takes.currentRowChanged.connect(self._commit_take)
        selection.changed.connect(self.refresh)
        self.bind_timeline()

    def bind_timeline(self) -> None:
        if self._connected is not None:
            self._connected.changed.disconnect(self._on_changed)
        self._connected = self.editor.timeline
        self._connected.changed.connect(self._on_changed)
        self._shown: Segment | None = None
        self.refresh()

    def _on_changed(self) -> None:
        index, segment = self._segment()
        shown = self._shown
        if segment is not None and shown is not None and segment.id == shown.id \
                and segment.replace(status=shown.status) == shown:
            # only the status moved (a progress step): the rest of the form stays as it is
            self.status.setText(segment.status.label())
            self._shown = segment
            return
        self.refresh()

    def _segment(self) -> tuple[int, Segment] | tuple[None, None]:
        index = self.selection.index
        return (index, self.editor.timeline[index]) if index is not None else (None, None)

    def refresh(self) -> None:
        index, segment = self._segment()
        self._shown = segment
        self._updating = True
        try:
            widgets = (self.prompt, self.apply_prompt, self.auto, self.frames, self.seed, self.locked, self.takes)
            for widget in widgets:
                widget.setEnabled(segment is not None)
            if segment is None:
                self.title.setText("No segment selected")
                self.prompt.setPlainText("")
                self.takes.clear()
                self.status.setText("")
                self.predicted.setText("")
                self.chart.set_distribution((), None)
                self.source.setText("")
                return
            self.title.setText(f"Segment {index + 1}")
            if self.prompt.toPlainText() != segment.prompt and not self.prompt.hasFocus():
                self.prompt.setPlainText(segment.prompt)
            self.auto.setChecked(segment.frames is None)
            self.frames.setEnabled(segment.frames is not None)
            if segment.source:  # an imported clip is as long as the clip
                self.auto.setEnabled(False)
                self.frames.setEnabled(False)
            self.frames.setValue(segment.frames if segment.frames is not None else segment.display_frames)
            self.seconds.setText(f"{segment.display_frames / FPS:.2f} s")
            if segment.predicted_frames is not None:
                self.predicted.setText(f"{segment.predicted_frames} frames ({segment.predicted_frames / FPS:.1f} s)")
            else:
                self.predicted.setText("not yet")
            self.chart.set_distribution(segment.predicted_distribution, segment.predicted_frames)
            self.seed.setValue(segment.seed)
            self.locked.setChecked(segment.locked)
            self.status.setText(segment.status.label())
            self.takes.clear()
            for number, take in enumerate(segment.takes):
                item = QListWidgetItem(
                    f"Take {number + 1}: seed {take.seed}, {take.feature_rows / FPS:.1f} s — {take.prompt}"
                )
                self.takes.addItem(item)
            if segment.active_take is not None:
                self.takes.setCurrentRow(segment.active_take)
            self.source.setText(f"Imported from {segment.source}" if segment.source else "")
        finally:
            self._updating = False

    # ----- edits
    def _report(self, error: AmdError) -> None:
        self.window().statusBar().showMessage(str(error), 6000)
        self.refresh()

    def _commit_prompt(self) -> None:
        index, segment = self._segment()
        if segment is None:
            return
        try:
            self.editor.set_prompt(index, self.prompt.toPlainText())
        except AmdError as error:
            self._report(error)

    def _commit_frames(self) -> None:
        index, segment = self._segment()
        if self._updating or segment is None:
            return
        frames = None if self.auto.isChecked() else self.frames.value()
        try:
            self.editor.set_frames(index, frames)
        except AmdError as error:
            self._report(error)

    def _commit_seed(self, value: int) -> None:
        index, segment = self._segment()
        if not self._updating and segment is not None:
            self.editor.set_seed(index, value)

    def _commit_locked(self, locked: bool) -> None:
        index, segment = self._segment()
        if not self._updating and segment is not None:
            self.editor.set_locked(index, locked)

    def _commit_take(self, row: int) -> None:
        index, segment = self._segment()
        if not self._updating and segment is not None and row >= 0:
            try:
                self.editor.select_take(index, row)
            except AmdError as error:
                self._report(error)
