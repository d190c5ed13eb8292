"""The duration predictor of the paper (Sec. 3.2, 4.2): how long a prompt's motion should last.

API:
  DurationPredictor(DurationPredictorConfig(input_dim=encoder.dim))   MLP -> 41 logits
  model.predict(embedding (D,)) -> DurationEstimate(frames, probabilities (41,), expected_frames)
  model.predict_batch(embeddings (N, D)) -> list[DurationEstimate]
  frames_to_class / class_to_frames / CLASS_FRAMES                    40, 44, ..., 200 frames
  train_duration_predictor(embeddings, frames, groups=, seed=) -> TrainedDurationPredictor
  cross_validate_duration(embeddings, frames, folds=4) -> CrossValidation
  brier_score / cross_entropy / evaluate_duration -> DurationMetrics
"""

from amd_core.duration.metrics import DurationMetrics, brier_score, cross_entropy, evaluate_duration
from amd_core.duration.model import (
    CLASS_FRAMES,
    DEFAULT_MAX_FRAMES,
    NUM_CLASSES,
    DurationEstimate,
    DurationPredictor,
    DurationPredictorConfig,
    class_to_frames,
    frames_to_class,
)
from amd_core.duration.train import (
    CrossValidation,
    TrainedDurationPredictor,
    cross_validate_duration,
    train_duration_predictor,
)

__all__ = [
    "CLASS_FRAMES",
    "CrossValidation",
    "DEFAULT_MAX_FRAMES",
    "DurationEstimate",
    "DurationMetrics",
    "DurationPredictor",
    "DurationPredictorConfig",
    "NUM_CLASSES",
    "TrainedDurationPredictor",
    "brier_score",
    "class_to_frames",
    "cross_entropy",
    "cross_validate_duration",
    "evaluate_duration",
    "frames_to_class",
    "train_duration_predictor",
]
