"""Which feet touch the floor in each frame, for highlighting them in the viewport.

The rule is HumanML3D's: a foot joint is in contact when its squared displacement to the next
frame is below 0.002 m^2. The viewport also asks that it be near the floor, so that a foot
held still in the air (a pose at the top of a kick) is not lit as planted.
"""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.features import FOOT_CONTACT_THRESHOLD, foot_contacts
from amd_core.skeleton import FOOT_JOINTS

# Ankles sit higher above the floor than toes when the foot is planted (metres).
CONTACT_HEIGHTS = (0.12, 0.06, 0.12, 0.06)


def detect_foot_contacts(
    joints: np.ndarray,
    floor_height: float = 0.0,
    heights: tuple[float, ...] = CONTACT_HEIGHTS,
    threshold: float = FOOT_CONTACT_THRESHOLD,
) -> np.ndarray:
    """(N, 22, 3) joints -> (N, 4) bool contacts of FOOT_JOINTS (l_ankle, l_foot, r_ankle, r_foot).

    Frame i compares with frame i+1, as HumanML3D's feature rows do; the last frame repeats
    the one before it, and a single frame counts as still.
    """
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[-1] != 3 or len(joints) == 0:
        raise InvalidInputError(f"joints must be (frames, joints, 3), got {joints.shape}")
    if len(heights) != len(FOOT_JOINTS):
        raise InvalidInputError(f"give one contact height per foot joint ({len(FOOT_JOINTS)})")
    if len(joints) > 1:
        still = foot_contacts(joints, threshold=threshold) > 0.5
        still = np.concatenate([still, still[-1:]], axis=0)
    else:
        still = np.ones((1, len(FOOT_JOINTS)), dtype=bool)
    low = joints[:, list(FOOT_JOINTS), 1] - floor_height < np.asarray(heights)
    return still & low
