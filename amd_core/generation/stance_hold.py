"""Planted feet held still in the sampler's estimates, so the network draws legs that stand.

    hold = StanceHold(normalizer)
    sample_progressive(..., hold=hold)     # every estimate down to t/T = HOLD_DOWN_TO

The network's legs and its root travel are often out of step: a foot it labels planted glides
over the floor. Holding the feet only in the finished segment (`plant_feet`) fixes what is
shown but leaves the model's own motion as it was. Here each denoising estimate x0 has its
planted feet held on one spot per stance (`stance_lock`, the same hold the finished segment
gets, knees re-bent to reach), and the sampler steps on from the held estimate while keeping
the network's own noise estimate: re-deriving the noise from the edited estimate would cancel
most of the edit in the late steps, where two noise levels are close (from t = 61 to 41 of a
50-step schedule, DDIM at eta 0 would carry 30% of it). The network then denoises legs that already
stand, for its next estimate and the ones after it.

Only the joints' root-relative positions change; the root (the travel the prompt asks for),
the rotations and the contact labels stay the network's. The last steps (t/T below
`HOLD_DOWN_TO`: two of 50) are left alone, so the finished estimate is the network's own
drawing and the raw model stays measurable (`plant_feet` 0).

It is off by default (`stance_hold` 0): on own tuning timelines (mostly travelling prompts)
the model's own sliding fell from 38.5% to 30.5% of planted frames, but on
`benchmarks/bench_seams.py` (three 20-segment timelines, half of them standing gestures) it
rose from 22.4% to 26.0% with the model's own feet and from 6.4% to 8.4% held, the peak seam
jerk from 130 to 157 m/s^3 and the frames labelled planted fell from 80% to 75%: held feet in
the estimates of a standing gesture make the network lift them (a raise of both hands went
from 97% to 63% planted, sliding 11% -> 51%).
"""

from __future__ import annotations

import numpy as np
import torch

from amd_core.errors import InvalidInputError
from amd_core.features import LAYOUT
from amd_core.generation.stance_lock import MAX_HOLD, lock_segment_feet
from amd_core.normalizer import Normalizer

# Estimates at t/T at or above this are held; below it the network finishes on its own. Measured
# on own tuning timelines (12 prompts, 4 seeds, planted frames sliding faster than 0.25 m/s with
# the model's own feet): 38.5% never held, 30.5% held down to t = 41 of 1000 (this), 27.9%
# down to t = 20; the noise estimate re-derived from the held estimate instead: 34.0%.
HOLD_DOWN_TO = 0.03


class StanceHold:
    """Holds the planted feet of normalised estimates (B, F, 263) with `strength` 0..1."""

    def __init__(self, normalizer: Normalizer, strength: float = 1.0, down_to: float = HOLD_DOWN_TO,
                 max_hold: float = MAX_HOLD):
        if not (isinstance(strength, (int, float)) and 0.0 < strength <= 1.0):
            raise InvalidInputError(f"the stance hold's strength must lie in (0, 1], got {strength!r}")
        self.normalizer = normalizer
        self.strength = float(strength)
        self.down_to = float(down_to)
        self.max_hold = float(max_hold)

    def applies_at(self, share: float) -> bool:
        """Whether the estimate at t/T = `share` is held."""
        return share >= self.down_to

    def apply(self, x0: torch.Tensor) -> torch.Tensor:
        """x0 (B, F, 263) normalised, its planted feet held (root-relative joint positions only)."""
        held = x0.clone()
        for row in range(x0.shape[0]):
            rows = self.normalizer.denormalize(x0[row].double().cpu().numpy())
            locked = self.normalizer.normalize(lock_segment_feet(rows, self.strength, self.max_hold))
            held[row, :, LAYOUT.ric] = torch.from_numpy(np.asarray(locked[:, LAYOUT.ric])).to(x0)
        return held
