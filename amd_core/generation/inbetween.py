"""In-between: regenerate a segment with both neighbours held, so neither seam moves.

    for item in generate_inbetween(generator, request, previous=held_before, following=held_after):
        ...  # Progress for every sampling step, then the SegmentResult

The previous segment is AMD's condition, as for any segment. The next segment's first
`END_FRAMES` rows become an end constraint through the sampler's inpainting: the segment is
sampled that many rows longer, those last rows held at the next segment's first rows (known
values in every x0 estimate, re-noised to each timestep in x_t), and cut off again. The model
so draws the approach to where the next segment begins inside its own window, and the
segment's last frame leads into the next segment's first. What is left of the seam is
blended (`blend_into`, the mirror of the start's inertialisation: the last rows are eased
toward one step before the next segment's first pose, moving as it moves), and the low-pass
reads the next segment's first rows as context.

The next segment's rows are the same whatever comes before them (features are relative to the
root), so holding it fixed means its motion plays unchanged after the in-between.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch

from amd_core.diffusion.sampler import Inpaint
from amd_core.errors import InvalidInputError
from amd_core.features import features_to_joints
from amd_core.generation.requests import Progress, SegmentRequest, SegmentResult
from amd_core.generation.seams import (
    _POSE,
    _VELOCITY,
    SMOOTHING_CONTEXT,
    _hermite,
    inertialize,
    prefix_split,
    smooth_rows,
)

END_FRAMES = 10  # the next segment's first rows the window ends on (half a second)


def generate_inbetween(
    generator,
    request: SegmentRequest,
    previous: SegmentResult | None,
    following: SegmentResult,
    index: int = 0,
    before: np.ndarray | None = None,
    end_frames: int = END_FRAMES,
) -> Iterator[Progress | SegmentResult]:
    """Progress for every sampling step, then the SegmentResult of the segment between
    `previous` (None: it is the first) and `following`; `before` as in `generate_segment`."""
    following_rows = np.asarray(following.features, dtype=np.float32)
    if following_rows.ndim != 2 or len(following_rows) < 2:
        raise InvalidInputError("an in-between needs a next segment with at least two frames of motion")
    duration = None
    frames = request.frames
    if frames is None:
        duration = generator.predict_duration(request.prompt)
        frames = duration.frames
    generator._check_frames(frames)
    joined = previous is not None and generator.past_frames > 0
    window = _Window.plan(generator, frames, previous if joined else None, following_rows, end_frames)
    guidance = generator._root_guidance(request, frames, previous, before)
    correction = None
    if guidance is not None:  # the guidance plans the segment, not the rows around it
        start, stop = window.prefix_rows, window.prefix_rows + frames
        correction = lambda x0: torch.cat(  # noqa: E731
            [x0[:, :start], guidance.correct(x0[:, start:stop]), x0[:, stop:]], dim=1)
    cond = generator.condition(request.prompt, window.rows, previous, window.music(request.music),
                               past_rows=window.past, snap=request.sampling.prompt_snap)
    mirror = generator.mirror_condition(request.prompt, cond, request.sampling)
    inpaint = window.inpaint(generator)
    finish = lambda rows: _finished(generator, rows, previous if joined else None, following_rows, guidance)  # noqa: E731
    for item in generator.sample_features(cond, request.seed, index, inpaint, correction, sampling=request.sampling,
                                          mirror=mirror):
        if isinstance(item, Progress):
            yield item.then(lambda rows: finish(window.segment(rows)))
        else:
            rows = finish(window.segment(item))
            extra = {"seam": generator.seam if joined else "none", "inbetween": window.end_rows}
            if guidance is not None:
                extra["stage"] = guidance.report(rows)
            yield SegmentResult(index, request.prompt, request.seed, frames, rows, duration, extra=extra)


class _Window:
    """The rows the sampler draws: [prefix of the previous segment] + segment + [start of the next]."""

    def __init__(self, frames: int, past: np.ndarray | None, prefix: np.ndarray, end: np.ndarray):
        self.frames = frames
        self.past = past
        self.prefix = prefix
        self.end = end

    @classmethod
    def plan(cls, generator, frames: int, previous: SegmentResult | None, following: np.ndarray,
             end_frames: int) -> "_Window":
        limit = generator.model.config.max_frames
        past = prefix = None
        prefix = np.zeros((0, following.shape[1]), np.float32)
        if previous is not None and generator.seam == "prefix":
            rows = max(0, min(generator.seam_frames, limit - frames - 1))
            past, prefix = prefix_split(previous.features, generator.past_frames, rows)
        end_rows = min(end_frames, len(following), limit - frames - len(prefix))
        if end_rows < 1:
            raise InvalidInputError(
                f"a {frames}-frame in-between leaves no room in the model's {limit}-frame window for the "
                f"next segment's first frames: shorten the segment to at most {limit - len(prefix) - 1} frames")
        return cls(frames, past, np.asarray(prefix, np.float32), following[:end_rows])

    @property
    def prefix_rows(self) -> int:
        return len(self.prefix)

    @property
    def end_rows(self) -> int:
        return len(self.end)

    @property
    def rows(self) -> int:
        return self.prefix_rows + self.frames + self.end_rows

    def music(self, music: np.ndarray | None) -> np.ndarray | None:
        """The segment's music widened to the window (its first and last rows held)."""
        if music is None:
            return None
        return np.concatenate([np.repeat(music[:1], self.prefix_rows, axis=0), music,
                               np.repeat(music[-1:], self.end_rows, axis=0)], axis=0)

    def inpaint(self, generator) -> Inpaint:
        device = generator.device
        values = torch.zeros(1, self.rows, generator.model.config.feature_dim, device=device)
        mask = torch.zeros(1, self.rows, dtype=torch.bool, device=device)
        for start, rows in ((0, self.prefix), (self.rows - self.end_rows, self.end)):
            if len(rows):
                normalised = generator.normalizer.normalize(torch.from_numpy(np.ascontiguousarray(rows)))
                values[0, start:start + len(rows)] = normalised.to(device)
                mask[0, start:start + len(rows)] = True
        return Inpaint(mask, values)

    def segment(self, rows: np.ndarray) -> np.ndarray:
        return rows[self.prefix_rows:self.prefix_rows + self.frames]


def _finished(generator, rows: np.ndarray, previous: SegmentResult | None, following: np.ndarray,
              guidance) -> np.ndarray:
    """The sampled rows joined at both ends and low-passed with both neighbours as context."""
    if previous is not None and generator.seam == "inertialize":
        rows = inertialize(previous.features, rows, generator.seam_frames)
    if guidance is not None:
        rows = guidance.finish(rows)
    rows = blend_into(rows, following, generator.seam_frames)
    if generator.smoothing > 0:
        context = following[:SMOOTHING_CONTEXT]
        rows = smooth_rows(None if previous is None else previous.features,
                           np.concatenate([rows, context], axis=0), generator.smoothing)[:len(rows)]
    return np.asarray(rows, dtype=np.float32)


def blend_into(features: np.ndarray, following: np.ndarray, frames: int) -> np.ndarray:
    """`features` (F, 263) eased over its last `frames` rows so that it leads into `following`.

    Poses end one step before the next segment's first pose, stepping as it steps; velocities
    end at its first velocities. The mirror in time of `seams.inertialize`.
    """
    features = np.asarray(features, dtype=np.float64)
    following = np.asarray(following, dtype=np.float64)
    if len(features) < 2 or len(following) < 2:
        return features.astype(np.float32)
    out = features.copy()
    h0, h1 = _hermite(len(features), frames)
    h0, h1 = h0[::-1, None], h1[::-1, None]  # weight 1 on the last row, 0 from `frames` rows back
    step_before = features[-1, _POSE] - features[-2, _POSE]
    step_after = following[1, _POSE] - following[0, _POSE]
    offset = following[0, _POSE] - step_after - features[-1, _POSE]
    out[:, _POSE] += h0 * offset + h1 * (step_before - step_after)
    out[:, _VELOCITY] += h0 * (following[0, _VELOCITY] - features[-1, _VELOCITY])
    return out.astype(np.float32)


def end_seam_jump(segment: np.ndarray, following: np.ndarray, before: np.ndarray | None = None) -> float:
    """Metres: the largest joint displacement from the segment's last frame to the next one's first,
    decoded as one motion after `before` (the features of everything earlier)."""
    parts = [np.asarray(p, dtype=np.float32) for p in (before, segment, following[:2]) if p is not None]
    joints = features_to_joints(np.concatenate(parts, axis=0))
    seam = len(joints) - 2
    return float(np.linalg.norm(joints[seam] - joints[seam - 1], axis=-1).max())
