"""Undoable edits of the timeline document: each edit is a QUndoCommand over a snapshot.

An edit runs once against the `Timeline` (so a bad value raises before anything is pushed),
and the command remembers the document before and after. The status of segments being
generated right now is live information, not history: restoring a snapshot keeps it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from PySide6.QtGui import QUndoCommand, QUndoStack

from amd_core.timeline import Segment, SegmentState, Status, Take, Timeline, TimelineState

_LIVE = (SegmentState.QUEUED, SegmentState.GENERATING)


def _with_live_status(target: TimelineState, current: Timeline) -> TimelineState:
    live = {s.id: s.status for s in current.segments if s.status.state in _LIVE}
    segments = []
    for segment in target.segments:
        if segment.id in live:
            segment = segment.replace(status=live[segment.id])
        elif segment.status.state in _LIVE:
            # a job that has ended since this snapshot was taken
            state = SegmentState.STALE if segment.has_motion else SegmentState.EMPTY
            segment = segment.replace(status=Status(state))
        segments.append(segment)
    return TimelineState(tuple(segments), target.settings)


class SnapshotCommand(QUndoCommand):
    def __init__(self, timeline: Timeline, text: str, before: TimelineState, after: TimelineState,
                 merge_key: Any = None):
        super().__init__(text)
        self._timeline = timeline
        self._before = before
        self._after = after
        self._merge_key = merge_key
        self._first = True

    def redo(self) -> None:
        if self._first:  # the edit already ran when the command was made
            self._first = False
            return
        self._timeline.restore(_with_live_status(self._after, self._timeline))

    def undo(self) -> None:
        self._timeline.restore(_with_live_status(self._before, self._timeline))

    def id(self) -> int:
        return 1 if self._merge_key is not None else -1

    def mergeWith(self, other: QUndoCommand) -> bool:
        # consecutive edits of the same field of the same segment (typing a seed) are one step
        if not isinstance(other, SnapshotCommand) or other._merge_key != self._merge_key:
            return False
        self._after = other._after
        return True


class TimelineEditor:
    """Every user edit of the timeline, each one undoable. Views call these, never the document."""

    def __init__(self, timeline: Timeline, stack: QUndoStack):
        self.timeline = timeline
        self.stack = stack

    def set_timeline(self, timeline: Timeline) -> None:
        self.timeline = timeline
        self.stack.clear()

    def _edit(self, text: str, change: Callable[[], Any], merge_key: Any = None) -> Any:
        before = self.timeline.snapshot()
        result = change()
        after = self.timeline.snapshot()
        if after != before:  # tuples compare by identity first, so this is cheap
            self.stack.push(SnapshotCommand(self.timeline, text, before, after, merge_key))
        return result

    # ----- structure
    def add(self, prompt: str, frames: int | None = None) -> Segment:
        return self._edit("Add segment", lambda: self.timeline.add(prompt, frames))

    def insert(self, index: int, prompt: str) -> Segment:
        def change() -> Segment:
            segment = Segment(prompt=prompt, seed=self.timeline.next_seed())
            return self.timeline.insert(index, segment)

        return self._edit("Insert segment", change)

    def insert_segment(self, index: int, segment: Segment, text: str = "Insert segment") -> Segment:
        return self._edit(text, lambda: self.timeline.insert(index, segment))

    def duplicate(self, index: int) -> Segment:
        return self._edit("Duplicate segment", lambda: self.timeline.duplicate(index))

    def delete(self, index: int) -> Segment:
        return self._edit("Delete segment", lambda: self.timeline.delete(index))

    def move(self, source: int, destination: int) -> None:
        self._edit("Move segment", lambda: self.timeline.move(source, destination))

    # ----- a range of segments, each edit one undo step
    def delete_range(self, first: int, last: int) -> None:
        self._edit(_counted("Delete", first, last), lambda: self.timeline.delete_range(first, last))

    def move_range(self, first: int, last: int, destination: int) -> None:
        """Move segments first..last so the first of them lands at `destination`."""
        self._edit(_counted("Move", first, last), lambda: self.timeline.move_range(first, last, destination))

    def set_locked_range(self, first: int, last: int, locked: bool) -> None:
        def change() -> None:
            for index in range(first, last + 1):
                self.timeline.set_locked(index, locked)

        self._edit(_counted("Lock" if locked else "Unlock", first, last), change)

    # ----- one segment
    def set_prompt(self, index: int, prompt: str) -> None:
        self._edit("Edit prompt", lambda: self.timeline.set_prompt(index, prompt))

    def set_frames(self, index: int, frames: int | None) -> None:
        key = ("frames", self.timeline[index].id)
        self._edit("Set duration", lambda: self.timeline.set_frames(index, frames), key)

    def set_seed(self, index: int, seed: int) -> None:
        key = ("seed", self.timeline[index].id)
        self._edit("Set seed", lambda: self.timeline.set_seed(index, seed), key)

    def set_locked(self, index: int, locked: bool) -> None:
        self._edit("Lock segment" if locked else "Unlock segment",
                   lambda: self.timeline.set_locked(index, locked))

    def set_follow_music(self, index: int, follow: bool) -> None:
        self._edit("Follow music" if follow else "Stop following music",
                   lambda: self.timeline.set_follow_music(index, follow))

    def set_mark(self, index: int, mark, merge: object = None) -> None:
        """The segment's end mark (an amd_core.stage.Mark, None to clear it). Edits passing the same
        `merge` token (one mouse drag) are one undo step."""
        key = None if merge is None else ("mark", self.timeline[index].id, merge)
        self._edit("Clear mark" if mark is None else "Set mark", lambda: self.timeline.set_mark(index, mark), key)

    def set_path(self, index: int, points, merge: object = None) -> None:
        """The segment's floor path points; edits passing the same `merge` token (one drag) are one undo step."""
        key = None if merge is None else ("path", self.timeline[index].id, merge)
        self._edit("Set floor path" if points else "Clear floor path", lambda: self.timeline.set_path(index, points),
                   key)

    def set_stage(self, stage, merge: object = None) -> None:
        key = None if merge is None else ("stage", merge)
        self._edit("Set stage", lambda: self.timeline.set_stage(stage), key)

    def set_foot_lock(self, on: bool) -> None:
        self._edit("Lock feet on contact" if on else "Unlock feet", lambda: self.timeline.set_foot_lock(on))

    def set_audio(self, path: str | None) -> None:
        self._edit("Set song" if path else "Remove song", lambda: self.timeline.set_audio(path))

    def set_audio_offset(self, seconds: float, merge: object = None) -> None:
        """Where the song starts on the timeline; edits passing the same `merge` token (one drag) are one undo step."""
        key = None if merge is None else ("audio offset", merge)
        self._edit("Move song", lambda: self.timeline.set_audio_offset(seconds), key)

    def set_sampling(self, choice) -> None:
        """The project's sampling steps, guidance and sampler (an amd_core SamplingChoice)."""
        self._edit("Set project sampling", lambda: self.timeline.set_sampling(choice), ("sampling",))

    def set_segment_sampling(self, index: int, choice) -> None:
        key = ("sampling", self.timeline[index].id)
        self._edit("Set segment sampling", lambda: self.timeline.set_segment_sampling(index, choice), key)

    def select_take(self, index: int, take_index: int) -> None:
        """Use another take; the segment's seed becomes the take's, so regenerating remakes it."""

        def change() -> None:
            self.timeline.select_take(index, take_index)
            seed = self.timeline[index].takes[take_index].seed
            if seed != self.timeline[index].seed:
                self.timeline.update(index, lambda segment: segment.replace(seed=seed))

        self._edit("Select take", change)

    def add_take(self, index: int, take: Take, text: str = "Generate segment") -> None:
        """A new active take; the segment's seed becomes the take's, so the take can be remade."""

        def change() -> None:
            if take.seed != self.timeline[index].seed:
                self.timeline.update(index, lambda segment: segment.replace(seed=take.seed))
            self.timeline.add_take(index, take)

        self._edit(text, change)

    def add_inbetween_take(self, index: int, take: Take, text: str = "Regenerate in-between") -> None:
        """A new active take made to end where the next segment begins: the next stays as it is."""

        def change() -> None:
            if take.seed != self.timeline[index].seed:
                self.timeline.update(index, lambda segment: segment.replace(seed=take.seed))
            self.timeline.add_inbetween_take(index, take)

        self._edit(text, change)


def _counted(verb: str, first: int, last: int) -> str:
    """An undo step's name: "Move segment", "Move 5 segments"."""
    count = last - first + 1
    return f"{verb} segment" if count == 1 else f"{verb} {count} segments"
