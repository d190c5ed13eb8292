"""Consecutive windows of one long clip: the autoregressive model's same-action pairs.

A clip long enough for two segments of the paper's duration range (40..196 frames, 2..9.8 s)
is cut into a chain of back-to-back windows, each 40..196 feature rows, with seeded random
lengths; each window and the next form a pair (segment i-1, segment i). Only contents whose
every stretch still shows the caption are cut (walking, running, waving, dancing...): half a
bow is not "a bow", and the first half of a turning walk has no turn in it.
"""

from __future__ import annotations

import numpy as np

from amd_core.motion_format import MAX_FRAMES, MIN_FRAMES

# Contents where any window of the clip is described by the clip's captions.
REPETITIVE_CONTENTS = frozenset(
    {
        "walk", "run", "dash", "walk-back", "walk-left", "walk-right", "bye", "byebye",
        "wave-both-hands", "wave-left-hand", "wave-right-hand", "punch", "slash",
        "dance-short", "dance-long", "deepmimic-walk", "deepmimic-run", "deepmimic-jog",
        "deepmimic-stealthy-walk", "deepmimic-zombie-walk", "deepmimic-crawl", "deepmimic-dance-a",
        "deepmimic-dance-b",
    }
)  # fmt: skip


def window_chain(
    rows: int, rng: np.random.Generator, min_frames: int = MIN_FRAMES, max_frames: int = MAX_FRAMES
) -> list[tuple[int, int]]:
    """Back-to-back half-open (start, end) ranges of 40..196 rows, from row 0, as many as fit.

    Each length is drawn so that what is left is either nothing or enough for another window;
    a tail shorter than `min_frames` that cannot be absorbed is left out.
    """
    windows: list[tuple[int, int]] = []
    start = 0
    while rows - start >= min_frames:
        remaining = rows - start
        can_finish = remaining <= max_frames
        can_split = remaining >= 2 * min_frames
        if can_finish and (not can_split or (windows and rng.random() < 0.5)):
            length = remaining
        else:
            length = int(rng.integers(min_frames, min(max_frames, remaining - min_frames) + 1))
        windows.append((start, start + length))
        start += length
    return windows
