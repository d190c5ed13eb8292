"""Mean and standard deviation of a training split, computed as HumanML3D's cal_mean_variance does.

HumanML3D takes the per-dimension mean, but replaces each dimension's standard deviation by
the average standard deviation of its feature part (root angular velocity, root linear
velocity, root height, local positions, 6D rotations, local velocities, foot contacts), so
that no single coordinate of a part dominates or vanishes after normalisation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.features import FEATURE_DIM, FeatureLayout


def mean_and_std(motions: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-dimension Mean (263,) and part-averaged Std (263,), float32, of feature arrays."""
    usable = [np.asarray(m, dtype=np.float64) for m in motions if len(m) and np.isfinite(m).all()]
    if not usable:
        raise InvalidInputError("no finite motion to compute the mean and standard deviation from")
    if any(m.ndim != 2 or m.shape[1] != FEATURE_DIM for m in usable):
        raise InvalidInputError(f"motions must be (frames, {FEATURE_DIM}) feature arrays")
    data = np.concatenate(usable, axis=0)
    mean = data.mean(axis=0)
    std = data.std(axis=0)
    for part in FeatureLayout.parts().values():
        std[part] = std[part].mean()
    return mean.astype(np.float32), std.astype(np.float32)
