"""The range of peak seam jerk over real transitions, for the studio's seam scores.

    .venv/bin/python benchmarks/real_seam_range.py --data DATASET [--split all]

DATASET is a folder built by `amd data build` from the real captures (its `pairs.jsonl` and
`new_joints/`). For every real transition (two consecutive windows of one capture) it takes the
peak jerk in the 10 frames either side of the seam (`amd_core.evaluation.seams.seam_jerk_curve`,
the measure `bench_seams.py` uses) and prints the 5th, 50th and 95th percentiles. The studio
records them in `amd_core/evaluation/seam_score.py`.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from amd_core.data.pairs import read_pairs  # noqa: E402
from amd_core.evaluation.seams import SEAM_WINDOW, seam_jerk_curve  # noqa: E402


def real_peaks(data: Path, split: str) -> np.ndarray:
    peaks = []
    for pair in read_pairs(data / "pairs.jsonl"):
        if pair.kind != "window" or split not in ("all", pair.split):
            continue
        joints = np.load(data / "new_joints" / f"{pair.current.motion}.npy")
        seam = pair.current.start
        if seam - 2 - SEAM_WINDOW >= 0 and seam - 2 + SEAM_WINDOW <= len(joints) - 4:
            peaks.append(seam_jerk_curve(joints, seam).max())
    return np.asarray(peaks)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, required=True, help="a dataset folder built by `amd data build`")
    parser.add_argument("--split", default="all", help="train, val, test or all (default)")
    args = parser.parse_args()
    peaks = real_peaks(args.data, args.split)
    if not len(peaks):
        print(f"no real transitions in {args.data} (split {args.split})")
        return 1
    low, median, high = np.percentile(peaks, [5, 50, 95])
    print(f"{len(peaks)} real transitions ({args.split}): peak seam jerk 5th percentile {low:.1f}, "
          f"median {median:.1f}, 95th percentile {high:.1f} m/s^3")
    return 0


if __name__ == "__main__":
    sys.exit(main())
