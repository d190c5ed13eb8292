"""Stage marks and floor paths: how well segments land, and what the guidance costs the motion.

    .venv/bin/python benchmarks/bench_marks.py [--model default] [--steps 50] [--trials 12]

For travelling prompts (walks, runs, backward walks) and standing ones (gestures), each
generated as the second segment of a two-segment timeline, it draws a random mark 1-5 m from
where the segment starts (and, for half of them, a facing), or a random 3-point floor path,
and prints: end-point error and facing error (mean and worst), path deviation, the share the
kinematic probe still reads as the prompt's kind of action (travelling, hand gesture, bow), the peak jerk at the seam, the share of
contact frames sliding faster than 0.25 m/s (as the model drew them, and as the studio shows and
exports them: foot lock on, `amd_core.pose.pipeline.posed_motion`), and the sampling time, each against the same
prompts and seeds generated without marks. Marks beyond what the segment can travel at the
guidance's speed limit are counted apart (reported as unreachable by the generator).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_seams import sliding_share  # noqa: E402

from amd_core.checkpoint import load_checkpoint  # noqa: E402
from amd_core.diffusion.sampler import preferred_dtype  # noqa: E402
from amd_core.evaluation.probe import kind_of, probe  # noqa: E402
from amd_core.evaluation.seams import seam_jerk_curve  # noqa: E402
from amd_core.generation.generator import Generator  # noqa: E402
from amd_core.generation.requests import SegmentRequest, SegmentResult  # noqa: E402
from amd_core.generation.stitching import stitch  # noqa: E402
from amd_core.pose.pipeline import posed_motion  # noqa: E402
from amd_core.stage import Mark  # noqa: E402

CASES = (  # (prompt, the probe's class for it)
    ("a person walks forward", "walk"),
    ("someone jogs ahead", "run"),
    ("a person walks backward", "walk_backward"),
    ("a person waves the right hand", "wave_right_hand"),
    ("someone raises both hands", "raise_both_hands"),
)
LEAD = SegmentRequest("a person walks forward", 60, 0)


def _run(generator: Generator, request: SegmentRequest) -> tuple[list[SegmentResult], float]:
    started = time.perf_counter()
    results = [r for r in generator.generate_timeline([LEAD, request]) if isinstance(r, SegmentResult)]
    return results, time.perf_counter() - started


def _scores(results: list[SegmentResult], expected: str) -> dict:
    motion = stitch(results)
    seam = motion.seam_frames[0]
    second = motion.joints[seam:]
    shown = posed_motion(motion.joints, motion.features, motion.seam_frames, foot_lock=True).joints()
    return {
        # A walk toward a mark off to the side is no longer "forward": what must hold is its kind
        # (travelling, a hand gesture, a bow), as the probe reads it.
        "adheres": kind_of(probe(second).label) == kind_of(expected),
        "seam_jerk": float(seam_jerk_curve(motion.joints, seam).max()),
        "sliding": sliding_share(second, motion.features[seam:, 259:263]),
        "shown_sliding": sliding_share(shown[seam:], motion.features[seam:, 259:263]),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="default")
    parser.add_argument("--steps", type=int, default=None)
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--trials", type=int, default=10, help="marks (and paths) per prompt")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    rng = np.random.default_rng(args.seed)
    checkpoint = load_checkpoint(args.model)
    generator = Generator.from_checkpoint(checkpoint, steps=args.steps, dtype=preferred_dtype("cpu"))
    print(f"model {checkpoint.name} ({checkpoint.content_hash[:8]}), {generator.steps} steps, "
          f"{args.frames}-frame segments after a 60-frame walk, {args.trials} marks and paths per prompt")
    header = (f"{'prompt':<32} {'target':<6} {'end err m':>10} {'worst':>6} {'facing deg':>11} {'path dev':>9} "
              f"{'probe':>6} {'seam jerk':>10} {'sliding':>8} {'shown':>6} {'time x':>7}")
    print(header)
    print("-" * len(header))
    totals: dict[str, list] = {"end": [], "facing": [], "path": [], "unreachable": 0}
    for prompt, expected in CASES:
        plain_scores, plain_time = [], []
        rows: dict[str, list] = {"mark": [], "path": []}
        for trial in range(args.trials):
            seed = 100 + trial
            results, seconds = _run(generator, SegmentRequest(prompt, args.frames, seed))
            plain_scores.append(_scores(results, expected))
            plain_time.append(seconds)
            start = stitch(results[:1]).joints[-1, 0, [0, 2]]
            distance, angle = rng.uniform(1.0, 5.0), rng.uniform(-math.pi, math.pi)
            facing = rng.uniform(-math.pi, math.pi) if trial % 2 else None
            mark = Mark(float(start[0] + distance * math.sin(angle)), float(start[1] + distance * math.cos(angle)), facing)
            bend = rng.normal(0.0, 0.8, 2)
            end = start + distance * np.array([math.sin(angle), math.cos(angle)])
            path = (tuple(start), tuple((start + end) / 2 + bend), tuple(end))
            for kind, request in (("mark", SegmentRequest(prompt, args.frames, seed, mark=mark)),
                                  ("path", SegmentRequest(prompt, args.frames, seed, path=path))):
                guided, seconds = _run(generator, request)
                stage = guided[1].extra["stage"]
                if not stage["reachable"]:
                    totals["unreachable"] += 1
                    continue
                rows[kind].append({**_scores(guided, expected), **stage, "time": seconds})
        plain = {k: np.mean([s[k] for s in plain_scores]) for k in plain_scores[0]}
        print(f"{prompt:<32} {'none':<6} {'':>10} {'':>6} {'':>11} {'':>9} {100 * plain['adheres']:>5.0f}% "
              f"{plain['seam_jerk']:>10.0f} {100 * plain['sliding']:>7.1f}% {100 * plain['shown_sliding']:>5.1f}% {1.0:>7.2f}")
        for kind, measured in rows.items():
            if not measured:
                continue
            ends = [m["end_error"] for m in measured]
            facings = [m["facing_error_degrees"] for m in measured if "facing_error_degrees" in m]
            paths = [m["path_deviation"] for m in measured if "path_deviation" in m]
            totals["end"] += ends
            totals["facing"] += facings
            totals["path"] += paths
            print(f"{'':<32} {kind:<6} {np.mean(ends):>10.3f} {np.max(ends):>6.2f} "
                  f"{(np.mean(facings) if facings else float('nan')):>11.1f} "
                  f"{(np.mean(paths) if paths else float('nan')):>9.3f} "
                  f"{100 * np.mean([m['adheres'] for m in measured]):>5.0f}% "
                  f"{np.mean([m['seam_jerk'] for m in measured]):>10.0f} "
                  f"{100 * np.mean([m['sliding'] for m in measured]):>7.1f}% "
                  f"{100 * np.mean([m['shown_sliding'] for m in measured]):>5.1f}% "
                  f"{np.mean([m['time'] for m in measured]) / np.mean(plain_time):>7.2f}")
    print(f"\nall reachable marks and paths: end error mean {np.mean(totals['end']):.3f} m, worst "
          f"{np.max(totals['end']):.3f} m; facing error mean {np.mean(totals['facing']):.1f} deg, worst "
          f"{np.max(totals['facing']):.1f}; path deviation mean {np.mean(totals['path']):.3f} m; "
          f"{totals['unreachable']} unreachable")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
