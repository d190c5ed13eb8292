"""Seeded clip-level train/val/test splits, stratified by content label.

A split assigns whole source clips. Everything derived from a clip (its windows, the joined
transition motions it takes part in) is made inside the clip's split afterwards, so no part of
a clip is ever seen on both sides of a split. Each content label is split on its own (the
paper's 85/5/10 of HumanLong3D by default), so every action appears in every split where it has
enough clips; a content with one or two clips keeps them for training.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable

import numpy as np

from amd_core.errors import InvalidInputError

SPLIT_NAMES = ("train", "val", "test")
DEFAULT_FRACTIONS = {"train": 0.85, "val": 0.05, "test": 0.10}


def split_clips(
    clips: Iterable[tuple[str, str]], seed: int, fractions: dict[str, float] | None = None
) -> dict[str, list[str]]:
    """(name, group label) pairs -> {"train": [...], "val": [...], "test": [...]}, names sorted.

    The result depends only on the seed and the set of (name, label) pairs, not their order.
    """
    fractions = dict(DEFAULT_FRACTIONS if fractions is None else fractions)
    if set(fractions) != set(SPLIT_NAMES) or any(f < 0 for f in fractions.values()) or not np.isclose(sum(fractions.values()), 1.0):
        raise InvalidInputError(f"split fractions must give train, val and test, each >= 0, summing to 1; got {fractions}")
    by_label: dict[str, list[str]] = defaultdict(list)
    for name, label in clips:
        by_label[label].append(name)
    result: dict[str, list[str]] = {split: [] for split in SPLIT_NAMES}
    rng = np.random.default_rng(seed)
    for label in sorted(by_label):
        names = sorted(set(by_label[label]))
        order = [names[i] for i in rng.permutation(len(names))]
        test = int(round(fractions["test"] * len(names)))
        val = int(round(fractions["val"] * len(names)))
        if test + val >= len(names):  # too few clips to hold any out: keep them for training
            test = val = 0
        result["test"] += order[:test]
        result["val"] += order[test:test + val]
        result["train"] += order[test + val:]
    return {split: sorted(names) for split, names in result.items()}
