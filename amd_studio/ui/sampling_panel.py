"""The inspector's sampling panel: steps, guidance weight, sampler, prompt snap and side guidance
for the project and the segment.

Each box shows what generation will use. Its lowest entry is "inherited": the model's own
setting for the project (the loaded checkpoint's stored diffusion settings), the project's
for a segment, named with its value ("model's (50)"). Every change is an undoable edit of the
document, which stales the segments whose settings change.
"""

from __future__ import annotations

from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFormLayout,
    QGroupBox,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

from amd_core.errors import AmdError
from amd_core.generation.sampling_choice import (MAX_GUIDANCE, MAX_SIDE_GUIDANCE, MAX_STEPS, SAMPLER_LABELS,
                                                 SamplingChoice, guidance_weight, stored_for)
from amd_studio.ui.undo import TimelineEditor

INHERITED_GUIDANCE = -0.5  # the guidance box's "inherited" entry sits below every real weight
INHERITED_SNAP = -1  # the snap box's "inherited" entry sits below 0 %
INHERITED_SIDE = -0.25  # the side guidance box's "inherited" entry sits below 0 (off)


class SamplingFields(QWidget):
    """Steps, guidance, sampler, snap and side guidance boxes editing one SamplingChoice (None: inherited)."""

    def __init__(self, name: str, parent: QWidget | None = None):
        super().__init__(parent)
        self.steps = QSpinBox()
        self.steps.setObjectName(f"{name}Steps")
        self.steps.setRange(0, MAX_STEPS)
        self.steps.setKeyboardTracking(False)
        self.steps.setToolTip("Denoising steps per segment: fewer are faster, more follow the model more closely")
        self.guidance = QDoubleSpinBox()
        self.guidance.setObjectName(f"{name}Guidance")
        self.guidance.setRange(INHERITED_GUIDANCE, MAX_GUIDANCE)
        self.guidance.setSingleStep(0.5)
        self.guidance.setDecimals(2)
        self.guidance.setKeyboardTracking(False)
        self.guidance.setToolTip("Classifier-free guidance weight: higher follows the prompt harder (the paper: 2.5); "
                                 "a model may guide a segment that follows another harder than a first one")
        self.sampler = QComboBox()
        self.sampler.setObjectName(f"{name}Sampler")
        self.sampler.addItem("", None)
        for key, label in SAMPLER_LABELS.items():
            self.sampler.addItem(label, key)
        self.snap = QSpinBox()
        self.snap.setObjectName(f"{name}Snap")
        self.snap.setRange(INHERITED_SNAP, 100)
        self.snap.setSingleStep(25)
        self.snap.setSuffix(" %")
        self.snap.setKeyboardTracking(False)
        self.snap.setToolTip("Pull the prompt toward the training captions nearest to it (on the same side): "
                             "try it when a prompt in words of its own is not performed; 0 % = as written")
        self.side = QDoubleSpinBox()
        self.side.setObjectName(f"{name}Side")
        self.side.setRange(INHERITED_SIDE, MAX_SIDE_GUIDANCE)
        self.side.setSingleStep(0.25)
        self.side.setDecimals(2)
        self.side.setKeyboardTracking(False)
        self.side.setToolTip("For a prompt that names left or right: how hard it is steered away from the same "
                             "prompt with the sides swapped (0 = off); raise it when a side is mixed up")
        form = QFormLayout(self)
        form.setContentsMargins(0, 0, 0, 0)
        form.addRow("Steps", self.steps)
        form.addRow("Guidance", self.guidance)
        form.addRow("Sampler", self.sampler)
        form.addRow("Snap to captions", self.snap)
        form.addRow("Side guidance", self.side)

    def show_choice(self, choice: SamplingChoice, inherited: dict, source: str) -> None:
        """Show `choice`, its unset fields as `source`'s `inherited` values."""
        def named(value) -> str:
            return f"{source} ({value})" if value is not None else source

        self.steps.setSpecialValueText(named(inherited.get("steps")))
        self.steps.setValue(choice.steps or 0)
        guidance, after_past = inherited.get("guidance"), inherited.get("past_guidance")
        if guidance is not None and after_past is not None and after_past != guidance:
            weights = f"{guidance:g}, {after_past:g} after a segment"  # the model's own two weights
        else:
            weights = None if guidance is None else f"{guidance:g}"
        self.guidance.setSpecialValueText(named(weights))
        self.guidance.setValue(INHERITED_GUIDANCE if choice.guidance is None else choice.guidance)
        sampler = inherited.get("sampler")
        self.sampler.setItemText(0, named(SAMPLER_LABELS[sampler].split(" (")[0] if sampler else None))
        self.sampler.setCurrentIndex(self.sampler.findData(choice.sampler) if choice.sampler else 0)
        snap = inherited.get("prompt_snap")
        self.snap.setSpecialValueText(named(None if snap is None else f"{snap:.0%}"))
        self.snap.setValue(INHERITED_SNAP if choice.prompt_snap is None else round(100 * choice.prompt_snap))
        side = inherited.get("side_guidance")
        self.side.setSpecialValueText(named(None if side is None else f"{side:g}"))
        self.side.setValue(INHERITED_SIDE if choice.side_guidance is None else choice.side_guidance)

    def choice(self) -> SamplingChoice:
        steps = self.steps.value() or None
        guidance = self.guidance.value()
        snap = self.snap.value()
        side = self.side.value()
        return SamplingChoice(steps=steps, guidance=None if guidance < 0 else guidance,
                              sampler=self.sampler.currentData(), prompt_snap=None if snap < 0 else snap / 100,
                              side_guidance=None if side < 0 else side)

    def connect_changes(self, slot) -> None:
        self.steps.valueChanged.connect(slot)
        self.guidance.valueChanged.connect(slot)
        self.sampler.currentIndexChanged.connect(slot)
        self.snap.valueChanged.connect(slot)
        self.side.valueChanged.connect(slot)


class SamplingPanel(QWidget):
    """The project's and the selected segment's sampling, in the inspector."""

    def __init__(self, editor: TimelineEditor, parent: QWidget | None = None):
        super().__init__(parent)
        self.editor = editor
        self.index: int | None = None
        self.model_defaults: dict = {}  # the loaded model's steps, guidance, sampler, snap and side guidance
        self._updating = False
        self.project = SamplingFields("project")
        self.segment = SamplingFields("segment")
        self.use_project = QPushButton("Use the project's")
        self.use_project.setToolTip("Drop this segment's own sampling settings")
        self.use_project.clicked.connect(lambda: self._set_segment(SamplingChoice()))
        self.use_model = QPushButton("Use the model's")
        self.use_model.setToolTip("Sample as the model's checkpoint says it was measured best")
        self.use_model.clicked.connect(lambda: self._set_project(SamplingChoice()))
        project_box = QGroupBox("Sampling: project")
        column = QVBoxLayout(project_box)
        column.addWidget(self.project)
        column.addWidget(self.use_model)
        self.segment_box = QGroupBox("Sampling: this segment")
        column = QVBoxLayout(self.segment_box)
        column.addWidget(self.segment)
        column.addWidget(self.use_project)
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.segment_box)
        layout.addWidget(project_box)
        self.project.connect_changes(lambda *_: self._set_project(self.project.choice()))
        self.segment.connect_changes(lambda *_: self._set_segment(self.segment.choice()))

    def show_segment(self, index: int | None) -> None:
        timeline = self.editor.timeline
        self.index = index if index is not None and 0 <= index < len(timeline) else None
        project = timeline.settings.sampling
        self._updating = True
        try:
            self.project.show_choice(project, self.model_defaults, "model's")
            # One weight per segment: the one it samples with (a first segment has no past).
            inherited = {**stored_for(project.to_json(), self.model_defaults), **project.to_json()}
            after_past = inherited.pop("past_guidance", None)
            if inherited.get("guidance") is not None:
                inherited["guidance"] = guidance_weight(inherited["guidance"], after_past, bool(self.index))
            segment = timeline[self.index].sampling if self.index is not None else SamplingChoice()
            self.segment.show_choice(segment, inherited, "project's")
            self.segment_box.setEnabled(self.index is not None)
            self.segment_box.setTitle("Sampling: this segment" if self.index is None
                                      else f"Sampling: segment {self.index + 1}")
            self.use_project.setEnabled(not segment.empty)
            self.use_model.setEnabled(not project.empty)
        finally:
            self._updating = False

    def _set_project(self, choice: SamplingChoice) -> None:
        if self._updating:
            return
        self._apply(lambda: self.editor.set_sampling(choice))

    def _set_segment(self, choice: SamplingChoice) -> None:
        if self._updating or self.index is None:
            return
        index = self.index
        self._apply(lambda: self.editor.set_segment_sampling(index, choice))

    def _apply(self, edit) -> None:
        try:
            edit()
        except AmdError as error:
            self.window().statusBar().showMessage(f"Sampling not changed: {error}", 6000)
        self.show_segment(self.index)
