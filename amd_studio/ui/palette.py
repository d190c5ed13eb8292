"""Segment colours, shared by the timeline blocks, the viewport and the plots so they agree."""

from __future__ import annotations

import numpy as np

# Distinguishable on the dark background and for the common colour-vision deficiencies
# (Okabe-Ito order, without black).
SEGMENT_COLOURS: tuple[tuple[int, int, int], ...] = (
    (230, 159, 0),
    (86, 180, 233),
    (0, 158, 115),
    (240, 228, 66),
    (0, 114, 178),
    (213, 94, 0),
    (204, 121, 167),
)


def segment_colour(index: int) -> tuple[int, int, int]:
    return SEGMENT_COLOURS[index % len(SEGMENT_COLOURS)]


def palette_array(count: int) -> np.ndarray:
    """(count, 3) float32 RGB in 0..1, the renderer's palette for `count` segments."""
    colours = [segment_colour(i) for i in range(max(count, 1))]
    return np.asarray(colours, dtype=np.float32) / 255.0
