"""Posing off the GUI thread while the model generates.

Each finished segment changes the timeline's motion, and posing it (the rigid solve of the new
segment, foot lock over the timeline) takes tens of milliseconds, far more on a long timeline:
too long for the GUI thread while the model samples the next segment. While a job runs the
window hands the work to a `PoseJob`; the viewport keeps the motion it has until the new one
is ready. Outside jobs, and for exports, the window poses at once, on its own thread.
"""

from __future__ import annotations

import os
import threading
import traceback

from PySide6.QtCore import QObject, Signal, Slot

from amd_core.pose.pipeline import SolveCache
from amd_core.timeline import Timeline
from amd_studio.ui.motion import TimelineMotion, build_motion


class PoseJob(QObject):
    """Builds one TimelineMotion from a snapshot of the timeline; reports by queued signals."""

    posed = Signal(object, object)  # key, TimelineMotion
    failed = Signal(str)
    finished = Signal(bool)

    def __init__(self, timeline: Timeline, cache: SolveCache, key: tuple):
        super().__init__()
        self.timeline = timeline  # a snapshot: its own segments tuple and settings
        self.cache = cache
        self.key = key
        self.result: TimelineMotion | None = None

    def cancel(self) -> None:
        """Nothing to interrupt: a result nobody waits for any more is ignored."""

    @Slot()
    def run(self) -> None:
        _lower_priority()  # the GUI thread and the sampling come first
        try:
            self.result = build_motion(self.timeline, self.cache)
            self.posed.emit(self.key, self.result)
        except Exception as error:  # noqa: BLE001 - reported, never lost on a worker thread
            self.failed.emit(f"{type(error).__name__}: {error}\n{traceback.format_exc(limit=3)}")
        finally:
            self.finished.emit(False)


def _lower_priority(step: int = 5) -> None:
    """Nice this thread (Linux threads have their own priority); elsewhere leave it be."""
    try:
        thread = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, thread, min(os.getpriority(os.PRIO_PROCESS, thread) + step, 19))
    except (AttributeError, OSError):
        pass


def snapshot(timeline: Timeline) -> Timeline:
    """A timeline holding the same segments and settings, which later edits leave alone."""
    return Timeline(timeline.segments, timeline.settings)
