"""`GaussianSchedule`: the forward (noising) process of DDPM with linear betas.

    schedule = GaussianSchedule()                 # T=1000, betas 1e-4 .. 0.02 (the paper's)
    x_t = schedule.q_sample(x0, t, noise)         # sqrt(ab_t) x0 + sqrt(1 - ab_t) noise
    schedule.timesteps(50)                        # [999, 979, ..., 0]: respaced, descending

Timesteps are 0-based: t = 0 is the least noisy step (alpha_bar_0 = 1 - beta_1) and t = T-1
the noisiest. Coefficients are kept in float64 and cast where used, so long products stay
exact.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch

from amd_core.errors import InvalidInputError


@dataclass(frozen=True)
class GaussianSchedule:
    num_timesteps: int = 1000
    beta_start: float = 1e-4
    beta_end: float = 0.02
    betas: np.ndarray = field(init=False, repr=False, compare=False)
    alphas_cumprod: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not isinstance(self.num_timesteps, int) or self.num_timesteps < 1:
            raise InvalidInputError(f"num_timesteps must be a positive integer, got {self.num_timesteps!r}")
        if not 0.0 < self.beta_start <= self.beta_end < 1.0:
            raise InvalidInputError(
                f"betas must satisfy 0 < beta_start <= beta_end < 1, got {self.beta_start}, {self.beta_end}")
        betas = np.linspace(self.beta_start, self.beta_end, self.num_timesteps, dtype=np.float64)
        betas.setflags(write=False)
        alphas_cumprod = np.cumprod(1.0 - betas)
        alphas_cumprod.setflags(write=False)
        object.__setattr__(self, "betas", betas)
        object.__setattr__(self, "alphas_cumprod", alphas_cumprod)

    def to_dict(self) -> dict:
        return {"num_timesteps": self.num_timesteps, "beta_start": self.beta_start, "beta_end": self.beta_end}

    def alpha_bar(self, t: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
        """alpha_bar at integer timesteps t (B,), shaped (B, 1, ..., 1) to broadcast over `like`."""
        table = torch.tensor(self.alphas_cumprod, device=like.device)  # a copy: the array is read-only
        values = table[t.to(device=like.device, dtype=torch.long)].to(like.dtype)
        return values.reshape(-1, *([1] * (like.ndim - 1)))

    def q_sample(self, x0: torch.Tensor, t: torch.Tensor, noise: torch.Tensor) -> torch.Tensor:
        """Sample q(x_t | x0) with the given standard normal `noise` (same shape as x0)."""
        if noise.shape != x0.shape:
            raise InvalidInputError(f"noise shape {tuple(noise.shape)} differs from x0 shape {tuple(x0.shape)}")
        ab = self.alpha_bar(t, x0)
        return ab.sqrt() * x0 + (1.0 - ab).sqrt() * noise

    def timesteps(self, steps: int) -> list[int]:
        """`steps` evenly spaced timesteps from T-1 down to 0 (all T of them when steps == T)."""
        if not isinstance(steps, int) or not 1 <= steps <= self.num_timesteps:
            raise InvalidInputError(
                f"the number of sampling steps must be an integer in 1..{self.num_timesteps}, got {steps!r}")
        if steps == 1:
            return [self.num_timesteps - 1]
        spaced = np.round(np.linspace(self.num_timesteps - 1, 0, steps)).astype(int)
        return [int(v) for v in spaced]

    def sample_timesteps(self, batch: int, generator: torch.Generator | None = None,
                         device: torch.device | str = "cpu") -> torch.Tensor:
        """Training timesteps, uniform over 0..T-1, (batch,) int64."""
        return torch.randint(0, self.num_timesteps, (batch,), generator=generator, device=device)
