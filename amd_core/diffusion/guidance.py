"""Classifier-free guidance (Eq. 14): x0 = (1 - w) x0_uncond + w x0_cond, w = 2.5 by default.

    guided = GuidedDenoiser.prepare(model, cond, guidance=2.5)   # encodes the condition once
    x0 = guided(x_t, t)                                          # one forward of batch 2B

With w = 1 the unconditional branch is skipped and the batch stays B.

Two unconditional branches (`mode`):
  "paper"      drops the text and the past motion together, as the paper trains its 10%
               unconditional rows: w then amplifies "continue the previous segment" as
               strongly as the prompt, and a continuation tends to keep doing what it did.
  "keep_past"  drops only the current text (the random text mask RM trains that case) and
               keeps the past: w amplifies only what the prompt adds to the past, so a new
               prompt in a timeline is performed rather than the previous one continued.
On a first segment (no past) the two coincide.

Guidance away from a second condition (`away`, weight `away_weight` = gamma): for a prompt that
names a side, the same prompt with "left" and "right" swapped, same past. Then
    x0 = CFG + gamma (x0_cond - x0_away)
amplifies only what the side word adds: the model bears right and raises its right hand less
readily than the left (its text encoder moves "right" less from a sideless sentence), and
plain guidance amplifies the sideless part of the prompt as much as its side. All branches
run in one forward (batch 2B, or 3B with `away`).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from amd_core.errors import InvalidInputError
from amd_core.generation.sampling_choice import GUIDANCE_MODES
from amd_core.model.condition import DenoiserCondition
from amd_core.model.denoiser import AmdDenoiser, DenoiserContext

DEFAULT_GUIDANCE = 2.5
DEFAULT_GUIDANCE_MODE = "paper"


def combine_guidance(x0_uncond: torch.Tensor, x0_cond: torch.Tensor, guidance: float) -> torch.Tensor:
    """Eq. 14 of the paper."""
    return (1.0 - guidance) * x0_uncond + guidance * x0_cond


@dataclass(frozen=True)
class GuidedDenoiser:
    """The model with its encoded condition (conditional rows first, then unconditional)."""

    model: AmdDenoiser
    context: DenoiserContext
    guidance: float
    batch_size: int
    away_weight: float = 0.0  # > 0: the context's last B rows are the condition to guide away from

    @classmethod
    def prepare(cls, model: AmdDenoiser, cond: DenoiserCondition, guidance: float,
                mode: str = DEFAULT_GUIDANCE_MODE, away: DenoiserCondition | None = None,
                away_weight: float = 0.0) -> "GuidedDenoiser":
        if mode not in GUIDANCE_MODES:
            raise InvalidInputError(f"unknown guidance mode {mode!r}; choose one of {', '.join(GUIDANCE_MODES)}")
        rows = [cond]
        if guidance != 1.0:
            rows.append(cond.unconditional() if mode == "paper" else cond.without_text())
        if away is not None and away_weight != 0.0:
            if (away.batch_size, away.frames) != (cond.batch_size, cond.frames):
                raise InvalidInputError(
                    f"the condition to guide away from has {away.batch_size} row(s) of {away.frames} frames, "
                    f"the prompt's {cond.batch_size} of {cond.frames}: build both for the same segment")
            rows.append(away)
        else:
            away_weight = 0.0
        context = model.encode_context(rows[0] if len(rows) == 1 else DenoiserCondition.cat(rows))
        return cls(model, context, guidance, cond.batch_size, float(away_weight))

    def __call__(self, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        branches = (1 if self.guidance == 1.0 else 2) + (1 if self.away_weight else 0)
        if branches == 1:
            return self.model.denoise(x_t, t, self.context)
        out = self.model.denoise(torch.cat([x_t] * branches), torch.cat([t] * branches), self.context)
        parts = out.split(self.batch_size)
        x0_cond = parts[0]
        x0 = x0_cond if self.guidance == 1.0 else combine_guidance(parts[1], x0_cond, self.guidance)
        if self.away_weight:
            x0 = x0 + self.away_weight * (x0_cond - parts[-1])
        return x0
