"""Compound motion (the paper's Table 5): AMD against the Joint, Interpolation and Fill baselines.

On held-out pairs of consecutive segments (the test split of the pairs file), each mode makes
both segments from their captions at the real lengths, as `amd_core.generation.baselines`
does, but for all pairs in batches (`generate_pairs`). Every segment is scored by the single-segment metrics against its own
caption (so 2 samples per pair), and each stitched two-segment motion by the seam metrics:
peak jerk around the seam against the same window of the real transition, foot skating and
ground penetration. The real pairs give the ground-truth row, computed the same way.

Joint makes both segments as one, so only pairs whose two lengths fit the model together
(at most 196 frames) can be compared; longer pairs are left out, and the report says how many.
FID is measured against the statistics of the real segments of all held-out pairs.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
import torch

from amd_core.errors import InvalidInputError
from amd_core.evaluation.dataset import EvalPair
from amd_core.evaluation.metrics import GaussianStatistics, confidence_interval
from amd_core.evaluation.protocol import EmbeddingSpace, RowResult, Samples, per_label_top3, score_run
from amd_core.evaluation.sampling import Past, SamplingSettings, fill_seams, generate_segments
from amd_core.evaluation.seams import SEAM_WINDOW, SeamSummary, TwoSegmentMotion
from amd_core.features import LAYOUT, features_to_joints

MODES = ("amd", "joint", "interpolation", "fill")
MODE_NAMES = {"amd": "AMD", "joint": "Joint", "interpolation": "Interpolation", "fill": "Fill"}
SINGLE_METRICS = ("r_precision_top1", "r_precision_top2", "r_precision_top3", "fid", "mm_dist", "diversity")


@dataclass(frozen=True)
class CompoundSettings:
    repeats: int = 3
    pairs: int | None = None          # at most this many pairs (a seeded sample)
    seed: int = 0
    window: int = SEAM_WINDOW
    diversity_pairs: int = 300
    modes: tuple[str, ...] = MODES
    sampling: SamplingSettings = field(default_factory=SamplingSettings)

    def __post_init__(self) -> None:
        if self.repeats < 1:
            raise InvalidInputError(f"compound repeats must be at least 1, got {self.repeats}")
        unknown = set(self.modes) - set(MODES)
        if unknown:
            raise InvalidInputError(f"unknown compound modes {sorted(unknown)}; choose from {', '.join(MODES)}")


@dataclass(frozen=True)
class CompoundRow:
    """One row of the compound table: segment metrics and seam metrics."""

    single: RowResult
    seams: SeamSummary

    def to_dict(self) -> dict:
        return {"single": self.single.to_dict(), "seams": self.seams.to_dict()}


@dataclass(frozen=True)
class CompoundResult:
    rows: dict[str, CompoundRow]      # "truth" then the modes
    pairs_used: int
    pairs_left_out: int               # longer together than the model makes in one segment
    window_pairs: int                 # of the pairs used, how many are windows of one capture
    captured_seams: SeamSummary | None = None   # the real seams of those windows alone

    def to_dict(self) -> dict:
        return {"rows": {k: v.to_dict() for k, v in self.rows.items()}, "pairs_used": self.pairs_used,
                "pairs_left_out": self.pairs_left_out, "window_pairs": self.window_pairs,
                "captured_seams": None if self.captured_seams is None else self.captured_seams.to_dict()}


def usable_pairs(pairs: Sequence[EvalPair], max_frames: int) -> tuple[list[EvalPair], int]:
    """Pairs both of whose segments fit one segment of the model (Joint needs it); and how many are left out."""
    kept = [p for p in pairs if p.previous.frames + p.current.frames <= max_frames]
    return kept, len(pairs) - len(kept)


def two_segment_motion(first: np.ndarray, second: np.ndarray) -> TwoSegmentMotion:
    """Decode two consecutive feature segments as one motion (root path carried across the seam)."""
    features = np.concatenate([first, second]).astype(np.float32)
    return TwoSegmentMotion(features_to_joints(features), features[:, LAYOUT.foot_contact], seam=int(first.shape[0]))


def segment_samples(pairs: Sequence[EvalPair]) -> Samples:
    """Both segments of every pair as single-segment samples, one caption each (the first)."""
    captions, groups, motions, labels = [], [], [], []
    for index, pair in enumerate(pairs):
        for offset, segment in enumerate((pair.previous, pair.current)):
            captions.append(segment.captions[0])
            groups.append(2 * index + offset)
            motions.append(segment.features)
            labels.append(segment.label)
    return Samples(captions, np.asarray(groups), motions, labels)


def _captions(pairs: Sequence[EvalPair], rng: np.random.Generator) -> list[tuple[str, str]]:
    return [(p.previous.captions[int(rng.integers(len(p.previous.captions)))],
             p.current.captions[int(rng.integers(len(p.current.captions)))]) for p in pairs]


def generate_pairs(checkpoint, captions: Sequence[tuple[str, str]], lengths: Sequence[tuple[int, int]],
                   modes: Sequence[str], settings: SamplingSettings, generator: torch.Generator
                   ) -> dict[str, list[tuple[np.ndarray, np.ndarray]]]:
    """Both segments of every pair in each mode, batched; the modes of `amd_core.generation.baselines`.

    The first segments of AMD and the two independent segments of Interpolation and Fill are
    one set of generations, so the modes differ only in how they make what follows: the
    comparison is paired, and cheaper.
    """
    from amd_core.generation.baselines import blend_seam, joint_prompt, seam_half_window

    firsts = [c[0] for c in captions]
    seconds = [c[1] for c in captions]
    first = generate_segments(checkpoint, firsts, [n[0] for n in lengths], settings, generator)
    made: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    if "amd" in modes:
        past = [Past(caption, motion) for caption, motion in zip(firsts, first)]
        second = generate_segments(checkpoint, seconds, [n[1] for n in lengths], settings, generator, past=past)
        made["amd"] = list(zip(first, second))
    joint_captions = [joint_prompt(list(pair)) for pair in captions]
    if "joint" in modes:
        whole = generate_segments(checkpoint, joint_captions, [a + b for a, b in lengths], settings, generator)
        made["joint"] = [(motion[:a], motion[a:]) for motion, (a, b) in zip(whole, lengths)]
    if "interpolation" in modes or "fill" in modes:
        independent = list(zip(first, generate_segments(checkpoint, seconds, [n[1] for n in lengths], settings, generator)))
        if "interpolation" in modes:
            made["interpolation"] = [blend_seam(a, b, seam_half_window(len(a), len(b))) for a, b in independent]
        if "fill" in modes:
            made["fill"] = fill_seams(checkpoint, independent, joint_captions, settings, generator)
    return {mode: made[mode] for mode in modes}


def evaluate_compound(
    checkpoint,
    space: EmbeddingSpace,
    pairs: Sequence[EvalPair],
    settings: CompoundSettings,
    log: Callable[[str], None] | None = None,
) -> CompoundResult:
    """The compound table over the pairs that fit the model (see the module docstring)."""
    max_frames = min(checkpoint.model.config.max_frames, 196)
    # FID is measured against the segments of every held-out pair, the long ones included, so
    # the real row shows what leaving those out costs.
    reference = GaussianStatistics.of(space.motions([s.features for p in pairs for s in (p.previous, p.current)]))
    kept, left_out = usable_pairs(pairs, max_frames)
    if settings.pairs is not None and settings.pairs < len(kept):
        # A seeded sample in file order: the file lists all windows before all transitions.
        chosen = np.sort(np.random.default_rng([settings.seed, 5]).choice(len(kept), settings.pairs, replace=False))
        kept = [kept[i] for i in chosen]
    if 2 * len(kept) < 32:
        raise InvalidInputError(
            f"only {len(kept)} test pairs fit the model's {max_frames} frames together; R-precision needs "
            "at least 16 pairs: build the dataset with more test pairs")
    real = segment_samples(kept)
    names = ("truth", *settings.modes)
    runs = {name: {key: [] for key in SINGLE_METRICS} for name in names}
    ranks = {name: [] for name in names}
    motions = {name: [] for name in names}
    for run in range(settings.repeats):
        rng = np.random.default_rng([settings.seed, run, 3])
        captions = _captions(kept, rng)
        samples = Samples([c for pair in captions for c in pair], real.groups, real.motions, real.labels)
        made = {"truth": [(p.previous.features, p.current.features) for p in kept]}
        made |= generate_pairs(checkpoint, captions, [(p.previous.frames, p.current.frames) for p in kept],
                               settings.modes, settings.sampling, torch.Generator().manual_seed(settings.seed * 100_003 + run))
        if log is not None:
            log(f"compound run {run + 1}/{settings.repeats}: {', '.join(MODE_NAMES[m] for m in settings.modes)} generated")
        for name in names:
            flat = [segment for pair in made[name] for segment in pair]
            values, run_ranks = score_run(space, samples, flat, reference, np.random.default_rng([settings.seed, run, 4]),
                                          settings.diversity_pairs)
            for key in SINGLE_METRICS:
                runs[name][key].append(values[key])
            ranks[name].append(run_ranks)
            if name != "truth" or run == 0:   # the real pairs are the same in every run
                motions[name] += [two_segment_motion(a, b) for a, b in made[name]]
    rows = {}
    for name in names:
        metrics = {key: confidence_interval(values) for key, values in runs[name].items()}
        single = RowResult("Real motion" if name == "truth" else MODE_NAMES[name], metrics,
                           per_label_top3(real.labels, ranks[name]), runs[name])
        rows[name] = CompoundRow(single, SeamSummary.of(motions[name], settings.window))
    # Joined transitions are cross-faded by the dataset builder; windows of one capture are
    # seams no one made, the strictest reference.
    captured = [motions["truth"][i] for i, p in enumerate(kept) if p.kind == "window"]
    return CompoundResult(rows, len(kept), left_out, len(captured),
                          SeamSummary.of(captured, settings.window) if captured else None)
