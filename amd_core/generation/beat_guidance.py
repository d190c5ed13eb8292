"""Steering a music segment's kinematic beats onto the music's beats while denoising.

A dancer's kinematic beats are where the mean joint speed, smoothed, has a local minimum
(the Beat Align Score's definition, `amd_core.audio.beats`). At every sampling step the
current estimate x0 is decoded to joints (differentiably, from its root and root-relative
joint channels), its smoothed mean joint speed s(t) is taken, and x0 takes a small gradient
step on a beat term that asks for a dip of s at each target beat b:

    L = mean_b  [ s(b) - (s(b - h) + s(b + h)) / 2 ] / mean_t s(t)

with h half the interval between target beats (where the speed should peak). Dividing by the
mean speed asks for dips, not for a dancer that stops moving. The smoothing (sigma 5 frames,
as the score's) cannot show dips closer than about 0.6 s apart, so on fast music the targets
are every second (or third) beat, the half-time pulse a dancer would mark.

The step's size is fixed in the normalised feature space (`strength` times the gradient's
direction, scaled to unit RMS), so it does not depend on how steep the term happens to be;
the network's next denoising step redraws the body around the nudged estimate. Nothing
changes over the first `FADE_IN_FRAMES`, so the seam with the previous segment is left alone.
"""

from __future__ import annotations

import math

import numpy as np
import torch

from amd_core.errors import InvalidInputError
from amd_core.features import features_to_joints
from amd_core.normalizer import Normalizer

DEFAULT_STRENGTH = 0.05     # RMS of one step's change, in normalised feature units
SPEED_SIGMA = 5.0           # frames: the Beat Align Score's smoothing of the joint speed
MIN_TARGET_INTERVAL = 12    # frames between target beats that the smoothed speed can resolve
FADE_IN_FRAMES = 6          # frames at the start of a segment the guidance never moves


def target_beats(beat_frames: np.ndarray, frames: int) -> tuple[np.ndarray, int]:
    """The beats to dip at (every k-th beat, k so that they are >= MIN_TARGET_INTERVAL apart) and
    the half interval h between them; beats too close to the segment's ends are dropped."""
    beats = np.asarray(sorted(int(b) for b in beat_frames), dtype=np.int64)
    if len(beats) < 2:
        interval = MIN_TARGET_INTERVAL
    else:
        interval = float(np.median(np.diff(beats)))
    every = max(1, math.ceil(MIN_TARGET_INTERVAL / max(interval, 1.0)))
    half = max(3, int(round(interval * every / 2)))
    chosen = beats[::every]
    chosen = chosen[(chosen >= max(half, FADE_IN_FRAMES)) & (chosen < frames - 1 - half)]
    return chosen, half


def _gaussian_kernel(sigma: float) -> torch.Tensor:
    radius = int(math.ceil(4 * sigma))
    x = torch.arange(-radius, radius + 1, dtype=torch.float64)
    kernel = torch.exp(-0.5 * (x / sigma) ** 2)
    return kernel / kernel.sum()


def smoothed_speed(joints: torch.Tensor, sigma: float = SPEED_SIGMA) -> torch.Tensor:
    """Mean joint speed (F-1,) of joints (F, 22, 3), Gaussian-smoothed (edges reflected)."""
    speed = torch.linalg.vector_norm(joints[1:] - joints[:-1], dim=-1).mean(dim=-1)
    kernel = _gaussian_kernel(sigma).to(speed)
    radius = (len(kernel) - 1) // 2
    padded = torch.nn.functional.pad(speed[None, None], (radius, radius), mode="replicate")
    return torch.nn.functional.conv1d(padded, kernel[None, None])[0, 0]


def beat_loss(speed: torch.Tensor, beats: np.ndarray, half: int) -> torch.Tensor:
    """The dip term L of the module docstring (lower: deeper dips at the beats)."""
    index = torch.as_tensor(beats, dtype=torch.long, device=speed.device)
    dips = speed[index] - 0.5 * (speed[index - half] + speed[index + half])
    return dips.mean() / (speed.mean() + 1e-6)


class BeatGuidance:
    """Nudges x0 estimates (normalised, (1, F, 263)) so the motion's speed dips on the beats."""

    def __init__(self, beat_frames: np.ndarray, normalizer: Normalizer, frames: int,
                 strength: float = DEFAULT_STRENGTH):
        if not (isinstance(strength, (int, float)) and math.isfinite(strength) and strength >= 0):
            raise InvalidInputError(f"the beat guidance strength must be a number >= 0, got {strength!r}")
        self.beats, self.half = target_beats(beat_frames, frames)
        self.frames = frames
        self.strength = float(strength)
        self.mean = torch.as_tensor(np.asarray(normalizer.mean), dtype=torch.float32)
        self.std = torch.as_tensor(np.asarray(normalizer.std), dtype=torch.float32)
        fade = np.clip((np.arange(frames) - FADE_IN_FRAMES + 1) / FADE_IN_FRAMES, 0.0, 1.0)
        self.fade = torch.as_tensor(fade, dtype=torch.float32)[:, None]

    @property
    def active(self) -> bool:
        return self.strength > 0 and len(self.beats) > 0

    def loss(self, x0: torch.Tensor) -> torch.Tensor:
        """The beat term of one normalised estimate (1, F, 263)."""
        features = x0[0] * self.std.to(x0) + self.mean.to(x0)
        return beat_loss(smoothed_speed(features_to_joints(features)), self.beats, self.half)

    def correct(self, x0: torch.Tensor) -> torch.Tensor:
        """x0 after one fixed-size step down the beat term (unchanged when there is nothing to do)."""
        if not self.active or x0.shape[1] != self.frames:
            return x0
        with torch.inference_mode(False), torch.enable_grad():
            estimate = x0.detach().clone().double().requires_grad_(True)
            (gradient,) = torch.autograd.grad(self.loss(estimate), estimate)
        gradient = gradient.float() * self.fade.to(x0)
        rms = gradient.pow(2).mean().sqrt()
        if not bool(torch.isfinite(rms)) or float(rms) == 0.0:
            return x0
        return x0 - self.strength * gradient / rms
