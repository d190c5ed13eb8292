"""Onion skin: which ghost poses to draw around the playhead, and how faint each one is.

Ghosts sit every `every` frames before and after the playhead (moving with it), the past ones
cool blue and the future ones warm orange, as animation tools show them, fading with their
distance in time. Plain numpy; the renderer draws them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError

PAST_COLOUR = np.array([0.45, 0.68, 1.0], np.float32)
FUTURE_COLOUR = np.array([1.0, 0.64, 0.32], np.float32)
NEAREST_ALPHA = 0.42  # the ghost next to the playhead; farther ones fade toward nothing
MAX_EVERY = 200
MAX_COUNT = 20


@dataclass(frozen=True)
class Ghost:
    frame: float
    colour: np.ndarray  # (3,) RGB 0..1
    alpha: float


def check_onion_settings(every: int, before: int, after: int) -> None:
    if not (isinstance(every, (int, np.integer)) and 1 <= every <= MAX_EVERY):
        raise InvalidInputError(f"onion skin spacing must be 1..{MAX_EVERY} frames, got {every!r}")
    for name, count in (("before", before), ("after", after)):
        if not (isinstance(count, (int, np.integer)) and 0 <= count <= MAX_COUNT):
            raise InvalidInputError(
                f"onion skin ghosts {name} the playhead must be 0..{MAX_COUNT}, got {count!r}"
            )


def ghosts(frame: float, frame_count: int, every: int = 10, before: int = 3, after: int = 3) -> list[Ghost]:
    """The ghosts around `frame` that fall inside the motion, farthest in time first (drawn
    first, so the nearer, stronger ones blend over them)."""
    check_onion_settings(every, before, after)
    last = frame_count - 1
    found = []
    for sign, count, colour in ((-1, before, PAST_COLOUR), (+1, after, FUTURE_COLOUR)):
        for step in range(1, count + 1):
            ghost_frame = float(frame) + sign * step * every
            if 0.0 <= ghost_frame <= last:
                alpha = NEAREST_ALPHA * (count + 1 - step) / count
                found.append((step, Ghost(ghost_frame, colour, alpha)))
    found.sort(key=lambda item: -item[0])
    return [ghost for _step, ghost in found]
