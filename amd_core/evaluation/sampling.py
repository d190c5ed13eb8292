"""Many single segments at once: the generator's first-segment sampling, batched for evaluation.

The metrics need hundreds of generations per run. `Generator.generate_segment` makes one at a
time; here rows of similar length are padded into one batch (the denoiser masks the padding)
and sampled together with the same sampler, guidance and number of steps, which is many
times faster on a CPU. A segment has no past (the first of a timeline) or continues a given
one, conditioned as the generator conditions the next segment; `fill_seams` is the Fill
baseline of `amd_core.generation.baselines` for many pairs at once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from amd_core.data.mirror import mirror_caption
from amd_core.diffusion.sampler import sample
from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.generation.sampling_choice import guidance_weight
from amd_core.generation.seams import inertialize, smooth_rows
from amd_core.model.condition import DenoiserCondition


@dataclass(frozen=True)
class SamplingSettings:
    steps: int = 10
    guidance: float = 2.5
    past_guidance: float | None = None  # the weight of a segment that continues a past (None: guidance)
    sampler: str = "amd"
    batch_size: int = 64
    bf16: bool = False
    guidance_mode: str = "paper"
    eta: float = 0.0
    # How a continuation joins its past, as the studio joins it ("prefix" is not batched).
    seam: str = "inertialize"
    smoothing: float = 0.0  # Gaussian sigma in frames, as the generator low-passes its segments
    side_guidance: float = 0.0  # a caption naming a side guided away from its mirror, as the generator does

    def __post_init__(self) -> None:
        if self.steps < 1 or self.batch_size < 1:
            raise InvalidInputError(f"sampling needs steps >= 1 and batch_size >= 1, got {self.steps} and {self.batch_size}")
        if self.seam not in ("none", "inertialize"):
            raise InvalidInputError(f"batched evaluation joins seams by 'none' or 'inertialize', not {self.seam!r}")


@dataclass(frozen=True)
class Past:
    """The segment a generated one continues from: its caption and its raw features (F, 263)."""

    caption: str
    features: np.ndarray


def _past_condition(checkpoint, past: Sequence[Past], table: torch.Tensor, rows: dict[str, int],
                    device: torch.device) -> dict[str, torch.Tensor]:
    """prev_text, prev_motion (right-aligned last P frames, normalised) and prev_mask, as the generator builds them."""
    frames = checkpoint.model.config.max_past_frames
    motion = np.zeros((len(past), frames, 263), dtype=np.float32)
    mask = np.zeros((len(past), frames), dtype=bool)
    for row, item in enumerate(past):
        tail = checkpoint.normalizer.normalize(np.asarray(item.features[-frames:], dtype=np.float32))
        motion[row, frames - len(tail):] = tail
        mask[row, frames - len(tail):] = True
    return {"prev_text": table[[rows[p.caption] for p in past]].to(device),
            "prev_motion": torch.from_numpy(motion).to(device), "prev_mask": torch.from_numpy(mask).to(device)}


def generate_segments(
    checkpoint,
    captions: Sequence[str],
    lengths: Sequence[int],
    settings: SamplingSettings,
    generator: torch.Generator,
    past: Sequence[Past] | None = None,
) -> list[np.ndarray]:
    """One denormalised (length, 263) float32 motion per caption, from a loaded checkpoint.

    With `past`, segment i continues past[i] as the generator's next segment of a timeline
    does (the previous caption and its last P frames as the condition); without, each is a
    first segment.
    """
    if len(captions) != len(lengths) or (past is not None and len(past) != len(captions)):
        raise InvalidInputError(f"{len(captions)} captions but {len(lengths)} lengths: give one length (and past) per caption")
    model = checkpoint.model.eval()
    max_frames = model.config.max_frames
    if any(not 1 <= int(n) <= max_frames for n in lengths):
        raise InvalidInputError(f"segment lengths must lie in 1..{max_frames} frames for this model")
    with_past = past is not None and model.config.max_past_frames > 0
    mirrored = {caption: mirror_caption(caption) for caption in captions} if settings.side_guidance > 0 else {}
    distinct = sorted(set(captions) | set(mirrored.values()) | ({p.caption for p in past} if with_past else set()))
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
        extra = _past_condition(checkpoint, [past[i] for i in chosen], table, rows, device) if with_past else {}
        cond = DenoiserCondition.create(text, int(batch_lengths.max()), lengths=batch_lengths.to(device), **extra)
        away = None
        if any(mirrored.get(captions[i], captions[i]) != captions[i] for i in chosen):
            # A caption without a side is its own mirror: its rows get nothing from the extra branch.
            away = dataclasses.replace(cond, text=table[[rows[mirrored[captions[i]]] for i in chosen]].to(device))
        x0 = sample(model, cond, steps=settings.steps, sampler=settings.sampler,
                    guidance=guidance_weight(settings.guidance, settings.past_guidance, with_past),
                    generator=generator, dtype=dtype, eta=settings.eta, guidance_mode=settings.guidance_mode,
                    away=away, away_weight=settings.side_guidance if away is not None else 0.0)
        if not bool(torch.isfinite(x0).all()):
            raise CheckpointError("the model produced NaN or infinite motion: the checkpoint is broken; retrain it or load another")
        features = checkpoint.normalizer.denormalize(x0.float()).cpu().numpy().astype(np.float32)
        for row, index in enumerate(chosen):
            results[index] = features[row, : int(lengths[index])]
            if with_past and settings.seam == "inertialize":
                results[index] = inertialize(past[index].features, results[index])
            if settings.smoothing > 0:
                results[index] = smooth_rows(past[index].features if with_past else None, results[index],
                                             settings.smoothing)
    return results  # type: ignore[return-value]


def fill_seams(
    checkpoint,
    pairs: Sequence[tuple[np.ndarray, np.ndarray]],
    captions: Sequence[str],
    settings: SamplingSettings,
    generator: torch.Generator,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """The Fill baseline, batched: each pair's seam window re-generated with the rest held fixed.

    As `amd_core.generation.baselines` does for one pair: the window is 10% of the two
    segments' duration around the seam, the condition the joint caption (`captions`), held
    frames are copied back bit for bit. Each pair must fit one segment of the model.
    """
    from amd_core.diffusion.sampler import Inpaint
    from amd_core.generation.baselines import seam_half_window

    model = checkpoint.model.eval()
    lengths = [len(a) + len(b) for a, b in pairs]
    if max(lengths) > model.config.max_frames:
        raise InvalidInputError(f"a pair of {max(lengths)} frames does not fit the model's {model.config.max_frames}")
    distinct = sorted(set(captions))
    table = checkpoint.text_encoder.encode(distinct).embeddings.float()
    rows = {caption: row for row, caption in enumerate(distinct)}
    device = next(model.parameters()).device
    dtype = torch.bfloat16 if settings.bf16 else None
    results: list[tuple[np.ndarray, np.ndarray] | None] = [None] * len(pairs)
    order = np.argsort(-np.asarray(lengths), kind="stable")
    for start in range(0, len(order), settings.batch_size):
        chosen = order[start : start + settings.batch_size]
        frames = max(lengths[i] for i in chosen)
        values = np.zeros((len(chosen), frames, 263), dtype=np.float32)
        known = np.ones((len(chosen), frames), dtype=bool)
        for row, index in enumerate(chosen):
            first, second = pairs[index]
            values[row, : lengths[index]] = checkpoint.normalizer.normalize(np.concatenate([first, second]))
            half = seam_half_window(len(first), len(second))
            known[row, len(first) - half : len(first) + half] = False
        text = table[[rows[captions[i]] for i in chosen]].to(device)
        batch_lengths = torch.tensor([lengths[i] for i in chosen], device=device)
        cond = DenoiserCondition.create(text, frames, lengths=batch_lengths)
        inpaint = Inpaint(torch.from_numpy(known).to(device), torch.from_numpy(values).to(device))
        x0 = sample(model, cond, steps=settings.steps, guidance=settings.guidance, sampler=settings.sampler,
                    generator=generator, inpaint=inpaint, dtype=dtype)
        features = checkpoint.normalizer.denormalize(x0.float()).cpu().numpy().astype(np.float32)
        for row, index in enumerate(chosen):
            first, second = pairs[index]
            # Outside the window the inpainting kept the inputs; the originals are copied back
            # so held frames stay bit-identical after the normalise/denormalise round trip.
            refilled = features[row, : lengths[index]].copy()
            keep = known[row, : lengths[index]]
            refilled[keep] = np.concatenate([first, second])[keep]
            results[index] = (refilled[: len(first)], refilled[len(first) :])
    return results  # type: ignore[return-value]
