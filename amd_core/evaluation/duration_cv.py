"""The duration predictor's density estimate, scored as in the paper (Sec. 4.2).

  cross_validated_duration(clips, text_encoder)   four-fold cross-validation over every clip
                                                   of the dataset (captions of one clip stay in
                                                   one fold): Brier score and cross-entropy
  shipped_duration_scores(checkpoint, clips)       the checkpoint's own predictor on the test split

Lengths are the clips' feature rows, capped at 196 (the longest a segment may be, as
generation cuts longer clips); a clip's every caption is one sample.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amd_core.duration import CrossValidation, DurationMetrics, cross_validate_duration, evaluate_duration
from amd_core.errors import InvalidInputError
from amd_core.evaluation.dataset import MAX_FRAMES, EvalClip, caption_table
from amd_core.text.encoder import TextEncoder

FOLDS = 4


@dataclass(frozen=True)
class DurationSamples:
    embeddings: np.ndarray    # (N, D)
    frames: np.ndarray        # (N,) int
    groups: np.ndarray        # (N,) clip index


def duration_samples(clips: Sequence[EvalClip], text_encoder: TextEncoder) -> DurationSamples:
    if not clips:
        raise InvalidInputError("no clips to score the duration predictor on")
    captions, sentences = caption_table(text_encoder, clips)
    rows = {caption: row for row, caption in enumerate(captions)}
    picked, frames, groups = [], [], []
    for index, clip in enumerate(clips):
        for caption in clip.captions:
            picked.append(rows[caption])
            frames.append(min(clip.frames, MAX_FRAMES))
            groups.append(index)
    return DurationSamples(sentences[picked].numpy(), np.asarray(frames, dtype=np.int64), np.asarray(groups))


def cross_validated_duration(clips: Sequence[EvalClip], text_encoder: TextEncoder, folds: int = FOLDS,
                             seed: int = 0, **train_options) -> CrossValidation:
    """Each fold held out once and scored by a predictor trained on the other three."""
    samples = duration_samples(clips, text_encoder)
    return cross_validate_duration(samples.embeddings, samples.frames, folds=folds, groups=samples.groups,
                                   seed=seed, **train_options)


def shipped_duration_scores(checkpoint, clips: Sequence[EvalClip]) -> DurationMetrics | None:
    """The checkpoint's own duration predictor on `clips` (None when it has none)."""
    if checkpoint.duration_predictor is None:
        return None
    samples = duration_samples(clips, checkpoint.text_encoder)
    return evaluate_duration(checkpoint.duration_predictor, samples.embeddings, samples.frames)
