"""Playback clock: wall-clock advance, speed, loop modes, stepping (no timer needed)."""

from __future__ import annotations

import pytest

from amd_core.errors import InvalidInputError
from amd_studio.ui.playback import LoopMode, PlaybackClock


def clock(length: int = 100) -> PlaybackClock:
    result = PlaybackClock(fps=20)
    result.set_length(length)
    result.playing = True
    return result


def test_one_second_of_wall_time_plays_twenty_frames_times_speed():
    playing = clock()
    assert playing.advance(1.0) == pytest.approx(20.0)
    playing.set_speed(0.25)
    assert playing.advance(1.0) == pytest.approx(25.0)
    playing.set_speed(2.0)
    assert playing.advance(0.5) == pytest.approx(45.0)
    # between two 20 fps frames: the display is interpolated, not snapped
    assert playing.advance(0.01) == pytest.approx(45.4)
    with pytest.raises(InvalidInputError, match="0.25x..2x"):
        playing.set_speed(4.0)


def test_no_loop_stops_at_the_end_and_loop_all_wraps():
    once = clock()
    once.loop = LoopMode.OFF
    once.advance(10.0)
    assert once.position == 99 and not once.playing
    looping = clock()
    looping.loop = LoopMode.ALL
    looping.seek(95)
    looping.advance(0.5)  # 10 frames: 95 -> 105 -> wraps past 99 to 6
    assert looping.position == pytest.approx(6.0)
    assert looping.playing


def test_loop_segment_and_a_b_range():
    playing = clock()
    playing.loop = LoopMode.SEGMENT
    playing.segment_span = (40, 60)
    playing.seek(55)
    playing.advance(0.5)  # 55 + 10 = 65 -> past 59, wraps into 40..59
    assert 40 <= playing.position <= 59
    playing.loop = LoopMode.RANGE
    playing.range_a, playing.range_b = 30.0, 10.0  # set in either order
    assert playing.loop_span() == (10.0, 30.0)
    playing.seek(80)  # outside the range: jumps in
    playing.advance(0.05)
    assert playing.position == 10.0


def test_steps_land_on_whole_frames_and_stay_inside():
    paused = clock()
    paused.playing = False
    paused.seek(10.4)
    assert paused.step(+1) == 11
    paused.seek(10.4)
    assert paused.step(-1) == 10
    assert paused.step(-1) == 9
    paused.seek(0)
    assert paused.step(-1) == 0
    paused.seek(1000)
    assert paused.position == 99
