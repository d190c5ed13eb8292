"""The inspector: everything about the selected segment, editable, plus its takes."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QEvent, QObject, QRectF, QSize, Qt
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
from amd_core.evaluation.reading import read_take
from amd_core.timeline import FPS, MAX_FRAMES, MIN_FRAMES, Segment
from amd_studio.ui.selection import Selection
from amd_studio.ui.undo import TimelineEditor


class DurationChart(QWidget):
    """The duration predictor's distribution as bars, the chosen length highlighted."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.distribution: tuple[tuple[int, float], ...] = ()
        self.chosen: int | None = None
        self.empty_text = "predicted when generated"
        self.setMinimumHeight(44)

    def sizeHint(self) -> QSize:
        return QSize(220, 48)

    def set_distribution(self, distribution, chosen: int | None, empty_text: str = "predicted when generated") -> None:
        self.distribution, self.chosen, self.empty_text = tuple(distribution), chosen, empty_text
        self.update()

    def message(self) -> str:
        """What the chart says instead of bars ("" when it shows a distribution)."""
        return "" if self.distribution else self.empty_text

    def paintEvent(self, event) -> None:
        painter = QPainter(self)
        painter.fillRect(self.rect(), QColor(36, 37, 40))
        if not self.distribution:
            painter.setPen(QColor(150, 150, 150))
            painter.drawText(self.rect(), Qt.AlignmentFlag.AlignCenter, self.empty_text)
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


class FramesBox(QSpinBox):
    """Frames of a segment. Typed values outside 40..196 reach the document, which refuses them
    with a message (a narrower range would clamp or revert them silently); the arrows stay inside."""

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self.setRange(1, 9999)

    def stepBy(self, steps: int) -> None:
        self.setValue(min(max(self.value() + steps, MIN_FRAMES), MAX_FRAMES))


class _KeysStayInEditors(QObject):
    """Keys an editor uses itself (arrows, Page Up/Down, Home/End, digits) go to it, not to the
    window's single-key shortcuts (Down: next segment, Home: go to start, ...)."""

    KEYS = {Qt.Key.Key_Up, Qt.Key.Key_Down, Qt.Key.Key_PageUp, Qt.Key.Key_PageDown, Qt.Key.Key_Left,
            Qt.Key.Key_Right, Qt.Key.Key_Home, Qt.Key.Key_End, Qt.Key.Key_Minus, Qt.Key.Key_Plus,
            Qt.Key.Key_Equal, Qt.Key.Key_Delete, Qt.Key.Key_Space}

    def eventFilter(self, watched, event) -> bool:
        if event.type() == QEvent.Type.ShortcutOverride:
            plain = not (event.modifiers() & (Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.AltModifier))
            if plain and (event.key() in self.KEYS or event.text().isalnum()):
                event.accept()
                return True
        return False


class Inspector(QWidget):
    def __init__(self, editor: TimelineEditor, selection: Selection, parent: QWidget | None = None):
        super().__init__(parent)
        self.editor = editor
        self.selection = selection
        self._updating = False
        self._connected = None
        # The prompt box holds text the user typed and has not applied yet.
        self._prompt_dirty = False

        self.title = QLabel("No segment selected")
        self.title.setObjectName("inspectorTitle")
        self.prompt = QPlainTextEdit()
        self.prompt.setObjectName("inspectorPrompt")
        self.prompt.setPlaceholderText("Describe the motion, e.g. 'a person walks forward'")
        self.prompt.setFixedHeight(64)
        self.apply_prompt = QPushButton("Apply prompt")
        self.apply_prompt.clicked.connect(self._commit_prompt)
        self.auto = QCheckBox("auto (duration predictor)")
        self.frames = FramesBox()
        self.frames.setSuffix(" frames")
        self.frames.setKeyboardTracking(False)
        range_text = (f"{MIN_FRAMES}–{MAX_FRAMES} frames ({MIN_FRAMES / FPS:g}–{MAX_FRAMES / FPS:g} s "
                      f"at {FPS} fps)")
        self.frames.setToolTip(f"A segment lasts {range_text}")
        self.frames_range = QLabel(range_text)
        self.frames_range.setObjectName("framesRange")
        self.seconds = QLabel()
        self.seconds.setWordWrap(True)
        self.predicted = QLabel()
        self.chart = DurationChart()
        self.seed = QSpinBox()
        self.seed.setRange(0, 2**31 - 1)
        self.seed.setKeyboardTracking(False)
        self.locked = QCheckBox("locked (never regenerated)")
        self.locked.setToolTip("A locked segment is never regenerated; the next segment continues from it")
        self.status = QLabel()
        self.status.setWordWrap(True)
        # what the kinematic probe reads the active take as, so a block that did not do its prompt shows
        self.reading = QLabel()
        self.reading.setObjectName("takeReading")
        self.reading.setWordWrap(True)
        self.reading.setToolTip("The benchmark's kinematic probe on this take: the action it reads and the "
                                "measurement that decided it")
        self._readings: dict[str, str] = {}  # take id -> reading, worked out once per take
        # the prompt against the training captions and the text encoder's length, when known
        self.familiarity = QLabel()
        self.familiarity.setObjectName("promptFamiliarity")
        self.familiarity.setWordWrap(True)
        self.familiarity.setTextFormat(Qt.TextFormat.PlainText)
        self.prompt_checks: dict = {}  # prompt -> worker.PromptCheck, filled by the generation controller
        self.takes = QListWidget()
        self.takes.setObjectName("inspectorTakes")
        self.source = QLabel()
        self.source.setWordWrap(True)

        frames_row = QHBoxLayout()
        frames_row.addWidget(self.frames)
        form = QFormLayout()
        form.addRow("Reads as", self.reading)  # under the prompt, where the two are compared
        form.addRow("Duration", self.auto)
        form.addRow("", frames_row)
        form.addRow("", self.frames_range)
        form.addRow("", self.seconds)
        form.addRow("Predicted", self.predicted)
        form.addRow("", self.chart)
        form.addRow("Seed", self.seed)
        form.addRow("", self.locked)
        form.addRow("Status", self.status)
        layout = QVBoxLayout(self)
        layout.addWidget(self.title)
        layout.addWidget(self.prompt)
        layout.addWidget(self.apply_prompt)
        layout.addWidget(self.familiarity)
        layout.addLayout(form)
        layout.addWidget(QLabel("Takes (click to use one)"))
        layout.addWidget(self.takes, 1)
        layout.addWidget(self.source)

        self._keys_filter = _KeysStayInEditors(self)
        for widget in (self.frames, self.seed):
            widget.installEventFilter(self._keys_filter)
        self.prompt.textChanged.connect(self._on_prompt_typed)
        self.auto.toggled.connect(self._commit_frames)
        self.frames.valueChanged.connect(self._commit_frames)
        self.seed.valueChanged.connect(self._commit_seed)
        self.locked.toggled.connect(self._commit_locked)
        self.takes.currentRowChanged.connect(self._commit_take)
        selection.changed.connect(self._on_selection_changed)
        self.bind_timeline()

    def bind_timeline(self) -> None:
        if self._connected is not None:
            self._connected.changed.disconnect(self._on_changed)
        self._connected = self.editor.timeline
        self._connected.changed.connect(self._on_changed)
        self._shown: Segment | None = None
        self._prompt_dirty = False
        self.refresh()

    def _on_prompt_typed(self) -> None:
        if not self._updating:
            self._prompt_dirty = True

    def _on_selection_changed(self) -> None:
        self.apply_pending_prompt()
        self.refresh()

    def apply_pending_prompt(self) -> None:
        """Apply text typed in the prompt box to the segment it was typed for, saying so; typed
        text is never dropped without a word when the inspector moves to another segment."""
        shown, text = self._shown, self.prompt.toPlainText()
        self._prompt_dirty, dirty = False, self._prompt_dirty
        if not dirty or shown is None or text.strip() == shown.prompt:
            return
        try:
            index = self.editor.timeline.index_of(shown.id)
            self.editor.set_prompt(index, text)
        except AmdError as error:
            self.window().statusBar().showMessage(f"The edited prompt was not applied: {error}", 8000)
            return
        self.window().statusBar().showMessage(f"Applied the edited prompt to segment {index + 1}", 6000)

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
        previous, self._shown = self._shown, segment
        self._updating = True
        try:
            widgets = (self.prompt, self.apply_prompt, self.auto, self.frames, self.seed, self.locked, self.takes)
            for widget in widgets:
                widget.setEnabled(segment is not None)
            if segment is None:
                self.title.setText("No segment selected")
                self._prompt_dirty = False
                self.prompt.setPlainText("")
                self.takes.clear()
                self.status.setText("")
                self.reading.setText("")
                self.predicted.setText("")
                self.chart.set_distribution((), None)
                self.source.setText("")
                self.familiarity.setText("")
                return
            self.title.setText(f"Segment {index + 1}")
            if previous is None or previous.id != segment.id or not self._prompt_dirty:
                # the segment's own prompt, unless the user is typing a new one for it
                self._prompt_dirty = False
                if self.prompt.toPlainText() != segment.prompt:
                    self.prompt.setPlainText(segment.prompt)
            self.auto.setChecked(segment.frames is None)
            self.frames.setEnabled(segment.frames is not None)
            if segment.source:  # an imported clip is as long as the clip
                self.auto.setEnabled(False)
                self.frames.setEnabled(False)
            requested = segment.frames if segment.frames is not None else segment.display_frames
            self.frames.setValue(requested)
            seconds = f"{requested / FPS:.2f} s"
            if segment.take is not None and segment.take.feature_rows != requested:
                seconds += f" (the take lasts {segment.take.feature_rows / FPS:.2f} s: regenerate to apply)"
            self.seconds.setText(seconds)
            if segment.predicted_frames is not None:
                self.predicted.setText(f"{segment.predicted_frames} frames ({segment.predicted_frames / FPS:.1f} s)")
            else:
                self.predicted.setText("not yet")
            self.chart.set_distribution(
                segment.predicted_distribution, segment.predicted_frames,
                "predicted when generated" if segment.frames is None and not segment.source
                else "fixed length: no prediction needed")
            self.seed.setValue(segment.seed)
            self.locked.setChecked(segment.locked)
            self.status.setText(segment.status.label())
            self.reading.setText(self._reading(segment))
            self.takes.clear()
            for number, take in enumerate(segment.takes):
                item = QListWidgetItem(
                    f"Take {number + 1}: seed {take.seed}, {take.feature_rows / FPS:.1f} s — {take.prompt}"
                )
                self.takes.addItem(item)
            if segment.active_take is not None:
                self.takes.setCurrentRow(segment.active_take)
            self.source.setText(f"Imported from {segment.source}" if segment.source else "")
            self.show_prompt_check()
        finally:
            self._updating = False

    def show_prompt_check(self) -> None:
        """The selected prompt's nearest training captions, and warnings, when they are known."""
        _, segment = self._segment()
        check = self.prompt_checks.get(segment.prompt) if segment is not None and not segment.source else None
        lines, warn = [], False
        if check is not None:
            familiarity = check.familiarity
            if familiarity is not None and familiarity.nearest:
                if familiarity.warning():
                    lines.append(f"⚠ {familiarity.warning()}; Snap to captions (Sampling) performs its "
                                 "nearest captions instead")
                    warn = True
                shown = ", ".join(f"'{caption}' {similarity:.2f}" for caption, similarity in familiarity.nearest)
                lines.append(f"Nearest training captions: {shown}")
            snap = self._prompt_snap(segment, check.model_snap)
            if check.snapped is not None and check.snapped.toward and snap > 0:
                lines.append(f"Performed toward ({snap:.0%} snap): {check.snapped.describe()}")
            if check.truncated:
                lines.append(f"⚠ The text encoder reads only the first {check.max_tokens} tokens of this prompt: "
                             "the rest is ignored")
                warn = True
        self.familiarity.setText("\n".join(lines))
        self.familiarity.setStyleSheet("color: #e67e22" if warn else "color: #9aa0a6")

    def _reading(self, segment: Segment) -> str:
        take = segment.take
        if take is None:
            return "not generated yet"
        if take.id not in self._readings:
            try:
                self._readings[take.id] = read_take(take.features)
            except AmdError as error:  # a take too short or broken to read says so, never a traceback
                self._readings[take.id] = f"cannot be read ({error})"
        return self._readings[take.id]

    def _prompt_snap(self, segment, model_snap: float) -> float:
        """The snap the segment samples with: its own, else the project's, else the model's."""
        chosen = segment.sampling.over(self.editor.timeline.settings.sampling).prompt_snap
        return model_snap if chosen is None else chosen

    def on_prompt_checked(self, prompt: str, _check) -> None:
        _, segment = self._segment()
        if segment is not None and segment.prompt == prompt:
            self.show_prompt_check()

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
            return
        self._prompt_dirty = False
        self.refresh()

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
