"""The evaluator: a text encoder and a motion encoder that map both into one 512-d space.

T2M's evaluator (Guo et al. 2022) plays this role for HumanML3D; this one is small enough to
train here in minutes and is trained the same way, contrastively, on the training split:

  text    frozen MiniLM sentence embedding (384) -> MLP -> 512, unit length
  motion  raw 263-d features -> the evaluator's own mean/std -> a linear layer over each patch
          of 4 frames -> residual 1-D convolutions -> masked mean and max -> 512, unit length

Embeddings have unit length, so the Euclidean distances of the metrics rank exactly as the
cosine similarities trained by InfoNCE. The evaluator normalises motion with statistics saved
beside its weights: generated motion of any checkpoint is judged on the same scale.

  evaluator = Evaluator(EvaluatorConfig(), mean, std)
  evaluator.embed_motion(features (B, F, 263) raw, lengths (B,)) -> (B, 512)
  evaluator.embed_text(sentence_embeddings (B, 384)) -> (B, 512)
  save_evaluator(evaluator, folder, card=...);  load_evaluator(folder)
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
import torch
from safetensors.torch import load_file, save_file
from torch import nn
from torch.nn import functional as F

from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.features import FEATURE_DIM

WEIGHTS_FILE = "model.safetensors"
CONFIG_FILE = "config.json"
FORMAT = "amd-evaluator"
FORMAT_VERSION = 1
PATCH = 4  # frames per patch of the motion encoder
MIN_FRAMES = 1


@dataclass(frozen=True)
class EvaluatorConfig:
    feature_dim: int = FEATURE_DIM
    text_dim: int = 384
    embedding_dim: int = 512
    hidden_dim: int = 192
    text_hidden_dim: int = 512
    conv_layers: int = 3
    dropout: float = 0.1
    text_encoder: str = "minilm"

    def __post_init__(self) -> None:
        for name in ("feature_dim", "text_dim", "embedding_dim", "hidden_dim", "text_hidden_dim", "conv_layers"):
            value = getattr(self, name)
            if not isinstance(value, int) or isinstance(value, bool) or value < 1:
                raise InvalidInputError(f"EvaluatorConfig.{name} must be a positive integer, got {value!r}")
        if not 0.0 <= self.dropout < 1.0:
            raise InvalidInputError(f"EvaluatorConfig.dropout must be in [0, 1), got {self.dropout!r}")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "EvaluatorConfig":
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InvalidInputError(f"EvaluatorConfig: unknown keys {unknown}; the known keys are {sorted(known)}")
        return cls(**dict(data))


class TextHead(nn.Module):
    """Sentence embedding -> evaluator space."""

    def __init__(self, config: EvaluatorConfig):
        super().__init__()
        self.net = nn.Sequential(
            nn.Linear(config.text_dim, config.text_hidden_dim), nn.GELU(), nn.Dropout(config.dropout),
            nn.Linear(config.text_hidden_dim, config.text_hidden_dim), nn.GELU(),
            nn.Linear(config.text_hidden_dim, config.embedding_dim),
        )

    def forward(self, sentence: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.net(sentence), dim=-1)


class MotionEncoder(nn.Module):
    """Normalised features (B, F, 263) with lengths (B,) -> evaluator space.

    Frames are taken four at a time (one linear layer over each 0.2 s patch, the padding of
    the last patch zero), then `conv_layers` residual 1-D convolutions run over the patches,
    pooled by masked mean and max. On a CPU this trains many times faster than a recurrent
    encoder of the same width. Padding is zeroed before every layer, so a motion's embedding
    does not depend on how much padding its batch carries.
    """

    def __init__(self, config: EvaluatorConfig):
        super().__init__()
        width = config.hidden_dim
        self.patch = nn.Linear(PATCH * config.feature_dim, width)
        self.blocks = nn.ModuleList(nn.Conv1d(width, width, 3, padding=1) for _ in range(config.conv_layers))
        self.norms = nn.ModuleList(nn.LayerNorm(width) for _ in range(config.conv_layers))
        self.dropout = nn.Dropout(config.dropout)
        self.output = nn.Sequential(nn.Linear(2 * width, width), nn.GELU(), nn.Linear(width, config.embedding_dim))

    def forward(self, motion: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        lengths = lengths.to(motion.device)
        batch, frames, channels = motion.shape
        valid_frames = torch.arange(frames, device=motion.device)[None] < lengths[:, None]
        motion = motion * valid_frames[..., None].to(motion.dtype)
        padded = -frames % PATCH
        if padded:
            motion = F.pad(motion, (0, 0, 0, padded))
        patches = motion.reshape(batch, -1, PATCH * channels)
        steps = torch.div(lengths + PATCH - 1, PATCH, rounding_mode="floor")
        valid = (torch.arange(patches.shape[1], device=motion.device)[None] < steps[:, None])[..., None]
        hidden = self.patch(patches) * valid                                           # (B, P, W)
        for block, norm in zip(self.blocks, self.norms):
            update = block(F.gelu(norm(hidden)).transpose(1, 2)).transpose(1, 2)
            hidden = (hidden + self.dropout(update)) * valid
        mean = hidden.sum(1) / steps[:, None].to(hidden.dtype)
        peak = hidden.masked_fill(~valid, float("-inf")).amax(1)
        return F.normalize(self.output(torch.cat([mean, peak], dim=-1)), dim=-1)


class Evaluator(nn.Module):
    """Both encoders and the motion statistics they were trained with."""

    def __init__(self, config: EvaluatorConfig, mean: np.ndarray | torch.Tensor, std: np.ndarray | torch.Tensor):
        super().__init__()
        self.config = config
        mean = torch.as_tensor(np.asarray(mean, dtype=np.float32))
        std = torch.as_tensor(np.asarray(std, dtype=np.float32))
        if mean.shape != (config.feature_dim,) or std.shape != (config.feature_dim,):
            raise InvalidInputError(
                f"the evaluator's mean and std must be ({config.feature_dim},), got {tuple(mean.shape)} and {tuple(std.shape)}")
        if not bool((std > 0).all()):
            raise InvalidInputError("the evaluator's std must be positive in every channel")
        self.register_buffer("mean", mean)
        self.register_buffer("std", std)
        # Learned InfoNCE temperature (as CLIP's), stored as log(1/tau).
        self.logit_scale = nn.Parameter(torch.tensor(float(np.log(1 / 0.07))))
        self.text_head = TextHead(config)
        self.motion_encoder = MotionEncoder(config)

    def encode_motion(self, features: torch.Tensor, lengths: torch.Tensor) -> torch.Tensor:
        """Raw (denormalised) features (B, F, 263), valid lengths (B,) -> (B, D) unit vectors."""
        if features.ndim != 3 or features.shape[-1] != self.config.feature_dim:
            raise InvalidInputError(
                f"the evaluator takes motion features (B, F, {self.config.feature_dim}), got {tuple(features.shape)}")
        lengths = torch.as_tensor(lengths, device=features.device).long().reshape(-1)
        if (lengths.shape[0] != features.shape[0] or bool((lengths < MIN_FRAMES).any())
                or bool((lengths > features.shape[1]).any())):
            raise InvalidInputError(
                f"lengths must give {MIN_FRAMES}..{features.shape[1]} valid frames for each of the "
                f"{features.shape[0]} motions, got {lengths.tolist()[:8]}")
        return self.motion_encoder((features - self.mean) / self.std, lengths)

    def encode_text(self, sentence_embeddings: torch.Tensor) -> torch.Tensor:
        if sentence_embeddings.ndim != 2 or sentence_embeddings.shape[-1] != self.config.text_dim:
            raise InvalidInputError(
                f"the evaluator takes {self.config.text_dim}-d {self.config.text_encoder} sentence embeddings, "
                f"got shape {tuple(sentence_embeddings.shape)}")
        return self.text_head(sentence_embeddings)

    @torch.no_grad()
    def embed_motion(self, features, lengths, batch_size: int = 256) -> np.ndarray:
        """Evaluation-mode motion embeddings as float64 numpy (N, D), in batches."""
        features = torch.as_tensor(np.asarray(features, dtype=np.float32) if not isinstance(features, torch.Tensor) else features)
        lengths = torch.as_tensor(lengths).long().reshape(-1)
        return self._embed(lambda rows: self.encode_motion(features[rows], lengths[rows]), features.shape[0], batch_size)

    @torch.no_grad()
    def embed_text(self, sentence_embeddings, batch_size: int = 1024) -> np.ndarray:
        sentences = torch.as_tensor(sentence_embeddings, dtype=torch.float32)
        return self._embed(lambda rows: self.encode_text(sentences[rows]), sentences.shape[0], batch_size)

    def _embed(self, encode, count: int, batch_size: int) -> np.ndarray:
        was_training = self.training
        self.eval()
        try:
            parts = [encode(torch.arange(start, min(start + batch_size, count)))
                     for start in range(0, count, batch_size)]
        finally:
            self.train(was_training)
        if not parts:
            return np.zeros((0, self.config.embedding_dim))
        return torch.cat(parts).double().cpu().numpy()


def info_nce(text: torch.Tensor, motion: torch.Tensor, logit_scale: torch.Tensor,
             same_text: torch.Tensor | None = None) -> torch.Tensor:
    """Symmetric InfoNCE over a batch of unit vectors; `same_text` (B, B) marks pairs that are not negatives.

    Captions of a small dataset repeat (one label, many clips): a clip whose caption says the
    same as the anchor's is no negative, so it is left out of the softmax (as TMR filters them).
    """
    logits = logit_scale.exp().clamp(max=100.0) * text @ motion.T
    if same_text is not None:
        eye = torch.eye(len(text), dtype=torch.bool, device=text.device)
        logits = logits.masked_fill(same_text & ~eye, float("-inf"))
    targets = torch.arange(len(text), device=text.device)
    return 0.5 * (F.cross_entropy(logits, targets) + F.cross_entropy(logits.T, targets))


# -- files -------------------------------------------------------------------------------------

def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def save_evaluator(evaluator: Evaluator, folder: str | Path, metadata: Mapping[str, Any] | None = None) -> Path:
    """Write `model.safetensors` and `config.json` (config, sha256 of the weights, metadata)."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    weights = folder / WEIGHTS_FILE
    state = {name: tensor.detach().cpu().contiguous() for name, tensor in evaluator.state_dict().items()}
    save_file(state, str(weights))
    config = {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "config": evaluator.config.to_dict(),
        "weights_sha256": _digest(weights),
        "metadata": dict(metadata or {}),
    }
    (folder / CONFIG_FILE).write_text(json.dumps(config, indent=2) + "\n")
    return folder


def read_evaluator_config(folder: str | Path) -> dict[str, Any]:
    path = Path(folder) / CONFIG_FILE
    if not path.is_file():
        raise CheckpointError(
            f"no evaluator at {Path(folder)}: {CONFIG_FILE} is missing; train one with "
            "`python -m amd_core.evaluation.train_evaluator --data DIR --out FOLDER`")
    try:
        config = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as error:
        raise CheckpointError(f"{path}: not valid JSON ({error}); restore the file or retrain the evaluator") from error
    if not isinstance(config, dict) or config.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not an evaluator config (its 'format' is not {FORMAT!r})")
    if config.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"{path}: evaluator format version {config.get('format_version')!r}, this version reads {FORMAT_VERSION}")
    return config


def load_evaluator(folder: str | Path) -> Evaluator:
    """The evaluator saved in `folder`, in evaluation mode; the weights' hash and shapes are checked."""
    folder = Path(folder)
    config = read_evaluator_config(folder)
    weights = folder / WEIGHTS_FILE
    if not weights.is_file():
        raise CheckpointError(f"{weights} is missing: copy the evaluator's weights beside its config.json")
    if _digest(weights) != config.get("weights_sha256"):
        raise CheckpointError(
            f"{weights} does not match the sha256 in {folder / CONFIG_FILE}: the file is damaged or from another evaluator")
    try:
        evaluator_config = EvaluatorConfig.from_dict(config["config"])
    except (KeyError, TypeError, InvalidInputError) as error:
        raise CheckpointError(f"{folder / CONFIG_FILE}: bad evaluator configuration ({error})") from error
    state = load_file(str(weights))
    evaluator = Evaluator(evaluator_config, state["mean"].numpy(), state["std"].numpy())
    expected = {name: tuple(t.shape) for name, t in evaluator.state_dict().items()}
    found = {name: tuple(t.shape) for name, t in state.items()}
    if expected != found:
        wrong = sorted(set(expected.items()) ^ set(found.items()))[:3]
        raise CheckpointError(f"{weights} does not fit its configuration (first differences: {wrong})")
    evaluator.load_state_dict(state)
    return evaluator.eval()
