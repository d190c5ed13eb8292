"""Seams of a long generated timeline, per way of joining and per guidance, against real seams.

    .venv/bin/python benchmarks/bench_seams.py --data DATASET [--model default] [--segments 20] [--steps 50]

For every combination of seam method (none = the raw model, inertialize, prefix) and guidance
mode (paper, keep_past) it generates the same timeline of prompts and prints, over its seams:
the peak jerk in the 10 frames either side (m/s^3, mean and worst), its ratio to the peak jerk
of real seams (consecutive windows of one capture in the dataset's test split), the largest
single-frame foot step at the seams against the 99th percentile inside the segments (a pop a
person sees), the share of contact frames whose foot slides faster than 0.25 m/s, and the share
of foot-joint frames the model labels planted (so fewer contacts cannot pass for less sliding).

`--prompts FILE` (like benchmarks/tuning_prompts.json) takes the timeline's prompts from that
file instead, its classes in an order where every action follows every other kind, so settings
can be chosen on prompts this benchmark does not report. `--worst N` lists the N jerkiest seams
of each row with the prompts either side and the joints that jerk most, to see what to fix.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from amd_core.checkpoint import load_checkpoint  # noqa: E402
from amd_core.data.pairs import read_pairs  # noqa: E402
from amd_core.diffusion.guidance import GUIDANCE_MODES  # noqa: E402
from amd_core.diffusion.sampler import preferred_dtype  # noqa: E402
from amd_core.evaluation.adherence import load_prompts, timeline_order  # noqa: E402
from amd_core.evaluation.seams import SEAM_WINDOW, seam_jerk_curve  # noqa: E402
from amd_core.generation.generator import Generator  # noqa: E402
from amd_core.generation.requests import SegmentRequest, SegmentResult  # noqa: E402
from amd_core.generation.seams import SEAM_METHODS  # noqa: E402
from amd_core.generation.stitching import stitch  # noqa: E402
from amd_core.skeleton import FOOT_JOINTS, JOINT_NAMES  # noqa: E402
from bench_adherence import generator_options  # noqa: E402

PROMPTS = (
    "a person walks forward", "a person waves the right hand", "a person walks backward",
    "someone raises both hands", "a person runs forward", "a person bows", "someone waves the left hand",
    "a person walks and turns left", "a person raises the right hand", "someone waves both hands",
    "a person walks and turns right", "a person raises the left hand",
)
FPS = 20
SLIDE_SPEED = 0.25  # m/s


def real_peak_jerk(data: Path, split: str = "test") -> np.ndarray:
    """Peak jerk around the seams of real consecutive windows of one capture."""
    peaks = []
    for pair in read_pairs(data / "pairs.jsonl"):
        if pair.kind != "window" or pair.split != split:
            continue
        joints = np.load(data / "new_joints" / f"{pair.current.motion}.npy")
        seam = pair.current.start
        if seam - 2 - SEAM_WINDOW >= 0 and seam - 2 + SEAM_WINDOW <= len(joints) - 4:
            peaks.append(seam_jerk_curve(joints, seam).max())
    return np.asarray(peaks)


def sliding_share(joints: np.ndarray, contacts: np.ndarray) -> float:
    feet = joints[:, list(FOOT_JOINTS)][..., [0, 2]]
    speed = np.linalg.norm(np.diff(feet, axis=0), axis=-1) * FPS
    on = contacts[:-1] > 0.5
    return float((speed[on] > SLIDE_SPEED).mean()) if on.any() else 0.0


def timeline_prompts(path: Path | None, segments: int) -> list[str]:
    """The benchmark's prompts in turn, or a file's classes in a covering order, prompts in turn."""
    if path is None:
        return [PROMPTS[i % len(PROMPTS)] for i in range(segments)]
    prompts = load_prompts(path)
    used = {label: 0 for label in prompts}
    chosen = []
    for label in timeline_order(list(prompts), segments):
        chosen.append(prompts[label][used[label] % len(prompts[label])])
        used[label] += 1
    return chosen


def seam_peaks(joints: np.ndarray, seams) -> list[tuple[int, float, int, list[int]]]:
    """(seam index, peak jerk, offset of the peak, the three joints that jerk most there) per measurable seam."""
    found = []
    for k, seam in enumerate(seams):
        if seam - 2 + SEAM_WINDOW > len(joints) - 4:
            continue
        curve = seam_jerk_curve(joints, seam)
        at = int(curve.argmax())
        first = seam - 2 - SEAM_WINDOW + at  # jerk index: frames first..first+3
        window = joints[first:first + 4]
        third = np.linalg.norm(window[3] - 3 * window[2] + 3 * window[1] - window[0], axis=-1)
        found.append((k, float(curve[at]), at - SEAM_WINDOW, [int(j) for j in np.argsort(third)[::-1][:3]]))
    return found


def measure(motion, found: list[tuple[int, float, int, list[int]]]) -> dict[str, float]:
    """The row's numbers for one stitched timeline and its `seam_peaks`."""
    joints = motion.joints.astype(np.float64)
    peaks = np.array([peak for _, peak, _, _ in found])
    # The same window in the middle of each segment: what the motion's own jitter reads as.
    starts = (0,) + motion.seam_frames
    ends = motion.seam_frames + (len(joints),)
    middles = np.array([seam_jerk_curve(joints, (a + b) // 2).max() for a, b in zip(starts, ends)
                        if (a + b) // 2 - 2 - SEAM_WINDOW >= 0 and (a + b) // 2 - 2 + SEAM_WINDOW <= len(joints) - 4])
    foot = joints[:, list(FOOT_JOINTS)]
    steps = np.linalg.norm(np.diff(foot, axis=0), axis=-1).max(axis=-1)  # (N-1,) fastest foot per frame
    near = np.zeros(len(steps), dtype=bool)
    for seam in motion.seam_frames:
        near[max(0, seam - 3):seam + 2] = True
    return {
        "peak_jerk": float(peaks.mean()), "worst_jerk": float(peaks.max()), "middle_jerk": float(middles.mean()),
        "foot_pop": float(steps[near].max()), "foot_p99_inside": float(np.percentile(steps[~near], 99)),
        "sliding": sliding_share(joints, motion.features[:, 259:263]),
        "planted": float((motion.features[:-1, 259:263] > 0.5).mean()),
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, required=True, help="HumanML3D-format folder (for the real seams)")
    parser.add_argument("--model", default="default")
    parser.add_argument("--segments", type=int, default=20)
    parser.add_argument("--frames", type=int, default=100)
    parser.add_argument("--steps", type=int, default=None, help="default: the checkpoint's")
    parser.add_argument("--guidance", type=float, default=None)
    parser.add_argument("--sampler", choices=("amd", "ddim"), default=None, help="default: the checkpoint's")
    parser.add_argument("--eta", type=float, default=None, help="DDIM eta (default: the checkpoint's)")
    parser.add_argument("--seeds", type=int, default=1, help="timelines per setting (different seeds)")
    parser.add_argument("--methods", nargs="+", default=list(SEAM_METHODS), choices=SEAM_METHODS)
    parser.add_argument("--modes", nargs="+", default=list(GUIDANCE_MODES), choices=GUIDANCE_MODES)
    parser.add_argument("--plant-feet", nargs="+", type=float, default=[None], metavar="SHARE",
                        help="planted-foot slip taken out of the root's travel, one row per value (default: the model's)")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                        help="another Generator keyword for every row (repeatable), e.g. stance_hold=1")
    parser.add_argument("--prompts", type=Path, help="a prompts file like benchmarks/tuning_prompts.json (for tuning)")
    parser.add_argument("--worst", type=int, default=0, metavar="N", help="list each row's N jerkiest seams")
    parser.add_argument("--threads", type=int, default=1)
    args = parser.parse_args()
    options = generator_options(args.option)
    torch.set_num_threads(args.threads)

    real = real_peak_jerk(args.data)
    print(f"real seams (test split, {len(real)} consecutive windows): peak jerk {real.mean():.0f} m/s^3 "
          f"(median {np.median(real):.0f}); 'mid-segment' is the same window centred inside each segment")
    checkpoint = load_checkpoint(args.model)
    prompts = timeline_prompts(args.prompts, args.segments)
    print(f"model {checkpoint.name} ({checkpoint.content_hash[:8]}), {args.segments} segments x {args.frames} frames, "
          f"{args.steps} steps, sampler {args.sampler or 'the model default'}, {args.seeds} timeline(s) per row"
          + (f", prompts from {args.prompts.name}" if args.prompts else "")
          + (f", options {' '.join(args.option)}" if args.option else ""))
    header = (f"{'seam':<12} {'guidance':<10} {'feet':>5} {'peak jerk':>10} {'x real':>7} {'worst':>7} "
              f"{'mid-segment':>11} {'foot pop cm':>12} {'p99 inside':>11} {'sliding':>8} {'planted':>8} {'s/segment':>10}")
    print(header)
    print("-" * len(header))
    for method, mode, feet in ((m, g, f) for m in args.methods for g in args.modes for f in args.plant_feet):
        generator = Generator.from_checkpoint(checkpoint, steps=args.steps, guidance=args.guidance, seam=method,
                                              guidance_mode=mode, sampler=args.sampler, eta=args.eta,
                                              plant_feet=feet, dtype=preferred_dtype("cpu"), **options)
        rows, seams, started = [], [], time.perf_counter()
        for seed in range(args.seeds):
            requests = [SegmentRequest(p, args.frames, seed * 1000 + i) for i, p in enumerate(prompts)]
            motion = stitch([r for r in generator.generate_timeline(requests) if isinstance(r, SegmentResult)])
            found = seam_peaks(motion.joints.astype(np.float64), motion.seam_frames)
            rows.append(measure(motion, found))
            seams += [(seed, *peak) for peak in found]
        seconds = (time.perf_counter() - started) / (args.segments * args.seeds)
        mean = {k: float(np.mean([r[k] for r in rows])) for k in rows[0]}
        print(f"{method:<12} {mode:<10} {generator.plant_feet:>5.2f} {mean['peak_jerk']:>10.0f} {mean['peak_jerk'] / real.mean():>7.2f} "
              f"{max(r['worst_jerk'] for r in rows):>7.0f} {mean['middle_jerk']:>11.0f} {100 * mean['foot_pop']:>12.1f} "
              f"{100 * mean['foot_p99_inside']:>11.1f} {100 * mean['sliding']:>7.1f}% {100 * mean['planted']:>7.1f}% {seconds:>10.2f}")
        for seed, k, peak, offset, top in sorted(seams, key=lambda found: -found[2])[:args.worst]:
            # Seam k joins segment k (prompts[k]) to segment k + 1.
            print(f"    {peak:>6.0f} m/s^3 at {offset:+d}, timeline {seed}, seam {k + 1}: {prompts[k]!r} -> "
                  f"{prompts[k + 1]!r}; {', '.join(JOINT_NAMES[j] for j in top)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
