"""Sampling steps, guidance and sampler in the studio, wired to a window.

    window.sampling = SamplingControls(window)

Puts the sampling panel (project and selected segment) in the inspector, names the loaded
model's own settings in it once the model is ready, and badges the timeline blocks of
segments that choose their own.
"""

from __future__ import annotations

from PySide6.QtCore import QObject

from amd_core.timeline import Timeline
from amd_studio.ui.sampling_panel import SamplingPanel


def sampling_badges(timeline: Timeline) -> dict[str, str]:
    """For each segment with its own sampling (by id): what it chose, for its block's badge."""
    return {segment.id: segment.sampling.describe() for segment in timeline.segments if not segment.sampling.empty}


class SamplingControls(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self._timeline: Timeline | None = None
        self.panel = SamplingPanel(window.editor)
        window.inspector.layout().addWidget(self.panel)
        self.panel.show()  # children added to a window already on screen start hidden
        if window.loaded_model is not None:
            self._on_model_ready(window.loaded_model)
        window.generation.model_ready.connect(self._on_model_ready)
        window.selection.changed.connect(self.refresh)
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

    def _on_model_ready(self, loaded) -> None:
        self.panel.model_defaults = loaded.generator.sampling_defaults()
        self.refresh()

    def refresh(self) -> None:
        self._bind()
        self.panel.show_segment(self.window.selection.index)
        badges = sampling_badges(self.window.editor.timeline)
        view = self.window.timeline_view
        if view.block_badges != badges:
            view.block_badges = badges
            view.update()
