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
A `correction` (x0 -> x0) edits every estimate before it is re-noised: guidance of the root
trajectory toward a mark (`amd_core.generation.marks`) steers the whole motion that way.
A `spread` (`amd_core.diffusion.take_spread.TakeSpread`) keeps the noisiest steps' estimates
apart from earlier takes, so a regenerated take is not a copy of the one before.
A `hold` (`amd_core.generation.stance_hold.StanceHold`) holds the planted feet of the estimates
still; DDIM then steps on from the held estimate with the network's own noise estimate.
Inpainting (`Inpaint(mask, values)`): known entries are held at their values in every x0
estimate and re-noised to the current timestep in the noisy motion, so the output keeps them
exactly (the Fill baseline of Sec. 4.3 refills a window with the rest held fixed).

All randomness comes from `generator` (or the given initial `noise`): the same seed gives
the same motion bit for bit. The network runs under `torch.inference_mode()` and, with
`dtype=torch.bfloat16`, under autocast (`preferred_dtype(device)` says whether the hardware
runs bf16 natively); the state and the yielded x0 stay float32. Motion is
in the model's normalised feature space. The model must be in eval mode.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Callable, Iterator

import torch
from torch import nn

from amd_core.diffusion.guidance import DEFAULT_GUIDANCE, DEFAULT_GUIDANCE_MODE, GUIDANCE_MODES, GuidedDenoiser
from amd_core.diffusion.schedule import GaussianSchedule
from amd_core.diffusion.take_spread import TakeSpread
from amd_core.errors import InvalidInputError
from amd_core.model.condition import DenoiserCondition
from amd_core.model.denoiser import AmdDenoiser

if TYPE_CHECKING:  # the hold lives with generation; the sampler only calls it
    from amd_core.generation.stance_hold import StanceHold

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


def preferred_dtype(device: torch.device | str) -> torch.dtype | None:
    """bfloat16 where the hardware runs it natively (CUDA with bf16, CPUs with oneDNN bf16), else None.

    On such CPUs bf16 autocast samples about twice as fast as float32 for a small loss of
    precision (the denoised motion differs by a few percent of its magnitude).
    """
    device = torch.device(device)
    if device.type == "cuda":
        return torch.bfloat16 if torch.cuda.is_bf16_supported() else None
    if device.type == "cpu":
        try:
            return torch.bfloat16 if torch.ops.mkldnn._is_mkldnn_bf16_supported() else None
        except (AttributeError, RuntimeError):  # builds without oneDNN
            return None
    return None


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


@dataclass(frozen=True)
class _Plan:
    """A validated sampling request."""

    model: AmdDenoiser
    cond: DenoiserCondition
    timesteps: list[int]
    guidance: float
    guidance_mode: str
    sampler: str
    eta: float
    dtype: torch.dtype | None
    schedule: GaussianSchedule
    generator: torch.Generator | None
    known: torch.Tensor | None         # (B, F, C) bool, inpainted entries
    known_values: torch.Tensor | None  # (B, F, C) float32
    correction: Callable[[torch.Tensor], torch.Tensor] | None = None  # edits every x0 estimate
    condition_noise: float = 0.0  # CADS: the text embedding's noise at the noisiest steps
    spread: TakeSpread | None = None  # earlier takes to keep the layout apart from
    hold: "StanceHold | None" = None  # holds the estimates' planted feet
    away: DenoiserCondition | None = None  # guided away from (amd_core.diffusion.guidance)
    away_weight: float = 0.0


# Condition annealing (CADS, Sadat et al. 2024): over the noisiest steps the prompt's embedding
# is blended with Gaussian noise, fully at t/T >= CADS_FULL and fading out by t/T <= CADS_NONE,
# then rescaled to the embedding's own mean and spread. The network then lays out the coarse
# motion from a condition that differs per seed, and the clean prompt shapes the rest: a model
# that learnt one mean motion per caption (two seeds of a wave 2-5 cm apart) draws distinct takes.
CADS_NONE, CADS_FULL = 0.6, 0.9
# With few steps each one is a long jump: two of six spent on a noised prompt leave a
# continuation too little to recover its own prompt (a walk after a walk then stands), so
# below this many steps the noise is scaled down in proportion.
CADS_STEPS = 20


def effective_condition_noise(condition_noise: float, steps: int) -> float:
    """The CADS noise scale used at `steps` sampling steps."""
    return float(condition_noise) * min(1.0, steps / CADS_STEPS)


def condition_annealing(t: int, total: int) -> float:
    """CADS's gamma at timestep t of `total`: 1 keeps the text, 0 replaces it by noise."""
    share = t / max(total - 1, 1)
    return float(min(max((CADS_FULL - share) / (CADS_FULL - CADS_NONE), 0.0), 1.0))


def annealed_steps(steps: int, condition_noise: float, schedule: GaussianSchedule | None = None) -> int:
    """How many of the first sampling steps see an annealed (noised) prompt: 0 without CADS."""
    if effective_condition_noise(condition_noise, steps) <= 0:
        return 0
    schedule = schedule or GaussianSchedule()
    return sum(condition_annealing(t, schedule.num_timesteps) < 1.0 for t in schedule.timesteps(steps))


def noised_text(cond: DenoiserCondition, gamma: float, scale: float, generator: torch.Generator | None) -> DenoiserCondition:
    """`cond` with its text embeddings annealed toward noise (CADS), statistics kept per row."""
    text = cond.text.float()
    noise = torch.randn(text.shape, generator=generator, device=text.device)
    mean, std = text.mean(-1, keepdim=True), text.std(-1, keepdim=True)
    mixed = gamma ** 0.5 * text + scale * (1.0 - gamma) ** 0.5 * std * noise
    mixed = (mixed - mixed.mean(-1, keepdim=True)) / mixed.std(-1, keepdim=True).clamp_min(1e-8) * std + mean
    return dataclasses.replace(cond, text=mixed.to(cond.text.dtype))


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
    guidance_mode: str = DEFAULT_GUIDANCE_MODE,
    correction: Callable[[torch.Tensor], torch.Tensor] | None = None,
    condition_noise: float = 0.0,
    spread: TakeSpread | None = None,
    hold: "StanceHold | None" = None,
    away: DenoiserCondition | None = None,
    away_weight: float = 0.0,
) -> Iterator[SampleStep]:
    """Yield a `SampleStep` after every denoising step; see the module docstring.

    `away` (weight `away_weight`) is a condition the guidance steers away from, such as the
    prompt's mirror (`amd_core.diffusion.guidance`); not on steps whose prompt is annealed.
    Bad arguments raise here, at the call, not at the first `next()`.
    """
    if sampler not in SAMPLERS:
        raise InvalidInputError(f"unknown sampler {sampler!r}; choose one of {SAMPLERS}")
    if model.training:
        raise InvalidInputError("the model is in training mode: call model.eval() before sampling")
    if frames is not None and frames != cond.frames:
        raise InvalidInputError(
            f"frames={frames} but the condition's frame_mask has {cond.frames} frames; make them agree")
    if not (isinstance(guidance, (int, float)) and math.isfinite(guidance)):
        raise InvalidInputError(f"the guidance weight must be a finite number (the paper uses 2.5), got {guidance!r}")
    if guidance_mode not in GUIDANCE_MODES:
        raise InvalidInputError(f"unknown guidance mode {guidance_mode!r}; choose one of {', '.join(GUIDANCE_MODES)}")
    if not eta >= 0.0:
        raise InvalidInputError(f"DDIM eta must be >= 0, got {eta}")
    if not (isinstance(away_weight, (int, float)) and math.isfinite(away_weight)):
        raise InvalidInputError(f"the weight of the guidance away from a condition must be a finite number, got {away_weight!r}")
    if not (isinstance(condition_noise, (int, float)) and 0.0 <= condition_noise <= 4.0):
        raise InvalidInputError(f"the condition noise (CADS) must lie in 0..4, got {condition_noise!r}")
    schedule = schedule or GaussianSchedule()
    timesteps = schedule.timesteps(steps)
    device = cond.text.device
    shape = torch.Size((cond.batch_size, cond.frames, model.config.feature_dim))
    known = known_values = None
    if inpaint is not None:
        known = inpaint.expanded_mask(shape).to(device)
        known_values = inpaint.values.to(device=device, dtype=torch.float32)
    if noise is None:
        noise = torch.randn(shape, generator=generator, device=device)
    elif noise.shape != shape:
        raise InvalidInputError(f"initial noise has shape {tuple(noise.shape)}, expected {tuple(shape)}")
    plan = _Plan(model, cond, timesteps, float(guidance), guidance_mode, sampler, float(eta), dtype, schedule,
                 generator, known, known_values, correction, effective_condition_noise(condition_noise, steps),
                 spread, hold, away, float(away_weight))
    return _loop(plan, noise.to(torch.float32))


def _loop(plan: _Plan, x: torch.Tensor) -> Iterator[SampleStep]:
    # Each step enters inference mode and autocast on its own, so the consumer's code between
    # steps (previews, UI) never runs inside them.
    device, batch = x.device, plan.cond.batch_size
    valid = plan.cond.frame_mask[..., None].to(torch.float32)
    with torch.no_grad():
        model = _inference_model(plan.model, plan.dtype)
    with torch.inference_mode(), _autocast(device, plan.dtype):
        guided = GuidedDenoiser.prepare(model, plan.cond, plan.guidance, plan.guidance_mode, plan.away, plan.away_weight)
    total = len(plan.timesteps)
    for index, t in enumerate(plan.timesteps):
        t_next = plan.timesteps[index + 1] if index + 1 < total else None
        with torch.inference_mode():
            t_batch = torch.full((batch,), t, dtype=torch.long, device=device)
            with _autocast(device, plan.dtype):
                gamma = condition_annealing(t, plan.schedule.num_timesteps) if plan.condition_noise > 0 else 1.0
                if gamma < 1.0:
                    annealed = noised_text(plan.cond, gamma, plan.condition_noise, plan.generator)
                    x0 = GuidedDenoiser.prepare(model, annealed, plan.guidance, plan.guidance_mode)(x, t_batch)
                else:
                    x0 = guided(x, t_batch)
            x0 = x0.float() * valid
            if plan.correction is not None:
                x0 = plan.correction(x0) * valid
            if plan.spread is not None and plan.spread.applies_at(t / plan.schedule.num_timesteps):
                x0 = plan.spread.apply(x0) * valid
            drawn = x0
            if plan.hold is not None and plan.hold.applies_at(t / plan.schedule.num_timesteps):
                x0 = plan.hold.apply(x0) * valid
            if plan.known is not None:
                x0 = torch.where(plan.known, plan.known_values, x0)
                drawn = torch.where(plan.known, plan.known_values, drawn)
            if t_next is not None:
                x = _next_state(plan, x, x0, t, t_next, drawn)
        # A normal tensor (not an inference tensor) so the consumer may edit it in place.
        yield SampleStep(index + 1, total, t, x0.clone())


def _randn(like: torch.Tensor, generator: torch.Generator | None) -> torch.Tensor:
    return torch.randn(like.shape, generator=generator, device=like.device, dtype=like.dtype)


def _next_state(plan: _Plan, x_t: torch.Tensor, x0: torch.Tensor, t: int, t_next: int,
                drawn: torch.Tensor | None = None) -> torch.Tensor:
    """The noisy motion at `t_next` from the estimate x0 at `t`, known entries re-imposed.

    DDIM's noise estimate comes from `drawn` (default x0): the estimate before the stance hold,
    so the hold's edit is carried into the next state instead of being subtracted back out.
    """
    ab, ab_next = (float(plan.schedule.alphas_cumprod[i]) for i in (t, t_next))
    if plan.sampler == "amd":
        # Re-diffuse the estimate straight to the next timestep (paper Eq. 7).
        x_next = ab_next ** 0.5 * x0 + (1.0 - ab_next) ** 0.5 * _randn(x0, plan.generator)
    else:
        eps = (x_t - ab ** 0.5 * (x0 if drawn is None else drawn)) / (1.0 - ab) ** 0.5
        sigma = plan.eta * ((1.0 - ab_next) / (1.0 - ab) * (1.0 - ab / ab_next)) ** 0.5
        x_next = ab_next ** 0.5 * x0 + max(1.0 - ab_next - sigma ** 2, 0.0) ** 0.5 * eps
        if sigma > 0:
            x_next = x_next + sigma * _randn(x0, plan.generator)
    if plan.known is not None:
        # Known entries follow q(x_t | known values), so the network sees them at the right noise level.
        renoised = ab_next ** 0.5 * plan.known_values + (1.0 - ab_next) ** 0.5 * _randn(x0, plan.generator)
        x_next = torch.where(plan.known, renoised, x_next)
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
    *,
    schedule: GaussianSchedule | None = None,
    eta: float = 0.0,
    dtype: torch.dtype | None = None,
    noise: torch.Tensor | None = None,
    guidance_mode: str = DEFAULT_GUIDANCE_MODE,
    correction: Callable[[torch.Tensor], torch.Tensor] | None = None,
    away: DenoiserCondition | None = None,
    away_weight: float = 0.0,
) -> torch.Tensor:
    """Run `sample_progressive` to the end and return the final x0 (B, F, 263)."""
    last = None
    for last in sample_progressive(model, cond, frames, steps, guidance, sampler, generator, inpaint,
                                   schedule=schedule, eta=eta, dtype=dtype, noise=noise,
                                   guidance_mode=guidance_mode, correction=correction,
                                   away=away, away_weight=away_weight):
        pass
    return last.x0
