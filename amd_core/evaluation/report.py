"""The evaluation report: markdown tables, PNG plots and the numbers as JSON.

    write_report(folder, EvaluationResults(...)) -> Path of README.md

Writes `README.md` (the tables), `results.json` (every number, per run), and the plots
`seam_jerk.png` (mean jerk around the seam for the real transitions and each mode),
`per_label_r_precision.png` (top-3 R-precision of each content label, real against
generated) and `compound_metrics.png` (FID and peak seam jerk of each mode with their 95%
intervals). Plots are drawn by matplotlib's Agg backend: no display is needed. The kinematic
probe's per-label accuracy of real and generated motion (`probe_table`) and the prompt
adherence benchmark (`amd_core.evaluation.adherence`) have tables of their own.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from amd_core.duration import CrossValidation, DurationMetrics
from amd_core.evaluation.compound import MODE_NAMES, CompoundResult
from amd_core.evaluation.metrics import Interval
from amd_core.evaluation.protocol import RowResult

if TYPE_CHECKING:
    from amd_core.evaluation.adherence import AdherenceResult

SINGLE_COLUMNS = (
    ("r_precision_top1", "R-prec. top 1 ↑"), ("r_precision_top2", "top 2 ↑"), ("r_precision_top3", "top 3 ↑"),
    ("fid", "FID ↓"), ("mm_dist", "MM dist. ↓"), ("diversity", "Diversity →"), ("multimodality", "MModality ↑"),
)


@dataclass(frozen=True)
class EvaluationResults:
    """Everything `amd eval` measured, with what it measured it on."""

    info: dict[str, Any]                          # model, data, evaluator, settings, seconds
    single: tuple[RowResult, RowResult] | None = None
    compound: CompoundResult | None = None
    duration_cv: CrossValidation | None = None
    duration_shipped: DurationMetrics | None = None
    evaluator_retrieval: dict | None = None
    notes: list[str] = field(default_factory=list)
    adherence: "AdherenceResult | None" = None

    def to_dict(self) -> dict:
        return {
            "info": self.info,
            "single": None if self.single is None else [row.to_dict() for row in self.single],
            "compound": None if self.compound is None else self.compound.to_dict(),
            "duration_cv": None if self.duration_cv is None else
            {"summary": self.duration_cv.summary(), "folds": [m.to_dict() for m in self.duration_cv.folds]},
            "duration_shipped": None if self.duration_shipped is None else self.duration_shipped.to_dict(),
            "evaluator_retrieval": self.evaluator_retrieval,
            "notes": self.notes,
            "adherence": None if self.adherence is None else self.adherence.to_dict(),
        }


def _cell(interval: Interval | None, digits: int = 3) -> str:
    if interval is None:
        return "–"
    # One run has no spread to report; "± 0.000" would claim a precision it does not have.
    return f"{interval.mean:.{digits}f}" if interval.runs == 1 else interval.format(digits)


def _runs(count: int) -> str:
    return f"{count} run" if count == 1 else f"{count} runs"


def markdown_table(header: list[str], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(header) + " |", "| " + " | ".join("---" for _ in header) + " |"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return "\n".join(lines) + "\n"


def single_table(rows: tuple[RowResult, ...]) -> str:
    header = ["Method", *(title for _, title in SINGLE_COLUMNS)]
    body = [[f"**{row.name}**" if i == 0 else row.name, *(_cell(row.metrics.get(key)) for key, _ in SINGLE_COLUMNS)]
            for i, row in enumerate(rows)]
    return markdown_table(header, body)


def _share(counts: tuple[int, int] | None) -> str:
    if not counts or not counts[1]:
        return "–"
    return f"{counts[0] / counts[1]:.0%} ({counts[1]})"


def probe_table(rows: tuple[RowResult, ...]) -> str:
    """Per action class, how often the kinematic probe saw the clip's own action in each row's
    motions, then the grouped distinctions (hand side, wave vs raise, kind, class)."""
    probed = [row for row in rows if row.probe is not None]
    if not probed:
        return ""
    header = ["Probe label", *(row.name for row in probed)]
    labels = [label for label in dict.fromkeys(k for row in probed for k in row.probe.classes)]
    body = [[label, *(_share(row.probe.classes.get(label)) for row in probed)] for label in labels]
    groups = list(dict.fromkeys(k for row in probed for k in row.probe.groups))
    body += [[f"**{group}**", *(_share(row.probe.groups.get(group)) for row in probed)] for group in groups]
    return markdown_table(header, body)


def compound_tables(result: CompoundResult) -> str:
    keys = ("r_precision_top1", "r_precision_top3", "fid", "mm_dist", "diversity")
    header = ["Method", "R-prec. top 1 ↑", "top 3 ↑", "FID ↓", "MM dist. ↓", "Diversity →"]
    single = [[row.single.name, *(_cell(row.single.metrics.get(k)) for k in keys)] for row in result.rows.values()]
    seam_header = ["Method", "peak jerk at seam (m/s³, 95% interval) →", "foot skating (share of contact frames) ↓",
                   "skating speed (m/s) ↓", "ground penetration (mean cm) ↓", "frames sinking > 2 cm ↓"]
    named = [(row.single.name, row.seams) for row in result.rows.values()]
    if result.captured_seams is not None:
        named.insert(1, (f"Real motion, captured windows only ({result.captured_seams.motions})", result.captured_seams))
    seams = [[name, f"{s.peak_jerk:.1f} ± {s.peak_jerk_ci95:.1f}", f"{s.skating_ratio:.3f}", f"{s.skating_speed:.3f}",
              f"{100 * s.penetration_mean:.2f}", f"{s.penetration_ratio:.3f}"] for name, s in named]
    return markdown_table(header, single) + "\n" + markdown_table(seam_header, seams)


def duration_table(cv: CrossValidation | None, shipped: DurationMetrics | None) -> str:
    header = ["Predictor", "Brier ↓", "cross-entropy ↓", "accuracy ↑", "mean abs. error (frames) ↓"]
    rows = []
    if cv is not None:
        summary = cv.summary()
        rows.append([f"4-fold cross-validation ({summary['folds']} folds, mean ± std)",
                     *(f"{summary[k]['mean']:.3f} ± {summary[k]['std']:.3f}"
                       for k in ("brier", "cross_entropy", "accuracy", "mean_abs_frames"))])
    if shipped is not None:
        rows.append([f"the checkpoint's predictor, test split ({shipped.samples} captions)",
                     f"{shipped.brier:.3f}", f"{shipped.cross_entropy:.3f}", f"{shipped.accuracy:.3f}",
                     f"{shipped.mean_abs_frames:.1f}"])
    return markdown_table(header, rows)


def _pyplot():
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    return plt


def plot_seam_jerk(result: CompoundResult, path: Path) -> Path:
    plt = _pyplot()
    figure, axes = plt.subplots(figsize=(7, 4), dpi=110)
    for name, row in result.rows.items():
        curve = row.seams.jerk_curve
        offsets = np.arange(len(curve)) - len(curve) // 2
        label = "real transitions" if name == "truth" else MODE_NAMES[name]
        axes.plot(offsets, curve, label=label, linewidth=2.4 if name in ("truth", "amd") else 1.4,
                  color="black" if name == "truth" else None)
    axes.axvline(0, color="grey", linestyle=":", linewidth=1)
    axes.set_xlabel("frames from the seam (20 fps)")
    axes.set_ylabel("mean joint jerk (m/s³)")
    axes.set_title("Jerk around the seam between two segments")
    axes.legend()
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def plot_per_label(truth: RowResult, model: RowResult, path: Path) -> Path:
    plt = _pyplot()
    labels = sorted(set(truth.per_label_top3) | set(model.per_label_top3))
    positions = np.arange(len(labels))
    figure, axes = plt.subplots(figsize=(max(6, 0.45 * len(labels) + 2), 4.2), dpi=110)
    axes.bar(positions - 0.2, [truth.per_label_top3.get(l, 0.0) for l in labels], 0.4, label=truth.name, color="#555555")
    axes.bar(positions + 0.2, [model.per_label_top3.get(l, 0.0) for l in labels], 0.4, label=model.name, color="#3b7dd8")
    axes.set_xticks(positions, labels, rotation=60, ha="right", fontsize=8)
    axes.set_ylim(0, 1)
    axes.set_ylabel("R-precision top 3")
    axes.set_title("Top-3 R-precision per content label", pad=28)
    axes.legend(loc="lower left", bbox_to_anchor=(0.0, 1.0), ncol=2, frameon=False)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def plot_compound_metrics(result: CompoundResult, path: Path) -> Path:
    plt = _pyplot()
    names = list(result.rows)
    titles = ["real" if n == "truth" else MODE_NAMES[n] for n in names]
    figure, (left, right) = plt.subplots(1, 2, figsize=(9, 3.6), dpi=110)
    fid = [result.rows[n].single.metrics["fid"] for n in names]
    left.bar(titles, [f.mean for f in fid], yerr=[f.half_width for f in fid], color="#3b7dd8", capsize=4)
    left.set_title("FID of the segments (95% interval)")
    jerk = [result.rows[n].seams for n in names]
    right.bar(titles, [s.peak_jerk for s in jerk], yerr=[s.peak_jerk_ci95 for s in jerk], color="#d8843b", capsize=4)
    right.set_title("peak jerk at the seam (m/s³, 95% interval)")
    for axes in (left, right):
        axes.tick_params(axis="x", labelrotation=20)
    figure.tight_layout()
    figure.savefig(path)
    plt.close(figure)
    return path


def verdict(result: CompoundResult) -> list[str]:
    """Plain sentences: does AMD beat each baseline in FID and at the seams, as the paper claims?"""
    if "amd" not in result.rows:
        return []
    amd = result.rows["amd"]
    real_jerk = result.rows["truth"].seams.peak_jerk
    lines = []
    fid_wins = seam_wins = 0
    baselines = [mode for mode in result.rows if mode not in ("truth", "amd")]
    for mode in baselines:
        row = result.rows[mode]
        fid_a, fid_b = amd.single.metrics["fid"], row.single.metrics["fid"]
        if fid_a.mean + fid_a.half_width < fid_b.mean - fid_b.half_width:
            fid_word = "lower (better), beyond both intervals"
        elif fid_a.mean < fid_b.mean:
            fid_word = "lower, but within the intervals"
        else:
            fid_word = "not lower"
        gap_a, gap_b = abs(amd.seams.peak_jerk - real_jerk), abs(row.seams.peak_jerk - real_jerk)
        seam_word = "closer to" if gap_a < gap_b else "farther from"
        fid_wins += fid_a.mean < fid_b.mean
        seam_wins += gap_a < gap_b
        lines.append(f"- AMD against {MODE_NAMES[mode]}: FID {fid_a.mean:.3f} vs {fid_b.mean:.3f}, {fid_word}; "
                     f"peak seam jerk {amd.seams.peak_jerk:.1f} vs {row.seams.peak_jerk:.1f} m/s³, "
                     f"{seam_word} the real transitions' {real_jerk:.1f}.")
    if baselines:
        lines.insert(0, f"The paper finds AMD ahead of its baselines in FID and at the seams. Here AMD has the lower "
                        f"FID against {fid_wins} of {len(baselines)} baselines and the seam jerk closer to the real "
                        f"transitions against {seam_wins} of {len(baselines)}:\n")
    return lines


def write_report(folder: str | Path, results: EvaluationResults) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    info = results.info
    parts = [f"# Evaluation of `{info.get('model', '?')}`\n"]
    parts.append(
        f"Model `{info.get('model')}` (content hash `{str(info.get('model_hash', ''))[:12]}`, trained on "
        f"`{info.get('model_data', '?')}`, step {info.get('model_step', '?')}), evaluated on the test split of "
        f"`{info.get('data_id', '?')}` with the evaluator in `{info.get('evaluator', '?')}`. Sampling: "
        f"{info.get('steps')} steps of the `{info.get('sampler')}` sampler, guidance {info.get('guidance')}"
        + (f" ({info['past_guidance']} for a segment that continues another)" if info.get("past_guidance") is not None else "")
        + (f", captions naming a side guided away from their mirror at {info['side_guidance']:g}"
           if info.get("side_guidance") else "")
        + ", "
        f"the real lengths. Every metric is the mean over repeated runs ± the half-width of its 95% interval "
        f"(Student's t with n - 1 degrees of freedom, s / √n). Made by `amd eval` in {info.get('seconds', 0):.0f} s.\n")
    if results.evaluator_retrieval:
        r = results.evaluator_retrieval
        parts.append("## The evaluator\n")
        parts.append(
            "Retrieval accuracy of the evaluator itself on real test motion (R-precision in batches of 32): "
            f"top 1 {r['top1']['mean']:.3f} ± {r['top1']['ci95']:.3f}, top 2 {r['top2']['mean']:.3f} ± "
            f"{r['top2']['ci95']:.3f}, top 3 {r['top3']['mean']:.3f} ± {r['top3']['ci95']:.3f}.\n")
    if results.single is not None:
        truth, model = results.single
        runs = truth.metrics["fid"].runs
        mm = model.metrics.get("multimodality")
        parts.append("## Single segments (the paper's Table 1 protocol)\n")
        parts.append(
            f"{_runs(runs)} over every caption of every test clip; MultiModality over "
            f"{_runs(mm.runs if mm else 0)} of {info.get('mm_texts')} captions generated {info.get('mm_repeats')} times "
            f"each, {info.get('mm_pairs')} pairs per caption. Distances are between unit vectors (0..2).\n")
        parts.append(
            "The real-motion row is a floor, not a copy: each run splits the test clips into two disjoint "
            "halves (a captured clip with its mirror image always in one half, every action divided evenly); "
            "the real motions of one half are scored against the other half's, and the model generates from "
            "the first half's captions and is scored against the same other half. Its FID is what two sets of "
            "real motion differ by, the best a model can expect.\n")
        parts.append(single_table(results.single))
        plot_per_label(truth, model, folder / "per_label_r_precision.png")
        parts.append("\n![Top-3 R-precision per content label](per_label_r_precision.png)\n")
        table = probe_table(results.single)
        if table:
            parts.append("### What the body does: the kinematic probe\n")
            parts.append(
                "The share of motions in which the kinematic probe (`amd_core.evaluation.probe`: travel, "
                "turning, which hand is up, side-to-side wrist swings, bowing) sees the action class of the "
                "clip whose caption made them, over every run (samples in brackets). Unlike R-precision it "
                "tells left from right and a wave from a raised hand; clips whose content has no probe class "
                "are left out.\n")
            parts.append(table)
    if results.compound is not None:
        c = results.compound
        parts.append("## Compound motion (the paper's Table 5 protocol)\n")
        parts.append(
            f"{_runs(info.get('compound_repeats', 1))} over {c.pairs_used} held-out pairs of consecutive segments ({c.window_pairs} consecutive windows of one "
            f"capture, {c.pairs_used - c.window_pairs} joined transitions between two clips); {c.pairs_left_out} "
            "longer pairs are left out because Joint makes both segments as one, at most 196 frames. Both segments "
            "of each pair are scored against their captions; the seam metrics look at the stitched motion, "
            f"{info.get('seam_window', 10)} frames either side of the seam.\n")
        parts.append(compound_tables(c))
        lines = verdict(c)
        if lines:
            parts.append("\n" + "\n".join(lines) + "\n")
        plot_seam_jerk(c, folder / "seam_jerk.png")
        plot_compound_metrics(c, folder / "compound_metrics.png")
        parts.append("\n![Jerk around the seam](seam_jerk.png)\n\n![FID and seam jerk per mode](compound_metrics.png)\n")
    if results.adherence is not None:
        from amd_core.evaluation.adherence import adherence_summary, adherence_tables

        parts.append("## Prompt adherence (paraphrased prompts, judged by the kinematic probe)\n")
        parts.append(adherence_summary(results.adherence) + "\n")
        parts.append(adherence_tables(results.adherence))
    if results.duration_cv is not None or results.duration_shipped is not None:
        parts.append("## Duration predictor (the paper's Sec. 4.2)\n")
        parts.append("Density estimate over 41 length classes (40..200 frames); captions of one clip stay in one fold.\n")
        parts.append(duration_table(results.duration_cv, results.duration_shipped))
    if results.notes:
        parts.append("## Notes\n")
        parts.append("\n".join(f"- {note}" for note in results.notes) + "\n")
    text = "\n".join(parts)
    (folder / "README.md").write_text(text, encoding="utf-8")
    (folder / "results.json").write_text(json.dumps(results.to_dict(), indent=1, default=_json_default) + "\n",
                                         encoding="utf-8")
    return folder / "README.md"


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    raise TypeError(f"cannot write {type(value).__name__} to JSON")
