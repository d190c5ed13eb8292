"""Edits made while a job runs: a finished segment is checked against the past it was made on."""

from __future__ import annotations

import threading
import time

import numpy as np
import pytest

from amd_core.timeline import SegmentState, Take, Timeline
from amd_studio.ui.worker import GeneratorHolder

GENERATION_TIMEOUT_MS = 120_000


def take_of(rows: int, seed: int, step: float) -> Take:
    """A plain motion: walking on the spot with a constant root step (enough to decode)."""
    features = np.zeros((rows, 263), np.float32)
    features[:, 2] = step
    features[:, 3] = 0.9
    return Take(features=features, seed=seed, prompt="a person walks forward")


def first_with_two_takes() -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=40)
    timeline.add("then bows politely", frames=40)
    timeline.add_take(0, take_of(40, 1, 0.02))
    timeline.add_take(0, take_of(40, 2, 0.05))
    return timeline


def wait_generating(window, qtbot, index: int) -> None:
    segment = lambda: window.editor.timeline[index]  # noqa: E731
    qtbot.waitUntil(lambda: segment().status.state is SegmentState.GENERATING and segment().status.progress > 0,
                    timeout=GENERATION_TIMEOUT_MS)


@pytest.fixture
def slow_sampling(loaded_model, monkeypatch):
    monkeypatch.setattr(loaded_model.generator, "steps", 150)  # long enough to edit meanwhile


@pytest.mark.parametrize("edit", ["select another take", "undo the take choice"])
def test_a_segment_made_on_a_past_that_changed_meanwhile_is_stale(make_studio, qtbot, slow_sampling, edit):
    window = make_studio(first_with_two_takes())
    timeline = window.editor.timeline
    if edit == "undo the take choice":
        window.editor.select_take(0, 0)  # the job continues take 1 ...
    window.generation.generate_from(1)
    wait_generating(window, qtbot, 1)
    if edit == "select another take":
        window.editor.select_take(0, 0)  # ... of a segment whose take changes under it
    else:
        window.undo_stack.undo()  # ... or whose take choice is undone
    assert timeline[1].status.state is SegmentState.GENERATING  # still running
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert not window.errors, window.errors
    assert timeline[1].takes, "the finished motion is kept as a take"
    assert timeline[1].status.state is SegmentState.STALE


def test_a_past_changed_and_changed_back_meanwhile_leaves_the_segment_done(make_studio, qtbot, slow_sampling):
    window = make_studio(first_with_two_takes())
    timeline = window.editor.timeline
    window.generation.generate_from(1)
    wait_generating(window, qtbot, 1)
    window.editor.select_take(0, 0)
    window.editor.select_take(0, 1)  # the take it is being made on again
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert timeline[1].status.state is SegmentState.DONE


def test_a_duration_changed_while_generating_leaves_the_segment_stale(make_studio, qtbot, slow_sampling):
    window = make_studio(first_with_two_takes())
    timeline = window.editor.timeline
    window.generation.generate_from(1)
    wait_generating(window, qtbot, 1)
    window.editor.set_frames(1, 60)
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert timeline[1].status.state is SegmentState.STALE


def test_model_loading_is_reported_from_the_gui_thread(make_studio, qtbot, loaded_model):
    from PySide6.QtCore import Qt

    def slow_load():
        time.sleep(2)  # still loading behind the window when Generate asks for it
        return loaded_model

    window = make_studio(first_with_two_takes(), holder=GeneratorHolder(slow_load))
    seen = []
    # A direct connection runs where emit() is called: the controller must only emit (and so
    # only touch the status bar) on the GUI thread, whatever thread the worker's signal came from.
    window.generation.message.connect(
        lambda text: seen.append((text, threading.current_thread() is threading.main_thread())),
        Qt.ConnectionType.DirectConnection)
    window.generation.generate_from(1)
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert ("Loading the model…", True) in seen
    assert all(on_gui_thread for _, on_gui_thread in seen), seen


class NaNResults:
    """A generator whose finished segments hold NaN (its own checks let them through)."""

    steps = 1

    def sampling_defaults(self) -> dict:  # read by the inspector once the model has loaded
        return {"steps": 1, "guidance": 1.0, "sampler": "ddim"}

    def generate_segment(self, request, previous, index, before=None):
        from amd_core.generation.requests import SegmentResult

        features = np.full((request.frames, 263), np.nan, np.float32)
        yield SegmentResult(index, request.prompt, request.seed, request.frames, features)


def test_a_finished_segment_holding_nan_fails_instead_of_becoming_a_take(make_studio, qtbot):
    from amd_studio.ui.worker import LoadedModel

    holder = GeneratorHolder(lambda: LoadedModel(NaNResults(), "nan", "0" * 64, "nan"))
    window = make_studio(first_with_two_takes(), holder=holder)
    window.generation.generate_from(1)
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    segment = window.editor.timeline[1]
    assert segment.status.state is SegmentState.FAILED and "NaN" in segment.status.reason
    assert not segment.takes and window.errors and "Segment 2 failed" in window.errors[-1]
