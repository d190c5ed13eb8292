"""Connects the generation worker to the timeline: statuses, takes, previews, cancel.

All document changes happen here, on the GUI thread, in answer to the worker's signals.
Each finished segment becomes a new take through the undo stack ("Generate segment 2"), so
undo brings the previous take back; statuses are live information and are not undone.
"""

from __future__ import annotations

import secrets
from collections.abc import Callable
from typing import Any

import numpy as np
from PySide6.QtCore import QObject, Signal

from amd_core.errors import AmdError, InvalidInputError
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.stage import StageReport
from amd_core.timeline import STALE_PAST, SegmentState, Status, Take
from amd_studio.ui.generation_plan import GenerationPlan, plan_generation, plan_inbetween, segment_path
from amd_studio.ui.undo import TimelineEditor
from amd_studio.ui.worker import GenerationWorker, GeneratorHolder, PredictionWorker, WorkerThread




class GenerationController(QObject):
    """Starts and cancels generation jobs for the editor's timeline; one job at a time."""

    busy_changed = Signal(bool)
    # joints (F, 22, 3) of the current x0 estimate and the timeline frame they start at;
    # None when the job is over
    preview = Signal(object, int)
    message = Signal(str)  # a line for the status bar
    error = Signal(str)  # a problem the user must see (shown in a message box)
    model_ready = Signal(object)
    # a prompt and its PromptCheck (nearest training captions, truncation), once worked out
    prompt_checked = Signal(str, object)

    def __init__(self, editor: TimelineEditor, holder: GeneratorHolder, parent: QObject | None = None):
        super().__init__(parent)
        self.editor = editor
        self.holder = holder
        self._job: WorkerThread | None = None
        self._prediction: WorkerThread | None = None
        # cancelled prediction jobs that have not returned yet (a model may be loading)
        self._retiring: list[WorkerThread] = []
        self._preload = None  # superqt's worker loading the model at start-up, while it runs
        self._cancelling = False
        self._planned: list[str] = []
        self._status_before: dict[str, Status] = {}
        self._made: dict[str, Take] = {}
        # what each segment of the job was asked for (its mark and path may change meanwhile)
        self._requests: dict[str, SegmentRequest] = {}
        self._takes_at_start: list[tuple[str, str]] = []  # (segment id, active take id or "")
        self._any_finished = False
        # Gives the timeline's analysed song (or None) for segments that follow the music.
        self.song_source: Callable[[], Any] | None = None
        # Every prompt checked so far (worked out on the worker thread, once per prompt).
        self.prompt_checks: dict[str, Any] = {}

    @property
    def busy(self) -> bool:
        return self._job is not None

    # ----- starting jobs
    def generate_all(self) -> None:
        self._start(range(len(self.editor.timeline)))

    def generate_from(self, index: int) -> None:
        self._start(range(index, len(self.editor.timeline)))

    def regenerate(self, index: int) -> None:
        """A new take of one segment with a new seed; the segment before it is held fixed."""
        segment = self.editor.timeline[index]
        if segment.locked:
            raise InvalidInputError(f"segment {index + 1} is locked: unlock it to regenerate it")
        self._start([index], seeds={index: secrets.randbelow(2**31)})

    def regenerate_range(self, first: int, last: int) -> None:
        """New takes of segments first..last, in order, each continuing from the one before;
        the segment before the range is held fixed, and so are locked segments inside it."""
        if first == last:
            self.regenerate(first)
            return
        segments = self.editor.timeline.segments
        free = [i for i in range(first, last + 1) if not segments[i].locked]
        if not free:
            raise InvalidInputError(
                f"segments {first + 1}-{last + 1} are all locked: unlock them to regenerate them")
        self._start(free, seeds={i: secrets.randbelow(2**31) for i in free})

    def regenerate_inbetween(self, index: int) -> None:
        """A new take of segment `index` that ends where the next segment begins: the segment
        before it is its condition and the next one is held as it is (neither seam moves)."""
        if self._job is not None:
            raise InvalidInputError("a generation is already running: cancel it (Esc) or wait for it")
        song = self.song_source() if self.song_source is not None else None
        plan = plan_inbetween(self.editor.timeline, index, secrets.randbelow(2**31), song)
        self._retire_prediction()
        self._run(plan)

    def regenerate_across_seam(self, after: int) -> None:
        """Mend the seam before segment `after`: a new take of that segment on the one before it
        (in between, when a next segment with motion follows, so the seam after it stays); when it
        is locked, a new take of the segment before the seam that ends where it begins."""
        segments = self.editor.timeline.segments
        if not 0 < after < len(segments):
            raise InvalidInputError(f"there is no seam before segment {after + 1}")
        if not segments[after].locked:
            following = segments[after + 1] if after + 1 < len(segments) else None
            if following is not None and following.take is not None:
                self.regenerate_inbetween(after)
            else:
                self.regenerate(after)
        elif not segments[after - 1].locked:
            self.regenerate_inbetween(after - 1)
        else:
            raise InvalidInputError(
                f"segments {after} and {after + 1} are both locked: unlock one of them to mend the seam between them")

    def refresh_stale(self) -> None:
        timeline = self.editor.timeline
        stale = [i for i, s in enumerate(timeline.segments) if s.status.state is SegmentState.STALE]
        if not stale:
            raise InvalidInputError("no segment is stale: every motion matches its prompt and the one before")
        self._start(stale)

    def _start(self, indices, seeds: dict[int, int] | None = None) -> None:
        if self._job is not None:
            raise InvalidInputError("a generation is already running: cancel it (Esc) or wait for it")
        song = self.song_source() if self.song_source is not None else None
        plan = plan_generation(self.editor.timeline, indices, seeds, song=song)
        self._retire_prediction()  # generation predicts what it needs itself
        self._run(plan)

    # ----- the model, loaded behind the window
    def preload_model(self) -> None:
        """Load the model on a worker thread now, so the first Generate need not wait for it;
        the status bar says so. A model that fails to load is reported here and again (with
        the reason) by the first Generate."""
        if self.holder.loaded is not None or self._preload is not None:
            return
        from superqt.utils import create_worker  # a one-off call with a result: superqt's worker fits

        self.message.emit("Loading the model…")
        # bound slots of this QObject: superqt's signals then arrive queued, on the GUI thread
        self._preload = create_worker(self.holder.get, _start_thread=False, _ignore_errors=True)
        self._preload.returned.connect(self._on_preloaded)
        self._preload.errored.connect(self._on_preload_failed)
        self._preload.start()

    def _on_preloaded(self, loaded) -> None:
        self._preload = None
        self.message.emit("Model ready")
        self.model_ready.emit(loaded)

    def _on_preload_failed(self, error: Exception) -> None:
        self._preload = None
        self.message.emit(f"The model could not be loaded: {error}")

    # ----- duration predictions for "auto" blocks
    def predict_durations(self) -> None:
        """Predict the length of every "auto" segment that lacks one, and check every prompt not
        yet checked (`prompt_checks`), on the worker thread."""
        if self._job is not None or self._prediction is not None:
            return
        segments = self.editor.timeline.segments
        items = [(s.id, s.prompt) for s in segments
                 if s.frames is None and s.predicted_frames is None and s.take is None]
        prompts = tuple(dict.fromkeys(s.prompt for s in segments if s.prompt not in self.prompt_checks))
        if not items and not prompts:
            return
        worker = PredictionWorker(self.holder, items, prompts)
        worker.model_ready.connect(self.model_ready)
        worker.predicted.connect(self._on_predicted)
        worker.prompt_checked.connect(self._on_prompt_checked)
        worker.finished.connect(self._on_prediction_done)
        self._prediction = WorkerThread(worker)
        self._prediction.start()

    def _on_predicted(self, segment_id: str, prompt: str, frames: int, distribution) -> None:
        index = self._index(segment_id)
        if index is None:
            return
        segment = self.editor.timeline[index]
        if segment.prompt == prompt and segment.frames is None and segment.predicted_frames is None:
            self.editor.timeline.set_prediction(index, frames, distribution)

    def _on_prompt_checked(self, prompt: str, check) -> None:
        self.prompt_checks[prompt] = check
        self.prompt_checked.emit(prompt, check)

    def _on_prediction_done(self, _cancelled: bool) -> None:
        worker = self.sender()
        for job in [j for j in [self._prediction, *self._retiring] if j is not None]:
            if job.worker is worker:
                job.thread.quit()
                job.thread.wait()  # it has returned from run(): only its event loop is left
                job.worker.deleteLater()
                if job is self._prediction:
                    self._prediction = None
                else:
                    self._retiring.remove(job)

    def _retire_prediction(self) -> None:
        """Cancel the prediction job without waiting for it (it may be loading the model)."""
        job, self._prediction = self._prediction, None
        if job is not None:
            job.worker.cancel()
            self._retiring.append(job)

    def _run(self, plan: GenerationPlan) -> None:
        timeline = self.editor.timeline
        self._planned = [step.segment_id for step in plan.generated]
        self._status_before = {s.id: s.status for s in timeline.segments if s.id in self._planned}
        self._any_finished = False
        self._made = {}
        self._requests = {step.segment_id: step.request for step in plan.generated}
        # every segment's active take id when the job starts, in order: the past of each take
        # it makes is these, with the takes it made itself in place of the ones they replace
        self._takes_at_start = [(s.id, s.take.id if s.take is not None else "") for s in timeline.segments]
        for segment_id in self._planned:
            timeline.set_status(timeline.index_of(segment_id), Status(SegmentState.QUEUED))
        worker = GenerationWorker(self.holder, plan)
        # A bound slot of this QObject (which lives on the GUI thread): the signal is queued,
        # so the status bar is written on the GUI thread, never from the worker's.
        worker.model_loading.connect(self._on_model_loading)
        worker.model_ready.connect(self.model_ready)
        worker.segment_started.connect(self._on_started)
        worker.progress.connect(self._on_progress)
        worker.segment_finished.connect(self._on_finished)
        worker.segment_failed.connect(self._on_failed)
        worker.job_failed.connect(self._on_job_failed)
        worker.finished.connect(self._on_job_done)
        self._job = WorkerThread(worker)
        self._cancelling = False
        self.busy_changed.emit(True)
        self._job.start()

    # ----- cancel
    def cancel(self) -> None:
        if self._job is not None:
            self._job.worker.cancel()
            # Progress already queued from the worker is stale now: it must not move the bars on.
            self._cancelling = True
            self.message.emit("Cancelling…")

    def shutdown(self) -> None:
        """Stop any job and join its thread (closing the window, or the end of a test)."""
        if self._preload is not None:
            # A model still loading cannot be stopped (it is an import): left running it would
            # run on into the interpreter's shutdown. Its pool is Qt's global one.
            from PySide6.QtCore import QThreadPool

            QThreadPool.globalInstance().waitForDone()
            self._preload = None
        for job in [j for j in [self._prediction, *self._retiring] if j is not None]:
            job.stop()
            job.worker.deleteLater()
        self._prediction, self._retiring = None, []
        if self._job is not None:
            self._job.stop()
            self._on_job_done(True)

    # ----- worker signals (GUI thread)
    def _index(self, segment_id: str) -> int | None:
        try:
            return self.editor.timeline.index_of(segment_id)
        except AmdError:
            return None  # deleted while it was being generated

    def _on_model_loading(self) -> None:
        self.message.emit("Loading the model…")

    def _on_started(self, segment_id: str, frames: int) -> None:
        index = self._index(segment_id)
        if index is not None:
            self.editor.timeline.set_status(index, Status(SegmentState.GENERATING, 0.0))
            self.message.emit(f"Generating segment {index + 1}…")

    def _on_progress(self, segment_id: str, step: int, total: int, joints: np.ndarray) -> None:
        index = self._index(segment_id)
        if index is None or self._cancelling:
            return
        timeline = self.editor.timeline
        timeline.set_status(index, Status(SegmentState.GENERATING, step / max(total, 1)))
        # The worker decodes a preview only as often as the view can show one (PREVIEW_INTERVAL).
        if joints is not None:
            self.preview.emit(joints, timeline.start_frames()[index])

    def _on_finished(self, segment_id: str, result: SegmentResult) -> None:
        index = self._index(segment_id)
        if index is None:
            return
        timeline = self.editor.timeline
        if result.duration is not None:
            estimate = result.duration
            from amd_core.duration.model import CLASS_FRAMES  # torch: loaded with the model by now

            classes = getattr(estimate, "class_frames", CLASS_FRAMES)
            distribution = list(zip(np.asarray(classes).tolist(), np.asarray(estimate.probabilities).tolist()))
            timeline.set_prediction(index, estimate.frames, distribution)
        requested = timeline[index].frames
        inputs_kept = timeline[index].prompt == result.prompt and requested in (None, result.frames)
        asked = self._requests.get(segment_id)
        if asked is not None:  # moved its mark or path while it was being generated
            inputs_kept = inputs_kept and (asked.mark, asked.path) == (timeline[index].mark,
                                                                       segment_path(timeline[index]))
        try:
            take = Take(features=result.features, seed=result.seed, prompt=result.prompt,
                        stage=StageReport.from_dict(result.extra.get("stage")),
                        past=self._past_made_on(segment_id))
        except InvalidInputError as error:  # NaN: never kept, never shown, never saved
            self._on_failed(segment_id, str(error))
            return
        regenerated = result.seed != timeline[index].seed
        verb = "Regenerate" if regenerated else "Generate"
        self._keep_take(index, take, result, f"{verb} segment {index + 1}")
        self._made[segment_id] = take
        if not inputs_kept:
            # edited while it was being generated: it is not what the timeline now asks for
            # (a motion before it that is no longer the one it continued is judged by the
            # timeline from the take's recorded past)
            timeline.set_status(index, Status(SegmentState.STALE))
        self._planned = [s for s in self._planned if s != segment_id]
        self._any_finished = True

    def _keep_take(self, index: int, take: Take, result: SegmentResult, text: str) -> None:
        """The new take, through the undo stack; an in-between keeps the next segment as it is."""
        if result.extra.get("inbetween"):
            self.editor.add_inbetween_take(index, take, text.replace("Regenerate", "Regenerate in-between", 1))
        else:
            self.editor.add_take(index, take, text)

    def _past_made_on(self, segment_id: str) -> tuple[str, ...]:
        """The take ids of the motions before `segment_id` that the model continued (`Take.past`)."""
        past = []
        for other_id, take_id in self._takes_at_start:
            if other_id == segment_id:
                break
            made = self._made.get(other_id)
            past.append(made.id if made is not None else take_id)
        return tuple(past)

    def _on_failed(self, segment_id: str, reason: str) -> None:
        index = self._index(segment_id)
        if index is not None:
            self.editor.timeline.set_status(index, Status(SegmentState.FAILED, reason=reason))
            self.error.emit(f"Segment {index + 1} failed: {reason}")
        self._planned = [s for s in self._planned if s != segment_id]

    def _on_job_failed(self, reason: str) -> None:
        self.error.emit(reason)

    def _on_job_done(self, cancelled: bool) -> None:
        job, self._job = self._job, None
        if job is None:
            return
        # The worker has returned from run(): the thread only has to leave its event loop.
        job.thread.quit()
        job.thread.wait()
        job.worker.deleteLater()
        timeline = self.editor.timeline
        for segment_id in self._planned:  # never reached: cancelled, or after a failure
            index = self._index(segment_id)
            if index is None:
                continue
            status = self._status_before.get(segment_id, Status())
            if self._any_finished and timeline[index].has_motion:
                # a segment before it got a new motion (done again if the old one comes back)
                status = Status(SegmentState.STALE, reason=STALE_PAST)
            elif not timeline[index].has_motion:
                status = Status(SegmentState.EMPTY)
            timeline.set_status(index, status)
        self._planned, self._status_before = [], {}
        self._made, self._requests, self._takes_at_start = {}, {}, []
        self.preview.emit(None, 0)
        self.message.emit("Generation cancelled" if cancelled else "Generation finished")
        self.busy_changed.emit(False)
