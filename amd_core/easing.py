"""Easing curves shared by the generation steps that blend one motion into another."""

from __future__ import annotations

import numpy as np


def smoothstep(s):
    """0 below 0, 1 above 1, and 3s^2 - 2s^3 between: an ease with zero slope at both ends."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)
