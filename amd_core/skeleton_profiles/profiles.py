"""The skeleton profiles: rigs a motion is read from and written onto.

A profile names a rig's joints, their hierarchy and its rest pose (offsets in metres, Y up,
the character facing +Z with its left side on +X, as SMPL and BVH have it), and says which
SMPL-22 joint drives each of its joints (its world rotation follows that joint's, see
`amd_core.skeleton_profiles.retarget`). Importing any skeleton goes through
`amd_core.skeleton_profiles.matching`, which maps joints by name and hierarchy; a profile
only adds how to recognise its rig by name and, where a rig needs one (Bandai-Namco, whose
spine has one joint fewer), an explicit table of SMPL joints as blends of its joints.

Rest poses (authored here with each rig's joint names and typical proportions, not copied
from any character file):

=========  ===========================================  =====================================
profile    joint names and hierarchy                    rest pose
=========  ===========================================  =====================================
smpl       HumanML3D's SMPL-22 (pelvis, l_hip, ...)     the target skeleton, arms hanging down
mixamo     Mixamo's ``mixamorig:`` rig without fingers  T-pose
unreal     Unreal Engine 4 mannequin (pelvis, spine_01   A-pose (arms 45 degrees down)
           ..03, clavicle_l, upperarm_l, thigh_l, ...)
rokoko     Rokoko Studio's Newton body (Hips, Spine1    T-pose
           ..4, LeftThigh, LeftShin, LeftToe, ...)
cmu        CMU mocap BVH conversion (Hips, LHipJoint,   T-pose
           LeftUpLeg, LowerBack, Spine1, Neck1, ...)
bandai     Bandai-Namco-Research-Motiondataset          its own: bones along the joints' X axes
=========  ===========================================  =====================================
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.skeleton import JOINT_NAMES, PARENTS

# A row: (joint, parent or None, offset from the parent in cm, the SMPL-22 joint driving it).
Row = tuple[str, str | None, tuple[float, float, float], str]


@dataclass(frozen=True, eq=False)
class SkeletonProfile:
    key: str                       # what --rig takes
    title: str                     # how messages name the rig
    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray            # (J, 3) metres, rest pose
    drivers: tuple[int, ...]       # (J,) SMPL-22 joint index each joint follows
    end_sites: Mapping[int, np.ndarray] = field(default_factory=dict)  # leaf joint -> (3,) metres
    # SMPL joint name -> ((rig joint, weight), ...), for rigs the generic matching cannot read.
    import_table: Mapping[str, tuple[tuple[str, float], ...]] | None = None

    @property
    def num_joints(self) -> int:
        return len(self.names)


def _profile(key: str, title: str, rows: list[Row], end_sites: dict[str, tuple[float, float, float]],
             import_table=None) -> SkeletonProfile:
    names = tuple(r[0] for r in rows)
    index = {n: i for i, n in enumerate(names)}
    parents = tuple(-1 if r[1] is None else index[r[1]] for r in rows)
    if any(p >= i for i, p in enumerate(parents)):
        raise AssertionError(f"profile {key}: a parent must come before its children")
    offsets = np.array([r[2] for r in rows], dtype=np.float64) / 100.0
    drivers = tuple(JOINT_NAMES.index(r[3]) for r in rows)
    ends = {index[n]: np.asarray(o, dtype=np.float64) / 100.0 for n, o in end_sites.items()}
    return SkeletonProfile(key, title, names, parents, offsets, drivers, MappingProxyType(ends),
                           None if import_table is None else MappingProxyType(import_table))


def _mirrored(rows: list[Row], rename) -> list[Row]:
    """Rows of the left side and the spine, then right-side copies (names through `rename`, X negated)."""
    left = {r[0] for r in rows if rename(r[0]) != r[0]}

    def right_driver(driver: str) -> str:
        return "r_" + driver[2:] if driver.startswith("l_") else driver

    right = [(rename(name), rename(parent) if parent in left else parent, (-x, y, z), right_driver(driver))
             for name, parent, (x, y, z), driver in rows if name in left]
    return list(rows) + right


def _mirror_ends(ends: dict, rename) -> dict:
    return {**ends, **{rename(n): (-x, y, z) for n, (x, y, z) in ends.items() if rename(n) != n}}


# ----- SMPL-22: the target skeleton (the exporters take its offsets from the motion itself).
def _smpl() -> SkeletonProfile:
    from amd_core.bvh.writer import END_SITE_OFFSETS
    from amd_core.skeleton import target_offsets

    offsets = target_offsets() * 100.0
    rows = [(n, None if p < 0 else JOINT_NAMES[p], tuple(offsets[i]), n)
            for i, (n, p) in enumerate(zip(JOINT_NAMES, PARENTS))]
    ends = {JOINT_NAMES[j]: tuple(np.asarray(o) * 100.0) for j, o in END_SITE_OFFSETS.items()}
    return _profile("smpl", "SMPL-22", rows, ends)


# ----- Mixamo: T-pose, arms along +-X, the rig's joint names with its namespace.
def _mixamo() -> SkeletonProfile:
    m = "mixamorig:"
    rename = lambda n: n.replace("Left", "Right")  # noqa: E731
    left: list[Row] = [
        (m + "Hips", None, (0.0, 0.0, 0.0), "pelvis"),
        (m + "Spine", m + "Hips", (0.0, 9.9, 0.5), "spine1"),
        (m + "Spine1", m + "Spine", (0.0, 11.7, 0.0), "spine2"),
        (m + "Spine2", m + "Spine1", (0.0, 13.4, 0.0), "spine3"),
        (m + "Neck", m + "Spine2", (0.0, 15.0, -0.5), "neck"),
        (m + "Head", m + "Neck", (0.0, 10.3, 1.2), "head"),
        (m + "LeftShoulder", m + "Spine2", (6.1, 9.1, -0.8), "l_collar"),
        (m + "LeftArm", m + "LeftShoulder", (12.9, 0.0, 0.0), "l_shoulder"),
        (m + "LeftForeArm", m + "LeftArm", (27.4, 0.0, 0.0), "l_elbow"),
        (m + "LeftHand", m + "LeftForeArm", (27.6, 0.0, 0.0), "l_wrist"),
        (m + "LeftUpLeg", m + "Hips", (9.1, -6.7, -0.2), "l_hip"),
        (m + "LeftLeg", m + "LeftUpLeg", (0.0, -40.6, 0.3), "l_knee"),
        (m + "LeftFoot", m + "LeftLeg", (0.0, -42.1, -1.5), "l_ankle"),
        (m + "LeftToeBase", m + "LeftFoot", (0.0, -8.8, 10.4), "l_foot"),
    ]
    ends = {m + "Head": (0.0, 18.5, 0.0), m + "LeftHand": (9.0, 0.0, 0.0), m + "LeftToeBase": (0.0, 0.0, 8.0)}
    return _profile("mixamo", "Mixamo", _mirrored(left, rename), _mirror_ends(ends, rename))


# ----- Unreal Engine 4 mannequin: A-pose, arms 45 degrees below the horizontal.
def _unreal() -> SkeletonProfile:
    rename = lambda n: n[:-2] + "_r" if n.endswith("_l") else n  # noqa: E731
    d = np.sqrt(0.5)
    left: list[Row] = [
        ("pelvis", None, (0.0, 0.0, 0.0), "pelvis"),
        ("spine_01", "pelvis", (0.0, 10.8, -1.0), "spine1"),
        ("spine_02", "spine_01", (0.0, 13.0, 0.0), "spine2"),
        ("spine_03", "spine_02", (0.0, 12.0, 0.5), "spine3"),
        ("neck_01", "spine_03", (0.0, 14.5, -0.5), "neck"),
        ("head", "neck_01", (0.0, 9.5, 1.5), "head"),
        ("clavicle_l", "spine_03", (3.8, 11.0, 0.0), "l_collar"),
        ("upperarm_l", "clavicle_l", (15.8, 0.0, 0.0), "l_shoulder"),
        ("lowerarm_l", "upperarm_l", (30.3 * d, -30.3 * d, 0.0), "l_elbow"),
        ("hand_l", "lowerarm_l", (26.9 * d, -26.9 * d, 0.0), "l_wrist"),
        ("thigh_l", "pelvis", (9.0, -5.0, 0.0), "l_hip"),
        ("calf_l", "thigh_l", (0.0, -45.0, 0.0), "l_knee"),
        ("foot_l", "calf_l", (0.0, -42.0, -1.0), "l_ankle"),
        ("ball_l", "foot_l", (0.0, -10.0, 13.0), "l_foot"),
    ]
    ends = {"head": (0.0, 18.0, 0.0), "hand_l": (6.4 * d, -6.4 * d, 0.0), "ball_l": (0.0, 0.0, 6.0)}
    return _profile("unreal", "Unreal mannequin", _mirrored(left, rename), _mirror_ends(ends, rename))


# ----- Rokoko Studio's Newton body: T-pose, four spine joints.
def _rokoko() -> SkeletonProfile:
    rename = lambda n: n.replace("Left", "Right")  # noqa: E731
    left: list[Row] = [
        ("Hips", None, (0.0, 0.0, 0.0), "pelvis"),
        ("Spine1", "Hips", (0.0, 9.0, 0.0), "spine1"),
        ("Spine2", "Spine1", (0.0, 9.5, 0.0), "spine2"),
        ("Spine3", "Spine2", (0.0, 9.5, 0.0), "spine2"),
        ("Spine4", "Spine3", (0.0, 9.5, 0.0), "spine3"),
        ("Neck", "Spine4", (0.0, 12.0, 0.0), "neck"),
        ("Head", "Neck", (0.0, 10.0, 0.0), "head"),
        ("LeftShoulder", "Spine4", (4.0, 8.0, 0.0), "l_collar"),
        ("LeftArm", "LeftShoulder", (13.0, 0.0, 0.0), "l_shoulder"),
        ("LeftForeArm", "LeftArm", (27.0, 0.0, 0.0), "l_elbow"),
        ("LeftHand", "LeftForeArm", (25.0, 0.0, 0.0), "l_wrist"),
        ("LeftThigh", "Hips", (8.5, -5.0, 0.0), "l_hip"),
        ("LeftShin", "LeftThigh", (0.0, -42.0, 0.0), "l_knee"),
        ("LeftFoot", "LeftShin", (0.0, -41.0, 0.0), "l_ankle"),
        ("LeftToe", "LeftFoot", (0.0, -7.0, 13.0), "l_foot"),
    ]
    ends = {"Head": (0.0, 18.0, 0.0), "LeftHand": (8.0, 0.0, 0.0), "LeftToe": (0.0, 0.0, 6.0)}
    return _profile("rokoko", "Rokoko", _mirrored(left, rename), _mirror_ends(ends, rename))


# ----- CMU's mocap BVH conversion (the 31-joint naming), without fingers: T-pose.
def _cmu() -> SkeletonProfile:
    rename = lambda n: "RHipJoint" if n == "LHipJoint" else n.replace("Left", "Right")  # noqa: E731
    left: list[Row] = [
        ("Hips", None, (0.0, 0.0, 0.0), "pelvis"),
        ("LHipJoint", "Hips", (0.0, 0.0, 0.0), "pelvis"),
        ("LeftUpLeg", "LHipJoint", (9.5, -7.0, 0.0), "l_hip"),
        ("LeftLeg", "LeftUpLeg", (0.0, -41.5, 0.0), "l_knee"),
        ("LeftFoot", "LeftLeg", (0.0, -41.0, 0.0), "l_ankle"),
        ("LeftToeBase", "LeftFoot", (0.0, -4.0, 11.0), "l_foot"),
        ("LowerBack", "Hips", (0.0, 0.0, 0.0), "spine1"),
        ("Spine", "LowerBack", (0.0, 11.0, 0.0), "spine2"),
        ("Spine1", "Spine", (0.0, 11.5, 0.0), "spine3"),
        ("Neck", "Spine1", (0.0, 0.0, 0.0), "neck"),
        ("Neck1", "Neck", (0.0, 9.5, 0.0), "neck"),
        ("Head", "Neck1", (0.0, 9.0, 0.0), "head"),
        ("LeftShoulder", "Spine1", (0.0, 0.0, 0.0), "l_collar"),
        ("LeftArm", "LeftShoulder", (17.5, 5.0, 0.0), "l_shoulder"),
        ("LeftForeArm", "LeftArm", (28.0, 0.0, 0.0), "l_elbow"),
        ("LeftHand", "LeftForeArm", (24.0, 0.0, 0.0), "l_wrist"),
    ]
    ends = {"Head": (0.0, 16.0, 0.0), "LeftHand": (8.0, 0.0, 0.0), "LeftToeBase": (0.0, 0.0, 5.5)}
    return _profile("cmu", "CMU", _mirrored(left, rename), _mirror_ends(ends, rename))


# ----- Bandai-Namco-Research-Motiondataset: bones along each joint's own X axis.
BANDAI_TO_SMPL: dict[str, tuple[tuple[str, float], ...]] = {
    "pelvis": (("Hips", 1.0),),
    "l_hip": (("UpperLeg_L", 1.0),),
    "r_hip": (("UpperLeg_R", 1.0),),
    "spine1": (("Spine", 1.0),),
    "l_knee": (("LowerLeg_L", 1.0),),
    "r_knee": (("LowerLeg_R", 1.0),),
    "spine2": (("Spine", 0.3), ("Chest", 0.7)),
    "l_ankle": (("Foot_L", 1.0),),
    "r_ankle": (("Foot_R", 1.0),),
    "spine3": (("Chest", 1.0),),
    "l_foot": (("Toes_L", 1.0),),
    "r_foot": (("Toes_R", 1.0),),
    "neck": (("Neck", 1.0),),
    "l_collar": (("Shoulder_L", 1.0),),
    "r_collar": (("Shoulder_R", 1.0),),
    "head": (("Head", 1.0),),
    "l_shoulder": (("UpperArm_L", 1.0),),
    "r_shoulder": (("UpperArm_R", 1.0),),
    "l_elbow": (("LowerArm_L", 1.0),),
    "r_elbow": (("LowerArm_R", 1.0),),
    "l_wrist": (("Hand_L", 1.0),),
    "r_wrist": (("Hand_R", 1.0),),
}


def _bandai() -> SkeletonProfile:
    rows: list[Row] = [
        ("Hips", None, (0.0, 0.0, 0.0), "pelvis"),
        ("Spine", "Hips", (15.7, 0.0, 0.0), "spine1"),
        ("Chest", "Spine", (9.0, -0.4, 0.0), "spine3"),
        ("Neck", "Chest", (16.4, 0.0, 0.0), "neck"),
        ("Head", "Neck", (6.5, 0.0, 0.0), "head"),
        ("Shoulder_L", "Chest", (13.0, -0.2, 5.0), "l_collar"),
        ("UpperArm_L", "Shoulder_L", (5.3, 0.0, 0.0), "l_shoulder"),
        ("LowerArm_L", "UpperArm_L", (24.3, 0.0, 0.0), "l_elbow"),
        ("Hand_L", "LowerArm_L", (22.3, 0.0, 0.0), "l_wrist"),
        ("Shoulder_R", "Chest", (13.0, -0.2, -5.0), "r_collar"),
        ("UpperArm_R", "Shoulder_R", (-5.3, 0.0, 0.0), "r_shoulder"),
        ("LowerArm_R", "UpperArm_R", (-24.3, 0.0, 0.0), "r_elbow"),
        ("Hand_R", "LowerArm_R", (-22.3, 0.0, 0.0), "r_wrist"),
        ("UpperLeg_L", "Hips", (-2.2, -6.5, 0.0), "l_hip"),
        ("LowerLeg_L", "UpperLeg_L", (39.1, 0.0, 0.0), "l_knee"),
        ("Foot_L", "LowerLeg_L", (41.0, 0.0, 0.0), "l_ankle"),
        ("Toes_L", "Foot_L", (11.8, 0.0, 0.0), "l_foot"),
        ("UpperLeg_R", "Hips", (-2.2, 6.5, 0.0), "r_hip"),
        ("LowerLeg_R", "UpperLeg_R", (-39.1, 0.0, 0.0), "r_knee"),
        ("Foot_R", "LowerLeg_R", (-41.0, 0.0, 0.0), "r_ankle"),
        ("Toes_R", "Foot_R", (-11.8, 0.0, 0.0), "r_foot"),
    ]
    ends = {"Head": (8.0, 0.0, 0.0), "Hand_L": (8.0, 0.0, 0.0), "Hand_R": (-8.0, 0.0, 0.0),
            "Toes_L": (5.0, 0.0, 0.0), "Toes_R": (-5.0, 0.0, 0.0)}
    return _profile("bandai", "Bandai-Namco", rows, ends, import_table=BANDAI_TO_SMPL)


_BUILDERS = {"smpl": _smpl, "mixamo": _mixamo, "unreal": _unreal, "rokoko": _rokoko, "cmu": _cmu,
             "bandai": _bandai}
RIGS: tuple[str, ...] = tuple(_BUILDERS)
_CACHE: dict[str, SkeletonProfile] = {}


def get_profile(key: str) -> SkeletonProfile:
    """The profile `key` (one of `RIGS`)."""
    key = str(key).lower()
    if key not in _BUILDERS:
        raise InvalidInputError(f"no skeleton profile {key!r}; choose one of {', '.join(RIGS)}")
    if key not in _CACHE:
        _CACHE[key] = _BUILDERS[key]()
    return _CACHE[key]


def recognise(names: tuple[str, ...]) -> SkeletonProfile | None:
    """The profile whose rig these joint names come from, or None for another naming."""
    present = set(names)
    lower = {n.lower() for n in names}
    if set(JOINT_NAMES) <= present:
        return get_profile("smpl")
    if {"Hips", "Chest", "UpperLeg_L", "LowerLeg_L", "Foot_L", "Toes_L", "Hand_L"} <= present:
        return get_profile("bandai")
    if any(n.startswith("mixamorig") for n in lower):
        return get_profile("mixamo")
    if {"pelvis", "thigh_l", "calf_l", "foot_l", "upperarm_l"} <= lower:
        return get_profile("unreal")
    if {"LeftThigh", "LeftShin"} <= present:
        return get_profile("rokoko")
    if {"LHipJoint", "LowerBack"} & present or {"LeftHip", "LeftKnee", "LeftAnkle"} <= present:
        return get_profile("cmu")
    if {"LeftUpLeg", "LeftLeg", "LeftFoot", "LeftArm", "LeftForeArm"} <= present:
        return get_profile("mixamo")  # Mixamo's names without the namespace
    return None
