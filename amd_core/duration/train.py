"""Training the duration predictor: cross-entropy over the 41 length classes (paper Eq. 2).

  train_duration_predictor(embeddings (N,D), frames (N,), seed=0, ...) -> TrainedDurationPredictor
      AdamW on a seeded split, early stopping on the validation cross-entropy (the best
      epoch's weights are kept), Brier score and cross-entropy of that split reported.
  cross_validate_duration(embeddings, frames, folds=4, ...) -> CrossValidation
      the paper's four-fold protocol: each fold held out once and scored by a model trained
      on the other three.

`groups` (N,) keeps rows of one group (the captions of one clip share its length) in the same
split or fold, so the validation prompts describe clips the model has not seen.
All randomness (split, initialisation, dropout, batches) comes from `seed`; the caller's
global torch random state is left as it was.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn

from amd_core.duration.metrics import DurationMetrics, evaluate_duration
from amd_core.duration.model import DurationPredictor, DurationPredictorConfig, frames_to_class
from amd_core.errors import InvalidInputError


@dataclass(frozen=True)
class TrainedDurationPredictor:
    model: DurationPredictor
    metrics: DurationMetrics          # on the validation split, best epoch
    best_epoch: int
    epochs_run: int
    history: list[dict] = field(default_factory=list)  # per epoch: train_loss, val_cross_entropy


@dataclass(frozen=True)
class CrossValidation:
    folds: list[DurationMetrics]

    def mean(self, name: str) -> float:
        return float(np.mean([getattr(m, name) for m in self.folds]))

    def std(self, name: str) -> float:
        return float(np.std([getattr(m, name) for m in self.folds]))

    def summary(self) -> dict:
        names = ("brier", "cross_entropy", "accuracy", "mean_abs_frames")
        return {n: {"mean": self.mean(n), "std": self.std(n)} for n in names} | {"folds": len(self.folds)}


def _check_inputs(embeddings, frames, groups) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
    x = torch.as_tensor(embeddings, dtype=torch.float32)
    y = np.asarray(frames.cpu() if isinstance(frames, torch.Tensor) else frames)
    if x.dim() != 2:
        raise InvalidInputError(f"embeddings must be (N, D), got shape {tuple(x.shape)}")
    if y.shape != (x.shape[0],):
        raise InvalidInputError(f"frames must hold one length per embedding ({x.shape[0]}), got shape {y.shape}")
    if not np.issubdtype(y.dtype, np.integer) or (y <= 0).any():
        raise InvalidInputError("frames must be positive integers (motion lengths in frames)")
    if not torch.isfinite(x).all():
        raise InvalidInputError("embeddings contain NaN or infinite values")
    g = np.arange(len(y)) if groups is None else np.asarray(groups)
    if g.shape != y.shape:
        raise InvalidInputError(f"groups must hold one id per embedding ({len(y)}), got shape {g.shape}")
    return x, y.astype(np.int64), g


def group_folds(groups: np.ndarray, folds: int, seed: int) -> list[np.ndarray]:
    """Row indices of `folds` disjoint folds; every group lies wholly in one fold."""
    unique = np.unique(groups)
    if len(unique) < folds:
        raise InvalidInputError(f"{len(unique)} groups cannot fill {folds} folds: give more data")
    order = np.random.default_rng(seed).permutation(unique)
    fold_of_group = {group: i % folds for i, group in enumerate(order)}
    fold = np.array([fold_of_group[g] for g in groups])
    return [np.flatnonzero(fold == i) for i in range(folds)]


def train_duration_predictor(
    embeddings,
    frames,
    *,
    groups=None,
    val_fraction: float = 0.1,
    seed: int = 0,
    config: DurationPredictorConfig | None = None,
    lr: float = 1e-3,
    weight_decay: float = 1e-2,
    batch_size: int = 128,
    max_epochs: int = 300,
    patience: int = 20,
    device: str | torch.device = "cpu",
) -> TrainedDurationPredictor:
    x, y, g = _check_inputs(embeddings, frames, groups)
    if not 0.0 < val_fraction < 1.0:
        raise InvalidInputError(f"val_fraction must be between 0 and 1, got {val_fraction}")
    folds = max(2, round(1.0 / val_fraction))
    parts = group_folds(g, folds, seed)
    val_rows = parts[0]
    train_rows = np.concatenate(parts[1:])
    return _fit(x, y, train_rows, val_rows, seed=seed, config=config, lr=lr,
                weight_decay=weight_decay, batch_size=batch_size, max_epochs=max_epochs,
                patience=patience, device=device)


def cross_validate_duration(
    embeddings, frames, *, folds: int = 4, groups=None, seed: int = 0, val_fraction: float = 0.1, **train_options
) -> CrossValidation:
    """Score on each of `folds` held-out folds; early stopping uses a split of the rest."""
    x, y, g = _check_inputs(embeddings, frames, groups)
    parts = group_folds(g, folds, seed)
    scores = []
    for index, test_rows in enumerate(parts):
        rest = np.concatenate([p for i, p in enumerate(parts) if i != index])
        trained = train_duration_predictor(
            x[rest], y[rest], groups=g[rest], val_fraction=val_fraction, seed=seed + index, **train_options)
        scores.append(evaluate_duration(trained.model, x[test_rows], y[test_rows]))
    return CrossValidation(scores)


def _fit(x, y, train_rows, val_rows, *, seed, config, lr, weight_decay, batch_size, max_epochs,
         patience, device) -> TrainedDurationPredictor:
    device = torch.device(device)
    config = config or DurationPredictorConfig(input_dim=int(x.shape[1]))
    if config.input_dim != x.shape[1]:
        raise InvalidInputError(
            f"the config's input_dim is {config.input_dim} but the embeddings are {x.shape[1]}-d")
    targets = torch.as_tensor(np.asarray(frames_to_class(y)), dtype=torch.long)
    x_train, t_train = x[train_rows].to(device), targets[train_rows].to(device)
    x_val, t_val = x[val_rows].to(device), targets[val_rows].to(device)
    loss_fn = nn.CrossEntropyLoss()
    history: list[dict] = []
    # A private random stream: the same seed trains the same model, whatever ran before.
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        model = DurationPredictor(config).to(device)
        optimiser = torch.optim.AdamW(model.parameters(), lr=lr, weight_decay=weight_decay)
        shuffle = torch.Generator().manual_seed(seed)
        best = (float("inf"), 0, {k: v.clone() for k, v in model.state_dict().items()})
        epoch = 0
        for epoch in range(1, max_epochs + 1):
            model.train()
            total = 0.0
            for rows in torch.randperm(len(x_train), generator=shuffle).split(batch_size):
                loss = loss_fn(model(x_train[rows]), t_train[rows])
                optimiser.zero_grad(set_to_none=True)
                loss.backward()
                optimiser.step()
                total += float(loss.detach()) * len(rows)
            model.eval()
            with torch.no_grad():
                val_loss = float(loss_fn(model(x_val), t_val))
            history.append({"epoch": epoch, "train_loss": total / len(x_train), "val_cross_entropy": val_loss})
            if val_loss < best[0]:
                best = (val_loss, epoch, {k: v.clone() for k, v in model.state_dict().items()})
            elif epoch - best[1] >= patience:
                break
    model.load_state_dict(best[2])
    model.eval()
    metrics = evaluate_duration(model, x[val_rows], y[val_rows])
    return TrainedDurationPredictor(model, metrics, best_epoch=best[1], epochs_run=epoch, history=history)
