"""The T2M evaluation protocol for single segments, for a checkpoint and for the ground truth.

Each run splits the test clips into two disjoint halves at random (`split_halves`: by
captured clip, so a clip, its mirror image and its captioned spans stay together; every
content label divided evenly). For every clip of the scored half and each of its captions it
draws a motion window (clips longer than 196 rows are cut at random) and generates a motion of
the same length from the caption. Both sets are embedded by the evaluator and scored the same
way:

  R-precision  top 1/2/3 in batches of 32 (two captions of one clip never share a batch)
  FID          against reference statistics of the other half's real motions, so the real
               motion's own FID is a floor measured between two disjoint sets of real motion
               (against itself it would read 0), and the model's is comparable with it
  MM distance  mean distance between each motion and its caption
  Diversity    300 random pairs of motions
  probe        the kinematic probe's action class of each motion against its clip's
               (`amd_core.evaluation.probe`): per label, and whether the hand's side
               (left / right / both) and the gesture (wave / raise) come out right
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
from amd_core.data.mirror import MIRROR_PREFIX
from amd_core.evaluation.dataset import EvalClip, clip_label, crop_window, encode_captions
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
from amd_core.evaluation.probe import CLASSES, class_of_clip, grouped_accuracy, probe_features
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
class ProbeAccuracy:
    """How often the kinematic probe saw each motion's own action class, over all runs."""

    classes: dict[str, tuple[int, int]]     # true class -> (correct, total)
    groups: dict[str, tuple[int, int]]      # hand side, wave vs raise, kind, action class -> (correct, total)
    confusions: dict[str, dict[str, int]]   # true class -> {predicted: count}

    @classmethod
    def of(cls, truth: Sequence[str | None], predicted: Sequence[str]) -> "ProbeAccuracy":
        classes, confusions = {}, {}
        for label in CLASSES:
            rows = [p for t, p in zip(truth, predicted) if t == label]
            if rows:
                classes[label] = (sum(p == label for p in rows), len(rows))
                counts: dict[str, int] = {}
                for p in rows:
                    counts[p] = counts.get(p, 0) + 1
                confusions[label] = dict(sorted(counts.items(), key=lambda kv: -kv[1]))
        return cls(classes, grouped_accuracy(truth, predicted), confusions)

    def to_dict(self) -> dict:
        return {"classes": {k: list(v) for k, v in self.classes.items()},
                "groups": {k: list(v) for k, v in self.groups.items()}, "confusions": self.confusions}


@dataclass(frozen=True)
class RowResult:
    """One row of a metric table: each metric over the runs, per-label top-3 R-precision, and
    the kinematic probe's accuracy (None where it was not measured)."""

    name: str
    metrics: dict[str, Interval]
    per_label_top3: dict[str, float]
    runs: dict[str, list[float]]
    probe: ProbeAccuracy | None = None

    def to_dict(self) -> dict:
        return {"name": self.name, "metrics": {k: v.to_dict() for k, v in self.metrics.items()},
                "per_label_top3": self.per_label_top3, "runs": self.runs,
                "probe": None if self.probe is None else self.probe.to_dict()}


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


def reference_statistics(space: EmbeddingSpace, clips: Sequence[EvalClip], seed: int, max_frames: int,
                         run: int = 0) -> GaussianStatistics:
    """Statistics of real motions that FIDs are measured against (their own draw of windows)."""
    rng = np.random.default_rng([seed, 7919, run])
    return GaussianStatistics.of(space.motions([crop_window(c.features, rng, max_frames) for c in clips for _ in c.captions]))


def source_of(name: str) -> str:
    """The captured clip a motion comes from: a mirror image and a captioned span count as their clip."""
    base = name.split("@", 1)[0]
    return base[len(MIRROR_PREFIX):] if base.startswith(MIRROR_PREFIX) else base


def split_halves(clips: Sequence[EvalClip], rng: np.random.Generator) -> tuple[list[int], list[int]]:
    """Two disjoint halves of `clips` (indices): whole captured clips go to one half or the other
    (with their mirror images and spans), each content label's clips dealt out alternately in a
    random order, so both halves hold every action about equally often."""
    by_label: dict[str, dict[str, list[int]]] = {}
    for index, clip in enumerate(clips):
        source = source_of(clip.name)
        by_label.setdefault(clip_label(source) or "", {}).setdefault(source, []).append(index)
    halves: tuple[list[int], list[int]] = ([], [])
    extra = 0
    for label in sorted(by_label):
        sources = sorted(by_label[label])
        for rank, pick in enumerate(rng.permutation(len(sources))):
            halves[(rank + extra) % 2].extend(by_label[label][sources[pick]])
        extra += len(sources) % 2  # an odd label's extra clip goes to the halves in turn
    if not halves[0] or not halves[1]:
        raise InvalidInputError(
            f"the real-motion floor compares two disjoint halves of the test clips; {len(clips)} clip(s) from "
            f"{len({source_of(c.name) for c in clips})} captured clip(s) cannot be split: evaluate more clips")
    return sorted(halves[0]), sorted(halves[1])


class _ProbeCache:
    """Probe labels of real windows, which repeat from run to run."""

    def __init__(self):
        self._seen: dict[tuple, str] = {}

    def label(self, name: str, motion: np.ndarray) -> str:
        key = (name, motion.shape[0], motion[:, :4].tobytes())
        if key not in self._seen:
            self._seen[key] = probe_features(motion).label
        return self._seen[key]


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


def _summarise(name: str, runs: dict[str, list[float]], labels, ranks, probe: ProbeAccuracy | None = None) -> RowResult:
    metrics = {key: confidence_interval(values) for key, values in runs.items() if values}
    return RowResult(name, metrics, per_label_top3(labels, ranks), runs, probe)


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
    truth_runs: dict[str, list[float]] = {key: [] for key in METRICS}
    model_runs: dict[str, list[float]] = {key: [] for key in METRICS}
    labels: list[str | None] = []
    truth_ranks, model_ranks = [], []
    classes: list[str | None] = []
    truth_probe: list[str] = []
    model_probe: list[str] = []
    cache = _ProbeCache()
    for run in range(settings.repeats):
        scored, held = split_halves(clips, np.random.default_rng([settings.seed, run, 3]))
        half = [clips[i] for i in scored]
        reference = reference_statistics(space, [clips[i] for i in held], settings.seed, max_frames, run)
        rng = np.random.default_rng([settings.seed, run])
        samples = draw_samples(half, rng, max_frames)
        generator = torch.Generator().manual_seed(settings.seed * 100_003 + run)
        generated = generate_segments(checkpoint, samples.captions, samples.lengths, settings.sampling, generator)
        truth, ranks = score_run(space, samples, samples.motions, reference, np.random.default_rng([settings.seed, run, 1]),
                                 settings.diversity_pairs)
        truth_ranks.append(ranks)
        scored_values, ranks = score_run(space, samples, generated, reference,
                                         np.random.default_rng([settings.seed, run, 1]), settings.diversity_pairs)
        model_ranks.append(ranks)
        labels += samples.labels
        names = [half[g].name for g in samples.groups]
        classes += [class_of_clip(n) for n in names]
        truth_probe += [cache.label(n, m) for n, m in zip(names, samples.motions)]
        model_probe += [probe_features(m).label for m in generated]
        for key in truth:
            truth_runs[key].append(truth[key])
            model_runs[key].append(scored_values[key])
        if log is not None:
            log(f"run {run + 1}/{settings.repeats}: " + ", ".join(f"{k} {v:.3f}" for k, v in scored_values.items())
                + f" (real floor: FID {truth['fid']:.3f})")
    for run in range(settings.mm_runs):
        rng = np.random.default_rng([settings.seed, run, 2])
        value = multimodality_run(checkpoint, space, clips, settings, rng, max_frames,
                                  torch.Generator().manual_seed(settings.seed * 7_919 + run))
        model_runs["multimodality"].append(value)
        if log is not None:
            log(f"multimodality run {run + 1}/{settings.mm_runs}: {value:.3f}")
    # Each run scores its own half: the labels and ranks of all runs side by side.
    truth_ranks, model_ranks = [np.concatenate(truth_ranks)], [np.concatenate(model_ranks)]
    return (_summarise("Real motion", truth_runs, labels, truth_ranks, ProbeAccuracy.of(classes, truth_probe)),
            _summarise(name, model_runs, labels, model_ranks, ProbeAccuracy.of(classes, model_probe)))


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
