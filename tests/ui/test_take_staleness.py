"""A segment is stale exactly when its take was made on another past than the one before it now."""

from __future__ import annotations

import numpy as np

from amd_core.project import load_project, save_project
from amd_core.timeline import SegmentState, Take, Timeline

GENERATION_TIMEOUT_MS = 120_000


def take_of(seed: int, past: tuple[str, ...] | None) -> Take:
    features = np.zeros((40, 263), np.float32)
    features[:, 2] = 0.01 * (seed + 1)
    features[:, 3] = 0.9
    return Take(features=features, seed=seed, prompt="a person walks forward", past=past)


def generate(window, qtbot, start) -> None:
    start()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert not window.errors, window.errors


def states(timeline: Timeline) -> list[SegmentState]:
    return [segment.status.state for segment in timeline.segments]


def test_going_back_to_the_first_take_makes_the_next_segment_done_again(make_studio, qtbot):
    timeline = Timeline()
    timeline.add("a person walks forward", frames=40)
    timeline.add("then bows politely", frames=40)
    window = make_studio(timeline)
    timeline = window.editor.timeline
    generate(window, qtbot, window.generation.generate_all)
    assert states(timeline) == [SegmentState.DONE, SegmentState.DONE]
    assert timeline[1].take.past == (timeline[0].take.id,)  # it names the motion it continued

    generate(window, qtbot, lambda: window.generation.regenerate(0))
    assert len(timeline[0].takes) == 2
    assert states(timeline) == [SegmentState.DONE, SegmentState.STALE]

    window.selection.select(0)
    window.actions_by_name["previous_take"].trigger()  # segment 1's first take again
    assert timeline[0].active_take == 0
    assert states(timeline) == [SegmentState.DONE, SegmentState.DONE]

    window.undo_stack.undo()  # back on the new take: stale again
    assert timeline[0].active_take == 1 and states(timeline) == [SegmentState.DONE, SegmentState.STALE]
    window.undo_stack.redo()
    assert timeline[0].active_take == 0 and states(timeline) == [SegmentState.DONE, SegmentState.DONE]


def test_a_take_of_the_segment_itself_made_on_another_past_is_stale():
    timeline = Timeline()
    timeline.add("a person walks forward")
    timeline.add("then bows politely")
    first, second = take_of(1, ()), take_of(2, ())
    timeline.add_take(0, first)
    timeline.add_take(0, second)
    timeline.add_take(1, take_of(3, (first.id,)))  # made on the first take of segment 1 ...
    assert states(timeline) == [SegmentState.DONE, SegmentState.STALE]  # ... which is not shown
    timeline.add_take(1, take_of(4, (second.id,)))
    assert states(timeline) == [SegmentState.DONE, SegmentState.DONE]
    timeline.select_take(1, 0)  # choosing the take made on the other past
    assert states(timeline) == [SegmentState.DONE, SegmentState.STALE]
    timeline.select_take(0, 0)  # and then that past
    assert states(timeline) == [SegmentState.DONE, SegmentState.DONE]


def test_a_segment_whose_own_inputs_changed_stays_stale_when_its_past_comes_back():
    timeline = Timeline()
    timeline.add("a person walks forward")
    timeline.add("then bows politely")
    first = take_of(1, ())
    timeline.add_take(0, first)
    timeline.add_take(1, take_of(2, (first.id,)))
    timeline.add_take(0, take_of(3, ()))
    timeline.set_prompt(1, "then jumps")  # its own prompt changed as well
    timeline.select_take(0, 0)
    assert states(timeline) == [SegmentState.DONE, SegmentState.STALE]


def test_the_pasts_of_takes_survive_saving_and_reopening(tmp_path):
    timeline = Timeline()
    timeline.add("a person walks forward")
    timeline.add("then bows politely")
    first = take_of(1, ())
    timeline.add_take(0, first)
    timeline.add_take(1, take_of(2, (first.id,)))
    timeline.add_take(0, take_of(3, ()))
    assert states(timeline) == [SegmentState.DONE, SegmentState.STALE]
    opened = load_project(save_project(tmp_path / "takes.amdproj", timeline))
    assert opened[0].takes[0].id == first.id and opened[1].take.past == (first.id,)
    opened.select_take(0, 0)
    assert states(opened) == [SegmentState.DONE, SegmentState.DONE]
