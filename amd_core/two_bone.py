"""Where a knee goes for an ankle at a given distance: the two-bone solve the planted-feet
hold (`generation.stance_lock`) and the export's foot lock (`pose.foot_lock`) share."""

from __future__ import annotations

import numpy as np


def knee_position(hip: np.ndarray, axis: np.ndarray, span: np.ndarray, thigh, shin, bend: np.ndarray) -> np.ndarray:
    """(F, 3) knees of legs whose ankles lie `span` (F, 1) from `hip` along the unit `axis`, with
    bones `thigh` and `shin` long, bent toward the unit `bend` (perpendicular to `axis`): the law
    of cosines in the plane the two span."""
    cosine = np.clip((thigh**2 + span**2 - shin**2) / (2 * thigh * span), -1.0, 1.0)
    return hip + thigh * (cosine * axis + np.sqrt(1.0 - cosine**2) * bend)
