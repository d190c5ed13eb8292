"""The generation worker: drives the plain `Generator` on a QThread and reports by signals.

The worker owns no Qt widgets and touches none; everything it learns goes out as a queued
signal. Cancelling sets an event the loop checks between two sampling steps, then closes the
generator, so a cancel takes effect within one step. The model is loaded on this thread the
first time it is needed, so the window appears at once and never waits for it.
"""

from __future__ import annotations

import os
import threading
import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from PySide6.QtCore import QObject, QThread, Signal, Slot

from amd_core.errors import AmdError
from amd_core.features import features_to_joints
from amd_core.generation.requests import Progress, SegmentResult
from amd_studio.ui.generation_plan import GenerationPlan

PREVIEW_INTERVAL = 0.1  # seconds between two live previews: the software-rendered view shows no more
BACKGROUND_NICENESS = 10  # how much lower than the interface a job thread is scheduled



@dataclass(frozen=True, eq=False)
class LoadedModel:
    """A ready generator and what the status bar and the project file say about it."""

    generator: Any  # amd_core.generation.generator.Generator
    name: str
    content_hash: str
    description: str


GeneratorFactory = Callable[[], LoadedModel]


def checkpoint_loader(model: str, steps: int | None = None) -> GeneratorFactory:
    """A factory loading checkpoint `model` (name or folder) with `steps` sampling steps."""

    def load() -> LoadedModel:
        import os

        from amd_core.torch_libraries import preload_torch_libraries

        preload_torch_libraries()  # the window stays responsive while torch's libraries map
        import torch

        from amd_core.checkpoint import load_checkpoint
        from amd_core.diffusion.sampler import preferred_dtype
        from amd_core.generation.generator import Generator

        # Every core but one, so painting and input never queue behind the model: on a 2-core
        # machine two model threads plus the GUI thread and Mesa's rasteriser thrash, and a
        # sampling step then takes several times longer than on one thread.
        torch.set_num_threads(max(1, (os.cpu_count() or 2) - 1))
        checkpoint = load_checkpoint(model)
        # bfloat16 where the CPU runs it natively: about twice as fast for nearly the same motion.
        settings = {"dtype": preferred_dtype("cpu")}
        if steps is not None:
            settings["steps"] = steps
        generator = Generator.from_checkpoint(checkpoint, **settings)
        config = checkpoint.config
        trained = getattr(config, "data_id", "") != "untrained"
        description = f"{checkpoint.name} ({'trained' if trained else 'untrained weights'}, " \
                      f"{generator.steps} steps, hash {checkpoint.content_hash[:8]})"
        return LoadedModel(generator, checkpoint.name, checkpoint.content_hash, description)

    return load


class GeneratorHolder:
    """Builds the generator once, on first use, on whichever thread asks (the worker's)."""

    GATE_TIMEOUT = 10.0  # seconds a load waits at most for the window's own imports

    def __init__(self, factory: GeneratorFactory):
        self._factory = factory
        self._generator = None
        self._lock = threading.Lock()
        # One model call at a time: generation and duration prediction run on different
        # threads, and text tokenisers are not safe to share between threads.
        self.use = threading.Lock()
        self._may_load = threading.Event()
        self._may_load.set()

    def hold_loading(self) -> None:
        """Make a load wait for `allow_loading` (or GATE_TIMEOUT).

        The model's loader maps torch's libraries with the interpreter lock released; another
        thread importing a compiled module meanwhile waits for the system's loader lock while
        holding the interpreter lock, and the interface stops for as long (0.3-1 s with the
        window's plotting library importing behind it). So the window holds a load, even one
        asked for by an early Generate, until its own imports are done.
        """
        self._may_load.clear()

    def allow_loading(self) -> None:
        self._may_load.set()

    def get(self):
        with self._lock:
            if self._generator is None:
                self._may_load.wait(self.GATE_TIMEOUT)
                self._generator = self._factory()
            return self._generator

    @property
    def loaded(self):
        return self._generator


def yield_to_the_interface(niceness: int = BACKGROUND_NICENESS) -> None:
    """Lower the calling thread's scheduling priority (Linux: per-thread nice).

    On a machine with few cores the GUI thread, the model's thread and the rasteriser share
    them; painting a frame then waits for the model's time slice unless the scheduler
    prefers it. Raised once per job thread and never lowered back (that needs privileges).
    """
    if not hasattr(os, "setpriority"):
        return
    try:
        thread = threading.get_native_id()
        os.setpriority(os.PRIO_PROCESS, thread, min(19, os.getpriority(os.PRIO_PROCESS, thread) + niceness))
    except OSError:  # a sandbox may refuse it: then the thread keeps the default priority
        pass


class GenerationWorker(QObject):
    """Runs one `GenerationPlan`; create one per job and move it to a QThread."""

    model_loading = Signal()
    model_ready = Signal(object)  # the LoadedModel, so the window can name it
    segment_started = Signal(str, int)  # segment id, frames
    progress = Signal(str, int, int, object)  # segment id, step, total steps, preview joints or None
    segment_finished = Signal(str, object)  # segment id, SegmentResult
    segment_failed = Signal(str, str)  # segment id, reason
    job_failed = Signal(str)  # a problem before any segment ran (the model did not load)
    finished = Signal(bool)  # True when cancelled

    def __init__(self, holder: GeneratorHolder, plan: GenerationPlan):
        super().__init__()
        self._holder = holder
        self._plan = plan
        self._cancel = threading.Event()

    def cancel(self) -> None:
        """Thread-safe: the loop stops before the next sampling step."""
        self._cancel.set()

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    @Slot()
    def run(self) -> None:
        yield_to_the_interface()
        try:
            self._run()
        finally:
            self.finished.emit(self._cancel.is_set())

    def _load(self):
        if self._holder.loaded is None:
            self.model_loading.emit()
        try:
            loaded = self._holder.get()
        except AmdError as error:
            self.job_failed.emit(str(error))
            return None
        except Exception as error:  # noqa: BLE001 - reported to the user, the studio keeps running
            self.job_failed.emit(f"the model could not be loaded: {error}\n{traceback.format_exc(limit=3)}")
            return None
        self.model_ready.emit(loaded)
        return loaded.generator

    def _run(self) -> None:
        generator = self._load()
        if generator is None:
            return
        previous: SegmentResult | None = None
        prefix = self._plan.prefix
        for step in self._plan.steps:
            if self._cancel.is_set():
                return
            if not step.generates:
                previous = step.held
                prefix = np.concatenate([prefix, step.held.features], axis=0)
                continue
            result = self._generate(generator, step, previous, prefix)
            if result is None:
                return  # failed or cancelled: later segments would lack their condition
            previous = result
            prefix = np.concatenate([prefix, result.features], axis=0)

    def _generate(self, generator, step, previous, prefix) -> SegmentResult | None:
        frames = step.request.frames
        self.segment_started.emit(step.segment_id, frames or 0)
        stream = segment_stream(generator, step, previous, prefix)
        try:
            with self._holder.use:
                return self._consume(stream, step, prefix)
        except AmdError as error:
            self.segment_failed.emit(step.segment_id, str(error))
        except Exception as error:  # noqa: BLE001 - a broken model must not take the studio down
            self.segment_failed.emit(step.segment_id, f"{type(error).__name__}: {error}")
        finally:
            stream.close()
        return None

    def _consume(self, stream, step, prefix) -> SegmentResult | None:
        decoded = 0.0
        for item in stream:
            if self._cancel.is_set():
                return None
            if isinstance(item, Progress):
                # Decoding the preview (after the whole timeline before it) holds the interpreter
                # lock the interface needs: only as often as the view shows one, and the last.
                now = time.perf_counter()
                joints = None
                if now - decoded >= PREVIEW_INTERVAL or item.step == item.total_steps:
                    joints, decoded = _placed_preview(prefix, item.preview_features), now
                self.progress.emit(step.segment_id, item.step, item.total_steps, joints)
            elif isinstance(item, SegmentResult):
                self.segment_finished.emit(step.segment_id, item)
                return item
        return None


def segment_stream(generator, step, previous: SegmentResult | None, prefix: np.ndarray):
    """The generator's stream for one plan step: an in-between when the step holds the next
    segment (`step.end`), else a plain segment. Everything before it (`prefix`) places the
    segment on the stage, for its mark or path."""
    if step.end is not None:
        from amd_core.generation.inbetween import generate_inbetween

        return generate_inbetween(generator, step.request, previous, step.end, step.index, before=prefix[:, :4])
    return generator.generate_segment(step.request, previous, step.index, before=prefix[:, :4])


@dataclass(frozen=True)
class PromptCheck:
    """What the model makes of a prompt before it is generated: how near it is to the training
    captions (None: the checkpoint carries none) and whether the text encoder reads all of it."""

    prompt: str
    familiarity: Any  # amd_core.text.familiarity.Familiarity | None
    truncated: bool
    max_tokens: int
    snapped: Any = None  # amd_core.text.prompt_snap.SnappedPrompt | None: the captions it would be pulled toward
    model_snap: float = 0.0  # the loaded model's own prompt snap, what a project that sets none uses


def check_prompt_with(generator, prompt: str) -> PromptCheck:
    import warnings

    familiarity = generator.familiarity(prompt)
    encoder = generator.text_encoder
    with warnings.catch_warnings():  # said in the inspector, not only on the terminal
        warnings.simplefilter("ignore")
        truncated = bool(encoder.encode([prompt]).truncated[0])
    # The captions do not depend on the strength, so they are ready for a segment that snaps.
    snapped = generator.snapped(prompt, generator.prompt_snap or 1.0)
    return PromptCheck(prompt, familiarity, truncated, int(getattr(encoder, "max_tokens", 0)), snapped,
                       generator.prompt_snap)


class PredictionWorker(QObject):
    """Asks the duration predictor for the length of "auto" segments, so blocks show it early,
    and checks prompts against the training captions (`PromptCheck`), off the GUI thread."""

    model_ready = Signal(object)
    predicted = Signal(str, str, int, object)  # segment id, prompt, frames, [(frames, p), ...]
    prompt_checked = Signal(str, object)  # prompt, PromptCheck
    finished = Signal(bool)

    def __init__(self, holder: GeneratorHolder, items: list[tuple[str, str]], prompts: tuple[str, ...] = ()):
        super().__init__()
        self._holder = holder
        self._items = items
        self._prompts = tuple(prompts)
        self._cancel = threading.Event()

    def cancel(self) -> None:
        self._cancel.set()

    @Slot()
    def run(self) -> None:
        try:
            self._run()
        finally:
            self.finished.emit(self._cancel.is_set())

    def _run(self) -> None:
        try:
            loaded = self._holder.get()
        except Exception:  # noqa: BLE001 - Generate reports a model that does not load
            return
        # imports torch: only once the model's loader has mapped its libraries (see load())
        from amd_core.duration.model import CLASS_FRAMES

        self.model_ready.emit(loaded)
        generator = loaded.generator
        for segment_id, prompt in self._items:
            if self._cancel.is_set():
                return
            try:
                with self._holder.use:
                    estimate = generator.predict_duration(prompt)
            except AmdError:
                continue  # no duration predictor: the block keeps its default length
            distribution = list(zip(CLASS_FRAMES.tolist(), np.asarray(estimate.probabilities).tolist()))
            self.predicted.emit(segment_id, prompt, int(estimate.frames), distribution)
        for prompt in self._prompts:
            if self._cancel.is_set():
                return
            try:
                with self._holder.use:
                    check = check_prompt_with(generator, prompt)
            except Exception:  # noqa: BLE001 - a check that cannot be made shows nothing; Generate reports
                continue
            self.prompt_checked.emit(prompt, check)


def _placed_preview(prefix: np.ndarray, preview: np.ndarray) -> np.ndarray:
    """The preview's joints where they will play: decoded after everything before them."""
    rows = preview.shape[0]
    # The root path is integrated over every frame before, so the prefix is decoded with it.
    features = np.concatenate([prefix, preview], axis=0) if len(prefix) else preview
    return features_to_joints(features)[-rows:].astype(np.float32)


class WorkerThread:
    """A QThread running one worker; `stop()` cancels and joins (never leaves a thread alive).

    Generation, duration prediction and posing keep this hand-made thread rather than superqt's
    workers (which the one-off model loading and song analysis use): each needs its own typed
    signals per event (segment started, progress, finished, failed), a cancel checked between
    sampling steps, a join when the window closes or a forced refresh needs the pose now, and a
    thread of its own: superqt's run on Qt's global pool, as many threads as cores (two here),
    where a job of minutes would hold back the short ones.
    """

    def __init__(self, worker: GenerationWorker | PredictionWorker, parent: QObject | None = None):
        self.worker = worker
        self.thread = QThread(parent)
        self.thread.setObjectName("generation")
        worker.moveToThread(self.thread)
        self.thread.started.connect(worker.run)
        worker.finished.connect(self.thread.quit)

    def start(self) -> None:
        self.thread.start()

    def stop(self) -> None:
        """Cancel and join. The worker stops within one sampling step, but a model still
        loading finishes loading first, so only call this where waiting is acceptable."""
        self.worker.cancel()
        self.thread.quit()
        self.thread.wait()

    @property
    def running(self) -> bool:
        return self.thread.isRunning()
