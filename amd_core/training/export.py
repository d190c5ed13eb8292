"""The end of a training run: fit the duration predictor, then write a checkpoint folder.

The duration predictor learns from the training split's (caption embedding, clip length)
pairs, reusing the embeddings cached for the denoiser, and is scored (Brier score and
cross-entropy) on the validation split. The checkpoint gets the averaged denoiser weights,
the dataset's normaliser, the text encoder's spec, the data id and licence, the step and the
losses, through `amd_core.checkpoint.save_checkpoint`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import torch

from amd_core.checkpoint import save_checkpoint
from amd_core.duration import evaluate_duration, train_duration_predictor
from amd_core.text.encoder import TextEncoder
from amd_core.text.familiarity import CaptionIndex
from amd_core.training.config import TrainingConfig
from amd_core.training.text_cache import TextEmbeddingTable

if TYPE_CHECKING:
    from amd_core.training.data_source import TrainingData
    from amd_core.training.trainer import TrainingSummary


def fit_duration_predictor(table: TextEmbeddingTable, data: "TrainingData", config: TrainingConfig):
    """The trained predictor and its validation scores (None when a split is too small)."""
    rows = table.row_index()
    captions, frames, groups = data.duration_pairs("train")
    if len(np.unique(groups)) < 10:
        return None, None  # too few clips to hold out a fold for early stopping
    settings = config.duration
    trained = train_duration_predictor(
        table.embeddings[[rows[c] for c in captions]], frames, groups=groups, seed=config.seed,
        lr=settings.learning_rate, weight_decay=settings.weight_decay, batch_size=settings.batch_size,
        max_epochs=settings.max_epochs, patience=settings.patience,
    )
    val_captions, val_frames, _ = data.duration_pairs("val")
    if not val_captions:
        return trained.model, trained.metrics.to_dict()
    metrics = evaluate_duration(trained.model, table.embeddings[[rows[c] for c in val_captions]], val_frames)
    return trained.model, metrics.to_dict()


def training_caption_index(table: TextEmbeddingTable, data: "TrainingData") -> CaptionIndex:
    """The training split's captions with the embeddings the model learnt them from."""
    rows = table.row_index()
    captions = sorted(data.train.captions())
    return CaptionIndex.build(captions, table.embeddings[[rows[c] for c in captions]].float().numpy())


def export_trained(
    out_dir: Path,
    model: torch.nn.Module,
    encoder: TextEncoder,
    table: TextEmbeddingTable,
    data: "TrainingData",
    config: TrainingConfig,
    summary: "TrainingSummary",
) -> tuple[Path, dict[str, Any] | None]:
    duration, duration_metrics = fit_duration_predictor(table, data, config)
    metrics: dict[str, Any] = {
        "train_loss": summary.train_loss,
        "val_loss": summary.val_loss,
        "loss_history": summary.history,
        "training": config.to_dict(),
    }
    if duration_metrics is not None:
        metrics["duration"] = duration_metrics
    save_checkpoint(
        out_dir,
        denoiser=model,
        normalizer=data.normalizer,
        text_encoder=encoder,
        duration_predictor=duration,
        data_id=data.data_id,
        licence=data.licence,
        step=summary.steps,
        metrics=metrics,
        max_frames=config.max_frames,
        diffusion=config.sampling or None,
        caption_index=training_caption_index(table, data),
    )
    return out_dir, duration_metrics
