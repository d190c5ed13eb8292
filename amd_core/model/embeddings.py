"""Embeddings of scalars for the denoiser: diffusion timestep, frame position, segment length.

`sinusoidal(values (...,), dim) -> (..., dim)` is the transformer's sine/cosine code of any
real number (negative positions included, so past frames sit before the segment's frame 0).
`TimestepEmbedding` is the usual sinusoid -> MLP of diffusion models; `LengthEmbedding`
turns the segment length F into one token, the paper's PE(F^i).
"""

from __future__ import annotations

import math

import torch
from torch import nn


def sinusoidal(values: torch.Tensor, dim: int, max_period: float = 10000.0) -> torch.Tensor:
    """Sine/cosine code of `values` at `dim // 2` geometric frequencies, shape (..., dim)."""
    if dim % 2:
        raise ValueError(f"sinusoidal embedding width must be even, got {dim}")
    half = dim // 2
    freqs = torch.exp(
        -math.log(max_period) * torch.arange(half, dtype=torch.float32, device=values.device) / half)
    angles = values.to(torch.float32).unsqueeze(-1) * freqs
    return torch.cat([torch.sin(angles), torch.cos(angles)], dim=-1)


class _ScalarMLP(nn.Module):
    """sinusoid(value) -> Linear -> SiLU -> Linear, one latent vector per value."""

    def __init__(self, latent_dim: int, scale: float = 1.0):
        super().__init__()
        self.latent_dim = latent_dim
        # Scales the raw value so that its useful range spans the sinusoid's frequencies.
        self.scale = scale
        self.mlp = nn.Sequential(nn.Linear(latent_dim, latent_dim), nn.SiLU(),
                                 nn.Linear(latent_dim, latent_dim))

    def forward(self, values: torch.Tensor) -> torch.Tensor:
        return self.mlp(sinusoidal(values * self.scale, self.latent_dim))


class TimestepEmbedding(_ScalarMLP):
    """Diffusion timestep t (B,) integer -> (B, latent): the paper's timestep MLP z_t."""


class LengthEmbedding(_ScalarMLP):
    """Segment length F (B,) in frames -> (B, latent): the token PE(F^i) of Eq. 3.

    Lengths are at most a few hundred frames, so they are spread by 10 to use more of the
    sinusoid's frequencies than a raw frame count would.
    """

    def __init__(self, latent_dim: int):
        super().__init__(latent_dim, scale=10.0)
