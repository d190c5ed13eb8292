"""The diffusion process of AMD, kept apart from the network (every function takes the model).

    from amd_core.diffusion import GaussianSchedule, sample, sample_progressive, training_losses
    schedule = GaussianSchedule()                                   # T=1000, linear betas
    terms = training_losses(model, schedule, x0, cond, generator=g) # dict of named terms + "total"
    for step in sample_progressive(model, cond, 120, steps=50, guidance=2.5, generator=g):
        ...                                                         # SampleStep(step, total, t, x0)

Modules: `schedule` (betas, q_sample, respacing), `losses` (Eq. 8-13, LossWeights),
`guidance` (Eq. 14), `sampler` (the paper's sampler, DDIM, inpainting, progress).
"""

from amd_core.diffusion.guidance import DEFAULT_GUIDANCE, GuidedDenoiser, combine_guidance
from amd_core.diffusion.losses import LOSS_TERMS, LossWeights, motion_loss_terms, training_losses
from amd_core.diffusion.sampler import (DEFAULT_STEPS, SAMPLERS, Inpaint, SampleStep, preferred_dtype,
                                        sample, sample_progressive)
from amd_core.diffusion.schedule import GaussianSchedule

__all__ = [
    "DEFAULT_GUIDANCE", "DEFAULT_STEPS", "GaussianSchedule", "GuidedDenoiser", "Inpaint",
    "LOSS_TERMS", "LossWeights", "SAMPLERS", "SampleStep", "combine_guidance", "motion_loss_terms",
    "preferred_dtype",
    "sample", "sample_progressive", "training_losses",
]
