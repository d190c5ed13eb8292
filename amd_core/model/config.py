"""`DenoiserConfig`: the architecture of the AMD denoiser, validated, JSON round-trippable.

    cfg = DenoiserConfig.preset("default_small")          # or "paper", "mdm_reference"
    cfg = DenoiserConfig.from_dict(json.load(f))           # unknown keys are an error
    json.dump(cfg.to_dict(), f)
    cfg = dataclasses.replace(cfg, text_dim=512)           # e.g. for the CLIP encoder

Sizes: `latent_dim` wide, `num_layers` pre-norm transformer layers of `num_heads` heads and
`ff_dim` hidden units. `max_frames` bounds the current segment, `max_past_frames` the past
condition (the last P frames of the previous segment). `text_mask_prob` is the paper's random
mask RM on the current text, `cond_drop_prob` the share of unconditional training samples that
classifier-free guidance needs.

Music: `music_dim` is the width of the per-frame music features a model takes (438 for the
paper's librosa features; 0, the default, for a text-only model, whose weights then hold no
music layer, so checkpoints saved before music existed load unchanged). `music_mask_prob` is
the share of training samples whose music is hidden, so one model also generates without it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, fields
from types import MappingProxyType
from typing import Any, Mapping

from amd_core.errors import InvalidInputError
from amd_core.motion_format import FEATURE_DIM, MAX_FRAMES

ACTIVATIONS = ("gelu", "relu", "silu")


@dataclass(frozen=True)
class DenoiserConfig:
    feature_dim: int = FEATURE_DIM
    text_dim: int = 384
    latent_dim: int = 256
    num_layers: int = 4
    num_heads: int = 4
    ff_dim: int = 1024
    dropout: float = 0.1
    activation: str = "gelu"
    max_frames: int = MAX_FRAMES
    max_past_frames: int = 40
    text_mask_prob: float = 0.1
    cond_drop_prob: float = 0.1
    music_dim: int = 0
    music_mask_prob: float = 0.1

    def __post_init__(self) -> None:
        for name in ("feature_dim", "text_dim", "latent_dim", "num_layers", "num_heads",
                     "ff_dim", "max_frames"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise InvalidInputError(f"DenoiserConfig.{name} must be a positive integer, got {value!r}")
        if not isinstance(self.max_past_frames, int) or self.max_past_frames < 0:
            raise InvalidInputError(
                f"DenoiserConfig.max_past_frames must be an integer >= 0, got {self.max_past_frames!r}")
        if self.latent_dim % self.num_heads:
            raise InvalidInputError(
                f"DenoiserConfig.num_heads={self.num_heads} does not divide latent_dim={self.latent_dim}; "
                f"pick a divisor such as {_divisors_near(self.latent_dim, self.num_heads)}")
        if not isinstance(self.music_dim, int) or isinstance(self.music_dim, bool) or self.music_dim < 0:
            raise InvalidInputError(
                f"DenoiserConfig.music_dim must be an integer >= 0 (0: no music, 438: librosa features), "
                f"got {self.music_dim!r}")
        for name in ("dropout", "text_mask_prob", "cond_drop_prob", "music_mask_prob"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not 0.0 <= value < 1.0:
                raise InvalidInputError(f"DenoiserConfig.{name} must be in [0, 1), got {value!r}")
        if self.activation not in ACTIVATIONS:
            raise InvalidInputError(
                f"DenoiserConfig.activation must be one of {ACTIVATIONS}, got {self.activation!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "DenoiserConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidInputError(
                f"DenoiserConfig: unknown keys {unknown}; the known keys are {sorted(known)}")
        return cls(**dict(data))

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> "DenoiserConfig":
        if name not in PRESETS:
            raise InvalidInputError(f"unknown denoiser preset {name!r}; choose one of {sorted(PRESETS)}")
        return dataclasses.replace(PRESETS[name], **overrides)


def _divisors_near(n: int, k: int) -> list[int]:
    divisors = [d for d in range(1, n + 1) if n % d == 0]
    return sorted(divisors, key=lambda d: abs(d - k))[:3]


PRESETS: Mapping[str, DenoiserConfig] = MappingProxyType({
    # Sized to train on a 2-core CPU within a session (about 3,500 bf16 steps an hour).
    "default_small": DenoiserConfig(latent_dim=256, num_layers=4, num_heads=4, ff_dim=1024),
    # The paper's sizes; its "6 heads" does not divide 512, so 8.
    "paper": DenoiserConfig(latent_dim=512, num_layers=6, num_heads=8, ff_dim=1024),
    # MDM's transformer (8 x 512, 4 heads, ff 1024): the speed reference of the benchmark.
    "mdm_reference": DenoiserConfig(latent_dim=512, num_layers=8, num_heads=4, ff_dim=1024),
})
