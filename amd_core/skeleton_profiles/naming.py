"""Reading a joint's side and body part from its name, whatever rig named it.

Rigs spell the same joint many ways: ``LeftUpLeg``, ``mixamorig:LeftUpLeg``, ``thigh_l``,
``UpperLeg_L``, ``LHipJoint``, ``l_hip``, ``lShldr``. A name is split into lower-case words
(at a namespace colon, underscores, dots, spaces, dashes, digits and camel-case humps), a
leading or trailing ``left``/``l``/``right``/``r`` word gives the side, and the remaining words
joined give the part (``upleg``, ``thigh``, ``upperleg``, ``hipjoint``, ``hip``).

Parts say roughly where a joint is, not exactly: Mixamo's ``LeftLeg`` is a knee, another rig's
is a thigh; Mixamo's ``LeftShoulder`` is a collar, the 19-joint CMU naming's is the upper arm.
So `amd_core.skeleton_profiles.matching` looks for the end of each limb (hand, foot) by part
and walks up the hierarchy from there, using parts only to confirm or to skip twist joints.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

# Namespaces and prefixes some exporters put before every joint name.
_PREFIXES = re.compile(r"^(mixamorig\d*[_.-]?|(bip0*1|character\d*|model|cc_base|def)[_\s.-]+)", re.IGNORECASE)
_WORDS = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")
_LEFT = frozenset({"left", "l", "lf", "lft"})
_RIGHT = frozenset({"right", "r", "rt", "rgt"})

# Parts of each limb joint, as rigs name them (words joined, lower case, no digits).
HAND = frozenset({"hand", "wrist"})
FOREARM = frozenset({"forearm", "lowerarm", "lowarm", "elbow", "foarm", "loarm"})
UPPER_ARM = frozenset({"arm", "upperarm", "uparm", "shoulder", "shldr", "humerus"})
COLLAR = frozenset({"shoulder", "clavicle", "collar", "clavic", "collarbone"})
ANKLE = frozenset({"foot", "ankle"})
KNEE = frozenset({"leg", "shin", "calf", "knee", "lowerleg", "lowleg", "tibia"})
THIGH = frozenset({"upleg", "thigh", "upperleg", "hip", "femur"})
TOE = frozenset({"toebase", "toe", "toes", "ball"})
HEAD = frozenset({"head"})
NECK = frozenset({"neck"})
PELVIS = frozenset({"hips", "hip", "pelvis"})


@dataclass(frozen=True)
class JointName:
    """A joint's name as read: its side ("L", "R" or None) and its part."""

    name: str
    side: str | None
    part: str


def parse_joint_name(name: str) -> JointName:
    """Side and part of a joint name; see the module docstring for the rules."""
    bare = name.rsplit(":", 1)[-1] if ":" in name else _PREFIXES.sub("", name)
    words = [w.lower() for w in _WORDS.findall(bare)]
    side = None
    if len(words) > 1 and words[0] in _LEFT | _RIGHT:
        side = "L" if words[0] in _LEFT else "R"
        words = words[1:]
    elif len(words) > 1 and words[-1] in _LEFT | _RIGHT:
        side = "L" if words[-1] in _LEFT else "R"
        words = words[:-1]
    part = "".join(w for w in words if not w.isdigit())
    return JointName(name, side, part)
