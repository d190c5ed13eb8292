"""What a caller asks the generator for, and what it yields back.

`frames` counts rows of 263-d features (HumanML3D lengths are feature rows, 20 per second);
`None` asks the duration predictor for a length.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.generation.sampling_choice import SamplingChoice
from amd_core.motion_format import (  # noqa: F401 - importable from here as before
    FEATURE_DIM,
    MAX_FRAMES,
    MIN_FRAMES,
    MUSIC_DIM,
    check_frames,
    check_prompt,
)
from amd_core.stage import Mark

if TYPE_CHECKING:  # the duration package needs torch, which a project opens without
    from amd_core.duration import DurationEstimate


@dataclass(frozen=True)
class SegmentRequest:
    """One segment of a timeline: its prompt, its length in frames (None: predicted) and seed.

    `music` (F, 438), the music features under the segment (one row per frame, see
    `amd_core.audio.features`), makes it a music segment for a model trained with music: its
    length is then the music's, and the prompt may be empty ("music only").
    """

    prompt: str
    frames: int | None = None
    seed: int = 0
    music: np.ndarray | None = field(default=None, compare=False, repr=False)
    # the music's beat frames under the segment (from its first frame), for beat guidance
    beats: tuple[int, ...] | None = None
    beat_guidance: bool | None = None  # steer the motion's beats onto them; None: the generator's choice
    mark: Mark | None = None  # where the segment should end on the floor (amd_core.stage)
    path: tuple[tuple[float, float], ...] | None = None  # floor points the root should pass through
    # steps, guidance and sampler chosen for it; what it leaves at None is the generator's own
    sampling: SamplingChoice = SamplingChoice()
    # features (F_k, 263) of the segment's earlier takes: a regenerated take is kept apart from
    # them while its motion is laid out (the generator's `take_spread`), so it is no copy
    away_from: tuple[np.ndarray, ...] = field(default=(), compare=False, repr=False)

    def __post_init__(self) -> None:
        if self.music is not None:
            music = np.asarray(self.music, dtype=np.float32)
            if music.ndim != 2 or music.shape[1] != MUSIC_DIM:
                raise InvalidInputError(
                    f"the music of a segment must be (frames, {MUSIC_DIM}) features, got shape {music.shape}; "
                    "compute them with amd_core.audio.features.music_features at 20 fps")
            if not np.isfinite(music).all():
                raise InvalidInputError("the music features of the segment contain NaN or infinite values")
            if self.frames is not None and self.frames != len(music):
                raise InvalidInputError(
                    f"the segment asks for {self.frames} frames but its music covers {len(music)}: "
                    "cut the music to the segment or leave frames unset")
            object.__setattr__(self, "music", music)
            if self.beats is not None:
                object.__setattr__(self, "beats", tuple(int(b) for b in self.beats if 0 <= int(b) < len(music)))
            object.__setattr__(self, "frames", check_frames(len(music)))
            prompt = self.prompt.strip() if isinstance(self.prompt, str) else self.prompt
            object.__setattr__(self, "prompt", check_prompt(prompt) if prompt else "")
        else:
            if self.beats is not None:
                raise InvalidInputError("a segment's beats are the beats of its music: give the music too")
            object.__setattr__(self, "prompt", check_prompt(self.prompt))
            object.__setattr__(self, "frames", check_frames(self.frames))
        if isinstance(self.seed, bool) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
            raise InvalidInputError(f"the seed must be a whole number >= 0, got {self.seed!r}")
        object.__setattr__(self, "seed", int(self.seed))
        if self.mark is not None and not isinstance(self.mark, Mark):
            raise InvalidInputError(f"a segment's mark must be an amd_core.stage.Mark, got {self.mark!r}")
        if not isinstance(self.sampling, SamplingChoice):
            raise InvalidInputError(f"a segment's sampling must be a SamplingChoice, got {self.sampling!r}")
        takes = []
        for take in self.away_from:
            take = np.asarray(take, dtype=np.float32)
            if take.ndim != 2 or take.shape[1] != FEATURE_DIM or len(take) < 1 or not np.isfinite(take).all():
                raise InvalidInputError(
                    f"a take to keep apart from must be finite features of shape (frames, {FEATURE_DIM}), "
                    f"got {take.shape}; pass the segment's takes' features")
            takes.append(take)
        object.__setattr__(self, "away_from", tuple(takes))
        if self.path is not None:
            points = np.asarray(self.path, dtype=np.float64)
            if points.ndim != 2 or points.shape[1] != 2 or len(points) < 2 or not np.isfinite(points).all():
                raise InvalidInputError("a segment's floor path needs at least two (x, z) points in metres")
            object.__setattr__(self, "path", tuple((float(x), float(z)) for x, z in points))


@dataclass(frozen=True, eq=False)
class Progress:
    """One sampling step of one segment; `preview_features` is the current x0 estimate.

    The estimate is made only when read: a step's preview (denormalised, joined to the previous
    segment, its feet planted) costs milliseconds, and most consumers read few of them (the
    command line none, the studio ten a second)."""

    segment_index: int
    step: int
    total_steps: int
    t: int
    preview: np.ndarray | Callable[[], np.ndarray]  # (F, 263) denormalised, or what makes it

    @cached_property
    def preview_features(self) -> np.ndarray:
        return self.preview() if callable(self.preview) else self.preview

    def then(self, finish: Callable[[np.ndarray], np.ndarray]) -> "Progress":
        """The same step whose preview is `finish` of this one's, made when read."""
        return Progress(self.segment_index, self.step, self.total_steps, self.t,
                        lambda: finish(self.preview_features))

    @property
    def fraction(self) -> float:
        return self.step / max(self.total_steps, 1)


@dataclass(frozen=True, eq=False)
class SegmentResult:
    """A finished segment: denormalised 263-d features, one row per frame."""

    segment_index: int
    prompt: str
    seed: int
    frames: int
    features: np.ndarray  # (frames, 263) float32, denormalised
    duration: DurationEstimate | None = None
    mode: str = "amd"
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.features.ndim != 2 or self.features.shape[0] != self.frames:
            raise InvalidInputError(
                f"segment {self.segment_index}: features of shape {self.features.shape} "
                f"do not hold {self.frames} frames"
            )

    @property
    def seconds(self) -> float:
        return self.frames / 20.0

