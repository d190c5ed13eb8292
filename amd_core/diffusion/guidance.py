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

    @classmethod
    def prepare(cls, model: AmdDenoiser, cond: DenoiserCondition, guidance: float,
                mode: str = DEFAULT_GUIDANCE_MODE) -> "GuidedDenoiser":
        if mode not in GUIDANCE_MODES:
            raise InvalidInputError(f"unknown guidance mode {mode!r}; choose one of {', '.join(GUIDANCE_MODES)}")
        if guidance == 1.0:
            return cls(model, model.encode_context(cond), guidance, cond.batch_size)
        uncond = cond.unconditional() if mode == "paper" else cond.without_text()
        both = DenoiserCondition.cat([cond, uncond])
        return cls(model, model.encode_context(both), guidance, cond.batch_size)

    def __call__(self, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        if self.guidance == 1.0:
            return self.model.denoise(x_t, t, self.context)
        out = self.model.denoise(torch.cat([x_t, x_t]), torch.cat([t, t]), self.context)
        x0_cond, x0_uncond = out[: self.batch_size], out[self.batch_size:]
        return combine_guidance(x0_uncond, x0_cond, self.guidance)
