"""Which segments the user selected, by id, so the selection survives reordering and undo.

A click selects one segment (the anchor); Shift+click extends the selection from the anchor
to another segment, so a selection is always a contiguous range. The anchor is the segment
the inspector shows; `indices` is the range the range edits (export, regenerate, lock,
delete, move) act on.
"""

from __future__ import annotations

from PySide6.QtCore import QObject, Signal

from amd_core.timeline import Timeline


class Selection(QObject):
    changed = Signal()

    def __init__(self, timeline: Timeline, parent: QObject | None = None):
        super().__init__(parent)
        self._timeline = timeline
        self._segment_id: str | None = None
        self._range_end_id: str | None = None  # the other end of a range; None: one segment

    def set_timeline(self, timeline: Timeline) -> None:
        self._timeline = timeline
        self._segment_id = None
        self._range_end_id = None
        self.changed.emit()

    def _position(self, segment_id: str | None) -> int | None:
        if segment_id is None:
            return None
        for position, segment in enumerate(self._timeline.segments):
            if segment.id == segment_id:
                return position
        return None

    @property
    def index(self) -> int | None:
        """Position of the selected segment (the anchor of a range), None when nothing (or a
        deleted one) is selected."""
        return self._position(self._segment_id)

    @property
    def indices(self) -> list[int]:
        """Positions of every selected segment, in timeline order ([] when none)."""
        anchor = self.index
        if anchor is None:
            return []
        end = self._position(self._range_end_id)
        if end is None:
            return [anchor]
        return list(range(min(anchor, end), max(anchor, end) + 1))

    @property
    def is_range(self) -> bool:
        return len(self.indices) > 1

    def describe(self) -> str:
        """The selection in words, as messages and menus say it: segment 3, segments 3-7."""
        indices = self.indices
        if not indices:
            return "no segment"
        if len(indices) == 1:
            return f"segment {indices[0] + 1}"
        return f"segments {indices[0] + 1}-{indices[-1] + 1}"

    def select(self, index: int | None) -> None:
        """Select one segment (None: nothing)."""
        segment_id = None
        if index is not None and 0 <= index < len(self._timeline):
            segment_id = self._timeline[index].id
        if segment_id != self._segment_id or self._range_end_id is not None:
            self._segment_id = segment_id
            self._range_end_id = None
            self.changed.emit()

    def extend_to(self, index: int) -> None:
        """Select the range from the anchor to segment `index` (Shift+click)."""
        if self.index is None:
            self.select(index)
            return
        if not 0 <= index < len(self._timeline):
            return
        end_id = self._timeline[index].id
        end_id = None if end_id == self._segment_id else end_id
        if end_id != self._range_end_id:
            self._range_end_id = end_id
            self.changed.emit()

    def select_range(self, first: int, last: int) -> None:
        """Select segments first..last, anchored at `first`."""
        self.select(first)
        self.extend_to(last)
