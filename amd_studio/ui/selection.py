"""Which segment the user selected, by id, so the selection survives reordering and undo."""

from __future__ import annotations

from PySide6.QtCore import QObject, Signal

from amd_core.timeline import Timeline


class Selection(QObject):
    changed = Signal()

    def __init__(self, timeline: Timeline, parent: QObject | None = None):
        super().__init__(parent)
        self._timeline = timeline
        self._segment_id: str | None = None

    def set_timeline(self, timeline: Timeline) -> None:
        self._timeline = timeline
        self._segment_id = None
        self.changed.emit()

    @property
    def index(self) -> int | None:
        """Position of the selected segment, None when nothing (or a deleted one) is selected."""
        if self._segment_id is None:
            return None
        for position, segment in enumerate(self._timeline.segments):
            if segment.id == self._segment_id:
                return position
        return None

    def select(self, index: int | None) -> None:
        segment_id = None
        if index is not None and 0 <= index < len(self._timeline):
            segment_id = self._timeline[index].id
        if segment_id != self._segment_id:
            self._segment_id = segment_id
            self.changed.emit()
