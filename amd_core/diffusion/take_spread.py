"""A regenerated take that differs from the takes its segment already has.

    spread = TakeSpread.from_takes(earlier_features_normalised, separation=1.4)
    sample_progressive(..., spread=spread)      # each estimate kept `separation` away

The model draws a gesture from a prompt nearly the same way whatever the seed (two seeds of a
raised hand lie 2-4 cm apart, two captured performers 6-10 cm), so a new seed alone gives
*Regenerate* a copy. While the sampler lays the motion out (its noisiest steps, t/T above
`SPREAD_ABOVE`), every estimate that comes closer than `separation` to the nearest earlier
take (root-mean-square over frames and channels, in the model's normalised features) is
pushed out to that distance along the line between them; the later steps then refine the
pushed layout freely, so the take is still a motion the model draws for its prompt. Only the
body's channels are pushed (joint positions, rotations and velocities relative to the root):
the root's channels carry the travel speed and direction the prompt asks for, and travelling
takes already lie far apart. Takes further apart than `separation` are left as they are.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import torch

from amd_core.errors import InvalidInputError

# Channels of the 263-d features pushed apart: the root-relative joint positions (4:67),
# rotations (67:193) and velocities (193:259); not the root (0:4) nor the foot contacts.
BODY_CHANNELS = slice(4, 259)
# The share of the schedule (t/T) above which estimates are kept apart: the steps that lay out
# the motion. Pushing later moves details the model then has no steps left to make coherent.
SPREAD_ABOVE = 0.5
# Measured on tuning prompts (gestures: two seeds 3.3 cm apart): 1.2 moves a new take of a
# gesture 7-10 cm from the last one and leaves walks, already further apart, alone. In a timeline
# (benchmarks/tuning_prompts.json, two 28-segment timelines) a regenerated take lay 9.2 cm from
# the one there at 1.2 and 10.5 cm at 1.4, performing 28/56 and 26/56: the default model ships 1.4.
DEFAULT_SEPARATION = 1.4
MAX_REFERENCES = 8  # the most recent takes kept apart from; older ones cost time for little


@dataclass(frozen=True)
class TakeSpread:
    """Earlier takes (K, F, 263) in normalised features; `mask` (K, F, 263) is 1 on the body
    channels of the frames each take has (the entries compared and pushed)."""

    references: torch.Tensor
    mask: torch.Tensor
    separation: float = DEFAULT_SEPARATION
    above: float = SPREAD_ABOVE

    @classmethod
    def from_takes(cls, takes: Sequence[torch.Tensor], frames: int, separation: float = DEFAULT_SEPARATION,
                   above: float = SPREAD_ABOVE) -> "TakeSpread | None":
        """Spread from earlier takes (each (F_k, 263), normalised) for a motion of `frames` rows.

        Takes of another length are compared over the frames both have. None when there is
        nothing to keep apart from (no takes, or a separation of 0).
        """
        if not separation >= 0:
            raise InvalidInputError(f"the take separation must be >= 0, got {separation!r}")
        takes = list(takes)[-MAX_REFERENCES:]
        if separation == 0 or not takes:
            return None
        channels = takes[0].shape[-1]
        references = torch.zeros(len(takes), frames, channels, dtype=torch.float32, device=takes[0].device)
        mask = torch.zeros_like(references)
        for k, take in enumerate(takes):
            if take.ndim != 2 or take.shape[-1] != channels:
                raise InvalidInputError(f"earlier takes must all be (frames, {channels}) features, got {tuple(take.shape)}")
            rows = min(frames, take.shape[0])
            references[k, :rows] = take[:rows].float()
            mask[k, :rows, BODY_CHANNELS] = 1.0
        return cls(references, mask, float(separation), float(above))

    def applies_at(self, share: float) -> bool:
        """Whether the step at schedule share t/T is one that keeps takes apart."""
        return share > self.above

    def apply(self, x0: torch.Tensor) -> torch.Tensor:
        """`x0` (1, F, 263) pushed out to `separation` from its nearest earlier take, if closer."""
        if x0.shape[0] != 1 or x0.shape[1] != self.references.shape[1]:
            raise InvalidInputError(
                f"take spread is set up for one motion of {self.references.shape[1]} frames, got {tuple(x0.shape)}")
        offsets = (x0 - self.references) * self.mask                  # (K, F, C)
        counted = self.mask.sum(dim=(1, 2)).clamp_min(1.0)
        distances = (offsets.pow(2).sum(dim=(1, 2)) / counted).sqrt()  # (K,) rms
        nearest = int(distances.argmin())
        distance = float(distances[nearest])
        if distance >= self.separation:
            return x0
        if distance < 1e-6:
            # The same motion: there is no line to push along; any seed's noise differs first.
            return x0
        return x0 + offsets[nearest][None] * (self.separation / distance - 1.0)
