"""Retargeting a RigidMotion on SMPL-22 onto a profile's skeleton, in that rig's rest pose.

Every joint k of the profile follows one SMPL joint d(k) (the profile's drivers): its world
rotation is the driver's times a fixed rest-pose correction C(k),

    G_profile(k) = G_smpl(d(k)) * C(k),

where C(k) turns k's rest bones onto the directions the SMPL rest pose has for them. A bone of
k is aimed at the first joint below it that has another driver and lies away from k (zero
offsets, as CMU's LHipJoint, are stepped over); its SMPL direction is from d(k) to that joint's
driver. One bone gives C(k) as the shortest arc; several (the pelvis, the chest) give the
least-squares rotation of them all; a joint with no bone below it keeps its parent's C. So in
every frame each profile bone points where the SMPL bone it stands for points, while its length
is the profile's own: a T-pose rig (Mixamo) gets T-pose offsets and rotations that bring its
arms down to where the motion has them.

The root moves along the motion's pelvis path scaled by the ratio of the legs (thigh plus shin,
the mean of both sides) of the profile to those of the motion, so a longer-legged rig takes
longer strides instead of sliding its feet, and stands on the floor where the motion does
(HumanML3D's retargeting scales the root the same way).
"""

from __future__ import annotations

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.pose import RigidMotion
from amd_core.rotations import qbetween, qfix, qinv, qmul, qrot
from amd_core.skeleton import JOINT_NAMES, LEGS
from amd_core.skeleton_profiles.profiles import SkeletonProfile, get_profile

_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
_LEGS = tuple(leg[:3] for leg in LEGS)  # SMPL hip, knee, ankle of each side


def world_rotations(parents, local_rotations: np.ndarray) -> np.ndarray:
    """World rotations (F, J, 4) from local ones by the hierarchy."""
    world = np.empty_like(np.asarray(local_rotations, dtype=np.float64))
    for joint, parent in enumerate(parents):
        world[:, joint] = local_rotations[:, joint] if parent < 0 else qmul(world[:, parent], local_rotations[:, joint])
    return world


def rest_positions(parents, offsets: np.ndarray) -> np.ndarray:
    rest = np.zeros((len(parents), 3))
    for joint, parent in enumerate(parents):
        rest[joint] = offsets[joint] + (rest[parent] if parent >= 0 else 0.0)
    return rest


def rest_corrections(profile: SkeletonProfile, smpl_offsets: np.ndarray) -> np.ndarray:
    """C(k) (J, 4) for each profile joint, given the SMPL rest offsets (22, 3) of the motion."""
    from amd_core.skeleton import PARENTS

    rest_t = rest_positions(profile.parents, profile.offsets)
    rest_s = rest_positions(PARENTS, np.asarray(smpl_offsets, dtype=np.float64))
    children = [[c for c, p in enumerate(profile.parents) if p == j] for j in range(profile.num_joints)]
    drivers = profile.drivers
    corrections = np.tile(_IDENTITY, (profile.num_joints, 1))
    for joint in range(profile.num_joints):
        pairs = []
        for child in children[joint]:
            aim = _aim(child, joint, children, drivers, rest_t)
            if aim is not None:
                target = rest_t[aim] - rest_t[joint]
                source = rest_s[drivers[aim]] - rest_s[drivers[joint]]
                if np.linalg.norm(source) > 1e-9:
                    pairs.append((target, source))
        if not pairs:
            parent = profile.parents[joint]
            corrections[joint] = corrections[parent] if parent >= 0 else _IDENTITY
        elif len(pairs) == 1:
            corrections[joint] = qbetween(pairs[0][0][None], pairs[0][1][None])[0]
        else:
            central = [i for i, child in enumerate(children[joint]) if i < len(pairs)
                       and JOINT_NAMES[drivers[_aim(child, joint, children, drivers, rest_t)]][:2] not in ("l_", "r_")]
            first = central[0] if central else 0
            corrections[joint] = _align_about(pairs[first], [p for i, p in enumerate(pairs) if i != first])
    return corrections


def _aim(child: int, joint: int, children, drivers, rest: np.ndarray) -> int | None:
    """The first joint from `child` down (first children) with another driver, away from `joint`."""
    current = child
    while True:
        if drivers[current] != drivers[joint] and np.linalg.norm(rest[current] - rest[joint]) > 1e-9:
            return current
        if not children[current]:
            return None
        current = children[current][0]


def _align_about(primary, others) -> np.ndarray:
    """The rotation (4,) that turns primary's target onto its source exactly, then turns about
    that direction to bring the other targets nearest their sources (a spine bone first, then
    the hips or collars: the trunk points where the motion's does, its sides as near as the
    rigs' shapes allow)."""
    first = qbetween(primary[0][None], primary[1][None])[0]
    axis = primary[1] / np.linalg.norm(primary[1])
    sine = cosine = 0.0
    for target, source in others:
        turned = qrot(first, target)
        t = turned - np.dot(turned, axis) * axis
        u = source - np.dot(source, axis) * axis
        sine += float(np.dot(axis, np.cross(t, u)))
        cosine += float(np.dot(t, u))
    angle = np.arctan2(sine, cosine)
    twist = np.concatenate([[np.cos(angle / 2)], np.sin(angle / 2) * axis])
    return qmul(twist, first)


def retarget(motion: RigidMotion, rig: str | SkeletonProfile) -> RigidMotion:
    """`motion` (on the SMPL-22 skeleton) as a RigidMotion on the profile `rig`'s skeleton."""
    profile = rig if isinstance(rig, SkeletonProfile) else get_profile(rig)
    if tuple(motion.names) != JOINT_NAMES:
        raise InvalidInputError(
            f"retargeting reads motions on the SMPL-22 skeleton; this one has joints {', '.join(motion.names[:5])}, ...")
    if profile.key == "smpl":
        return motion
    corrections = rest_corrections(profile, motion.offsets)
    world_s = world_rotations(motion.parents, np.asarray(motion.local_rotations, dtype=np.float64))
    world_t = qmul(world_s[:, list(profile.drivers)], np.broadcast_to(corrections, (motion.frames, *corrections.shape)))
    local = np.empty_like(world_t)
    for joint, parent in enumerate(profile.parents):
        local[:, joint] = world_t[:, joint] if parent < 0 else qmul(qinv(world_t[:, parent]), world_t[:, joint])
    local = qfix(local / np.linalg.norm(local, axis=-1, keepdims=True))
    from amd_core.skeleton import PARENTS

    source_rest = rest_positions(PARENTS, np.asarray(motion.offsets, dtype=np.float64))
    profile_rest = rest_positions(profile.parents, profile.offsets)
    scale = _height(profile_rest, 0, _profile_legs(profile)) / _height(source_rest, 0, _LEGS)
    root = np.asarray(motion.root_positions, dtype=np.float64) * scale
    out = RigidMotion(profile.names, profile.parents, profile.offsets.copy(), local, root, motion.fps)
    floor = float(motion.joints()[..., 1].min()) - float(out.joints()[..., 1].min())
    return RigidMotion(profile.names, profile.parents, profile.offsets.copy(), local,
                       root + np.array([0.0, floor, 0.0]), motion.fps)


def _height(rest: np.ndarray, root: int, legs) -> float:
    """How far the root stands above the ankles in the rest pose (the mean of both legs)."""
    return float(np.mean([rest[root, 1] - rest[ankle, 1] for _, _, ankle in legs]))


def _profile_legs(profile: SkeletonProfile):
    """The profile joints standing for SMPL's hip, knee and ankle on each side."""
    first = {}
    for joint, driver in enumerate(profile.drivers):
        first.setdefault(driver, joint)
    return tuple(tuple(first[j] for j in leg) for leg in _LEGS)
