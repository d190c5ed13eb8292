"""Density-estimation scores of the duration predictor (paper Sec. 4.2), numpy or torch inputs.

  brier_score(probabilities (N,K), targets (N,))   mean over prompts of sum_k (p_k - [k = y])^2
                                                  (0 is perfect, 2 is the worst; uniform over
                                                  41 classes scores 1 - 1/41)
  cross_entropy(probabilities, targets)           mean of -ln p_y (natural log)
  evaluate_duration(model, embeddings, frames)    both, plus accuracy and mean frame error
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch

from amd_core.errors import InvalidInputError

# Probabilities are floored here so that one impossible answer gives a large, finite loss.
_EPS = 1e-12


def _as_arrays(probabilities, targets) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(probabilities, torch.Tensor):
        probabilities = probabilities.detach().cpu().double().numpy()
    if isinstance(targets, torch.Tensor):
        targets = targets.detach().cpu().numpy()
    p = np.asarray(probabilities, dtype=np.float64)
    y = np.asarray(targets)
    if p.ndim != 2 or y.shape != (p.shape[0],):
        raise InvalidInputError(
            f"probabilities must be (N, K) and targets (N,), got {p.shape} and {y.shape}")
    if p.shape[0] == 0:
        raise InvalidInputError("no samples to score")
    if not np.issubdtype(y.dtype, np.integer) or y.min() < 0 or y.max() >= p.shape[1]:
        raise InvalidInputError(f"targets must be class indices in 0..{p.shape[1] - 1}")
    return p, y.astype(np.int64)


def brier_score(probabilities, targets) -> float:
    p, y = _as_arrays(probabilities, targets)
    onehot = np.zeros_like(p)
    onehot[np.arange(len(y)), y] = 1.0
    return float(((p - onehot) ** 2).sum(1).mean())


def cross_entropy(probabilities, targets) -> float:
    p, y = _as_arrays(probabilities, targets)
    return float(-np.log(np.maximum(p[np.arange(len(y)), y], _EPS)).mean())


@dataclass(frozen=True)
class DurationMetrics:
    brier: float
    cross_entropy: float
    accuracy: float            # share of prompts whose most probable class is the true one
    mean_abs_frames: float     # mean |predicted mode - true length| in frames
    samples: int

    def to_dict(self) -> dict:
        return asdict(self)


def evaluate_duration(model, embeddings: torch.Tensor, frames) -> DurationMetrics:
    """Scores of `model` (a DurationPredictor) on embeddings (N, D) with true lengths (N,)."""
    from amd_core.duration.model import CLASS_FRAMES, frames_to_class

    frames = np.asarray(frames.cpu() if isinstance(frames, torch.Tensor) else frames, dtype=np.int64)
    probs = model.probabilities(torch.as_tensor(embeddings)).double().cpu().numpy()
    targets = np.asarray(frames_to_class(frames))
    predicted = CLASS_FRAMES[probs.argmax(-1)]
    return DurationMetrics(
        brier=brier_score(probs, targets),
        cross_entropy=cross_entropy(probs, targets),
        accuracy=float((probs.argmax(-1) == targets).mean()),
        mean_abs_frames=float(np.abs(predicted - frames).mean()),
        samples=int(len(frames)),
    )
