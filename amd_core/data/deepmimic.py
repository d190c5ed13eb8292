"""DeepMimic's humanoid clips (JSON, quaternions): finding them, forward kinematics, SMPL-22 mapping.

A motion file is ``{"Loop": "wrap"|"none", "Frames": [[duration, root x y z, root w x y z,
then per joint in ID order: a w,x,y,z quaternion (spherical), one angle about the local Z
axis (revolute), nothing (fixed)], ...]}``; the skeleton (joint order, parents, attachment
offsets in metres) is ``characters/humanoid3d.txt``. Y is up, the character faces +X with its
right side on +Z (a right-handed frame, like SMPL's), frame durations vary per clip (8 to 62
ms), the last frame's duration is 0.

DeepMimic has 15 joints (root, chest, neck, hips, knees, ankles, shoulders, elbows, wrists)
where SMPL-22 has 22: there are no toes, no head joint above the neck, one spine joint, no
collars. Missing joints are interpolated between, or extended from, real ones:

=============  ===============================================================================
SMPL joint     DeepMimic source
=============  ===============================================================================
pelvis         root
l_hip, r_hip   left_hip, right_hip
spine1         midpoint of root and chest
spine2         chest
spine3         chest + 0.25 (neck - chest): where SMPL's collars branch, 0.29 m above the pelvis
neck           neck
head           extended 0.10 m up the neck's axis (the head sphere's centre is 0.175 m up)
l/r_collar     0.6 neck + 0.4 shoulder: between the neck and the shoulder, at shoulder height
l/r_shoulder   left/right_shoulder
l/r_elbow      left/right_elbow
l/r_wrist      left/right_wrist (a fixed joint: its position follows the elbow)
l/r_knee       left/right_knee
l/r_ankle      left/right_ankle
l/r_foot       extended to the ball of the foot: (0.12, -0.045, 0) m in the ankle's frame,
               the front of DeepMimic's foot box
=============  ===============================================================================

Locomotion and dance clips are single cycles (0.8 s of running, 1.3 s of walking), shorter
than any segment the model learns from, and their last pose only roughly matches their first.
They are tiled to at least `LOOP_SECONDS` the way the builder joins two clips (see
transitions.py): the cycle is joined to itself at its best-matching pair of frames, with
the small mismatch blended away, each repeat carrying on from where the last one ended in
the cycle's own direction (the actor's facing drifts by up to 15 degrees over a cycle; turning
every repeat by that much would make a straight walk go round in circles).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from amd_core.data.clips import TARGET_FPS, SourceClip, resample_at_times
from amd_core.data.transitions import join
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.rotations import qmul, qnormalize, qrot
from amd_core.skeleton import JOINT_NAMES, forward_kinematics

LICENCE = "MIT"
ATTRIBUTION = "DeepMimic (Peng et al. 2018), https://github.com/xbpeng/DeepMimic, MIT licence"
LOOP_SECONDS = 8.0
# Contents whose clip is one cycle of a motion that repeats (a flip or a get-up does not).
CYCLIC_CONTENTS = frozenset(
    {"deepmimic-walk", "deepmimic-run", "deepmimic-jog", "deepmimic-stealthy-walk", "deepmimic-zombie-walk",
     "deepmimic-crawl", "deepmimic-dance-a", "deepmimic-dance-b"}
)  # fmt: skip

HEAD_OFFSET = np.array([0.0, 0.10, 0.0])  # in the neck's frame
TOE_OFFSET = np.array([0.12, -0.045, 0.0])  # in the ankle's frame

# SMPL-22 joint -> ((DeepMimic point, weight), ...); "head" and "*_toe" are the extended points.
DEEPMIMIC_TO_SMPL: dict[str, tuple[tuple[str, float], ...]] = {
    "pelvis": (("root", 1.0),),
    "l_hip": (("left_hip", 1.0),),
    "r_hip": (("right_hip", 1.0),),
    "spine1": (("root", 0.5), ("chest", 0.5)),
    "l_knee": (("left_knee", 1.0),),
    "r_knee": (("right_knee", 1.0),),
    "spine2": (("chest", 1.0),),
    "l_ankle": (("left_ankle", 1.0),),
    "r_ankle": (("right_ankle", 1.0),),
    "spine3": (("chest", 0.75), ("neck", 0.25)),
    "l_foot": (("left_toe", 1.0),),
    "r_foot": (("right_toe", 1.0),),
    "neck": (("neck", 1.0),),
    "l_collar": (("neck", 0.6), ("left_shoulder", 0.4)),
    "r_collar": (("neck", 0.6), ("right_shoulder", 0.4)),
    "head": (("head", 1.0),),
    "l_shoulder": (("left_shoulder", 1.0),),
    "r_shoulder": (("right_shoulder", 1.0),),
    "l_elbow": (("left_elbow", 1.0),),
    "r_elbow": (("right_elbow", 1.0),),
    "l_wrist": (("left_wrist", 1.0),),
    "r_wrist": (("right_wrist", 1.0),),
}

DOFS = {"none": 0, "spherical": 4, "revolute": 1, "fixed": 0}


def read_skeleton(path: Path) -> tuple[tuple[str, ...], tuple[int, ...], tuple[str, ...], np.ndarray]:
    """(names, parents, joint types, offsets (J, 3)) of a DeepMimic character file."""
    try:
        joints = json.loads(Path(path).read_text(encoding="utf-8"))["Skeleton"]["Joints"]
        joints = sorted(joints, key=lambda j: int(j["ID"]))
        names = tuple(str(j["Name"]) for j in joints)
        parents = tuple(int(j["Parent"]) for j in joints)
        types = tuple(str(j["Type"]) for j in joints)
        offsets = np.array([[float(j["AttachX"]), float(j["AttachY"]), float(j["AttachZ"])] for j in joints])
    except FileNotFoundError:
        raise FileFormatError(path, "the character file is missing; DeepMimic keeps it in characters/humanoid3d.txt") from None
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise FileFormatError(path, f"not a DeepMimic character: {error}") from None
    unknown = sorted(set(types) - set(DOFS))
    if unknown:
        raise FileFormatError(path, f"unknown joint types {unknown}; expected {sorted(DOFS)}")
    return names, parents, types, offsets


def read_frames(path: Path, expected_width: int) -> np.ndarray:
    """The (F, width) frame table of a motion file."""
    try:
        motion = json.loads(Path(path).read_text(encoding="utf-8"))
        frames = np.asarray(motion["Frames"], dtype=np.float64)
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as error:
        raise FileFormatError(path, f"not a DeepMimic motion ({{\"Loop\": ..., \"Frames\": [[...], ...]}}): {error}") from None
    if frames.ndim != 2 or frames.shape[1] != expected_width or len(frames) < 2:
        raise FileFormatError(path, f"expected at least 2 frames of {expected_width} numbers, got shape {frames.shape}")
    return frames


def _axis_angle_z(angle: np.ndarray) -> np.ndarray:
    quats = np.zeros(angle.shape + (4,))
    quats[..., 0] = np.cos(angle / 2)
    quats[..., 3] = np.sin(angle / 2)
    return quats


def joint_positions(frames: np.ndarray, parents, types, offsets) -> tuple[np.ndarray, np.ndarray]:
    """World positions (F, J, 3) and world rotations of each joint from a DeepMimic frame table."""
    count = len(frames)
    local = np.zeros((count, len(types), 4))
    local[..., 0] = 1.0
    local[:, 0] = qnormalize(frames[:, 4:8])
    column = 8
    for joint, kind in enumerate(types):
        if joint == 0:
            continue
        if kind == "spherical":
            local[:, joint] = qnormalize(frames[:, column:column + 4])
        elif kind == "revolute":
            local[:, joint] = _axis_angle_z(frames[:, column])
        column += DOFS[kind]
    positions = forward_kinematics(parents, offsets, local, frames[:, 1:4])
    # World rotations, for the points extended beyond the last joints.
    world = local.copy()
    for joint, parent in enumerate(parents):
        if parent >= 0:
            world[:, joint] = qmul(world[:, parent], local[:, joint])
    return positions, world


def deepmimic_to_smpl(names, positions: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """SMPL-22 joints (F, 22, 3) from DeepMimic joint positions and world rotations."""
    points = {name: positions[:, k] for k, name in enumerate(names)}
    points["head"] = points["neck"] + qrot(rotations[:, names.index("neck")], np.broadcast_to(HEAD_OFFSET, (len(positions), 3)))
    for side in ("left", "right"):
        ankle = names.index(f"{side}_ankle")
        points[f"{side}_toe"] = points[f"{side}_ankle"] + qrot(rotations[:, ankle], np.broadcast_to(TOE_OFFSET, (len(positions), 3)))
    joints = np.zeros((len(positions), len(JOINT_NAMES), 3))
    for row, smpl_name in enumerate(JOINT_NAMES):
        for source, weight in DEEPMIMIC_TO_SMPL[smpl_name]:
            if source not in points:
                raise InvalidInputError(f"the character has no joint {source!r} (needed for SMPL's {smpl_name})")
            joints[:, row] += weight * points[source]
    return joints


def tile_cycle(joints: np.ndarray, frames: int) -> np.ndarray:
    """A cycle (F, 22, 3) repeated until it has at least `frames` frames, each repeat joined on."""
    tiled = joints
    while len(tiled) < frames:
        tiled = join(tiled, joints, search=max(2, len(joints) // 3), align_heading=False).joints
    return tiled


def find_clips(source: Path) -> tuple[list[SourceClip], list[Path]]:
    """Every motion of a DeepMimic data folder (with characters/ and motions/)."""
    source = Path(source)
    motions = source / "motions"
    if not (source / "characters" / "humanoid3d.txt").is_file() or not motions.is_dir():
        raise InvalidInputError(
            f"{source} is not a DeepMimic data folder: it needs characters/humanoid3d.txt and motions/humanoid3d_*.txt"
        )
    clips = []
    for path in sorted(motions.glob("humanoid3d_*.txt")):
        content = path.stem.removeprefix("humanoid3d_").replace("_", "-")
        clips.append(SourceClip(f"deepmimic_{content}", path, f"deepmimic-{content}", "normal", "deepmimic"))
    if not clips:
        raise InvalidInputError(f"no humanoid3d_*.txt motion in {motions}")
    return clips, []


def load_joints(clip: SourceClip) -> np.ndarray:
    """A DeepMimic clip as SMPL-22 joints (F, 22, 3) at 20 fps, cycles tiled (module docstring)."""
    names, parents, types, offsets = read_skeleton(clip.path.parent.parent / "characters" / "humanoid3d.txt")
    width = 8 + sum(DOFS[t] for t in types[1:])
    frames = read_frames(clip.path, width)
    positions, rotations = joint_positions(frames, parents, types, offsets)
    times = np.concatenate([[0.0], np.cumsum(frames[:-1, 0])])
    joints = resample_at_times(deepmimic_to_smpl(names, positions, rotations), times, TARGET_FPS)
    if clip.content in CYCLIC_CONTENTS:
        joints = tile_cycle(joints, int(LOOP_SECONDS * TARGET_FPS))
    return joints
