"""Classifier-free guidance (Eq. 14): x0 = (1 - w) x0_uncond + w x0_cond, w = 2.5 by default.

    guided = GuidedDenoiser.prepare(model, cond, guidance=2.5)   # encodes the condition once
    x0 = guided(x_t, t)                                          # one forward of batch 2B

With w = 1 the unconditional branch is skipped and the batch stays B.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch

from amd_core.model.condition import DenoiserCondition
from amd_core.model.denoiser import AmdDenoiser, DenoiserContext

DEFAULT_GUIDANCE = 2.5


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
    def prepare(cls, model: AmdDenoiser, cond: DenoiserCondition, guidance: float) -> "GuidedDenoiser":
        if guidance == 1.0:
            return cls(model, model.encode_context(cond), guidance, cond.batch_size)
        both = DenoiserCondition.cat([cond, cond.unconditional()])
        return cls(model, model.encode_context(both), guidance, cond.batch_size)

    def __call__(self, x_t: torch.Tensor, t: torch.Tensor) -> torch.Tensor:
        if self.guidance == 1.0:
            return self.model.denoise(x_t, t, self.context)
        out = self.model.denoise(torch.cat([x_t, x_t]), torch.cat([t, t]), self.context)
        x0_cond, x0_uncond = out[: self.batch_size], out[self.batch_size:]
        return combine_guidance(x0_uncond, x0_cond, self.guidance)
