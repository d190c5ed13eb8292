"""What a generation job does, worked out from the timeline before it starts (Qt-free).

A plan walks the timeline from the segment before the first one to generate up to the last
one to generate: segments it regenerates, and segments it holds (their active take is the
condition for the next one: a locked segment, or one the user did not ask to regenerate).
The features of every motion before the plan are kept too, so previews can be placed where
they will play: after everything before them, not at the origin.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.sampling_choice import SamplingChoice
from amd_core.motion_format import FEATURE_DIM
from amd_core.timeline import Segment, Timeline


@dataclass(frozen=True, eq=False)
class PlanStep:
    index: int
    segment_id: str
    request: SegmentRequest | None  # None: hold the segment's active take
    held: SegmentResult | None = None
    # An in-between: the next segment's motion, held, that this segment must lead into.
    end: SegmentResult | None = None

    @property
    def generates(self) -> bool:
        return self.request is not None


@dataclass(frozen=True, eq=False)
class GenerationPlan:
    steps: tuple[PlanStep, ...]
    # features (R, 263) of all motions on the timeline before the first step, for previews
    prefix: np.ndarray

    @property
    def generated(self) -> list[PlanStep]:
        return [step for step in self.steps if step.generates]


def held_result(segment: Segment, index: int) -> SegmentResult:
    take = segment.take
    if take is None:
        raise InvalidInputError(f"segment {index + 1} has no motion to hold")
    # a writable copy: takes are read-only, and torch refuses to wrap read-only arrays
    return SegmentResult(index, take.prompt, take.seed, take.feature_rows, take.features.copy())


def request_for(segment: Segment, seed: int | None = None, music: np.ndarray | None = None,
                project: SamplingChoice = SamplingChoice(), beats: tuple[int, ...] | None = None) -> SegmentRequest:
    """What the generator is asked for segment `segment`: its prompt, length, seed, music, its
    end mark and floor path (a path of one point is not a path yet: it is left out), and its
    sampling (its own over the `project`'s; the model's own where neither chooses).

    A new seed asks for a new take: it is kept apart from the segment's takes of the same
    prompt (`takes_to_differ_from`). The segment's own seed reproduces its take, so it is not.
    """
    new_take = seed is not None and seed != segment.seed
    return SegmentRequest(segment.prompt, segment.frames if music is None else None,
                          segment.seed if seed is None else seed, music=music,
                          beats=beats if music is not None else None,
                          mark=segment.mark, path=segment_path(segment), sampling=segment.sampling.over(project),
                          away_from=takes_to_differ_from(segment) if new_take else ())


def takes_to_differ_from(segment: Segment) -> tuple[np.ndarray, ...]:
    """The features of the segment's takes a new take of its prompt should not copy: those
    made from the same prompt (a take of another prompt is no copy to avoid)."""
    return tuple(take.features for take in segment.takes if take.prompt == segment.prompt)


def segment_path(segment: Segment) -> tuple[tuple[float, float], ...] | None:
    """The floor path the generator follows for `segment`: its points, once there are two."""
    return segment.path if len(segment.path) >= 2 else None


def music_for(timeline: Timeline, index: int, song) -> np.ndarray | None:
    """The song's features under segment `index` when it follows the music, else None.

    A segment on "auto" takes the length it shows (its prediction), so it ends where its
    block ends on the timeline and the next segment's music starts there.
    """
    segment = timeline[index]
    if not segment.follow_music:
        return None
    if song is None:
        raise InvalidInputError(
            f"segment {index + 1} follows the music, but the timeline has no song: add one to the audio lane "
            "or turn 'follow music' off")
    start = timeline.start_frames()[index] - song_start_frame(timeline)
    return song.features_for(start, segment.frames or segment.display_frames)


def song_start_frame(timeline: Timeline) -> int:
    """The timeline frame the song starts at (the audio lane's offset)."""
    return int(round(timeline.settings.audio_offset * timeline.settings.fps))


def beats_for(timeline: Timeline, index: int, song) -> tuple[int, ...] | None:
    """The song's beats under segment `index` (from its first frame) when it follows the music."""
    segment = timeline[index]
    if not segment.follow_music or song is None:
        return None
    start = timeline.start_frames()[index] - song_start_frame(timeline)
    return tuple(int(b) for b in song.beats_between(start, start + (segment.frames or segment.display_frames)))


def plan_generation(
    timeline: Timeline, indices: Iterable[int], seeds: dict[int, int] | None = None, song=None
) -> GenerationPlan:
    """Plan to (re)generate `indices` (locked ones are skipped); `seeds` overrides seeds.

    `song` (an `amd_core.audio.track.SongAnalysis`) gives the music of segments that follow it.
    """
    segments = timeline.segments
    wanted = sorted({i for i in indices if 0 <= i < len(segments) and not segments[i].locked})
    if not wanted:
        raise InvalidInputError(
            "nothing to generate: the chosen segments are locked or the timeline is empty"
        )
    seeds = seeds or {}
    first, last = wanted[0], wanted[-1]
    steps: list[PlanStep] = []
    if first > 0:
        before = segments[first - 1]
        if before.take is None:
            raise InvalidInputError(
                f"segment {first + 1} continues from segment {first}, which has no motion yet: "
                f"generate segment {first} first (or use Generate all)"
            )
        steps.append(PlanStep(first - 1, before.id, None, held_result(before, first - 1)))
    for index in range(first, last + 1):
        segment = segments[index]
        if index in wanted:
            steps.append(PlanStep(index, segment.id,
                                  request_for(segment, seeds.get(index), music_for(timeline, index, song),
                                              timeline.settings.sampling, beats_for(timeline, index, song))))
        elif segment.take is not None:
            steps.append(PlanStep(index, segment.id, None, held_result(segment, index)))
        else:
            raise InvalidInputError(
                f"segment {index + 2} continues from segment {index + 1}, which has no motion "
                f"and is {'locked' if segment.locked else 'not being generated'}: "
                f"{'unlock it or ' if segment.locked else ''}generate it as well"
            )
    prefix_rows = [s.take.features for s in segments[: max(first - 1, 0)] if s.take is not None]
    prefix = np.concatenate(prefix_rows, axis=0) if prefix_rows else np.zeros((0, FEATURE_DIM), np.float32)
    return GenerationPlan(tuple(steps), prefix)


def plan_inbetween(timeline: Timeline, index: int, seed: int, song=None) -> GenerationPlan:
    """Plan to regenerate segment `index` between its held neighbours (`amd_core.generation.inbetween`):
    the one before is its condition, as always; the next one's motion is where it must end."""
    segments = timeline.segments
    if not 0 <= index < len(segments):
        raise InvalidInputError(f"segment {index + 1} does not exist: the timeline has {len(segments)} segments")
    if segments[index].locked:
        raise InvalidInputError(f"segment {index + 1} is locked: unlock it to regenerate it in between")
    if index + 1 >= len(segments) or segments[index + 1].take is None:
        raise InvalidInputError(
            f"an in-between ends where the next segment begins, but segment {index + 1} has "
            f"{'no next segment' if index + 1 >= len(segments) else 'a next segment without motion'}: "
            "use Regenerate instead")
    plan = plan_generation(timeline, [index], {index: seed}, song)
    steps = tuple(dataclasses.replace(step, end=held_result(segments[index + 1], index + 1))
                  if step.generates else step for step in plan.steps)
    return GenerationPlan(steps, plan.prefix)
