"""The AMD denoiser network (Eq. 3 of the paper); the diffusion process is in `amd_core.diffusion`.

    from amd_core.model import AmdDenoiser, DenoiserCondition, DenoiserConfig
    model = AmdDenoiser(DenoiserConfig.preset("default_small"))
    cond = DenoiserCondition.create(text_embeddings, frames=120,
                                    prev_text=prev_embeddings, prev_motion=prev_last_40)
    x0 = model(x_t, t, cond)                      # (B,F,263) normalised features

See `config`, `condition` and `denoiser` for the details.
"""

from amd_core.model.condition import DenoiserCondition
from amd_core.model.config import PRESETS, DenoiserConfig
from amd_core.model.denoiser import AmdDenoiser, DenoiserContext

__all__ = ["AmdDenoiser", "DenoiserCondition", "DenoiserConfig", "DenoiserContext", "PRESETS"]
