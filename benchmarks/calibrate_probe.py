"""Fit the kinematic probe's thresholds on a train split and report its accuracy on held-out clips.

    python benchmarks/calibrate_probe.py --data DATASET_DIR [--write]

Reads a HumanML3D-format folder built from the Bandai-Namco captures (`amd data build
--source bandai`), measures every clip whose content maps to a probe class (originals and
mirrors), fits `amd_core.evaluation.probe.Thresholds` on the train split with `calibrate`,
and prints the fitted thresholds and a per-class accuracy table on the train, val and test
splits, for the fitted and for the committed thresholds (`THRESHOLDS`). The test split is
never used for fitting. Copy the printed `Thresholds(...)` into probe.py to commit a refit.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from amd_core.evaluation.probe import (
    THRESHOLDS,
    Thresholds,
    accuracy_by_class,
    calibrate,
    classify,
    labelled_motions,
)


def table(title: str, motions, thresholds: Thresholds) -> str:
    truth = [m.label for m in motions]
    predicted = [classify(m.measurements, thresholds) for m in motions]
    rows = accuracy_by_class(truth, predicted)
    lines = [f"{title}", f"| class | correct | clips | accuracy |", "| --- | --- | --- | --- |"]
    for label, (right, total) in rows.items():
        wrong = sorted({p for t, p in zip(truth, predicted) if t == label and p != label})
        lines.append(f"| {label} | {right} | {total} | {right / total:.0%} |" + (f" -> {', '.join(wrong)}" if wrong else ""))
    right = sum(r for r, _ in rows.values())
    total = sum(t for _, t in rows.values())
    mean = sum(r / t for r, t in rows.values()) / len(rows)
    lines.append(f"| all | {right} | {total} | {right / total:.1%} (class mean {mean:.1%}) |")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=os.environ.get("AMD_STUDIO_DATA"),
                        help="Bandai-Namco HumanML3D-format folder (default: $AMD_STUDIO_DATA)")
    args = parser.parse_args(argv)
    if args.data is None:
        parser.error("pass --data DIR")
    splits = {split: labelled_motions(args.data, split) for split in ("train", "val", "test")}
    fitted = calibrate([(m.measurements, m.label) for m in splits["train"]], start=Thresholds())
    print(f"fitted on {len(splits['train'])} train clips: {fitted!r}\n")
    for name, thresholds in (("fitted", fitted), ("committed", THRESHOLDS)):
        for split, motions in splits.items():
            print(table(f"{split} split, {name} thresholds", motions, thresholds) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
