"""How far apart two real performances of the same action lie, in the takes measure.

    .venv/bin/python benchmarks/real_take_spread.py --data DATASET [--frames 120] [--pairs 40]

DATASET is a folder built by `amd data build --source bandai`. For every probe class
(`amd_core.evaluation.probe.class_of_clip`), pairs of two different captured clips of that
class (originals only: a mirror is not another performance) are compared with the measure
`bench_adherence.py` prints for two takes of one prompt
(`amd_core.evaluation.adherence.take_distance_cm`: mean joint distance, each frame's pelvis
moved onto the same floor spot) over their first `--frames` frames. It prints a table per
class: the distance two generated takes would need for them to differ as much as two
captured performances do.
"""

from __future__ import annotations

import argparse
import itertools
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from amd_core.evaluation.adherence import take_distance_cm  # noqa: E402
from amd_core.evaluation.probe import labelled_joints  # noqa: E402

# Shorter captures (most raises last 3-4 s) are compared over their common length.
MIN_FRAMES = 60


def performances(data: Path, frames: int) -> dict[str, list[np.ndarray]]:
    """The first `frames` frames of joints of every original (unmirrored, unjoined) clip, by class."""
    by_class: dict[str, list[np.ndarray]] = {}
    for split in ("train", "val", "test"):
        for name, label, joints in labelled_joints(data, split, MIN_FRAMES):
            if "mirror" not in name and "__" not in name:
                by_class.setdefault(label, []).append(joints[:frames])
    return by_class


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="a dataset folder built by `amd data build`")
    parser.add_argument("--frames", type=int, default=120, help="frames compared (bench_adherence's segment length)")
    parser.add_argument("--pairs", type=int, default=40, help="random pairs of clips per class")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    print(f"{'class':20} {'clips':>5} {'pairs':>5} {'median cm':>10} {'mean cm':>8} {'min cm':>7}")
    every = []
    for label, clips in sorted(performances(args.data, args.frames).items()):
        pairs = list(itertools.combinations(range(len(clips)), 2))
        if not pairs:
            continue
        chosen = rng.permutation(len(pairs))[:args.pairs]
        distances = [take_distance_cm(clips[pairs[i][0]], clips[pairs[i][1]]) for i in chosen]
        every += distances
        print(f"{label:20} {len(clips):>5} {len(distances):>5} {np.median(distances):>10.1f} "
              f"{np.mean(distances):>8.1f} {np.min(distances):>7.1f}")
    print(f"{'all':20} {'':>5} {len(every):>5} {np.median(every):>10.1f} {np.mean(every):>8.1f} {np.min(every):>7.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
