"""Prompt adherence: does the model do what a paraphrased prompt asks, alone and in a long timeline?

    prompts = load_prompts()                                   # {class: [prompt, ...]}
    result = evaluate_adherence(generator, prompts, AdherenceSettings(seeds=3))
    print(adherence_tables(result))

Every prompt of `adherence_prompts.json` (paraphrases written for this benchmark, none a
caption of the training data) names one action class of the kinematic probe
(`amd_core.evaluation.probe`). Two settings are judged by the probe:

  alone      each prompt generated as a first segment with `seeds` seeds;
  timeline   one long timeline (`timeline_segments` segments) ordered so that every class
             follows every other kind of action (travel, hand, bow), each segment judged in
             its own frame where the one before left off (`timeline_order`); `timelines`
             of them, each with its own order, seeds and turn of the paraphrases, since one
             timeline holds only two or three segments of most classes.

"Takes" measures how far two takes of the same prompt and past lie apart: the mean joint
distance between the two motions, frame by frame, after moving each frame's pelvis onto the
same spot on the floor (cm). A model whose takes lie a few centimetres apart gives the user
nothing to choose from. Two kinds are measured: two seeds drawn independently (alone), and
what *Regenerate* gives (`regenerated`): a new seed kept apart from the take already there
(the generator's `take_spread`), alone against the first seed and in the timeline against
each segment's take; the regenerated takes are judged by the probe too, since a take that
differs by no longer doing what was asked is no take.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from importlib import resources
from itertools import combinations
from pathlib import Path

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.evaluation.probe import (
    CLASSES,
    Measurements,
    THRESHOLDS,
    Thresholds,
    classify,
    grouped_accuracy,
    kind_of,
    measure,
)

PROMPTS_FILE = "adherence_prompts.json"
REGENERATE_SEED = 10_007  # added to a take's seed for its regenerated take
KINDS = ("travel", "hand", "bow")


def load_prompts(path: str | Path | None = None) -> dict[str, list[str]]:
    """{class: prompts} from `path`, or the package's own `adherence_prompts.json`."""
    if path is None:
        text = resources.files("amd_core.evaluation").joinpath(PROMPTS_FILE).read_text(encoding="utf-8")
    else:
        text = Path(path).read_text(encoding="utf-8")
    classes = json.loads(text)["classes"]
    unknown = sorted(set(classes) - set(CLASSES))
    if unknown:
        raise InvalidInputError(f"prompts for unknown action classes {unknown}; the probe knows {', '.join(CLASSES)}")
    return {label: list(classes[label]) for label in CLASSES if classes.get(label)}


@dataclass(frozen=True)
class AdherenceSettings:
    frames: int | None = 120          # feature rows per segment (None: the duration predictor's)
    seeds: int = 3                    # seeds per prompt when generated alone
    timeline_segments: int = 40
    timelines: int = 1                # timelines, each ordered and seeded differently
    timeline_takes: bool = True       # a regenerated take of every timeline segment (for the takes measure)
    regenerated: bool = True          # alone, a regenerated take of every prompt's first seed
    seed: int = 0
    parts: tuple[str, ...] = ("alone", "timeline")

    def __post_init__(self) -> None:
        if self.seeds < 1 or self.timeline_segments < 2 or self.timelines < 1:
            raise InvalidInputError(f"adherence needs seeds >= 1, timeline_segments >= 2 and timelines >= 1, got "
                                    f"{self.seeds}, {self.timeline_segments} and {self.timelines}")
        unknown = set(self.parts) - {"alone", "timeline"}
        if unknown:
            raise InvalidInputError(f"unknown adherence parts {sorted(unknown)}; choose alone and/or timeline")


def required_transitions(classes: Sequence[str]) -> set[tuple[str, str]]:
    """(kind before, class) for every class and every kind other than its own."""
    kinds = {kind_of(c) for c in classes}
    return {(kind, label) for label in classes for kind in kinds if kind != kind_of(label)}


def covered_transitions(order: Sequence[str]) -> set[tuple[str, str]]:
    return {(kind_of(a), b) for a, b in zip(order, order[1:]) if kind_of(a) != kind_of(b)}


def timeline_order(classes: Sequence[str], segments: int, seed: int = 0, beam: int = 64) -> list[str]:
    """Classes for a timeline of `segments` segments in which every class follows every other
    kind of action (as many of those transitions as the length allows; with the 14 classes,
    40 segments cover all 28), then as many distinct class-to-class transitions as possible,
    no class twice in a row, uses kept even.

    A beam search over orders, scored by the transitions covered so far and by whether the
    last class's kind still owes transitions; seeded, so the same arguments give the same order.
    """
    classes = list(classes)
    if len(classes) < 2:
        raise InvalidInputError("a timeline needs prompts of at least two action classes")
    required = required_transitions(classes)
    kinds = {c: kind_of(c) for c in classes}
    rng = np.random.default_rng(seed)

    def score(state) -> float:
        order, covered, pairs, uses = state
        owes = any((kinds[order[-1]], d) in required - covered for d in classes)
        counts = np.array(list(uses.values()))
        return 10.0 * len(covered) + 5.0 * owes + 0.2 * len(pairs) - 0.3 * float(counts.max() - counts.min())

    states = []
    for first in classes:
        uses = {c: 0 for c in classes}
        uses[first] = 1
        states.append(([first], frozenset(), frozenset(), uses))
    for _ in range(segments - 1):
        grown = []
        for order, covered, pairs, uses in states:
            last = order[-1]
            for c in classes:
                if c == last:
                    continue
                step = (kinds[last], c)
                more = uses.copy()
                more[c] += 1
                grown.append((order + [c], covered | {step} if step in required else covered, pairs | {(last, c)}, more))
        noise = rng.random(len(grown)) * 1e-3
        ranked = sorted(range(len(grown)), key=lambda i: -(score(grown[i]) + noise[i]))
        states = [grown[i] for i in ranked[:beam]]
    return max(states, key=lambda s: (len(s[1]), len(s[2]), -max(s[3].values())))[0]


@dataclass(frozen=True)
class Judgement:
    """One generated segment as the probe saw it."""

    prompt: str
    expected: str
    predicted: str
    seed: int
    measurements: Measurements

    @property
    def correct(self) -> bool:
        return self.predicted == self.expected

    def to_dict(self) -> dict:
        return {"prompt": self.prompt, "expected": self.expected, "predicted": self.predicted, "seed": self.seed,
                "measurements": self.measurements.to_dict()}

    @classmethod
    def from_dict(cls, data: dict) -> "Judgement":
        return cls(data["prompt"], data["expected"], data["predicted"], int(data["seed"]),
                   Measurements.from_dict(data["measurements"]))


@dataclass(frozen=True)
class AdherenceResult:
    settings: AdherenceSettings
    alone: list[Judgement] = field(default_factory=list)
    timeline: list[Judgement] = field(default_factory=list)
    takes_alone_cm: list[float] = field(default_factory=list)      # one per pair of seeds of a prompt
    takes_timeline_cm: list[float] = field(default_factory=list)   # one per timeline segment (regenerated)
    transitions_required: int = 0
    transitions_covered: int = 0
    info: dict = field(default_factory=dict)
    regenerated: list[Judgement] = field(default_factory=list)     # alone, one per prompt
    regenerated_timeline: list[Judgement] = field(default_factory=list)  # one per timeline segment
    takes_regenerated_cm: list[float] = field(default_factory=list)  # alone: regenerated vs first seed

    def to_dict(self) -> dict:
        return {"settings": asdict(self.settings), "info": self.info,
                "alone": [j.to_dict() for j in self.alone], "timeline": [j.to_dict() for j in self.timeline],
                "alone_by_class": per_class(self.alone), "timeline_by_class": per_class(self.timeline),
                "takes_alone_cm": self.takes_alone_cm, "takes_timeline_cm": self.takes_timeline_cm,
                "regenerated": [j.to_dict() for j in self.regenerated],
                "regenerated_timeline": [j.to_dict() for j in self.regenerated_timeline],
                "regenerated_by_class": per_class(self.regenerated + self.regenerated_timeline),
                "takes_regenerated_cm": self.takes_regenerated_cm,
                "transitions_required": self.transitions_required, "transitions_covered": self.transitions_covered}

    @classmethod
    def from_dict(cls, data: dict) -> "AdherenceResult":
        """What `to_dict` wrote (its per-class summaries are derived, so not read back)."""
        settings = data["settings"]
        judged = {name: [Judgement.from_dict(j) for j in data[name]]
                  for name in ("alone", "timeline", "regenerated", "regenerated_timeline")}
        return cls(AdherenceSettings(**(settings | {"parts": tuple(settings["parts"])})),
                   takes_alone_cm=list(data["takes_alone_cm"]), takes_timeline_cm=list(data["takes_timeline_cm"]),
                   takes_regenerated_cm=list(data["takes_regenerated_cm"]),
                   transitions_required=int(data["transitions_required"]),
                   transitions_covered=int(data["transitions_covered"]), info=dict(data["info"]), **judged)


def load_adherence_results(path: str | Path, model_hash: str) -> AdherenceResult:
    """The results `benchmarks/bench_adherence.py --json` saved, checked to be of the model
    with `model_hash` at its own sampling settings (a report shows what the studio does)."""
    path = Path(path)
    try:
        result = AdherenceResult.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise InvalidInputError(
            f"{path} is not a readable adherence result ({type(error).__name__}: {error}); write one with "
            "`benchmarks/bench_adherence.py --json FILE`") from None
    info = result.info
    if info.get("model_hash") != model_hash:
        raise InvalidInputError(
            f"{path} holds the adherence of another model (content hash {str(info.get('model_hash'))[:12]}, "
            f"this one {model_hash[:12]}): run the benchmark again on this model")
    if info.get("overrides"):
        raise InvalidInputError(
            f"{path} was generated with settings other than the checkpoint's ({info['overrides']}): a report "
            "shows the model at its own settings; run the benchmark without them")
    return result


def per_class(judged: Sequence[Judgement]) -> dict[str, dict]:
    """{class: {"correct", "total", "accuracy", "predicted": {label: count}}} in `CLASSES` order."""
    table = {}
    for label in CLASSES:
        rows = [j for j in judged if j.expected == label]
        if rows:
            predicted: dict[str, int] = {}
            for j in rows:
                predicted[j.predicted] = predicted.get(j.predicted, 0) + 1
            correct = sum(j.correct for j in rows)
            table[label] = {"correct": correct, "total": len(rows), "accuracy": correct / len(rows),
                            "predicted": dict(sorted(predicted.items(), key=lambda kv: -kv[1]))}
    return table


def overall(judged: Sequence[Judgement]) -> float:
    return float(np.mean([j.correct for j in judged])) if judged else float("nan")


def take_distance_cm(first: np.ndarray, second: np.ndarray) -> float:
    """Mean joint distance (cm) of two motions (F, 22, 3), each frame's pelvis moved onto the same floor spot."""
    frames = min(len(first), len(second))
    a = np.asarray(first[:frames], dtype=np.float64).copy()
    b = np.asarray(second[:frames], dtype=np.float64).copy()
    for joints in (a, b):
        joints[..., [0, 2]] -= joints[:, :1, [0, 2]]
    return float(100.0 * np.linalg.norm(a - b, axis=-1).mean())


def _finish(generator, request, previous, index):
    from amd_core.generation.requests import SegmentResult

    result = None
    for item in generator.generate_segment(request, previous, index):
        if isinstance(item, SegmentResult):
            result = item
    return result


def _judge(prompt: str, expected: str, seed: int, joints: np.ndarray, thresholds: Thresholds) -> Judgement:
    measured = measure(joints)
    return Judgement(prompt, expected, classify(measured, thresholds), seed, measured)


def evaluate_adherence(
    generator,
    prompts: Mapping[str, Sequence[str]],
    settings: AdherenceSettings | None = None,
    thresholds: Thresholds | None = None,
    log: Callable[[str], None] | None = None,
) -> AdherenceResult:
    """Generate and judge the prompts alone and in one long timeline (see the module docstring)."""
    from amd_core.features import features_to_joints
    from amd_core.generation.requests import SegmentRequest

    settings = settings or AdherenceSettings()
    thresholds = thresholds or THRESHOLDS
    say = log or (lambda line: None)
    alone, takes_alone, timeline, takes_timeline = [], [], [], []
    regenerated, regenerated_timeline, takes_regenerated = [], [], []
    if "alone" in settings.parts:
        count = sum(len(v) for v in prompts.values())
        done = 0
        for label, texts in prompts.items():
            for prompt in texts:
                motions, first = [], None
                for k in range(settings.seeds):
                    seed = settings.seed + k
                    result = _finish(generator, SegmentRequest(prompt, settings.frames, seed), None, 0)
                    first = first or result
                    joints = features_to_joints(result.features)
                    motions.append(joints)
                    alone.append(_judge(prompt, label, seed, joints, thresholds))
                takes_alone += [take_distance_cm(a, b) for a, b in combinations(motions, 2)]
                if settings.regenerated:
                    seed = settings.seed + REGENERATE_SEED
                    again = _finish(generator, SegmentRequest(prompt, first.frames, seed, away_from=(first.features,)),
                                    None, 0)
                    joints = features_to_joints(again.features)
                    regenerated.append(_judge(prompt, label, seed, joints, thresholds))
                    takes_regenerated.append(take_distance_cm(motions[0], joints))
                done += 1
                say(f"alone {done}/{count} [{label}] {prompt!r}: "
                    + ", ".join(j.predicted for j in alone[-settings.seeds:]))
    required = covered = 0
    if "timeline" in settings.parts:
        required = len(required_transitions(list(prompts)))
        next_prompt = {label: 0 for label in prompts}  # carried over, so each timeline takes the next paraphrases
        runs = [_judge_timeline(generator, prompts, settings, thresholds, run, next_prompt, say)
                for run in range(settings.timelines)]
        covered = min(run.covered for run in runs)  # what every timeline covers
        for run in runs:
            timeline += run.judged
            takes_timeline += run.takes
            regenerated_timeline += run.regenerated
    info = {"steps": getattr(generator, "steps", None), "guidance": getattr(generator, "guidance", None),
            "past_guidance": getattr(generator, "past_guidance", None),
            "sampler": getattr(generator, "sampler", None), "prompts": sum(len(v) for v in prompts.values()),
            "thresholds": thresholds.to_dict()}
    return AdherenceResult(settings, alone, timeline, takes_alone, takes_timeline, required, covered, info,
                           regenerated, regenerated_timeline, takes_regenerated)


@dataclass(frozen=True)
class _TimelineRun:
    judged: list[Judgement]
    takes: list[float]              # one regenerated take's distance per segment
    regenerated: list[Judgement]
    covered: int                    # (kind before -> class) transitions its order covers


def _judge_timeline(generator, prompts, settings: AdherenceSettings, thresholds: Thresholds, run: int,
                    next_prompt: dict[str, int], say) -> _TimelineRun:
    """The `run`-th timeline, generated, regenerated segment by segment and judged."""
    from amd_core.features import features_to_joints
    from amd_core.generation.requests import SegmentRequest
    from amd_core.generation.stitching import stitch

    first_seed = settings.seed + run * settings.timeline_segments
    order = timeline_order(list(prompts), settings.timeline_segments, seed=settings.seed + run)
    covered = len(covered_transitions(order) & required_transitions(list(prompts)))
    results, timeline, takes_timeline, regenerated_timeline = [], [], [], []
    for index, label in enumerate(order):
        prompt = prompts[label][next_prompt[label] % len(prompts[label])]
        next_prompt[label] += 1
        seed = first_seed + index
        previous = results[-1] if results else None
        results.append(_finish(generator, SegmentRequest(prompt, settings.frames, seed), previous, index))
        if settings.timeline_takes:
            # Regenerate selected on this segment: a new seed, the same past, kept apart from its take.
            take = results[-1]
            other = _finish(generator, SegmentRequest(prompt, take.frames, seed + REGENERATE_SEED,
                                                      away_from=(take.features,)), previous, index)
            joints = features_to_joints(other.features)
            takes_timeline.append(take_distance_cm(features_to_joints(take.features), joints))
            regenerated_timeline.append(_judge(prompt, label, other.seed, joints, thresholds))
    stitched = stitch(results)
    for index, (label, result) in enumerate(zip(order, results)):
        joints = stitched.joints[stitched.segment_of_frame == index]
        timeline.append(_judge(result.prompt, label, result.seed, joints, thresholds))
        say(f"timeline {run + 1}, {index + 1}/{len(order)} [{label}] {result.prompt!r}: {timeline[-1].predicted}")
    return _TimelineRun(timeline, takes_timeline, regenerated_timeline, covered)


# -- tables ---------------------------------------------------------------------------------------


def _accuracy(correct: int, total: int) -> str:
    return f"{correct}/{total} ({correct / total:.0%})" if total else "–"


def _grouped(judged: Sequence[Judgement]) -> dict[str, tuple[int, int]]:
    groups = grouped_accuracy([j.expected for j in judged], [j.predicted for j in judged])
    groups.pop("action class")
    return groups


def adherence_summary(result: AdherenceResult) -> str:
    """One paragraph: what was generated and how it was judged."""
    s, info = result.settings, result.info
    frames = f"{s.frames} frames ({s.frames / 20:.1f} s)" if s.frames else "the predicted length"
    parts = []
    if result.alone:
        parts.append(f"each of the {info.get('prompts', '?')} prompts alone with {s.seeds} seed(s)")
    if result.timeline:
        runs = s.timelines
        each = len(result.timeline) // runs
        timelines = f"one {each}-segment timeline" if runs == 1 else f"{runs} timelines of {each} segments (each ordered and seeded apart)"
        parts.append(f"{timelines} in which every class follows every other kind "
                     f"of action ({result.transitions_covered} of the {result.transitions_required} "
                     f"kind-to-class transitions{' in each' if runs > 1 else ''})")
    return (f"Paraphrased prompts (`amd_core/evaluation/adherence_prompts.json`, none a training caption), "
            f"{' and '.join(parts)}; every segment {frames}, sampled with {info.get('steps')} steps of "
            f"`{info.get('sampler')}`, guidance {info.get('guidance')}"
            + (f" ({info['past_guidance']} after a segment)" if info.get("past_guidance") is not None else "")
            + ". Each segment is judged by the kinematic "
            "probe in its own starting frame. Takes: the mean joint distance of two takes of the same prompt "
            "and past, each frame's pelvis on the same spot: two seeds drawn independently, and what "
            "Regenerate gives (a new seed kept apart from the take there), alone and in the timeline.")


def takes_by_class(result: AdherenceResult) -> dict[str, tuple[float, float, float]]:
    """Per class, the mean take distance (cm): two seeds alone, a regenerated take alone, a
    regenerated take in the timeline (nan where none was measured).

    Alone, each prompt's seeds are judged in a row and give one take per pair of them, and one
    regenerated take against the first seed; in the timeline, each segment gives one
    regenerated take (when `timeline_takes` is on)."""
    pairs = math.comb(result.settings.seeds, 2)
    alone: dict[str, list[float]] = {}
    if pairs:
        for index, judged in enumerate(result.alone[::result.settings.seeds]):
            alone.setdefault(judged.expected, []).extend(result.takes_alone_cm[index * pairs:(index + 1) * pairs])
    again = _takes_of_class(result.regenerated, result.takes_regenerated_cm)
    timeline = _takes_of_class(result.timeline, result.takes_timeline_cm)
    return {label: (_mean_or_nan(alone.get(label, [])), _mean_or_nan(again.get(label, [])),
                    _mean_or_nan(timeline.get(label, [])))
            for label in {*alone, *again, *timeline}}


def _takes_of_class(judged: Sequence[Judgement], takes: Sequence[float]) -> dict[str, list[float]]:
    """One take distance per judged segment, grouped by the class it was asked for."""
    grouped: dict[str, list[float]] = {}
    for judgement, take in zip(judged, takes):
        grouped.setdefault(judgement.expected, []).append(take)
    return grouped


def _mean_or_nan(values: Sequence[float]) -> float:
    return float(np.mean(values)) if values else float("nan")


def adherence_tables(result: AdherenceResult) -> str:
    """Markdown: per class, alone and in the timeline, regenerated takes, the takes; the grouped
    accuracies; the summary."""
    alone, timeline = per_class(result.alone), per_class(result.timeline)
    again = per_class(result.regenerated + result.regenerated_timeline)
    takes = takes_by_class(result)
    header = ("| action class | alone | mostly judged (alone) | in the timeline | mostly judged (timeline) "
              "| regenerated | takes cm (seeds / regenerated alone / regenerated in timeline) |")
    lines = [header, "| --- | --- | --- | --- | --- | --- | --- |"]

    def top(row):
        if not row:
            return "–"
        return ", ".join(f"{label} {count}" for label, count in list(row["predicted"].items())[:3])

    def count(row):
        return _accuracy(row["correct"], row["total"]) if row else "–"

    for label in CLASSES:
        a, t = alone.get(label), timeline.get(label)
        if a is None and t is None:
            continue
        seeds, regenerated, in_timeline = takes.get(label, (float("nan"),) * 3)
        lines.append(f"| {label} | {count(a)} | {top(a)} | {count(t)} | {top(t)} | {count(again.get(label))} | "
                     f"{_cm(seeds)} / {_cm(regenerated)} / {_cm(in_timeline)} |")
    regenerated_all = result.regenerated + result.regenerated_timeline
    lines.append(f"| **all** | **{_accuracy(sum(j.correct for j in result.alone), len(result.alone))}** | | "
                 f"**{_accuracy(sum(j.correct for j in result.timeline), len(result.timeline))}** | | "
                 f"**{_accuracy(sum(j.correct for j in regenerated_all), len(regenerated_all))}** | |")
    ga, gt = _grouped(result.alone), _grouped(result.timeline)
    lines += ["", "| grouped | alone | in the timeline |", "| --- | --- | --- |"]
    for name in ga:
        lines.append(f"| {name} | {_accuracy(*ga[name])} | {_accuracy(*gt[name])} |")
    worst = [min((r["accuracy"] for r in table.values()), default=float("nan")) for table in (alone, timeline)]
    lines += ["", "| summary | alone | in the timeline |", "| --- | --- | --- |",
              f"| lowest class accuracy | {_pct(worst[0])} | {_pct(worst[1])} |",
              f"| takes: two seeds, same prompt and past (cm) | {_mean_cm(result.takes_alone_cm)} | |",
              f"| takes: Regenerate (a new seed kept apart from the take there, cm) | "
              f"{_mean_cm(result.takes_regenerated_cm)} | {_mean_cm(result.takes_timeline_cm)} |",
              f"| regenerated takes doing what was asked | "
              f"{_accuracy(sum(j.correct for j in result.regenerated), len(result.regenerated))} | "
              f"{_accuracy(sum(j.correct for j in result.regenerated_timeline), len(result.regenerated_timeline))} |"]
    if result.timeline:
        lines.append(f"| timeline: segments, (kind before -> class) transitions covered | | "
                     f"{len(result.timeline)}, {result.transitions_covered}/{result.transitions_required} |")
    return "\n".join(lines) + "\n"


def _pct(value: float) -> str:
    return "–" if not np.isfinite(value) else f"{value:.0%}"


def _cm(value: float) -> str:
    return "–" if not np.isfinite(value) else f"{value:.1f}"


def _mean_cm(values: Sequence[float]) -> str:
    if not values:
        return "–"
    values = np.asarray(values)
    return f"{values.mean():.1f} (min {values.min():.1f}, max {values.max():.1f})"
