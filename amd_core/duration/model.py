"""The duration predictor (paper Sec. 3.2): prompt embedding -> distribution over 41 lengths.

Classes. Class c (0..40) stands for 10 + c units of 4 frames: 40, 44, ..., 200 frames
(2 s to 10 s at 20 fps). A length of F frames belongs to the class of the nearest unit,
halfway lengths rounding up (F = 42 -> 44 frames), and lengths outside 40..200 are clamped
to the first or last class (`frames_to_class`).

Inference. `predict` returns the **mode** (the most probable class) as `frames`: a length
the model actually considers likely, where the expectation of a two-peaked distribution
(a short and a long way of doing the same thing) can fall between both. The expectation is
returned as well (`expected_frames`), with the whole distribution for the studio to draw.
`frames` is clamped to `max_frames` (196, HumanML3D's longest clip, 9.8 s): the last class's
200 frames are more than a segment may hold.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import Any, Mapping

import numpy as np
import torch
from torch import nn

from amd_core.errors import InvalidInputError
from amd_core.motion_format import MAX_FRAMES

FRAMES_PER_UNIT = 4
MIN_UNITS = 10
MAX_UNITS = 50
NUM_CLASSES = MAX_UNITS - MIN_UNITS + 1  # 41
MIN_FRAMES = MIN_UNITS * FRAMES_PER_UNIT  # 40
DEFAULT_MAX_FRAMES = MAX_FRAMES
# The length each class stands for, in frames: 40, 44, ..., 200.
CLASS_FRAMES = np.arange(MIN_UNITS, MAX_UNITS + 1) * FRAMES_PER_UNIT


def frames_to_class(frames: np.ndarray | torch.Tensor | int) -> np.ndarray | torch.Tensor | int:
    """The class of each length: nearest unit of 4 frames (halves up), clamped to 0..40."""
    if isinstance(frames, torch.Tensor):
        units = torch.div(frames.long() + FRAMES_PER_UNIT // 2, FRAMES_PER_UNIT, rounding_mode="floor")
        return (units - MIN_UNITS).clamp(0, NUM_CLASSES - 1)
    units = (np.asarray(frames, dtype=np.int64) + FRAMES_PER_UNIT // 2) // FRAMES_PER_UNIT
    classes = np.clip(units - MIN_UNITS, 0, NUM_CLASSES - 1)
    return int(classes) if np.ndim(classes) == 0 else classes


def class_to_frames(classes: np.ndarray | torch.Tensor | int) -> np.ndarray | torch.Tensor | int:
    """The length in frames a class stands for."""
    return (classes + MIN_UNITS) * FRAMES_PER_UNIT


@dataclass(frozen=True)
class DurationPredictorConfig:
    input_dim: int = 384
    hidden_dim: int = 256
    num_layers: int = 2
    dropout: float = 0.1

    def __post_init__(self) -> None:
        for name in ("input_dim", "hidden_dim", "num_layers"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise InvalidInputError(
                    f"DurationPredictorConfig.{name} must be a positive integer, got {value!r}")
        if not 0.0 <= self.dropout < 1.0:
            raise InvalidInputError(f"DurationPredictorConfig.dropout must be in [0, 1), got {self.dropout!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "DurationPredictorConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidInputError(
                f"DurationPredictorConfig: unknown keys {unknown}; the known keys are {sorted(known)}")
        return cls(**dict(data))


@dataclass(frozen=True)
class DurationEstimate:
    """A predicted length: `frames` (the mode, clamped), the 41 class probabilities, the mean."""

    frames: int
    probabilities: np.ndarray
    expected_frames: float

    @property
    def seconds(self) -> float:
        return self.frames / 20.0


class DurationPredictor(nn.Module):
    """MLP: embedding (..., input_dim) -> 41 logits over lengths of 40..200 frames."""

    def __init__(self, config: DurationPredictorConfig):
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        width = config.input_dim
        for _ in range(config.num_layers):
            layers += [nn.Linear(width, config.hidden_dim), nn.GELU(), nn.Dropout(config.dropout)]
            width = config.hidden_dim
        layers.append(nn.Linear(width, NUM_CLASSES))
        self.net = nn.Sequential(*layers)

    def forward(self, embeddings: torch.Tensor) -> torch.Tensor:
        if embeddings.shape[-1] != self.config.input_dim:
            raise InvalidInputError(
                f"the duration predictor takes {self.config.input_dim}-d text embeddings, got "
                f"{embeddings.shape[-1]}-d: use the text encoder it was trained with")
        return self.net(embeddings)

    def probabilities(self, embeddings: torch.Tensor) -> torch.Tensor:
        """Class probabilities (..., 41), in evaluation mode (no dropout), without gradients."""
        was_training = self.training
        self.eval()
        try:
            with torch.no_grad():
                weight = next(self.parameters())
                return self(embeddings.to(weight.device, weight.dtype)).softmax(-1)
        finally:
            self.train(was_training)

    def predict(self, embedding: torch.Tensor, max_frames: int = DEFAULT_MAX_FRAMES) -> DurationEstimate:
        """The length of one prompt from its embedding (dim,)."""
        if embedding.dim() != 1:
            raise InvalidInputError(
                f"predict() takes one embedding of shape ({self.config.input_dim},), got "
                f"{tuple(embedding.shape)}: use predict_batch for several")
        return self.predict_batch(embedding[None], max_frames)[0]

    def predict_batch(self, embeddings: torch.Tensor, max_frames: int = DEFAULT_MAX_FRAMES) -> list[DurationEstimate]:
        if max_frames < MIN_FRAMES:
            raise InvalidInputError(f"max_frames must be at least {MIN_FRAMES}, got {max_frames}")
        probs = self.probabilities(embeddings).float().cpu().numpy()
        modes = CLASS_FRAMES[probs.argmax(-1)]
        expected = probs @ CLASS_FRAMES.astype(np.float64)
        return [
            DurationEstimate(int(min(mode, max_frames)), p, float(e))
            for mode, p, e in zip(modes, probs, expected)
        ]
