"""The timeline document: edits, staleness, takes, events and undo snapshots."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_core.timeline import (
    FALLBACK_FRAMES,
    Segment,
    SegmentState,
    Status,
    Take,
    Timeline,
    mark_stale_after,
)


def make_take(rows: int = 59, seed: int = 0, value: float = 0.0) -> Take:
    features = np.full((rows, 263), value, dtype=np.float32)
    return Take(features=features, seed=seed, prompt="p")


def three_done() -> Timeline:
    timeline = Timeline()
    for prompt in ("a person walks forward", "then bows", "then waves the right hand"):
        timeline.add(prompt)
    for index in range(3):
        timeline.add_take(index, make_take(rows=59 + 10 * index, seed=index))
    return timeline


def states(timeline: Timeline) -> list[SegmentState]:
    return [segment.status.state for segment in timeline.segments]


def test_add_gives_unique_ids_and_seeds_and_auto_duration():
    timeline = Timeline()
    first = timeline.add("a person walks forward")
    second = timeline.add("a person jumps")
    assert first.id != second.id
    assert first.seed != second.seed
    assert first.frames is None and first.display_frames == FALLBACK_FRAMES
    assert [s.prompt for s in timeline.segments] == ["a person walks forward", "a person jumps"]


def test_bad_input_says_what_to_do():
    timeline = Timeline()
    with pytest.raises(InvalidInputError, match="needs a prompt"):
        timeline.add("   ")
    timeline.add("walk")
    with pytest.raises(InvalidInputError, match="40..196"):
        timeline.set_frames(0, 500)
    with pytest.raises(InvalidInputError, match="does not exist"):
        timeline.set_prompt(3, "jump")
    with pytest.raises(InvalidInputError, match="seed"):
        timeline.set_seed(0, -1)
    with pytest.raises(InvalidInputError, match="shape"):
        Take(features=np.zeros((10, 5)), seed=0, prompt="x")


def test_timing_follows_the_motion_once_there_is_one():
    timeline = Timeline()
    timeline.add("walk", frames=80)
    timeline.add("bow")
    timeline.set_prediction(1, 100, [(96, 0.4), (100, 0.6)])
    assert timeline.start_frames() == [0, 80]
    assert timeline.total_frames() == 180
    timeline.add_take(0, make_take(rows=63))
    # the motion's length wins over the requested one
    assert timeline.start_frames() == [0, 63]
    assert timeline.segment_at_frame(62.9) == 0
    assert timeline.segment_at_frame(63) == 1
    assert timeline.segment_at_frame(10_000) == 1


def test_changing_a_segment_marks_it_and_what_follows_stale():
    timeline = three_done()
    assert states(timeline) == [SegmentState.DONE] * 3
    timeline.set_prompt(1, "then bows deeply")
    assert states(timeline) == [SegmentState.DONE, SegmentState.STALE, SegmentState.STALE]


def test_a_locked_segment_stops_the_stale_chain():
    timeline = three_done()
    timeline.add("then sits down")
    timeline.add_take(3, make_take())
    timeline.set_locked(2, True)
    timeline.add_take(0, make_take(seed=9))  # a new take of the first segment
    assert states(timeline) == [
        SegmentState.DONE,
        SegmentState.STALE,
        SegmentState.DONE,  # locked: never regenerated, so its successor keeps its condition
        SegmentState.DONE,
    ]


def test_new_take_keeps_the_old_one_and_flipping_back_restores_it():
    timeline = three_done()
    old = timeline[1].take
    timeline.add_take(1, make_take(rows=80, seed=42, value=1.0))
    segment = timeline[1]
    assert len(segment.takes) == 2 and segment.active_take == 1
    assert segment.take.seed == 42
    assert states(timeline)[2] is SegmentState.STALE
    timeline.select_take(1, 0)
    assert timeline[1].take is old
    with pytest.raises(InvalidInputError, match="no take 3"):
        timeline.select_take(1, 2)


def test_insert_delete_move_duplicate():
    timeline = three_done()
    ids = [s.id for s in timeline.segments]
    timeline.move(0, 2)
    assert [s.id for s in timeline.segments] == [ids[1], ids[2], ids[0]]
    # every segment lost or changed its predecessor
    assert states(timeline) == [SegmentState.STALE] * 3
    timeline.move(2, 0)
    copy = timeline.duplicate(0)
    assert timeline[1] is copy and copy.id != ids[0] and copy.prompt == timeline[0].prompt
    assert copy.takes == timeline[0].takes
    removed = timeline.delete(1)
    assert removed is copy
    assert [s.id for s in timeline.segments] == ids
    with pytest.raises(InvalidInputError, match="already on the timeline"):
        timeline.insert(0, timeline[0])


def test_events_tell_views_what_changed():
    timeline = three_done()
    seen: list[tuple] = []
    timeline.segment_changed.connect(lambda index: seen.append(("segment", index)))
    timeline.structure_changed.connect(lambda: seen.append(("structure",)))
    timeline.changed.connect(lambda: seen.append(("changed",)))
    timeline.set_status(0, Status(SegmentState.GENERATING, progress=0.5))
    assert seen == [("segment", 0), ("changed",)]
    assert timeline[0].status.label() == "generating 50%"
    seen.clear()
    timeline.set_seed(1, 77)
    assert ("segment", 1) in seen and ("segment", 2) in seen and ("segment", 0) not in seen
    seen.clear()
    timeline.delete(0)
    assert seen == [("structure",), ("changed",)]
    seen.clear()
    timeline.set_seed(0, 77)  # unchanged value: no event
    assert seen == []


def test_snapshot_and_restore_undo_any_edit():
    timeline = three_done()
    before = timeline.snapshot()
    timeline.set_prompt(0, "a person runs")
    timeline.delete(2)
    timeline.add_take(0, make_take(value=3.0))
    events: list[str] = []
    timeline.changed.connect(lambda: events.append("changed"))
    timeline.restore(before)
    assert timeline.segments == before.segments
    assert states(timeline) == [SegmentState.DONE] * 3
    assert events == ["changed"]


def test_takes_are_read_only_and_compare_by_content():
    take = make_take(value=2.0)
    with pytest.raises(ValueError):
        take.features[0, 0] = 1.0
    same = Take(features=take.features.copy(), seed=take.seed, prompt=take.prompt, created=take.created)
    assert same == take
    other = Take(features=take.features + 1, seed=take.seed, prompt=take.prompt, created=take.created)
    assert other != take


def test_mark_stale_after_is_a_pure_function():
    segments = three_done().segments
    result = mark_stale_after(segments, 0)
    assert [s.status.state for s in segments] == [SegmentState.DONE] * 3
    assert [s.status.state for s in result] == [SegmentState.DONE, SegmentState.STALE, SegmentState.STALE]


def test_segment_rejects_a_missing_active_take():
    with pytest.raises(InvalidInputError, match="active take"):
        Segment(prompt="walk", active_take=0)
