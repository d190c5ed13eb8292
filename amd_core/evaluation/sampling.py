"""Many single segments at once: the generator's first-segment sampling, batched for evaluation.

The metrics need hundreds of generations per run. `Generator.generate_segment` makes one at a
time; here rows of similar length are padded into one batch (the denoiser masks the padding)
and sampled together with the same sampler, guidance and number of steps, which is many
times faster on a CPU. Each segment has no past, as the first segment of a timeline.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from amd_core.diffusion.sampler import sample
from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.model.condition import DenoiserCondition


@dataclass(frozen=True)
class SamplingSettings:
    steps: int = 10
    guidance: float = 2.5
    sampler: str = "amd"
    batch_size: int = 64
    bf16: bool = False

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 1:
            raise InvalidInputError(f"sampling needs steps >= 1 and batch_size >= 1, got {self.steps} and {self.batch_size}")


def generate_segments(
    checkpoint,
    captions: Sequence[str],
    lengths: Sequence[int],
    settings: SamplingSettings,
    generator: torch.Generator,
) -> list[np.ndarray]:
    """One denormalised (length, 263) float32 motion per caption, from a loaded checkpoint."""
    if len(captions) != len(lengths):
        raise InvalidInputError(f"{len(captions)} captions but {len(lengths)} lengths: give one length per caption")
    model = checkpoint.model.eval()
    max_frames = model.config.max_frames
    if any(not 1 <= int(n) <= max_frames for n in lengths):
        raise InvalidInputError(f"segment lengths must lie in 1..{max_frames} frames for this model")
    distinct = sorted(set(captions))
    table = checkpoint.text_encoder.encode(distinct).embeddings.float()
    rows = {caption: row for row, caption in enumerate(distinct)}
    device = next(model.parameters()).device
    dtype = torch.bfloat16 if settings.bf16 else None
    # Longest first, so each batch pads little; results go back to the callers' order.
    order = np.argsort(-np.asarray(lengths), kind="stable")
    results: list[np.ndarray | None] = [None] * len(captions)
    for start in range(0, len(order), settings.batch_size):
        chosen = order[start : start + settings.batch_size]
        batch_lengths = torch.tensor([int(lengths[i]) for i in chosen])
        text = table[[rows[captions[i]] for i in chosen]].to(device)
        cond = DenoiserCondition.create(text, int(batch_lengths.max()), lengths=batch_lengths.to(device))
        x0 = sample(model, cond, steps=settings.steps, guidance=settings.guidance, sampler=settings.sampler,
                    generator=generator, dtype=dtype)
        if not bool(torch.isfinite(x0).all()):
            raise CheckpointError("the model produced NaN or infinite motion: the checkpoint is broken; retrain it or load another")
        features = checkpoint.normalizer.denormalize(x0.float()).cpu().numpy().astype(np.float32)
        for row, index in enumerate(chosen):
            results[index] = features[row, : int(lengths[index])]
    return results  # type: ignore[return-value]
