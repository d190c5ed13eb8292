"""The timeline document: an ordered list of prompt segments, their takes and the settings.

Segments and takes are frozen dataclasses; the `Timeline` holds a tuple of them and replaces
it on every edit, then emits a psygnal event, so views subscribe instead of polling and an
undo step is just the previous tuple (`snapshot` / `restore`). Nothing here knows about Qt.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import time
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from psygnal import Signal

from amd_core.errors import InvalidInputError
from amd_core.motion_format import (  # noqa: F401 - FPS and the frame range are read from here too
    FEATURE_DIM,
    FPS,
    MAX_FRAMES,
    MIN_FRAMES,
    check_frames,
    check_prompt,
)
from amd_core.generation.sampling_choice import SamplingChoice
from amd_core.stage import Mark, Stage, StageReport, clean_path

# Shown (and used for layout) while a segment on "auto" has no prediction yet: 6 seconds.
FALLBACK_FRAMES = 120
DEFAULT_MODEL = "default"


class SegmentState(enum.Enum):
    EMPTY = "empty"
    QUEUED = "queued"
    GENERATING = "generating"
    DONE = "done"
    STALE = "stale"
    FAILED = "failed"


@dataclass(frozen=True)
class Status:
    """Where a segment stands; `progress` (0..1) matters while generating, `reason` on failure."""

    state: SegmentState = SegmentState.EMPTY
    progress: float = 0.0
    reason: str = ""

    def label(self) -> str:
        if self.state is SegmentState.GENERATING:
            return f"generating {round(100 * self.progress)}%"
        if self.state is SegmentState.FAILED:
            return f"failed: {self.reason}" if self.reason else "failed"
        return self.state.value


@dataclass(frozen=True, eq=False)
class Take:
    """One generated (or imported) motion of a segment: HumanML3D features (F, 263) float32."""

    features: np.ndarray
    seed: int
    prompt: str
    created: float = field(default_factory=time.time)
    # How close the take came to the segment's mark or path when it was made (None: it had none).
    stage: StageReport | None = None
    # Who this take is, so the segments made after it can name the motion they continued.
    id: str = field(default_factory=lambda: uuid.uuid4().hex[:12])
    # The ids of the active takes of the segments before it when it was made ("" for one that
    # had no motion), in order; None when that was not recorded (older projects, imported clips).
    past: tuple[str, ...] | None = None

    def __post_init__(self) -> None:
        if self.past is not None:
            object.__setattr__(self, "past", tuple(str(take_id) for take_id in self.past))
        # Always a private copy: freezing the caller's array would change it under their feet.
        features = np.array(self.features, dtype=np.float32, copy=True, order="C")
        if features.ndim != 2 or features.shape[1] != FEATURE_DIM or features.shape[0] < 1:
            raise InvalidInputError(
                f"a take needs features of shape (F, {FEATURE_DIM}), got {features.shape}; "
                "pass the generator's SegmentResult.features"
            )
        if not np.isfinite(features).all():
            # A motion with NaN cannot be shown, continued from or saved (a project holding one
            # would not open again): refuse it where it is made.
            raise InvalidInputError(
                f"a take's motion contains NaN or infinite numbers ({int((~np.isfinite(features)).sum())} of "
                f"{features.size}); it cannot be kept"
            )
        features.setflags(write=False)  # shared between undo snapshots: must never change
        object.__setattr__(self, "features", features)

    @property
    def feature_rows(self) -> int:
        return int(self.features.shape[0])

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Take):
            return NotImplemented
        return (
            self.seed == other.seed
            and self.prompt == other.prompt
            and self.created == other.created
            and self.stage == other.stage
            and self.features.shape == other.features.shape
            and self.features.tobytes() == other.features.tobytes()
        )

    __hash__ = None  # type: ignore[assignment]


def new_segment_id() -> str:
    return uuid.uuid4().hex[:12]


@dataclass(frozen=True)
class Segment:
    """One prompt on the timeline. `frames` is None for "auto" (the duration predictor decides)."""

    prompt: str
    frames: int | None = None
    seed: int = 0
    locked: bool = False
    predicted_frames: int | None = None
    # The duration predictor's distribution over frame counts, kept to show it in the inspector.
    predicted_distribution: tuple[tuple[int, float], ...] = ()
    status: Status = Status()
    takes: tuple[Take, ...] = ()
    active_take: int | None = None
    # Path of the clip this segment was imported from (a locked BVH clip), None when generated.
    source: str | None = None
    id: str = field(default_factory=new_segment_id)
    # Generated to the song under it (the timeline's audio track) as well as to its prompt.
    follow_music: bool = False
    # Where on the stage the segment should end (amd_core.stage: metres in the motion's world).
    mark: Mark | None = None
    # Floor points (x, z) the root should pass through, in order; () for none.
    path: tuple[tuple[float, float], ...] = ()
    # Steps, guidance or sampler of this segment's own, over the project's (empty: the project's).
    sampling: SamplingChoice = SamplingChoice()

    def __post_init__(self) -> None:
        if self.frames is not None:
            check_frames(self.frames)
        if self.mark is not None and not isinstance(self.mark, Mark):
            raise InvalidInputError(f"segment {self.id}: a mark must be an amd_core.stage.Mark, got {self.mark!r}")
        object.__setattr__(self, "path", clean_path(self.path))
        if self.active_take is not None and not 0 <= self.active_take < len(self.takes):
            raise InvalidInputError(
                f"segment {self.id}: active take {self.active_take} does not exist "
                f"(it has {len(self.takes)} takes)"
            )

    @property
    def take(self) -> Take | None:
        """The take shown and used as the next segment's condition."""
        return None if self.active_take is None else self.takes[self.active_take]

    @property
    def has_motion(self) -> bool:
        return self.active_take is not None

    @property
    def display_frames(self) -> int:
        """Frames the block covers: the motion's when there is one, else requested/predicted.

        Frames count feature rows, as the generator does: a take of F rows plays F frames.
        """
        if self.take is not None:
            return self.take.feature_rows
        if self.frames is not None:
            return self.frames
        return self.predicted_frames or FALLBACK_FRAMES

    def replace(self, **changes) -> Segment:
        return dataclasses.replace(self, **changes)


@dataclass(frozen=True)
class Settings:
    fps: int = FPS
    model: str = DEFAULT_MODEL
    # Hash of the checkpoint the takes were made with, so a project can tell it changed.
    model_hash: str = ""
    # The audio track: path of the song that starts with the timeline (None: no song).
    audio: str | None = None
    # Where the song starts on the timeline, seconds (negative: its first seconds are cut off).
    audio_offset: float = 0.0
    # Feet pinned while they touch the floor, in the viewport and in every export.
    foot_lock: bool = True
    # The stage the piece is blocked on (size, place); marks and paths are drawn on it.
    stage: Stage = Stage()
    # The project's steps, guidance and sampler; what it leaves at None is the model's own.
    sampling: SamplingChoice = SamplingChoice()


@dataclass(frozen=True)
class TimelineState:
    """Everything an undo step needs to put the document back."""

    segments: tuple[Segment, ...]
    settings: Settings


# The reason of a segment that is stale only because the motion before it is not the one its
# take continued: it is done again once that motion is back (another stale segment is not).
STALE_PAST = "the motion before it is not the one it was made on"


def _invalidated(segment: Segment) -> Segment:
    """A segment whose inputs changed: its motion (if any) no longer matches them."""
    if segment.status.state in (SegmentState.DONE, SegmentState.FAILED, SegmentState.STALE) and segment.has_motion:
        return segment.replace(status=Status(SegmentState.STALE))
    return segment


def past_of(segments: Sequence[Segment], position: int) -> tuple[str, ...]:
    """The ids of the active takes before `position` ("" where a segment has no motion): what a
    take made for that position now would record as its `Take.past`."""
    return tuple(s.take.id if s.take is not None else "" for s in segments[:position])


def on_its_past(segments: Sequence[Segment], position: int) -> bool | None:
    """Whether the active take at `position` continues the motions now before it; None when the
    take did not record its past. A locked segment before it is never regenerated, so the
    comparison starts there: what lies before a locked segment is not this segment's past."""
    take = segments[position].take
    if take is None or take.past is None:
        return None
    current = past_of(segments, position)
    start = next((q for q in range(position - 1, -1, -1) if segments[q].locked), 0)
    tail = current[start:]
    recorded = take.past if start == 0 else take.past[max(len(take.past) - len(tail), 0):]
    return recorded == tail


def _judged_on_its_past(segments: Sequence[Segment], position: int) -> Segment:
    """Segment `position` after the motion before it changed: stale when its take was made on
    another past, done again when it is back on the one it was made on."""
    segment = segments[position]
    verdict = on_its_past(segments, position)
    state = segment.status.state
    if verdict is True:
        if state is SegmentState.STALE and segment.status.reason == STALE_PAST:
            return segment.replace(status=Status(SegmentState.DONE))
        return segment
    if state in (SegmentState.DONE, SegmentState.FAILED) and segment.has_motion:
        return segment.replace(status=Status(SegmentState.STALE, reason=STALE_PAST))
    return segment


def mark_stale_after(segments: Sequence[Segment], index: int) -> tuple[Segment, ...]:
    """Judge the segments conditioned (directly or through each other) on segment `index` again:
    stale when their take was made on another past (or did not record it), done again when
    their past is back.

    AMD conditions a segment on its predecessor only, so the chain stops at the first locked
    segment: it is never regenerated, hence what follows it keeps its condition.
    """
    result = list(segments)
    for position in range(index + 1, len(result)):
        if result[position].locked:
            break
        result[position] = _judged_on_its_past(result, position)
    return tuple(result)


class Timeline:
    """The document the studio edits. Every edit replaces `segments` and emits `changed`.

    Finer events let views update only what moved: `segment_changed(index)` for an edit
    of one segment (also its status while generating), `structure_changed()` when segments
    were added, removed or reordered, `settings_changed()`.
    """

    changed = Signal()
    segment_changed = Signal(int)
    structure_changed = Signal()
    settings_changed = Signal()

    def __init__(self, segments: Sequence[Segment] = (), settings: Settings | None = None):
        self._segments: tuple[Segment, ...] = tuple(segments)
        self._settings = settings or Settings()
        self._check_unique_ids(self._segments)

    # ----- reading
    @property
    def segments(self) -> tuple[Segment, ...]:
        return self._segments

    @property
    def settings(self) -> Settings:
        return self._settings

    def __len__(self) -> int:
        return len(self._segments)

    def __getitem__(self, index: int) -> Segment:
        return self._segments[self._check_index(index)]

    def index_of(self, segment_id: str) -> int:
        for position, segment in enumerate(self._segments):
            if segment.id == segment_id:
                return position
        raise InvalidInputError(f"no segment with id {segment_id!r} on this timeline")

    def start_frames(self) -> list[int]:
        """First frame of each segment on the global time line (segments share no frame)."""
        starts, cursor = [], 0
        for segment in self._segments:
            starts.append(cursor)
            cursor += segment.display_frames
        return starts

    def total_frames(self) -> int:
        return sum(segment.display_frames for segment in self._segments)

    def segment_at_frame(self, frame: float) -> int | None:
        if not self._segments:
            return None
        cursor = 0
        for position, segment in enumerate(self._segments):
            cursor += segment.display_frames
            if frame < cursor:
                return position
        return len(self._segments) - 1

    # ----- undo support
    def snapshot(self) -> TimelineState:
        return TimelineState(self._segments, self._settings)

    def restore(self, state: TimelineState) -> None:
        structure = [s.id for s in state.segments] != [s.id for s in self._segments]
        changed = [
            i for i, (old, new) in enumerate(zip(self._segments, state.segments)) if old is not new
        ]
        settings = state.settings != self._settings
        self._segments, self._settings = state.segments, state.settings
        if structure:
            self.structure_changed.emit()
        else:
            for position in changed:
                self.segment_changed.emit(position)
        if settings:
            self.settings_changed.emit()
        self.changed.emit()

    # ----- structure edits
    def insert(self, index: int, segment: Segment) -> Segment:
        """Put `segment` before position `index` (len(self) appends); what follows goes stale."""
        if not 0 <= index <= len(self._segments):
            raise InvalidInputError(f"cannot insert at {index}: the timeline has {len(self)} segments")
        check_prompt(segment.prompt)
        if any(existing.id == segment.id for existing in self._segments):
            raise InvalidInputError(f"segment id {segment.id!r} is already on the timeline")
        segments = list(self._segments)
        segments.insert(index, segment)
        self._set_structure(mark_stale_after(segments, index))
        return segment

    def add(self, prompt: str, frames: int | None = None, seed: int | None = None) -> Segment:
        segment = Segment(prompt=check_prompt(prompt), frames=frames, seed=self._next_seed(seed))
        return self.insert(len(self._segments), segment)

    def duplicate(self, index: int) -> Segment:
        """A copy right after the original, with a fresh id and seed, takes kept."""
        original = self[index]
        copy = original.replace(id=new_segment_id(), seed=self._next_seed(None), locked=False)
        return self.insert(index + 1, copy)

    def delete(self, index: int) -> Segment:
        removed = self[index]
        segments = list(self._segments)
        del segments[index]
        # The segment now at `index` lost its predecessor, so it is invalid too.
        self._set_structure(mark_stale_after(segments, index - 1))
        return removed

    def move(self, source: int, destination: int) -> None:
        """Move a segment so it ends up at position `destination` (after removal)."""
        self._check_index(source)
        self._check_index(destination)
        if source == destination:
            return
        segments = list(self._segments)
        segments.insert(destination, segments.pop(source))
        self._set_structure(mark_stale_after(segments, min(source, destination) - 1))

    def delete_range(self, first: int, last: int) -> tuple[Segment, ...]:
        """Remove segments first..last (inclusive) in one edit; the one after them goes stale."""
        self._check_range(first, last)
        removed = self._segments[first : last + 1]
        segments = list(self._segments[:first] + self._segments[last + 1 :])
        self._set_structure(mark_stale_after(segments, first - 1))
        return removed

    def move_range(self, first: int, last: int, destination: int) -> None:
        """Move segments first..last together so the first of them ends up at `destination`."""
        self._check_range(first, last)
        count = last - first + 1
        if not 0 <= destination <= len(self._segments) - count:
            raise InvalidInputError(
                f"cannot move {count} segments to position {destination + 1}: "
                f"the timeline has {len(self._segments)} segments"
            )
        if destination == first:
            return
        block = list(self._segments[first : last + 1])
        rest = list(self._segments[:first] + self._segments[last + 1 :])
        segments = rest[:destination] + block + rest[destination:]
        self._set_structure(mark_stale_after(segments, min(first, destination) - 1))

    def _check_range(self, first: int, last: int) -> None:
        self._check_index(first)
        self._check_index(last)
        if last < first:
            raise InvalidInputError(f"a range of segments runs forward: got {first + 1} to {last + 1}")

    # ----- edits of one segment
    def set_prompt(self, index: int, prompt: str) -> None:
        prompt = check_prompt(prompt)
        segment = self[index]
        if prompt != segment.prompt:
            # A new prompt means a new predicted duration as well.
            self._edit_inputs(
                index, segment.replace(prompt=prompt, predicted_frames=None, predicted_distribution=())
            )

    def set_frames(self, index: int, frames: int | None) -> None:
        frames = None if frames is None else check_frames(frames)
        segment = self[index]
        if frames != segment.frames:
            self._edit_inputs(index, segment.replace(frames=frames))

    def set_seed(self, index: int, seed: int) -> None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**32:
            raise InvalidInputError(f"a seed is a whole number in 0..{2**32 - 1}, got {seed!r}")
        segment = self[index]
        if seed != segment.seed:
            self._edit_inputs(index, segment.replace(seed=int(seed)))

    def set_locked(self, index: int, locked: bool) -> None:
        segment = self[index]
        if bool(locked) != segment.locked:
            self._replace(index, segment.replace(locked=bool(locked)))

    def set_prediction(self, index: int, frames: int, distribution: Sequence[tuple[int, float]] = ()) -> None:
        """Record the duration predictor's answer for an "auto" segment (does not invalidate)."""
        segment = self[index]
        self._replace(
            index,
            segment.replace(
                predicted_frames=int(frames),
                predicted_distribution=tuple((int(f), float(p)) for f, p in distribution),
            ),
        )

    def set_status(self, index: int, status: Status) -> None:
        segment = self[index]
        if status != segment.status:
            self._replace(index, segment.replace(status=status))

    def add_take(self, index: int, take: Take) -> None:
        """Keep `take` as the newest take, make it active and invalidate what depends on it."""
        segment = self[index]
        updated = segment.replace(
            takes=segment.takes + (take,),
            active_take=len(segment.takes),
            status=Status(SegmentState.DONE),
        )
        self._edit_motion(index, updated)

    def add_inbetween_take(self, index: int, take: Take) -> None:
        """Keep `take` as segment `index`'s active take where it was made to end where the next
        segment's motion begins (an in-between): the takes that continued the take it replaces
        continue this one now (their recorded past says so), so they stay done."""
        segment = self[index]
        replaced = segment.take.id if segment.take is not None else None
        segments = list(self._segments)
        for position in range(index + 1, len(segments)):
            later = segments[position]
            active = later.take
            if replaced is None or active is None or active.past is None or len(active.past) <= index \
                    or active.past[index] != replaced:
                continue
            past = active.past[:index] + (take.id,) + active.past[index + 1:]
            takes = list(later.takes)
            takes[later.active_take] = dataclasses.replace(active, past=past)
            segments[position] = later.replace(takes=tuple(takes))
        self._segments = tuple(segments)  # announced with the new take, by _edit_motion
        self.add_take(index, take)

    def select_take(self, index: int, take_index: int) -> None:
        segment = self[index]
        if not 0 <= take_index < len(segment.takes):
            raise InvalidInputError(
                f"segment {index + 1} has {len(segment.takes)} takes; there is no take {take_index + 1}"
            )
        if take_index != segment.active_take:
            updated = segment.replace(active_take=take_index)
            if updated.status.state is SegmentState.EMPTY:
                updated = updated.replace(status=Status(SegmentState.DONE))
            self._edit_motion(index, updated)

    def set_follow_music(self, index: int, follow: bool) -> None:
        """Make a segment follow the song under it (a new condition: its motion goes stale)."""
        segment = self[index]
        if bool(follow) != segment.follow_music:
            self._edit_inputs(index, segment.replace(follow_music=bool(follow)))

    def set_mark(self, index: int, mark: Mark | None) -> None:
        """Where segment `index` should end on the stage (None: wherever the model takes it);
        a new goal for its motion, so it and what continues from it go stale."""
        if mark is not None and not isinstance(mark, Mark):
            raise InvalidInputError(f"a mark must be an amd_core.stage.Mark, got {mark!r}")
        segment = self[index]
        if mark != segment.mark:
            self._edit_inputs(index, segment.replace(mark=mark))

    def set_path(self, index: int, points) -> None:
        """The floor path (x, z points in order) segment `index` should travel; () or None for none."""
        path = clean_path(points)
        segment = self[index]
        if path != segment.path:
            self._edit_inputs(index, segment.replace(path=path))

    def set_sampling(self, choice: SamplingChoice) -> None:
        """The project's sampling choice. Segments whose effective settings change (those that
        do not override them) go stale: their motion was made another way."""
        if not isinstance(choice, SamplingChoice):
            raise InvalidInputError(f"the project's sampling must be a SamplingChoice, got {choice!r}")
        old = self._settings.sampling
        if choice == old:
            return
        self._settings = dataclasses.replace(self._settings, sampling=choice)
        segments = list(self._segments)
        affected = [i for i, s in enumerate(segments) if s.sampling.over(old) != s.sampling.over(choice)]
        for i in affected:
            segments[i] = _invalidated(segments[i])
        if affected:  # what follows them still continues the motion they have now
            self._set_segments(tuple(segments), affected[0])
        self.settings_changed.emit()
        self.changed.emit()

    def set_segment_sampling(self, index: int, choice: SamplingChoice) -> None:
        """Segment `index`'s own steps, guidance or sampler (an empty choice: the project's)."""
        if not isinstance(choice, SamplingChoice):
            raise InvalidInputError(f"a segment's sampling must be a SamplingChoice, got {choice!r}")
        segment = self[index]
        if choice != segment.sampling:
            changed = choice.over(self._settings.sampling) != segment.sampling.over(self._settings.sampling)
            updated = segment.replace(sampling=choice)
            if changed:
                self._edit_inputs(index, updated)
            else:  # the same settings, now its own: nothing to regenerate
                self._replace(index, updated)

    def set_stage(self, stage: Stage) -> None:
        """The stage's size and place (drawn, and checked against the motion; nothing goes stale)."""
        if not isinstance(stage, Stage):
            raise InvalidInputError(f"a stage must be an amd_core.stage.Stage, got {stage!r}")
        self.set_settings(dataclasses.replace(self._settings, stage=stage))

    def set_foot_lock(self, on: bool) -> None:
        """Pin the feet on contact (the motion every view and export shows), or show them as made."""
        self.set_settings(dataclasses.replace(self._settings, foot_lock=bool(on)))

    def set_audio(self, path: str | None) -> None:
        """Put a song on the audio track (None removes it); segments following music go stale."""
        if path == self._settings.audio:
            return
        self._settings = dataclasses.replace(self._settings, audio=path)
        self._music_moved()

    def set_audio_offset(self, seconds: float) -> None:
        """Place the song to start `seconds` into the timeline; segments following music go stale."""
        if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not math.isfinite(seconds):
            raise InvalidInputError(f"the song's offset must be a number of seconds, got {seconds!r}")
        if float(seconds) == self._settings.audio_offset:
            return
        self._settings = dataclasses.replace(self._settings, audio_offset=float(seconds))
        self._music_moved()

    def _music_moved(self) -> None:
        """The song under the timeline changed: segments following it, and all after, go stale."""
        following = [i for i, s in enumerate(self._segments) if s.follow_music]
        if following:
            segments = list(self._segments)
            for i in following:
                segments[i] = _invalidated(segments[i])
            self._set_segments(mark_stale_after(segments, following[0]), following[0])
        self.settings_changed.emit()
        self.changed.emit()

    def set_settings(self, settings: Settings) -> None:
        if settings != self._settings:
            self._settings = settings
            self.settings_changed.emit()
            self.changed.emit()

    def update(self, index: int, edit: Callable[[Segment], Segment]) -> None:
        """Replace one segment with `edit(segment)`; for edits the named methods don't cover."""
        self._replace(index, edit(self[index]))

    # ----- internals
    def _edit_inputs(self, index: int, updated: Segment) -> None:
        segments = list(self._segments)
        segments[index] = _invalidated(updated)
        self._set_segments(mark_stale_after(segments, index), index)

    def _edit_motion(self, index: int, updated: Segment) -> None:
        segments = list(self._segments)
        segments[index] = updated
        if on_its_past(segments, index) is not None and not updated.locked:
            # its own take may have been made on another past than the one before it now
            segments[index] = _judged_on_its_past(segments, index)
        self._set_segments(mark_stale_after(segments, index), index)

    def _replace(self, index: int, updated: Segment) -> None:
        if updated.id != self._segments[index].id:
            raise InvalidInputError("an edit must not change a segment's id")
        segments = list(self._segments)
        segments[index] = updated
        self._set_segments(tuple(segments), index)

    def _set_segments(self, segments: tuple[Segment, ...], edited: int) -> None:
        before = self._segments
        self._segments = segments
        for position in range(len(segments)):
            if position == edited or segments[position] is not before[position]:
                self.segment_changed.emit(position)
        self.changed.emit()

    def _set_structure(self, segments: tuple[Segment, ...]) -> None:
        self._segments = segments
        self.structure_changed.emit()
        self.changed.emit()

    def next_seed(self) -> int:
        """A seed no segment uses yet, for a new segment."""
        return self._next_seed(None)

    def _next_seed(self, seed: int | None) -> int:
        if seed is not None:
            return int(seed)
        # A new segment gets a seed no other segment uses, so duplicates don't repeat motion.
        used = {segment.seed for segment in self._segments}
        candidate = len(self._segments)
        while candidate in used:
            candidate += 1
        return candidate

    def _check_index(self, index: int) -> int:
        if not 0 <= index < len(self._segments):
            raise InvalidInputError(
                f"segment {index + 1} does not exist: the timeline has {len(self._segments)} segments"
            )
        return index

    @staticmethod
    def _check_unique_ids(segments: Sequence[Segment]) -> None:
        ids = [segment.id for segment in segments]
        if len(set(ids)) != len(ids):
            raise InvalidInputError("two segments share an id; every segment needs its own")
