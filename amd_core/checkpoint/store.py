"""Saving and loading checkpoints: `model.safetensors` + `config.json`, never a pickle.

Tensor names in model.safetensors carry their module's prefix: `denoiser.` and `duration.`.
Saving writes the weights first and config.json last, each atomically, so a folder whose
config.json exists is complete. Loading checks, in order: config.json (format, version,
fields), the sha256 of every file it lists, that the modules built from the config expect
exactly the stored tensor names and shapes, that every weight is finite, and that the text
encoder, the denoiser and the duration predictor agree on the embedding size. Any failure is
a `CheckpointError` saying which file and what is wrong.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from amd_core.atomic_files import replace_atomically, write_text_atomically
from amd_core.checkpoint.config import (
    CONFIG_FILE,
    DEFAULT_DIFFUSION,
    WEIGHTS_FILE,
    CheckpointConfig,
)
from amd_core.checkpoint.files import (
    check_tensors,
    sha256_of,
    stored_shapes,
    verify_hash,
)
from amd_core.checkpoint.search import find_checkpoint
from amd_core.errors import AmdError, CheckpointError, InvalidInputError

DENOISER_PREFIX = "denoiser."
DURATION_PREFIX = "duration."
from amd_core.motion_format import FPS as SUPPORTED_FPS


def content_hash(config: CheckpointConfig) -> str:
    """sha256 of the canonical config.json content; it covers the weights through their hashes."""
    canonical = json.dumps(config.to_dict(), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class LoadedCheckpoint:
    config: CheckpointConfig
    denoiser: nn.Module
    duration_predictor: nn.Module | None
    text_encoder: Any  # TextEncoder, or None when loaded without one
    normalizer: Any    # amd_core.normalizer.Normalizer
    name: str
    content_hash: str
    path: Path
    caption_index: Any = None  # amd_core.text.familiarity.CaptionIndex of the training captions, if stored

    @property
    def model(self) -> nn.Module:
        """The denoiser, under the name the generator uses."""
        return self.denoiser


def _spec_of(text_encoder) -> dict:
    if isinstance(text_encoder, str):
        return {"id": text_encoder}
    if isinstance(text_encoder, dict):
        return dict(text_encoder)
    return dict(text_encoder.spec())


def _state(prefix: str, module: nn.Module) -> dict[str, torch.Tensor]:
    return {prefix + name: tensor.detach().to("cpu").contiguous().clone()
            for name, tensor in module.state_dict().items()}


def save_checkpoint(
    folder: str | Path,
    *,
    denoiser: nn.Module,
    normalizer,
    text_encoder,
    duration_predictor: nn.Module | None = None,
    data_id: str = "",
    licence: str = "",
    step: int = 0,
    metrics: dict[str, Any] | None = None,
    diffusion: dict[str, Any] | None = None,
    fps: int = SUPPORTED_FPS,
    max_frames: int = 196,
    caption_index=None,
) -> CheckpointConfig:
    """Write a checkpoint folder; `text_encoder` is an encoder, its spec dict, or its name."""
    from amd_core.text import text_encoder_dim

    folder = Path(folder)
    spec = _spec_of(text_encoder)
    text_dim = text_encoder_dim(spec)
    if denoiser.config.text_dim != text_dim:
        raise InvalidInputError(
            f"the denoiser takes {denoiser.config.text_dim}-d text embeddings but the "
            f"{spec['id']} encoder gives {text_dim}-d: build the denoiser with text_dim={text_dim}")
    if duration_predictor is not None and duration_predictor.config.input_dim != text_dim:
        raise InvalidInputError(
            f"the duration predictor takes {duration_predictor.config.input_dim}-d embeddings but the "
            f"{spec['id']} encoder gives {text_dim}-d: train it on this encoder's embeddings")
    tensors = _state(DENOISER_PREFIX, denoiser)
    if duration_predictor is not None:
        tensors |= _state(DURATION_PREFIX, duration_predictor)
    bad = [name for name, tensor in tensors.items() if tensor.is_floating_point() and not torch.isfinite(tensor).all()]
    if bad:
        raise InvalidInputError(f"refusing to save non-finite weights: {', '.join(bad[:4])}")

    from safetensors.torch import save_file

    weights = folder / WEIGHTS_FILE
    weights.parent.mkdir(parents=True, exist_ok=True)
    replace_atomically(weights, lambda path: save_file(tensors, path, metadata={"format": "pt"}))
    files = {WEIGHTS_FILE: {"sha256": sha256_of(weights), "bytes": weights.stat().st_size}}
    if caption_index is not None:
        from amd_core.text.familiarity import CAPTIONS_FILE

        caption_index.save(folder / CAPTIONS_FILE)
        files[CAPTIONS_FILE] = {"sha256": sha256_of(folder / CAPTIONS_FILE), "bytes": (folder / CAPTIONS_FILE).stat().st_size}
    config = CheckpointConfig(
        denoiser=denoiser.config.to_dict(),
        text_encoder=spec,
        mean=np.asarray(normalizer.mean, dtype=np.float32),
        std=np.asarray(normalizer.std, dtype=np.float32),
        duration_predictor=None if duration_predictor is None else duration_predictor.config.to_dict(),
        fps=int(fps),
        max_frames=int(max_frames),
        data_id=data_id,
        licence=licence,
        diffusion=dict(DEFAULT_DIFFUSION) | dict(diffusion or {}),
        step=int(step),
        metrics=dict(metrics or {}),
        files=files,
    )
    text = config.to_json()
    write_text_atomically(folder / CONFIG_FILE, text)
    return config


def read_verified_config(folder: str | Path) -> CheckpointConfig:
    """config.json of a checkpoint folder, after checking the hash of every file it lists."""
    folder = Path(folder)
    config = CheckpointConfig.read(folder / CONFIG_FILE)
    if WEIGHTS_FILE not in config.files:
        raise CheckpointError(f"{folder / CONFIG_FILE}: 'files' does not list {WEIGHTS_FILE}")
    for name, entry in config.files.items():
        verify_hash(folder, name, entry["sha256"])
    return config


def _build_modules(config: CheckpointConfig, source: Path):
    from amd_core.duration import DurationPredictor, DurationPredictorConfig
    from amd_core.model import AmdDenoiser, DenoiserConfig

    try:
        denoiser = AmdDenoiser(DenoiserConfig.from_dict(config.denoiser))
        duration = (None if config.duration_predictor is None
                    else DurationPredictor(DurationPredictorConfig.from_dict(config.duration_predictor)))
    except AmdError as error:
        raise CheckpointError(f"{source}: the architecture cannot be built: {error}") from error
    if duration is not None and duration.config.input_dim != denoiser.config.text_dim:
        raise CheckpointError(
            f"{source}: the duration predictor takes {duration.config.input_dim}-d embeddings, "
            f"the denoiser {denoiser.config.text_dim}-d; they must share the text encoder")
    if config.fps != SUPPORTED_FPS:
        raise CheckpointError(f"{source}: fps is {config.fps}; HumanML3D-format models run at {SUPPORTED_FPS}")
    if config.max_frames > denoiser.config.max_frames:
        raise CheckpointError(
            f"{source}: max_frames {config.max_frames} exceeds the denoiser's {denoiser.config.max_frames}")
    return denoiser, duration


def _expected_shapes(denoiser: nn.Module, duration: nn.Module | None) -> dict[str, tuple[int, ...]]:
    expected = {DENOISER_PREFIX + k: tuple(v.shape) for k, v in denoiser.state_dict().items()}
    if duration is not None:
        expected |= {DURATION_PREFIX + k: tuple(v.shape) for k, v in duration.state_dict().items()}
    return expected


def _load_into(module: nn.Module, prefix: str, tensors: dict[str, torch.Tensor]) -> None:
    module.load_state_dict({k[len(prefix):]: v for k, v in tensors.items() if k.startswith(prefix)}, strict=True)


def load_checkpoint(
    name_or_path: str | Path,
    device: str | torch.device = "cpu",
    *,
    text_encoder=None,
    load_text_encoder: bool = True,
) -> LoadedCheckpoint:
    """Load a checkpoint by name (see `find_checkpoint`) or folder path, fully verified.

    `text_encoder` may be an already loaded encoder to reuse (it must match the config's
    encoder); with `load_text_encoder=False` none is loaded (e.g. to train or inspect).
    """
    from amd_core.normalizer import Normalizer
    from amd_core.text import make_text_encoder

    folder = find_checkpoint(name_or_path)
    config = read_verified_config(folder)
    source = folder / CONFIG_FILE
    denoiser, duration = _build_modules(config, source)
    weights = folder / WEIGHTS_FILE
    check_tensors(weights, _expected_shapes(denoiser, duration), stored_shapes(weights))

    from safetensors.torch import load_file

    tensors = load_file(str(weights))
    bad = [n for n, t in tensors.items() if t.is_floating_point() and not torch.isfinite(t).all()]
    if bad:
        raise CheckpointError(f"{weights}: {len(bad)} tensors hold NaN or infinite values ({', '.join(bad[:4])}); "
                              "the model diverged in training: use an earlier checkpoint")
    _load_into(denoiser, DENOISER_PREFIX, tensors)
    denoiser.to(device).eval()
    if duration is not None:
        _load_into(duration, DURATION_PREFIX, tensors)
        duration.to(device).eval()
    try:
        normalizer = Normalizer(config.mean, config.std)
    except AmdError as error:
        raise CheckpointError(f"{source}: the normalizer is invalid: {error}") from error

    encoder = text_encoder
    if encoder is None and load_text_encoder:
        encoder = make_text_encoder(dict(config.text_encoder, device=str(device)))
    if encoder is not None:
        if encoder.id != config.text_encoder["id"]:
            raise CheckpointError(
                f"{source}: the model was trained with the {config.text_encoder['id']} text encoder, "
                f"not {encoder.id}: load that encoder")
        if encoder.dim != denoiser.config.text_dim:
            raise CheckpointError(
                f"{source}: the {encoder.id} encoder gives {encoder.dim}-d embeddings but the "
                f"denoiser takes {denoiser.config.text_dim}-d")
    caption_index = None
    from amd_core.text.familiarity import CAPTIONS_FILE, CaptionIndex

    if CAPTIONS_FILE in config.files:  # verified with the other files above
        caption_index = CaptionIndex.load(folder / CAPTIONS_FILE)
    return LoadedCheckpoint(config, denoiser, duration, encoder, normalizer,
                            name=folder.name, content_hash=content_hash(config), path=folder,
                            caption_index=caption_index)
