"""A score for every seam of a timeline: its peak jerk against the range of real transitions.

    scores = seam_scores(joints, starts, done)   # [SeamScore(after=1, frame=60, peak_jerk=...), ...]

The peak jerk is `seams.seam_jerk_curve`'s largest value in the frames either side of the
seam, the measure `benchmarks/bench_seams.py` compares models by. Only seams between two
segments that both have their motion are scored.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amd_core.evaluation.seams import SEAM_WINDOW, seam_jerk_curve

# Peak seam jerk (m/s^3) of 980 real transitions (consecutive windows of one capture) of the
# Bandai captures in ../shared/data, built with `amd data build`: 5th, 50th and 95th percentiles.
# Measured with `.venv/bin/python benchmarks/real_seam_range.py --data DATASET`.
REAL_PEAK_JERK_LOW = 5.2
REAL_PEAK_JERK_MEDIAN = 58.7
REAL_PEAK_JERK_HIGH = 318.5


@dataclass(frozen=True)
class SeamScore:
    after: int         # the segment after the seam
    frame: int         # its first frame on the timeline
    peak_jerk: float   # m/s^3

    @property
    def above_real(self) -> bool:
        """Rougher than 95% of real transitions: a seam a person is likely to see."""
        return self.peak_jerk > REAL_PEAK_JERK_HIGH

    def describe(self) -> str:
        verdict = "above the real range: likely visible" if self.above_real else "within the real range"
        return (f"Seam {self.after} | {self.after + 1}: peak jerk {self.peak_jerk:.0f} m/s³ ({verdict}; real "
                f"transitions {REAL_PEAK_JERK_LOW:.0f}–{REAL_PEAK_JERK_HIGH:.0f}, median {REAL_PEAK_JERK_MEDIAN:.0f})")


def seam_scores(joints: np.ndarray, starts: Sequence[int], done: Sequence[bool]) -> list[SeamScore]:
    """Scores of the seams before segments 1.. whose segment and predecessor are both `done`;
    `joints` (N, 22, 3) the whole timeline, `starts` each segment's first frame."""
    joints = np.asarray(joints, dtype=np.float64)
    scores = []
    for after in range(1, len(starts)):
        if not (done[after - 1] and done[after]):
            continue
        frame = int(starts[after])
        # the window shrinks near the ends of the timeline (jerk at k reads frames k..k+3)
        window = min(SEAM_WINDOW, frame - 2, len(joints) - 4 - (frame - 2))
        if window < 0:
            continue
        scores.append(SeamScore(after, frame, float(seam_jerk_curve(joints, frame, window).max())))
    return scores
