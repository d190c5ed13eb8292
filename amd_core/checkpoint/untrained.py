"""A freshly initialised checkpoint of the real architecture, for tests and for the studio
while no trained model exists. Its motion is noise-like; its config says it is untrained."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from amd_core.checkpoint.config import CheckpointConfig
from amd_core.checkpoint.store import save_checkpoint

UNTRAINED_DATA_ID = "untrained"


def create_untrained_checkpoint(
    folder: str | Path,
    preset: str = "default_small",
    text_encoder: dict | str = "minilm",
    *,
    seed: int = 0,
    normalizer=None,
    **denoiser_overrides,
) -> CheckpointConfig:
    """Write a checkpoint with seeded random weights of `preset` (see DenoiserConfig.PRESETS).

    The normaliser is the identity (mean 0, std 1) unless one is given, e.g. a dataset's.
    """
    from amd_core.duration import DurationPredictor, DurationPredictorConfig
    from amd_core.features import FEATURE_DIM
    from amd_core.model import AmdDenoiser, DenoiserConfig
    from amd_core.normalizer import Normalizer
    from amd_core.text import text_encoder_dim

    spec = {"id": text_encoder} if isinstance(text_encoder, str) else dict(text_encoder)
    text_dim = text_encoder_dim(spec)
    config = DenoiserConfig.preset(preset, text_dim=text_dim, **denoiser_overrides)
    if normalizer is None:
        normalizer = Normalizer(np.zeros(FEATURE_DIM, np.float32), np.ones(FEATURE_DIM, np.float32))
    # A private random stream: the same seed gives the same weights and leaves the caller's alone.
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        denoiser = AmdDenoiser(config)
        duration = DurationPredictor(DurationPredictorConfig(input_dim=text_dim))
    return save_checkpoint(
        folder,
        denoiser=denoiser,
        duration_predictor=duration,
        normalizer=normalizer,
        text_encoder=spec,
        data_id=UNTRAINED_DATA_ID,
        licence="none: freshly initialised weights, trained on no data",
        step=0,
        metrics={},
        max_frames=config.max_frames,
    )
