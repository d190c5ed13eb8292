"""Left-right mirroring of motions and their captions: twice the data, and sides learnt.

A clip mirrored across the body's sagittal plane is a real motion of the other side: a wave
of the right hand becomes a wave of the left, a left turn a right turn. Mirroring joints is
exact (negate the lateral axis, swap each left joint with its right twin), so it is done on
world joints before the HumanML3D pipeline, which then derives every feature (rotations,
velocities, contacts) of the mirrored motion as it does for any capture. The caption is
mirrored by swapping the words that name a side.
"""

from __future__ import annotations

import re

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.skeleton import JOINT_NAMES

MIRROR_PREFIX = "mirror-"


def _mirror_order() -> list[int]:
    """Joint j of a mirrored pose is joint order[j] of the original (l_hip <-> r_hip, ...)."""
    index = {name: i for i, name in enumerate(JOINT_NAMES)}
    order = []
    for name in JOINT_NAMES:
        if name.startswith("l_"):
            order.append(index["r_" + name[2:]])
        elif name.startswith("r_"):
            order.append(index["l_" + name[2:]])
        else:
            order.append(index[name])
    return order


def mirror_joints(joints: np.ndarray) -> np.ndarray:
    """Joints (..., 22, 3) mirrored left to right: x negated, left and right joints swapped."""
    joints = np.asarray(joints)
    if joints.ndim < 2 or joints.shape[-2:] != (len(JOINT_NAMES), 3):
        raise InvalidInputError(f"mirroring needs (..., {len(JOINT_NAMES)}, 3) joints, got {joints.shape}")
    mirrored = joints[..., _mirror_order(), :].copy()
    mirrored[..., 0] *= -1
    return mirrored


_SIDE_WORDS = {
    "left": "right", "right": "left",
    "leftward": "rightward", "rightward": "leftward",
    "leftwards": "rightwards", "rightwards": "leftwards",
    "clockwise": "counterclockwise", "counterclockwise": "clockwise",
    "anticlockwise": "clockwise",
}  # fmt: skip
_SIDE_PATTERN = re.compile(r"\b(" + "|".join(sorted(_SIDE_WORDS, key=len, reverse=True)) + r")\b", re.IGNORECASE)


def _swap(match: re.Match) -> str:
    word = match.group(0)
    swapped = _SIDE_WORDS[word.lower()]
    return swapped.capitalize() if word[0].isupper() else swapped


def mirror_caption(caption: str) -> str:
    """The caption of the mirrored motion: "waves the left hand" -> "waves the right hand"."""
    return _SIDE_PATTERN.sub(_swap, caption)


def mirror_label(content: str) -> str:
    """A content label of the mirrored motion ("wave-left-hand" -> "wave-right-hand")."""
    return re.sub(r"(?<![a-z])(left|right)(?![a-z])", lambda m: "right" if m.group(1) == "left" else "left", content)


def mirrored_name(name: str) -> str:
    return MIRROR_PREFIX + name


def is_mirrored(name: str) -> bool:
    return name.startswith(MIRROR_PREFIX)
