"""The text-to-motion metrics of T2M (Guo et al. 2022), as MDM and the AMD paper report them.

All metrics work on embeddings of the evaluator (`amd_core.evaluation.evaluator_model`):
motion embeddings (N, D) and text embeddings (N, D), row i of both describing the same sample.

  frechet_distance(a, b)                  FID between two sets of embeddings
  r_precision(text, motion, rng)          top-1/2/3 retrieval accuracy in shuffled batches of 32
  multimodal_distance(text, motion)       mean distance between a motion and its own text
  diversity(motion, rng, pairs=300)       mean distance between 300 random pairs of motions
  multimodality(groups, rng, pairs=10)    mean distance between pairs of motions of one text
  confidence_interval(values)             mean and 95% half-width over repeated runs

Distances are Euclidean, as in T2M's `euclidean_distance_matrix`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import linalg

from amd_core.errors import InvalidInputError

R_PRECISION_BATCH = 32
R_PRECISION_TOP_K = 3
DIVERSITY_PAIRS = 300
MULTIMODALITY_PAIRS = 10


def _embeddings(name: str, array) -> np.ndarray:
    values = np.asarray(array, dtype=np.float64)
    if values.ndim != 2 or values.shape[0] == 0:
        raise InvalidInputError(f"{name} must be a non-empty (N, D) array of embeddings, got shape {values.shape}")
    if not np.isfinite(values).all():
        raise InvalidInputError(f"{name} contains NaN or infinite values: the motions or the evaluator are broken")
    return values


def _paired(text, motion) -> tuple[np.ndarray, np.ndarray]:
    text = _embeddings("text embeddings", text)
    motion = _embeddings("motion embeddings", motion)
    if text.shape != motion.shape:
        raise InvalidInputError(
            f"text and motion embeddings must pair row by row, got shapes {text.shape} and {motion.shape}")
    return text, motion


def euclidean_distance_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(N, M) distances between the rows of a (N, D) and b (M, D)."""
    squared = (a * a).sum(1)[:, None] - 2.0 * a @ b.T + (b * b).sum(1)[None, :]
    return np.sqrt(np.maximum(squared, 0.0))


@dataclass(frozen=True)
class GaussianStatistics:
    """Mean (D,) and covariance (D, D) of a set of embeddings."""

    mean: np.ndarray
    covariance: np.ndarray

    @classmethod
    def of(cls, embeddings) -> "GaussianStatistics":
        values = _embeddings("embeddings", embeddings)
        if values.shape[0] < 2:
            raise InvalidInputError("a covariance needs at least 2 embeddings; evaluate more samples")
        return cls(values.mean(0), np.cov(values, rowvar=False))


def frechet_distance_of(first: GaussianStatistics, second: GaussianStatistics) -> float:
    """||mu1 - mu2||^2 + Tr(S1 + S2 - 2 sqrt(S1 S2)), the Frechet distance of two Gaussians."""
    if first.mean.shape != second.mean.shape:
        raise InvalidInputError(
            f"cannot compare embeddings of {first.mean.shape[0]} and {second.mean.shape[0]} dimensions")
    diff = first.mean - second.mean
    root = linalg.sqrtm(first.covariance @ second.covariance)
    if not np.isfinite(root).all():
        # A singular product (fewer samples than dimensions): offset both as T2M's code does.
        offset = np.eye(first.covariance.shape[0]) * 1e-6
        root = linalg.sqrtm((first.covariance + offset) @ (second.covariance + offset))
    # sqrtm of a product of two PSD matrices is real up to rounding.
    root = np.real(root)
    value = diff @ diff + np.trace(first.covariance) + np.trace(second.covariance) - 2.0 * np.trace(root)
    # Rounding can push the distance of identical sets a hair below zero.
    return float(max(value, 0.0))


def frechet_distance(a, b) -> float:
    """FID between two sets of embeddings (N, D) and (M, D)."""
    return frechet_distance_of(GaussianStatistics.of(a), GaussianStatistics.of(b))


def retrieval_ranks(text: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """For each text of one batch, the rank (0 = nearest) of its own motion among the batch's."""
    distances = euclidean_distance_matrix(text, motion)
    own = np.diag(distances)[:, None]
    # Ties count against the text, so a collapsed evaluator cannot score well.
    return (distances < own).sum(1) + (distances == own).sum(1) - 1


@dataclass(frozen=True)
class RPrecision:
    """Top-1..k accuracies (k,) over the texts that fell in complete batches, and their ranks."""

    top_k: np.ndarray
    ranks: np.ndarray     # (N,) rank of each sample's own motion in its batch; -1 when left out
    batch_size: int


def _batches(count: int, batch_size: int, rng: np.random.Generator, groups: np.ndarray | None) -> list[np.ndarray]:
    """Complete batches of shuffled row indices; with `groups`, no two rows of a group share a batch."""
    order = rng.permutation(count)
    if groups is None:
        return [order[start : start + batch_size] for start in range(0, count - batch_size + 1, batch_size)]
    batches: list[list[int]] = []
    open_batches: list[tuple[list[int], set]] = []
    for row in order:
        group = groups[row]
        for rows, seen in open_batches:
            if group not in seen:
                rows.append(int(row))
                seen.add(group)
                if len(rows) == batch_size:
                    batches.append(rows)
                    open_batches.remove((rows, seen))
                break
        else:
            open_batches.append(([int(row)], {group}))
    return [np.array(rows) for rows in batches]


def r_precision(
    text,
    motion,
    rng: np.random.Generator,
    batch_size: int = R_PRECISION_BATCH,
    top_k: int = R_PRECISION_TOP_K,
    groups=None,
) -> RPrecision:
    """T2M's R-precision: shuffle, cut into batches of 32, rank each text's motion in its batch.

    Samples left over after the last complete batch are not scored (T2M drops the last batch).
    `groups` (N,) names the source of each sample: samples of one source (one clip under two
    of its captions) never share a batch, where one motion would compete with itself.
    """
    text, motion = _paired(text, motion)
    count = text.shape[0]
    if groups is not None:
        groups = np.asarray(groups)
        if groups.shape != (count,):
            raise InvalidInputError(f"groups must name the source of each of the {count} samples, got shape {groups.shape}")
    batches = _batches(count, batch_size, rng, groups)
    if not batches:
        sources = "" if groups is None else f" from distinct sources ({len(np.unique(groups))} here)"
        raise InvalidInputError(
            f"R-precision in batches of {batch_size} needs at least {batch_size} samples{sources}, got {count}: "
            "evaluate more clips")
    ranks = np.full(count, -1, dtype=np.int64)
    for rows in batches:
        ranks[rows] = retrieval_ranks(text[rows], motion[rows])
    scored = ranks[ranks >= 0]
    accuracy = np.array([(scored < k).mean() for k in range(1, top_k + 1)])
    return RPrecision(accuracy, ranks, batch_size)


def multimodal_distance(text, motion) -> float:
    """Mean distance between each motion and its own text (T2M's "matching score")."""
    text, motion = _paired(text, motion)
    return float(np.linalg.norm(text - motion, axis=1).mean())


def diversity(motion, rng: np.random.Generator, pairs: int = DIVERSITY_PAIRS) -> float:
    """Mean distance between `pairs` random pairs of motions (two index sets drawn without replacement)."""
    motion = _embeddings("motion embeddings", motion)
    if motion.shape[0] < pairs:
        raise InvalidInputError(
            f"diversity over {pairs} pairs needs at least {pairs} motions, got {motion.shape[0]}; "
            "evaluate more samples or lower the number of pairs")
    first = rng.choice(motion.shape[0], pairs, replace=False)
    second = rng.choice(motion.shape[0], pairs, replace=False)
    return float(np.linalg.norm(motion[first] - motion[second], axis=1).mean())


def multimodality(groups, rng: np.random.Generator, pairs: int = MULTIMODALITY_PAIRS) -> float:
    """Mean distance between `pairs` random pairs of generations of the same text.

    `groups` is (T, R, D): R repeated generations of each of T texts.
    """
    values = np.asarray(groups, dtype=np.float64)
    if values.ndim != 3 or values.shape[0] == 0:
        raise InvalidInputError(f"multimodality takes (texts, repeats, D) embeddings, got shape {values.shape}")
    if values.shape[1] < pairs:
        raise InvalidInputError(
            f"multimodality over {pairs} pairs needs at least {pairs} generations per text, got {values.shape[1]}")
    if not np.isfinite(values).all():
        raise InvalidInputError("multimodality embeddings contain NaN or infinite values")
    # One draw of repeat indices for all texts, as T2M's calculate_multimodality does.
    first = rng.choice(values.shape[1], pairs, replace=False)
    second = rng.choice(values.shape[1], pairs, replace=False)
    return float(np.linalg.norm(values[:, first] - values[:, second], axis=-1).mean())


@dataclass(frozen=True)
class Interval:
    """A metric over repeated runs: mean and the half-width of its 95% interval."""

    mean: float
    half_width: float
    runs: int

    def format(self, digits: int = 3) -> str:
        return f"{self.mean:.{digits}f} ± {self.half_width:.{digits}f}"

    def to_dict(self) -> dict:
        return {"mean": self.mean, "ci95": self.half_width, "runs": self.runs}


def confidence_interval(values) -> Interval:
    """Mean and the half-width of its 95% interval from Student's t with n - 1 degrees of freedom.

    T2M's get_metric_statistics uses 1.96 times the population std over sqrt(n), which is right
    for its 20 runs but far too narrow for the 3 to 5 runs a CPU can afford (t = 4.30 at n = 3);
    at n = 20 the two differ by 6%. One run has no interval (0).
    """
    from scipy.stats import t as student_t

    runs = np.asarray(values, dtype=np.float64).reshape(-1)
    if runs.size == 0:
        raise InvalidInputError("no runs to summarise")
    if runs.size == 1:
        return Interval(float(runs[0]), 0.0, 1)
    half = student_t.ppf(0.975, runs.size - 1) * runs.std(ddof=1) / np.sqrt(runs.size)
    return Interval(float(runs.mean()), float(half), int(runs.size))
