"""The numbers of the motion format, each defined once, and the checks of a segment's inputs.

HumanML3D motion is 20 frames a second, a frame is a row of 263 features, and a clip (so a
segment) lasts 40 to 196 frames (2 to 9.8 s); music comes as 438 librosa features per frame
(Bailando's composition: 20 MFCC + 20 MFCC delta + 12 chroma + 384 tempogram + onset strength
+ onset beats). Plain Python and numpy only: the timeline document, project files and every
layer of the model import these without pulling in torch.
"""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError

FPS = 20
FEATURE_DIM = 263
MUSIC_DIM = 438
MIN_FRAMES = 40
MAX_FRAMES = 196


def check_frames(frames: int | None) -> int | None:
    """A segment's length in feature rows (None: "auto", the duration predictor decides)."""
    if frames is None:
        return None
    if isinstance(frames, bool) or not isinstance(frames, (int, np.integer)):
        raise InvalidInputError(f"frames must be a whole number or 'auto', got {frames!r}")
    if not MIN_FRAMES <= int(frames) <= MAX_FRAMES:
        raise InvalidInputError(
            f"frames must lie in {MIN_FRAMES}..{MAX_FRAMES} ({MIN_FRAMES / FPS:g} s to {MAX_FRAMES / FPS:g} s "
            f"at {FPS} fps), got {frames}; split a longer motion into several segments, or use auto"
        )
    return int(frames)


def check_prompt(prompt: str) -> str:
    """The prompt without surrounding blanks; an empty one is refused."""
    if not isinstance(prompt, str) or not prompt.strip():
        raise InvalidInputError(
            "the prompt is empty: a segment needs a prompt that describes the motion, e.g. 'a person walks forward'")
    return prompt.strip()
