"""Sampling the AMD denoiser: the paper's denoise / re-diffuse loop, or DDIM.

    for step in sample_progressive(model, cond, frames=120, steps=50, guidance=2.5,
                                   sampler="amd", generator=torch.Generator().manual_seed(0)):
        preview(step.x0)            # SampleStep(step=1..total, total, t, x0 (B,F,263))
        if cancelled: break         # the loop is a plain generator: stopping is cancelling
    x0 = sample(model, cond, 120, steps=50, generator=g)        # runs to the end

Samplers (over `steps` evenly spaced timesteps of the schedule, T-1 first):
  "amd"   Sec. 3.3.2 / Fig. 3: predict x0-hat at t, then diffuse x0-hat back to the next
          timestep with fresh noise (q_sample); the last step only denoises.
  "ddim"  DDIM with `eta` (0: deterministic given the initial noise; 1: DDPM-like noise).
Classifier-free guidance as Eq. 14 with weight `guidance` (one forward of batch 2B).
Inpainting (`Inpaint(mask, values)`): known entries are held at their values in every x0
estimate and re-noised to the current timestep in the noisy motion, so the output keeps them
exactly (the Fill baseline of Sec. 4.3 refills a window with the rest held fixed).

All randomness comes from `generator` (or the given initial `noise`): the same seed gives
the same motion bit for bit. The network runs under `torch.inference_mode()` and, with
`dtype=torch.bfloat16`, under autocast; the state and the yielded x0 stay float32. Motion is
in the model's normalised feature space. The model must be in eval mode.
"""

from __future__ import annotations

import contextlib
import copy
from dataclasses import dataclass
from typing import Iterator

import torch
from torch import nn

from amd_core.diffusion.guidance import DEFAULT_GUIDANCE, GuidedDenoiser
from amd_core.diffusion.schedule import GaussianSchedule
from amd_core.errors import InvalidInputError
from amd_core.model.condition import DenoiserCondition
from amd_core.model.denoiser import AmdDenoiser

SAMPLERS = ("amd", "ddim")
DEFAULT_STEPS = 50


@dataclass(frozen=True)
class SampleStep:
    step: int           # 1-based: step == total is the final result
    total: int
    t: int              # the diffusion timestep just denoised
    x0: torch.Tensor    # (B, F, 263) the current estimate of the clean motion


@dataclass(frozen=True)
class Inpaint:
    """Known entries: `mask` (B,F) or (B,F,C) bool, True where `values` (B,F,C) are held fixed."""

    mask: torch.Tensor
    values: torch.Tensor

    def expanded_mask(self, shape: torch.Size) -> torch.Tensor:
        mask = self.mask
        if mask.dtype != torch.bool:
            raise InvalidInputError("Inpaint.mask must be a bool tensor")
        if mask.shape == shape[:2]:
            mask = mask[..., None]
        if mask.ndim != 3 or tuple(self.values.shape) != tuple(shape):
            raise InvalidInputError(
                f"Inpaint needs values of shape {tuple(shape)} and a mask of {tuple(shape[:2])} or "
                f"{tuple(shape)}; got values {tuple(self.values.shape)}, mask {tuple(self.mask.shape)}")
        return mask.expand(shape)


def _reduced_precision(dtype: torch.dtype | None) -> bool:
    return dtype is not None and dtype != torch.float32


def _autocast(device: torch.device, dtype: torch.dtype | None):
    if not _reduced_precision(dtype):
        return contextlib.nullcontext()
    return torch.autocast(device_type=device.type, dtype=dtype)


def _inference_model(model: AmdDenoiser, dtype: torch.dtype | None) -> AmdDenoiser:
    """For reduced precision, a private copy whose linear layers are already in `dtype`.

    Autocast would otherwise cast every weight again at every step (its cast cache dies when
    each step leaves autocast); layer norms and embeddings stay float32, as autocast wants.
    """
    if not _reduced_precision(dtype):
        return model
    cast = copy.deepcopy(model)
    for module in cast.modules():
        if isinstance(module, nn.Linear):
            module.to(dtype)
    return cast


def sample_progressive(
    model: AmdDenoiser,
    cond: DenoiserCondition,
    frames: int | None = None,
    steps: int = DEFAULT_STEPS,
    guidance: float = DEFAULT_GUIDANCE,
    sampler: str = "amd",
    generator: torch.Generator | None = None,
    inpaint: Inpaint | None = None,
    *,
    schedule: GaussianSchedule | None = None,
    eta: float = 0.0,
    dtype: torch.dtype | None = None,
    noise: torch.Tensor | None = None,
) -> Iterator[SampleStep]:
    """Yield a `SampleStep` after every denoising step; see the module docstring."""
    if sampler not in SAMPLERS:
        raise InvalidInputError(f"unknown sampler {sampler!r}; choose one of {SAMPLERS}")
    if model.training:
        raise InvalidInputError("the model is in training mode: call model.eval() before sampling")
    if frames is not None and frames != cond.frames:
        raise InvalidInputError(
            f"frames={frames} but the condition's frame_mask has {cond.frames} frames; make them agree")
    if not eta >= 0.0:
        raise InvalidInputError(f"DDIM eta must be >= 0, got {eta}")
    schedule = schedule or GaussianSchedule()
    timesteps = schedule.timesteps(steps)
    device = cond.text.device
    shape = torch.Size((cond.batch_size, cond.frames, model.config.feature_dim))
    known = inpaint.expanded_mask(shape) if inpaint is not None else None
    if noise is None:
        noise = torch.randn(shape, generator=generator, device=device)
    elif noise.shape != shape:
        raise InvalidInputError(f"initial noise has shape {tuple(noise.shape)}, expected {tuple(shape)}")
    valid = cond.frame_mask[..., None].to(torch.float32)
    return _loop(model, cond, timesteps, guidance, sampler, generator, inpaint, known,
                 schedule, eta, dtype, noise.to(torch.float32), valid, device)


def _loop(model, cond, timesteps, guidance, sampler, generator, inpaint, known,
          schedule, eta, dtype, x, valid, device) -> Iterator[SampleStep]:
    # Each step enters inference mode and autocast on its own, so the consumer's code between
    # steps (previews, UI) never runs inside them.
    with torch.no_grad():
        model = _inference_model(model, dtype)
    with torch.inference_mode(), _autocast(device, dtype):
        guided = GuidedDenoiser.prepare(model, cond, guidance)
    total = len(timesteps)
    for index, t in enumerate(timesteps):
        t_next = timesteps[index + 1] if index + 1 < total else None
        with torch.inference_mode():
            t_batch = torch.full((cond.batch_size,), t, dtype=torch.long, device=device)
            with _autocast(device, dtype):
                x0 = guided(x, t_batch)
            x0 = x0.float() * valid
            if inpaint is not None:
                x0 = torch.where(known, inpaint.values.to(x0.dtype), x0)
            if t_next is not None:
                x = _next_state(schedule, sampler, eta, x, x0, t, t_next, generator)
                if inpaint is not None:
                    t_next_batch = torch.full_like(t_batch, t_next)
                    renoised = schedule.q_sample(inpaint.values.to(x.dtype), t_next_batch,
                                                 _randn(x, generator))
                    x = torch.where(known, renoised, x)
        # A normal tensor (not an inference tensor) so the consumer may edit it in place.
        yield SampleStep(index + 1, total, t, x0.clone())


def _randn(like: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    return torch.randn(like.shape, generator=generator, device=like.device, dtype=like.dtype)


def _next_state(schedule: GaussianSchedule, sampler: str, eta: float, x_t: torch.Tensor,
                x0: torch.Tensor, t: int, t_next: int, generator: torch.Generator | None) -> torch.Tensor:
    ab_next = float(schedule.alphas_cumprod[t_next])
    if sampler == "amd":
        # Re-diffuse the estimate straight to the next timestep (paper Eq. 7).
        return ab_next ** 0.5 * x0 + (1.0 - ab_next) ** 0.5 * _randn(x0, generator)
    ab = float(schedule.alphas_cumprod[t])
    eps = (x_t - ab ** 0.5 * x0) / (1.0 - ab) ** 0.5
    sigma = eta * ((1.0 - ab_next) / (1.0 - ab) * (1.0 - ab / ab_next)) ** 0.5
    x_next = ab_next ** 0.5 * x0 + max(1.0 - ab_next - sigma ** 2, 0.0) ** 0.5 * eps
    if sigma > 0:
        x_next = x_next + sigma * _randn(x0, generator)
    return x_next


def sample(
    model: AmdDenoiser,
    cond: DenoiserCondition,
    frames: int | None = None,
    steps: int = DEFAULT_STEPS,
    guidance: float = DEFAULT_GUIDANCE,
    sampler: str = "amd",
    generator: torch.Generator | None = None,
    inpaint: Inpaint | None = None,
    **options,
) -> torch.Tensor:
    """Run `sample_progressive` to the end and return the final x0 (B, F, 263)."""
    last = None
    for last in sample_progressive(model, cond, frames, steps, guidance, sampler, generator,
                                   inpaint, **options):
        pass
    return last.x0
