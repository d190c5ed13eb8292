"""Joining a segment to the one before it without a pop.

AMD conditions each segment on the previous one's last frames, but what it samples need not
start exactly where the previous segment stops: a small model leaves a jump of a few
centimetres at the seam, and at 20 fps a jump is a pop. Three ways to join (`SEAM_METHODS`):

  "none"         the raw model: segments are concatenated as sampled.
  "inertialize"  what motion-matching systems do: the difference between where the previous
                 segment was heading (its last row plus its last step) and where the new one
                 starts is added to the new segment and decayed to nothing along a cubic Hermite
                 curve over `frames` rows, so position and velocity run on across the seam.
                 Applied in the 263-d feature space, to the channels the decoder reads (root
                 velocities, root height, joint positions) and to the rotations and velocities
                 that go with them, so joints, rotations and exporters see one motion.
                 The model sometimes holds the past pose for a few rows and then jumps to
                 its own in one frame (a hand or foot moving a metre at once): the rows
                 before that jump (the last of the first `JUMP_SEARCH` rows whose step is far
                 beyond the segment's own frame-to-frame motion) are then replaced by the
                 motion after it, run backwards, and the blend runs over them too.
  "prefix"       the new segment is sampled `frames` rows longer, those first rows inpainted
                 with the previous segment's last rows (known values held in every estimate)
                 and then cut off: the model itself draws the seam inside its own window. The
                 past condition then ends where the prefix begins, so it still leads straight
                 into what the model generates (`prefix_split`).
"""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.features import FeatureLayout

SEAM_METHODS = ("none", "inertialize", "prefix")
DEFAULT_SEAM = "inertialize"
SEAM_FRAMES = 10  # half a second at 20 fps
JUMP_SEARCH = 12  # rows after the seam where the model's own jump is looked for
JUMP_FACTOR = 3.0  # a step this many times the segment's 95th percentile step is a jump

_LAYOUT = FeatureLayout
# Channels that hold a pose (their offset decays with the pose's velocity matched too) and
# channels that hold a velocity (only their value is matched).
_POSE = np.r_[_LAYOUT.root_y.start:_LAYOUT.root_y.stop, _LAYOUT.ric.start:_LAYOUT.ric.stop,
              _LAYOUT.rot6d.start:_LAYOUT.rot6d.stop]
_VELOCITY = np.r_[_LAYOUT.root_rot_vel.start:_LAYOUT.root_lin_vel.stop, _LAYOUT.local_vel.start:_LAYOUT.local_vel.stop]


def check_seam(method: str) -> str:
    if method not in SEAM_METHODS:
        raise InvalidInputError(f"unknown seam method {method!r}; choose one of {', '.join(SEAM_METHODS)}")
    return method


def _hermite(frames: int, total: int) -> tuple[np.ndarray, np.ndarray]:
    """Weights (h0, h1) of an offset and its rate that reach zero, with zero slope, after `total` rows."""
    s = np.minimum(np.arange(frames) / total, 1.0)
    return 2 * s**3 - 3 * s**2 + 1, (s**3 - 2 * s**2 + s) * total


def _joint_steps(rows: np.ndarray) -> np.ndarray:
    """Largest root-relative joint displacement between consecutive rows (len(rows) - 1,), metres."""
    local = rows[:, _LAYOUT.ric].reshape(len(rows), -1, 3)
    return np.linalg.norm(np.diff(local, axis=0), axis=-1).max(axis=-1)


def jump_row(previous: np.ndarray, features: np.ndarray, search: int = JUMP_SEARCH) -> int:
    """The row where the segment really starts: 0, or the row after the last jump the model made early on."""
    rows = np.concatenate([previous[-1:], features], axis=0)
    steps = _joint_steps(rows)  # steps[k]: from row k-1 of the segment (the past's last at k=0) to row k
    if len(steps) < search + 4:
        return 0
    typical = float(np.percentile(steps[search:], 95))
    jumps = np.nonzero(steps[1:search] > JUMP_FACTOR * max(typical, 0.01))[0]
    return int(jumps[-1]) + 1 if len(jumps) else 0


def inertialize(previous: np.ndarray, features: np.ndarray, frames: int = SEAM_FRAMES) -> np.ndarray:
    """`features` (F, 263) of the segment after `previous` (P, 263), its start blended onto it."""
    previous = np.asarray(previous, dtype=np.float64)
    features = np.asarray(features, dtype=np.float64)
    if previous.ndim == 2 and features.ndim == 2 and previous.shape[1] == features.shape[1] and len(features) > 2:
        start = jump_row(previous, features)
        if start > 0:
            # The rows before the model's jump are its copy of the past, not motion: they are
            # replaced by its motion after the jump run backwards at its first step's pace, and
            # the blend from the past runs over them and `frames` rows more. Holding the past
            # pose there instead froze every limb at the seam: a swinging foot stopped dead in
            # one frame (bench_seams' worst seams, walks into a raised hand: 1,300-1,800 m/s^3).
            head = np.repeat(features[start:start + 1], start, axis=0)
            pace = features[start + 1, _POSE] - features[start, _POSE]
            head[:, _POSE] += (np.arange(start) - start)[:, None] * pace
            return _inertialize(previous, np.concatenate([head, features[start:]], axis=0), frames + start)
    return _inertialize(previous, features, frames)


def _inertialize(previous: np.ndarray, features: np.ndarray, frames: int) -> np.ndarray:
    previous = np.asarray(previous, dtype=np.float64)
    features = np.asarray(features, dtype=np.float64)
    if previous.ndim != 2 or features.ndim != 2 or previous.shape[1] != features.shape[1]:
        raise InvalidInputError(f"two (frames, 263) feature arrays are needed, got {previous.shape} and {features.shape}")
    if len(previous) < 2 or len(features) < 2:
        return features.astype(np.float32)
    if frames < 1:
        raise InvalidInputError(f"the seam blend needs at least one frame, got {frames}")
    out = features.copy()
    h0, h1 = _hermite(len(features), frames)
    # Poses: start one step on from the previous segment's last pose, moving as it moved.
    step_before = previous[-1, _POSE] - previous[-2, _POSE]
    step_after = features[1, _POSE] - features[0, _POSE]
    offset = previous[-1, _POSE] + step_before - features[0, _POSE]
    out[:, _POSE] += h0[:, None] * offset + h1[:, None] * (step_before - step_after)
    # Velocities: continue the previous segment's last velocities.
    out[:, _VELOCITY] += h0[:, None] * (previous[-1, _VELOCITY] - features[0, _VELOCITY])
    return out.astype(np.float32)


def prefix_split(previous: np.ndarray, past_frames: int, prefix_frames: int) -> tuple[np.ndarray, np.ndarray]:
    """(past condition, prefix rows) from the previous segment's features for the "prefix" method.

    The prefix is the previous segment's last `prefix_frames` rows; the past condition the
    `past_frames` rows before them, so past -> prefix -> new motion is one continuous motion.
    A previous segment too short for both keeps at least two rows of past.
    """
    previous = np.asarray(previous)
    prefix_frames = max(0, min(prefix_frames, len(previous) - 2))
    cut = len(previous) - prefix_frames
    return previous[max(0, cut - past_frames):cut], previous[cut:]


SMOOTHING_CONTEXT = 8  # rows of the previous segment the low-pass reads (never changes)


def smooth_rows(previous: np.ndarray | None, features: np.ndarray, sigma: float) -> np.ndarray:
    """`features` (F, 263) low-passed along time by a Gaussian of `sigma` frames.

    The sampler leaves a tremor of a few frames' period on the joints (the jerk of a generated
    walk was 3-6 times a captured one's); captured motion is low-passed the same way (6-10 Hz)
    before anyone sees it. Sigma 1 frame (50 ms) halves the response at about 3.7 Hz and keeps
    waves (2-3 Hz) waving. The previous segment's last rows are read as context (so the seam
    is filtered as one motion) but not changed; foot contacts are left as they are.
    """
    from scipy.ndimage import gaussian_filter1d

    features = np.asarray(features, dtype=np.float64)
    if sigma <= 0 or len(features) < 3:
        return features.astype(np.float32)
    context = np.zeros((0, features.shape[1])) if previous is None else np.asarray(previous, dtype=np.float64)[-SMOOTHING_CONTEXT:]
    rows = np.concatenate([context, features], axis=0)
    channels = slice(0, _LAYOUT.foot_contact.start)
    out = features.copy()
    out[:, channels] = gaussian_filter1d(rows[:, channels], sigma, axis=0, mode="nearest")[len(context):]
    return out.astype(np.float32)
