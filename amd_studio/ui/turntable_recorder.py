"""View > Record turntable…: the selected segments (or the whole timeline) as an MP4 or GIF with
the camera going once round the character, drawn as the viewport draws it (onion skin, grid,
stage and all).

The frames are drawn by the headless renderer on a worker thread (superqt's generator worker):
its EGL context is made after the viewport's GL surface has started, which works in one process
(the other order breaks the view). A progress dialog shows the frames and cancels between two.
"""

from __future__ import annotations

import dataclasses
import threading
from pathlib import Path

from PySide6.QtCore import QEvent, QObject, Qt, Signal
from PySide6.QtWidgets import QComboBox, QDialog, QDialogButtonBox, QFileDialog, QFormLayout, QProgressDialog

from amd_core.errors import InvalidInputError
from amd_studio.render.turntable import TurntableSettings, output_format, recording
from amd_studio.ui.palette import palette_array

SIZES = ((640, 480), (960, 720), (1280, 720), (480, 480), (320, 240))
FILE_FILTER = "MP4 video (*.mp4);;GIF animation (*.gif)"


@dataclasses.dataclass(frozen=True)
class TurntableJob:
    """What one recording draws: frames first..end (exclusive) of the timeline's motion."""

    first_frame: int
    end_frame: int
    description: str  # "segment 2", "segments 3-7", "the whole timeline"


class TurntableOptions(QDialog):
    """Range and size of a recording (the format comes from the file name)."""

    def __init__(self, parent=None, selection_text: str | None = "segment"):
        super().__init__(parent)
        self.setWindowTitle("Record turntable")
        self.range = QComboBox()
        self.range.addItem("Whole timeline", False)
        if selection_text is not None:
            self.range.addItem(f"Selected {selection_text}", True)
            self.range.setCurrentIndex(1)
        self.size = QComboBox()
        for width, height in SIZES:
            self.size.addItem(f"{width} x {height}")
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form = QFormLayout(self)
        form.addRow("Range", self.range)
        form.addRow("Size", self.size)
        form.addRow(buttons)

    @property
    def chosen_size(self) -> tuple[int, int]:
        return SIZES[max(self.size.currentIndex(), 0)]


def job_for(window, selected: bool) -> TurntableJob:
    """The frames of the selected segments (or of everything), refused when they hold no motion."""
    motion = window.motion
    if motion.frames == 0 or motion.empty:
        raise InvalidInputError("there is no motion to record yet: generate a segment first")
    indices = window.selection.indices if selected else []
    if selected and not indices:
        raise InvalidInputError("select a segment first: click its block on the timeline")
    if not indices:
        return TurntableJob(0, motion.frames, "the whole timeline")
    first, last = indices[0], indices[-1]
    starts = list(motion.starts) + [motion.frames]
    job = TurntableJob(starts[first], starts[last + 1], window.selection.describe())
    if not motion.has_motion[job.first_frame : job.end_frame].any():
        raise InvalidInputError(f"{job.description} has no motion yet: generate it first")
    return job


class TurntableRecorder(QObject):
    finished = Signal(object)  # the written Path, or None when cancelled or failed

    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.progress: QProgressDialog | None = None
        self._stop = threading.Event()
        self._worker = None
        self._running: tuple[TurntableJob, Path] | None = None
        window.installEventFilter(self)  # a window that closes ends its recording first

    def eventFilter(self, watched, event) -> bool:
        if event.type() == QEvent.Type.Close and self.busy:
            self.wait()
        return False

    @property
    def busy(self) -> bool:
        return self._worker is not None

    def start(self) -> None:
        """Ask for the range, size and file, then record (View > Record turntable…)."""
        if self.busy:
            raise InvalidInputError("a turntable is being recorded: wait for it or cancel it first")
        selection = self.window.selection
        dialog = TurntableOptions(self.window, selection.describe() if selection.indices else None)
        if dialog.exec() != QDialog.DialogCode.Accepted:
            return
        job = job_for(self.window, bool(dialog.range.currentData()))
        start = str(Path(self.window.settings.value("paths/turntable", str(Path.home()))) / "turntable.mp4")
        path, chosen_filter = QFileDialog.getSaveFileName(self.window, "Record turntable", start, FILE_FILTER)
        if not path:
            return
        path = Path(path)
        if not path.suffix:
            path = path.with_suffix(".gif" if "gif" in chosen_filter.lower() else ".mp4")
        self.record(job, path, TurntableSettings(size=dialog.chosen_size))

    def record(self, job: TurntableJob, path: Path, settings: TurntableSettings) -> None:
        """Record `job` into `path` on a worker thread; `finished` says how it ended."""
        from superqt.utils import create_worker

        if self.busy:
            raise InvalidInputError("a turntable is being recorded: wait for it or cancel it first")
        output_format(path)
        settings.check(path.suffix.lower())  # a bad name or size is said before anything runs
        viewport = self.window.viewport
        if viewport.renderer is None and viewport.gl_error is None:
            # a headless context made before the view's own would break the view
            raise InvalidInputError("the 3D view has not started yet: show the window, then record again")
        motion = self.window.motion
        span = slice(job.first_frame, job.end_frame)
        segment_index = motion.segment_index[span]
        options = dataclasses.replace(viewport.options, preview=False)
        self._stop.clear()
        worker = create_worker(
            recording, motion.joints[span], path,
            segment_index=segment_index, palette=palette_array(len(motion.starts)),
            contacts=motion.contacts[span], options=options, stage_scene=viewport.stage_scene,
            settings=settings, should_stop=self._stop.is_set, _start_thread=False,
        )  # fmt: skip
        # bound methods of this object: the worker's signals are delivered on the GUI thread
        worker.yielded.connect(self._on_progress)
        worker.returned.connect(self._done)
        worker.errored.connect(self._failed)
        self._worker, self._running = worker, (job, path)
        self._open_progress(job, path)
        worker.start()

    def cancel(self) -> None:
        """Stop after the frame being drawn; nothing is left on disk."""
        self._stop.set()

    def wait(self, timeout_ms: int = 30_000) -> None:
        """Block until a running recording has ended (the window calls this when it closes)."""
        from PySide6.QtCore import QThreadPool

        self.cancel()
        QThreadPool.globalInstance().waitForDone(timeout_ms)

    def _open_progress(self, job: TurntableJob, path: Path) -> None:
        dialog = QProgressDialog(f"Recording {job.description} to {path.name}…", "Cancel", 0,
                                 max(job.end_frame - job.first_frame, 1), self.window)
        dialog.setWindowTitle("Record turntable")
        dialog.setWindowModality(Qt.WindowModality.WindowModal)
        dialog.setAutoClose(False)
        dialog.setAutoReset(False)
        dialog.setMinimumDuration(0)
        dialog.canceled.connect(self.cancel)
        dialog.setValue(0)
        dialog.show()
        self.progress = dialog

    def _on_progress(self, step) -> None:
        done, total = step
        if self.progress is not None:
            self.progress.setMaximum(total)
            self.progress.setValue(done)

    def _close_progress(self) -> None:
        self._worker = self._running = None
        if self.progress is not None:
            self.progress.close()
            self.progress.deleteLater()
            self.progress = None

    def _done(self, written) -> None:
        job, _path = self._running
        self._close_progress()
        status = self.window.statusBar()
        if written is None:
            status.showMessage("Turntable recording cancelled: no file was written", 5000)
        else:
            self.window.settings.setValue("paths/turntable", str(Path(written).parent))
            frames = job.end_frame - job.first_frame
            status.showMessage(f"Turntable of {job.description} ({frames} frames) written to {written}", 10_000)
        self.finished.emit(written)

    def _failed(self, error: Exception) -> None:
        self._close_progress()
        self.window.report_error("Record turntable", error)
        self.finished.emit(None)
