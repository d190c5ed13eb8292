"""Whether a checkpoint's legs stride with its travel, against captured clips of the same gaits.

    .venv/bin/python benchmarks/bench_stride.py [--model NAME|PATH] [--prompts FILE] [--per-class 3]
        [--seeds 1] [--frames 120] [--data DATASET] [--option NAME=VALUE ...]

For every travelling class of the prompts file (default `benchmarks/tuning_prompts.json`), its
first `--per-class` prompts are generated alone with the model's own feet (`plant_feet` 0: the
sampled motion as the network gives it, low-passed as shipped) and measured by
`amd_core.evaluation.stride`: on the frames the motion labels planted, the foot's speed as
decoded from positions and as its own velocity channels give it (the share over 0.25 m/s is
the sliding `bench_seams.py` counts), and the stride ratio (the root travel the planted feet
imply over the root channel's: 1 when the legs carry the travel). With `--data` the test
split's captured clips of the same classes are measured the same way beside them.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_adherence import generator_options  # noqa: E402

from amd_core.checkpoint import load_checkpoint  # noqa: E402
from amd_core.evaluation.adherence import load_prompts  # noqa: E402
from amd_core.evaluation.probe import TRAVEL_CLASSES, class_of_clip  # noqa: E402
from amd_core.evaluation.stride import StrideConsistency, stride_consistency  # noqa: E402
from amd_core.generation.generator import Generator  # noqa: E402
from amd_core.generation.requests import SegmentRequest, SegmentResult  # noqa: E402

DEFAULT_PROMPTS = Path(__file__).resolve().parent / "tuning_prompts.json"


def pooled(reports: list[StrideConsistency]) -> dict[str, float]:
    """Means over motions weighted by their planted frames (the ratio by plain mean)."""
    weights = np.array([r.planted_frames for r in reports], dtype=np.float64)
    if not weights.sum():
        return {}
    ratios = [r.stride_ratio for r in reports if np.isfinite(r.stride_ratio)]

    def mean(name: str) -> float:
        return float(np.average([getattr(r, name) for r in reports], weights=weights))

    return {"ratio": float(np.mean(ratios)) if ratios else float("nan"), "pos_speed": mean("planted_speed_positions"),
            "vel_speed": mean("planted_speed_velocities"), "pos_slide": mean("sliding_positions"),
            "vel_slide": mean("sliding_velocities"), "motions": len(reports)}


def captured(data: Path, classes: set[str]) -> dict[str, list[StrideConsistency]]:
    from amd_core.data.folder import HumanML3DFolder

    folder = HumanML3DFolder(data)
    found: dict[str, list[StrideConsistency]] = {}
    for name in folder.split("test"):
        label = class_of_clip(name)
        if label in classes and "__" not in name:
            found.setdefault(label, []).append(stride_consistency(np.asarray(folder.features(name))))
    return found


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default", help="checkpoint name or folder (default: default)")
    parser.add_argument("--prompts", type=Path, default=DEFAULT_PROMPTS, help="a prompts file like adherence_prompts.json")
    parser.add_argument("--per-class", type=int, default=3, help="prompts per travelling class (default 3)")
    parser.add_argument("--seeds", type=int, default=1, help="seeds per prompt (default 1)")
    parser.add_argument("--frames", type=int, default=120, help="frames per motion, 20 fps (default 120)")
    parser.add_argument("--data", type=Path, help="a dataset folder: measure its test clips of the same classes too")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                        help="a Generator keyword (as bench_adherence.py)")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)

    prompts = {label: texts[:args.per_class] for label, texts in load_prompts(args.prompts).items() if label in TRAVEL_CLASSES}
    checkpoint = load_checkpoint(args.model)
    generator = Generator.from_checkpoint(checkpoint, **{"plant_feet": 0.0, **generator_options(args.option)})
    real = captured(args.data, set(prompts)) if args.data else {}

    print(f"model {checkpoint.name} ({checkpoint.content_hash[:12]}), own feet, {args.frames} frames, "
          f"{args.per_class} prompts x {args.seeds} seeds a class")
    print(f"{'class':15} {'source':9} {'motions':>7} {'stride ratio':>12} {'median planted m/s (pos / vel)':>31} "
          f"{'sliding (pos / vel)':>20}")
    for label, texts in prompts.items():
        reports = []
        for text in texts:
            for seed in range(args.seeds):
                results = generator.generate_segment(SegmentRequest(text, args.frames, seed))
                result = next(r for r in results if isinstance(r, SegmentResult))
                reports.append(stride_consistency(result.features))
        rows = [("generated", pooled(reports))] + ([("captured", pooled(real[label]))] if real.get(label) else [])
        for source, row in rows:
            if not row:
                continue
            print(f"{label:15} {source:9} {row['motions']:>7} {row['ratio']:>12.2f} "
                  f"{row['pos_speed']:>18.2f} / {row['vel_speed']:<10.2f} {100 * row['pos_slide']:>8.1f}% / "
                  f"{100 * row['vel_slide']:.1f}%")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
