"""The T2M evaluation protocol for single segments, for a checkpoint and for the ground truth.

One run draws, for every test clip and each of its captions, a motion window (clips longer
than 196 rows are cut at random) and generates a motion of the same length from the caption.
Both sets are embedded by the evaluator and scored the same way:

  R-precision  top 1/2/3 in batches of 32 (two captions of one clip never share a batch)
  FID          against reference statistics of the real test motions (a separate draw)
  MM distance  mean distance between each motion and its caption
  Diversity    300 random pairs of motions
MultiModality takes `mm_texts` captions, generates each `mm_repeats` times and averages the
distance of `mm_pairs` pairs of generations per caption. Runs are repeated (`repeats`, and
`mm_runs` for MultiModality) and each metric is reported with its 95% interval.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from amd_core.errors import InvalidInputError
from amd_core.evaluation.dataset import EvalClip, crop_window, encode_captions
from amd_core.evaluation.evaluator_model import Evaluator
from amd_core.evaluation.metrics import (
    DIVERSITY_PAIRS,
    GaussianStatistics,
    Interval,
    confidence_interval,
    diversity,
    frechet_distance_of,
    multimodal_distance,
    multimodality,
    r_precision,
)
from amd_core.evaluation.sampling import SamplingSettings, generate_segments
from amd_core.evaluation.train_evaluator import pad_motions
from amd_core.text.encoder import TextEncoder

METRICS = ("r_precision_top1", "r_precision_top2", "r_precision_top3", "fid", "mm_dist", "diversity", "multimodality")


@dataclass(frozen=True)
class ProtocolSettings:
    repeats: int = 20
    mm_runs: int = 5
    mm_texts: int = 10
    mm_repeats: int = 30
    mm_pairs: int = 10
    diversity_pairs: int = DIVERSITY_PAIRS
    seed: int = 0
    sampling: SamplingSettings = field(default_factory=SamplingSettings)

    def __post_init__(self) -> None:
        if self.repeats < 1 or self.mm_runs < 0:
            raise InvalidInputError(f"repeats must be >= 1 and mm_runs >= 0, got {self.repeats} and {self.mm_runs}")
        if self.mm_runs and self.mm_repeats < self.mm_pairs:
            raise InvalidInputError(
                f"MultiModality draws {self.mm_pairs} pairs from {self.mm_repeats} generations per text: "
                "mm_repeats must be at least mm_pairs")


@dataclass(frozen=True)
class Samples:
    """What one run scores: captions, their clip, and motions (raw features) of the same lengths."""

    captions: list[str]
    groups: np.ndarray            # (N,) index of the clip each sample comes from
    motions: list[np.ndarray]
    labels: list[str | None]

    @property
    def lengths(self) -> list[int]:
        return [m.shape[0] for m in self.motions]


@dataclass(frozen=True)
class RowResult:
    """One row of a metric table: each metric over the runs, and per-label top-3 R-precision."""

    name: str
    metrics: dict[str, Interval]
    per_label_top3: dict[str, float]
    runs: dict[str, list[float]]

    def to_dict(self) -> dict:
        return {"name": self.name, "metrics": {k: v.to_dict() for k, v in self.metrics.items()},
                "per_label_top3": self.per_label_top3, "runs": self.runs}


class EmbeddingSpace:
    """The evaluator with its text encoder: embeds captions (cached) and raw motions."""

    def __init__(self, evaluator: Evaluator, text_encoder: TextEncoder):
        if text_encoder.dim != evaluator.config.text_dim:
            raise InvalidInputError(
                f"the evaluator reads {evaluator.config.text_dim}-d {evaluator.config.text_encoder} embeddings, "
                f"the text encoder given makes {text_encoder.dim}-d ones")
        self.evaluator = evaluator
        self.text_encoder = text_encoder
        self._text: dict[str, np.ndarray] = {}

    def texts(self, captions: Sequence[str]) -> np.ndarray:
        missing = sorted(set(captions) - set(self._text))
        if missing:
            vectors = self.evaluator.embed_text(encode_captions(self.text_encoder, missing))
            self._text.update(zip(missing, vectors))
        return np.stack([self._text[c] for c in captions])

    def motions(self, motions: Sequence[np.ndarray]) -> np.ndarray:
        # Similar lengths together keep the padding, and so the work, small.
        order = np.argsort([m.shape[0] for m in motions], kind="stable")
        result = np.zeros((len(motions), self.evaluator.config.embedding_dim))
        for start in range(0, len(order), 128):
            rows = order[start : start + 128]
            batch, lengths = pad_motions([motions[i] for i in rows])
            result[rows] = self.evaluator.embed_motion(batch, lengths)
        return result


def draw_samples(clips: Sequence[EvalClip], rng: np.random.Generator, max_frames: int) -> Samples:
    """Every caption of every clip, each with its own random window of the clip."""
    captions, groups, motions, labels = [], [], [], []
    for index, clip in enumerate(clips):
        for caption in clip.captions:
            captions.append(caption)
            groups.append(index)
            motions.append(crop_window(clip.features, rng, max_frames))
            labels.append(clip.label)
    return Samples(captions, np.asarray(groups), motions, labels)


def reference_statistics(space: EmbeddingSpace, clips: Sequence[EvalClip], seed: int, max_frames: int) -> GaussianStatistics:
    """Statistics of the real test motions that every FID is measured against (its own draw of windows)."""
    rng = np.random.default_rng([seed, 7919])
    return GaussianStatistics.of(space.motions([crop_window(c.features, rng, max_frames) for c in clips for _ in c.captions]))


def score_run(space: EmbeddingSpace, samples: Samples, motions: Sequence[np.ndarray], reference: GaussianStatistics,
              rng: np.random.Generator, diversity_pairs: int) -> tuple[dict[str, float], np.ndarray]:
    """The metrics of one run, and each sample's retrieval rank (-1 when not in a batch)."""
    text = space.texts(samples.captions)
    motion = space.motions(motions)
    retrieval = r_precision(text, motion, rng, groups=samples.groups)
    values = {f"r_precision_top{k + 1}": float(retrieval.top_k[k]) for k in range(3)}
    values["fid"] = frechet_distance_of(GaussianStatistics.of(motion), reference)
    values["mm_dist"] = multimodal_distance(text, motion)
    values["diversity"] = diversity(motion, rng, min(diversity_pairs, len(motion)))
    return values, retrieval.ranks


def per_label_top3(labels: Sequence[str | None], ranks: Sequence[np.ndarray]) -> dict[str, float]:
    """Top-3 R-precision of each label over all runs' scored samples."""
    hits: dict[str, list[bool]] = {}
    for run in ranks:
        for label, rank in zip(labels, run):
            if label is not None and rank >= 0:
                hits.setdefault(label, []).append(bool(rank < 3))
    return {label: float(np.mean(values)) for label, values in sorted(hits.items())}


def _summarise(name: str, runs: dict[str, list[float]], labels, ranks) -> RowResult:
    metrics = {key: confidence_interval(values) for key, values in runs.items() if values}
    return RowResult(name, metrics, per_label_top3(labels, ranks), runs)


def evaluate_single_segments(
    checkpoint,
    space: EmbeddingSpace,
    clips: Sequence[EvalClip],
    settings: ProtocolSettings,
    name: str = "model",
    log: Callable[[str], None] | None = None,
) -> tuple[RowResult, RowResult]:
    """(ground truth row, model row) of the single-segment metric table."""
    max_frames = min(checkpoint.model.config.max_frames, 196)
    reference = reference_statistics(space, clips, settings.seed, max_frames)
    truth_runs: dict[str, list[float]] = {key: [] for key in METRICS}
    model_runs: dict[str, list[float]] = {key: [] for key in METRICS}
    truth_ranks, model_ranks = [], []
    samples = None
    for run in range(settings.repeats):
        rng = np.random.default_rng([settings.seed, run])
        samples = draw_samples(clips, rng, max_frames)
        generator = torch.Generator().manual_seed(settings.seed * 100_003 + run)
        generated = generate_segments(checkpoint, samples.captions, samples.lengths, settings.sampling, generator)
        # Each sample keeps its place, so the labels line up with the ranks of every run.
        truth, ranks = score_run(space, samples, samples.motions, reference, np.random.default_rng([settings.seed, run, 1]),
                                 settings.diversity_pairs)
        truth_ranks.append(ranks)
        scored, ranks = score_run(space, samples, generated, reference, np.random.default_rng([settings.seed, run, 1]),
                                  settings.diversity_pairs)
        model_ranks.append(ranks)
        for key in truth:
            truth_runs[key].append(truth[key])
            model_runs[key].append(scored[key])
        if log is not None:
            log(f"run {run + 1}/{settings.repeats}: " + ", ".join(f"{k} {v:.3f}" for k, v in scored.items()))
    for run in range(settings.mm_runs):
        rng = np.random.default_rng([settings.seed, run, 2])
        value = multimodality_run(checkpoint, space, clips, settings, rng, max_frames,
                                  torch.Generator().manual_seed(settings.seed * 7_919 + run))
        model_runs["multimodality"].append(value)
        if log is not None:
            log(f"multimodality run {run + 1}/{settings.mm_runs}: {value:.3f}")
    labels = samples.labels
    return _summarise("Real motion", truth_runs, labels, truth_ranks), _summarise(name, model_runs, labels, model_ranks)


def multimodality_run(checkpoint, space: EmbeddingSpace, clips: Sequence[EvalClip], settings: ProtocolSettings,
                      rng: np.random.Generator, max_frames: int, generator: torch.Generator) -> float:
    """MultiModality of one run: `mm_texts` captions of distinct clips, each generated `mm_repeats` times.

    Real motion has one take per caption, so its row has no MultiModality (as in T2M's tables).
    """
    chosen = rng.choice(len(clips), min(settings.mm_texts, len(clips)), replace=False)
    captions, lengths = [], []
    for index in chosen:
        clip = clips[index]
        captions += [clip.captions[int(rng.integers(len(clip.captions)))]] * settings.mm_repeats
        lengths += [min(clip.frames, max_frames)] * settings.mm_repeats
    generated = generate_segments(checkpoint, captions, lengths, settings.sampling, generator)
    embeddings = space.motions(generated).reshape(len(chosen), settings.mm_repeats, -1)
    return multimodality(embeddings, rng, settings.mm_pairs)
