"""Training settings: one frozen dataclass, read from and written to JSON.

The model's architecture is named by a preset of `amd_core.model` (or given as a dict of its
fields); everything else here is about the optimisation, the sampling of batches and the
schedule of validation and checkpoints.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from amd_core.errors import FileFormatError, InvalidInputError


LR_SCHEDULES = ("constant", "cosine")


@dataclass(frozen=True)
class DurationTrainingConfig:
    """How the duration predictor is fitted on (prompt embedding, length) pairs."""

    batch_size: int = 128
    learning_rate: float = 1e-3
    weight_decay: float = 1e-2
    max_epochs: int = 300
    patience: int = 20


@dataclass(frozen=True)
class TrainingConfig:
    model: str | dict[str, Any] = "default_small"
    text_encoder: str = "minilm"
    steps: int = 10_000
    batch_size: int = 32
    learning_rate: float = 1e-4
    weight_decay: float = 0.01
    warmup_steps: int = 200
    # After the warm-up: "constant" (the paper's fixed rate) or "cosine", which anneals to
    # learning_rate * final_lr_fraction at the last step; a fine-tuning that starts where a
    # constant rate has levelled off goes on falling only once the rate comes down.
    lr_schedule: str = "constant"
    final_lr_fraction: float = 0.1
    grad_clip: float = 1.0
    # EMA of the weights is exported; 0 disables it.
    ema_decay: float = 0.999
    # Share of samples drawn from the pairs file (autoregressive, with a past condition).
    pair_fraction: float = 0.5
    # Lift of rare actions in sampling (amd_core.training.batches.balance_weights): 0 uniform,
    # 1 every action drawn equally often.
    action_balance: float = 0.0
    min_frames: int = 40
    max_frames: int = 196
    # Share of samples that are music segments (needs `amd data music` and a model with
    # music_dim > 0); of those, the share without text ("music only").
    music_fraction: float = 0.0
    music_only_fraction: float = 0.5
    # The music layer's learning rate as a multiple of learning_rate: a zero-initialised layer
    # added to a trained model has far to go in a short fine-tuning.
    music_lr_scale: float = 1.0
    # Start from the denoiser weights of a checkpoint folder or of a training run's state
    # (fine-tuning); layers the source lacks (e.g. the music layer) keep their initial values.
    init_from: str | None = None
    seed: int = 0
    bf16: bool = False
    log_every: int = 10
    val_every: int = 500
    val_batches: int = 8
    checkpoint_every: int = 500
    # Weights of the loss terms (amd_core.diffusion.losses.LossWeights) that differ from 1, e.g.
    # {"foot_skate": 1.0}: the paper's terms all weigh 1 and foot_skate is off by default.
    loss_weights: dict[str, float] = field(default_factory=dict)
    # Sampling defaults written into the exported checkpoint's "diffusion" settings (with the
    # schedule), e.g. {"guidance": 2.5, "guidance_mode": "keep_past", "seam": "inertialize"}.
    sampling: dict[str, Any] = field(default_factory=dict)
    duration: DurationTrainingConfig = field(default_factory=DurationTrainingConfig)

    def __post_init__(self) -> None:
        positive = ("steps", "batch_size", "log_every", "val_every", "val_batches", "checkpoint_every")
        for name in positive:
            if int(getattr(self, name)) <= 0:
                raise InvalidInputError(f"training config: {name} must be positive, got {getattr(self, name)}")
        if not 0.0 <= self.pair_fraction <= 1.0:
            raise InvalidInputError(
                f"training config: pair_fraction must lie in 0..1, got {self.pair_fraction}"
            )
        if not 0.0 <= self.action_balance <= 1.0:
            raise InvalidInputError(
                f"training config: action_balance must lie in 0..1, got {self.action_balance}")
        for name in ("music_fraction", "music_only_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise InvalidInputError(f"training config: {name} must lie in 0..1, got {getattr(self, name)}")
        if self.music_lr_scale <= 0:
            raise InvalidInputError(f"training config: music_lr_scale must be positive, got {self.music_lr_scale}")
        if not 0.0 <= self.ema_decay < 1.0:
            raise InvalidInputError(f"training config: ema_decay must lie in [0, 1), got {self.ema_decay}")
        if self.lr_schedule not in LR_SCHEDULES:
            raise InvalidInputError(
                f"training config: lr_schedule must be one of {list(LR_SCHEDULES)}, got {self.lr_schedule!r}")
        if not 0.0 <= self.final_lr_fraction <= 1.0:
            raise InvalidInputError(
                f"training config: final_lr_fraction must lie in 0..1, got {self.final_lr_fraction}")
        if self.learning_rate <= 0:
            raise InvalidInputError(f"training config: learning_rate must be positive, got {self.learning_rate}")
        if not isinstance(self.loss_weights, dict):
            raise InvalidInputError(f"training config: loss_weights must be an object of term weights, got {self.loss_weights!r}")
        from amd_core.diffusion.losses import LossWeights

        LossWeights.from_dict(self.loss_weights)  # unknown terms or negative weights fail here, not at step 1
        from amd_core.generation.generator import SAMPLING_SETTINGS

        unknown_sampling = sorted(set(self.sampling) - set(SAMPLING_SETTINGS))
        if unknown_sampling:
            raise InvalidInputError(
                f"training config: unknown sampling setting(s) {unknown_sampling}; known are {list(SAMPLING_SETTINGS)}")
        if not 1 <= self.min_frames <= self.max_frames:
            raise InvalidInputError(
                f"training config: need 1 <= min_frames <= max_frames, got {self.min_frames}..{self.max_frames}"
            )

    def replace(self, **changes: Any) -> "TrainingConfig":
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any], source: str = "training config") -> "TrainingConfig":
        values = dict(values)
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise FileFormatError(
                source, f"unknown training setting(s) {unknown}; known settings are {sorted(known)}"
            )
        duration = values.pop("duration", {})
        if isinstance(duration, dict):
            known_duration = {f.name for f in dataclasses.fields(DurationTrainingConfig)}
            bad = sorted(set(duration) - known_duration)
            if bad:
                raise FileFormatError(
                    source, f"unknown duration setting(s) {bad}; known are {sorted(known_duration)}"
                )
            duration = DurationTrainingConfig(**duration)
        try:
            return cls(duration=duration, **values)
        except TypeError as error:
            raise FileFormatError(source, f"bad training setting: {error}") from error

    @classmethod
    def from_json(cls, path: str | Path) -> "TrainingConfig":
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except OSError as error:
            raise FileFormatError(path, f"cannot read the training config ({error.strerror})") from error
        try:
            values = json.loads(text)
        except json.JSONDecodeError as error:
            raise FileFormatError(path, f"not valid JSON: {error.msg}", line=error.lineno) from error
        if not isinstance(values, dict):
            raise FileFormatError(path, "a training config must be a JSON object of settings")
        return cls.from_dict(values, source=str(path))

    def write_json(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=2) + "\n", encoding="utf-8")
