"""Exponential moving average of a model's weights: the weights that get exported.

A diffusion model's raw weights wander from step to step; their average samples cleaner
motion at no cost beyond one copy of the parameters.
"""

from __future__ import annotations

import copy

import torch


class WeightAverage:
    """Keeps `averaged` = decay * averaged + (1 - decay) * model after every `update`."""

    def __init__(self, model: torch.nn.Module, decay: float):
        self.decay = float(decay)
        self.averaged = copy.deepcopy(model).eval()
        for parameter in self.averaged.parameters():
            parameter.requires_grad_(False)

    @torch.no_grad()
    def update(self, model: torch.nn.Module, step: int) -> None:
        # Warm-up of the decay (as in timm's ModelEmaV2 / diffusers): early weights are forgotten fast.
        decay = min(self.decay, (1.0 + step) / (10.0 + step))
        averaged = list(self.averaged.parameters())
        current = [p.detach() for p in model.parameters()]
        torch._foreach_lerp_(averaged, current, 1.0 - decay)
        for mine, theirs in zip(self.averaged.buffers(), model.buffers()):
            mine.copy_(theirs)

    def state_dict(self) -> dict[str, torch.Tensor]:
        return self.averaged.state_dict()

    def load_state_dict(self, state: dict[str, torch.Tensor]) -> None:
        self.averaged.load_state_dict(state)
