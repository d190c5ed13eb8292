"""Generated joints -> one `RigidMotion` on the target skeleton's fixed bones.

The model's joint positions stretch their bones from frame to frame (centimetres on the
forearms); a rig cannot. This solve finds, per frame, the local rotations of the SMPL-22
hierarchy whose forward kinematics on the target skeleton's bone lengths come closest to the
generated joints, with the root's path kept exactly:

1. **Skeleton**: the target's bone lengths on the target's rest directions; the two branch
   triangles (pelvis -> hips and spine1, spine3 -> neck and collars) take the motion's own
   shape (`amd_core.bvh.smpl_pose.smpl_offsets`), since the data a model learns from need
   not have the target's right angles there.
2. **Seed**: every bone aimed at the generated child joint, its twist from the hinge cues of
   knees, elbows and feet (`amd_core.bvh.smpl_pose.solve_local_rotations`). The model's 6D
   rotation channels can seed instead (`seed="rot6d"`: their twist, each bone swung onto the
   generated bone); measured on the default model they are the weaker seed. Relative to the
   pelvis they agree with the joints' bone directions to 2.5-7 degrees (median), but their
   root frame drifts in yaw from the integrated root rotation (by up to 140 degrees over a
   turning timeline), and their twist, HumanML3D's shortest arc from the rest pose, turns
   elbows 40-80 degrees off their hinge axis where the hinge cues keep them within 1-4. Both
   seeds end within 0.1 mm of each other's joint positions after the refinement.
3. **Refinement**: Gauss-Newton steps on all joint rotations at once minimise the squared
   distance of every joint to its generated position, so a bone the model made too long or
   too short spreads its error over the chain instead of piling it up at the wrist; a weak
   pull towards the seed fixes what positions cannot see (twist about straight limbs).

`solve_rigid_motion` does this; `amd_core.pose.foot_lock` then pins the feet.
"""

from __future__ import annotations

import numpy as np

from amd_core.bvh.smpl_pose import (
    BRANCHES,
    CHILDREN,
    LEAVES,
    _kabsch,
    _matrix_to_quat,
    _rotation_between,
    smpl_offsets,
    solve_local_rotations,
)
from amd_core.errors import InvalidInputError
from amd_core.features import FEATURE_DIM, LAYOUT
from amd_core.pose.rigid_motion import RigidMotion
from amd_core.rotations import qfix, qinv, qmul, qrot, sixd_to_quat
from amd_core.skeleton import (
    JOINT_NAMES,
    KINEMATIC_CHAINS,
    NUM_JOINTS,
    PARENTS,
    REST_DIRECTIONS,
    target_offsets,
)

DEFAULT_ITERATIONS = 3  # the squared error falls 6.1 -> 3.1 -> 3.0 -> 2.94 (then 2.93, 2.92)
# Pull of each joint's local rotation towards the seed, in squared metres per squared radian:
# one radian away from the seed costs as much as a joint 3 mm off its generated position.
PRIOR_WEIGHT = 1e-5
DAMPING = 1e-7
CHUNK = 256  # frames solved together: small enough to stay in the CPU's caches
# Joints whose rotation moves something (leaves move nothing: they keep their parent's frame).
ROTATING = tuple(j for j in range(NUM_JOINTS) if j not in LEAVES)


def _subtree(joint: int) -> list[int]:
    """The joint and every joint below it."""
    return [joint] + [k for child in CHILDREN[joint] for k in _subtree(child)]


DESCENDANTS = tuple(_subtree(joint) for joint in range(NUM_JOINTS))


def solve_rigid_motion(
    joints: np.ndarray,
    features: np.ndarray | None = None,
    fps: float = 20.0,
    offsets: np.ndarray | None = None,
    iterations: int = DEFAULT_ITERATIONS,
    seed: str = "positions",
) -> RigidMotion:
    """A RigidMotion on fixed bones whose joints follow `joints` (F, 22, 3) metres, Y up.

    `offsets` (22, 3) replace the skeleton (default: the target's bone lengths with the
    motion's branch triangles). `seed` "positions" (default) or "rot6d", which takes the
    twist from `features` (F, 263), the denormalised rows the joints were decoded from.
    The root path is kept exactly.
    """
    joints = _check_joints(joints)
    if seed not in ("positions", "rot6d"):
        raise InvalidInputError(f"seed must be 'positions' or 'rot6d', got {seed!r}")
    if seed == "rot6d" and features is None:
        raise InvalidInputError("seed='rot6d' takes the twist from the features: pass them")
    if features is not None:
        features = np.asarray(features, dtype=np.float64)
        if features.shape != (len(joints), FEATURE_DIM):
            raise InvalidInputError(
                f"features must be ({len(joints)}, {FEATURE_DIM}), one row per joint frame, got {features.shape}")
    offsets = rig_offsets(joints) if offsets is None else np.asarray(offsets, dtype=np.float64)
    if offsets.shape != (NUM_JOINTS, 3):
        raise InvalidInputError(f"offsets must be ({NUM_JOINTS}, 3), got {offsets.shape}")
    joints = separate_coincident(joints, offsets)
    start = seed_from_features(joints, features, offsets) if seed == "rot6d" else solve_local_rotations(joints, offsets)
    local = refine(start, offsets, joints, iterations=iterations)
    return RigidMotion(JOINT_NAMES, PARENTS, offsets, local, joints[:, 0].copy(), fps=float(fps))


def rig_offsets(joints: np.ndarray) -> np.ndarray:
    """The skeleton of a motion (22, 3): target bone lengths, branch triangles from the joints."""
    offsets = smpl_offsets(separate_coincident(_check_joints(joints), target_offsets()))
    return offsets if np.isfinite(offsets).all() else target_offsets()


def separate_coincident(joints: np.ndarray, offsets: np.ndarray, tolerance: float = 1e-6) -> np.ndarray:
    """The joints, with any joint sitting on its parent moved (with all below it) by its rest offset.

    A bone of no length has no direction to solve a rotation from; a frame of a broken or
    placeholder motion can have them (every joint at the root), and becomes the rest pose.
    """
    joints = np.array(joints, dtype=np.float64)
    for joint in range(1, NUM_JOINTS):
        bone = joints[:, joint] - joints[:, PARENTS[joint]]
        flat = np.linalg.norm(bone, axis=-1) < tolerance
        if flat.any():
            shift = joints[flat, PARENTS[joint]] + offsets[joint] - joints[flat, joint]
            joints[np.ix_(flat, DESCENDANTS[joint])] += shift[:, None]
    return joints


def seed_from_features(joints: np.ndarray, features: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Local rotations (F, 22, 4): the 6D channels' twist, each bone swung onto the joints' bone."""
    frames = len(joints)
    per_bone = sixd_to_quat(features[:, LAYOUT.rot6d].reshape(frames, NUM_JOINTS - 1, 6))
    # World rotation of the bone ending at each joint, in the channels' root frame; every
    # HumanML3D chain starts from the root (the arms too), see amd_core.skeleton.
    bone = np.zeros((frames, NUM_JOINTS, 4))
    bone[:, 0, 0] = 1.0
    for chain in KINEMATIC_CHAINS:
        accumulated = bone[:, 0]
        for child in chain[1:]:
            accumulated = qmul(accumulated, per_bone[:, child - 1])
            bone[:, child] = accumulated
    lengths = np.linalg.norm(offsets, axis=-1)

    def bone_vector(child: int) -> np.ndarray:  # the channels' bone, in their root frame
        return qrot(bone[:, child], np.broadcast_to(REST_DIRECTIONS[child] * lengths[child], (frames, 3)))

    world = np.zeros((frames, NUM_JOINTS, 4))
    for joint in range(NUM_JOINTS):
        children = CHILDREN[joint]
        if joint in BRANCHES:
            world[:, joint] = _kabsch_quat(offsets[list(children)], np.stack([bone_vector(c) for c in children], 1))
        elif joint in LEAVES:
            world[:, joint] = world[:, PARENTS[joint]]
        else:
            world[:, joint] = bone[:, children[0]]
    # The channels' frame -> the world: the pelvis as the joints place it.
    pelvis = _kabsch_quat(offsets[list(CHILDREN[0])], joints[:, list(CHILDREN[0])] - joints[:, :1])
    world = qmul(np.broadcast_to(qmul(pelvis, qinv(world[:, 0]))[:, None], world.shape), world)
    world[:, 0] = pelvis
    for joint in range(1, NUM_JOINTS):
        children = CHILDREN[joint]
        if joint in BRANCHES:
            posed = joints[:, list(children)] - joints[:, joint : joint + 1]
            world[:, joint] = _kabsch_quat(offsets[list(children)], posed)
        elif joint in LEAVES:
            world[:, joint] = world[:, PARENTS[joint]]
        else:
            child = children[0]
            current = qrot(world[:, joint], np.broadcast_to(offsets[child], (frames, 3)))
            world[:, joint] = qmul(_shortest_arc(current, joints[:, child] - joints[:, joint]), world[:, joint])
    return _world_to_local(world)


def refine(
    local: np.ndarray,
    offsets: np.ndarray,
    targets: np.ndarray,
    iterations: int = DEFAULT_ITERATIONS,
    prior_weight: float = PRIOR_WEIGHT,
) -> np.ndarray:
    """Gauss-Newton on every frame's rotations: joints towards `targets`, rotations near the start.

    A step turns joint i by a small world-frame rotation d_i about itself, which moves each
    joint k below it by d_i x (p_k - p_i); the step solves the normal equations of all joint
    errors plus the pull of each local rotation towards where it started (the seed). The
    Jacobian is never formed: with a = p_k - p_i and b = p_k - p_j, its block (i, j) is
    sum_k (a.b) I - b a^T over the joints k below both, which moments of each subtree (count,
    sum of p, sum of p p^T) give in closed form.
    """
    seed = np.asarray(local, dtype=np.float64)
    targets = np.asarray(targets, dtype=np.float64)
    local = np.concatenate([_refine_chunk(seed[start : start + CHUNK], offsets, targets[start : start + CHUNK],
                                          iterations, prior_weight)
                            for start in range(0, len(seed), CHUNK)]) if len(seed) else seed.copy()
    local[:, list(LEAVES)] = [1.0, 0.0, 0.0, 0.0]
    return qfix(local)


def _refine_chunk(seed, offsets, targets, iterations: int, prior_weight: float) -> np.ndarray:
    local = seed.copy()
    frames = len(local)
    count = len(ROTATING)
    rotating = list(ROTATING)
    upper, lower = _PAIRS  # i is j itself or an ancestor of j: the joints below j move with both
    eye = np.eye(3)
    for _ in range(iterations):
        world, positions = forward_pose(local, offsets, targets[:, 0])
        residual = targets - positions
        residual[:, 0] = 0.0  # the root is where the targets put it
        n, total, moment, torque, pull = _subtree_sums(positions, residual)
        # C = sum_k (p_k - p_i)(p_k - p_j)^T over the joints k below j = A_j - p_i u_j^T with
        # A_j = sum p_k p_k^T - (sum p_k) p_j^T and u_j = sum p_k - n_j p_j
        p_j = positions[:, rotating]
        a_j = moment[:, rotating] - total[:, rotating, :, None] * p_j[..., None, :]
        u_j = total[:, rotating] - n[rotating][None, :, None] * p_j
        c = a_j[:, _COLUMNS] - positions[:, upper, :, None] * u_j[:, _COLUMNS, None, :]
        block = np.trace(c, axis1=-2, axis2=-1)[..., None, None] * eye - np.swapaxes(c, -1, -2)
        normal = np.zeros((frames, 9 * count * count))
        normal[:, _BLOCK_AT] = block.reshape(frames, -1)
        normal[:, _MIRROR_AT] = block[:, _APART].reshape(frames, -1)
        normal = normal.reshape(frames, 3 * count, 3 * count)
        normal[:, np.arange(3 * count), np.arange(3 * count)] += prior_weight + DAMPING
        # J^T r for joint i: sum_k (p_k - p_i) x r_k
        gradient = torque[:, rotating] - np.cross(positions[:, rotating], pull[:, rotating])
        # the pull towards the seed: psi* = log(local^-1 seed), as a world-frame step G psi*
        gradient = gradient + prior_weight * qrot(world[:, rotating],
                                                  _log(qmul(qinv(local[:, rotating]), seed[:, rotating])))
        step = np.linalg.solve(normal, gradient.reshape(frames, 3 * count, 1))[..., 0].reshape(frames, count, 3)
        in_local = qrot(qinv(world[:, rotating]), step)  # d = G psi  ->  psi = G^-1 d
        local[:, rotating] = qmul(local[:, rotating], _exp(in_local))
        local = local / np.linalg.norm(local, axis=-1, keepdims=True)
    return local


def _ancestor_pairs() -> tuple[np.ndarray, np.ndarray]:
    """Pairs (i, j) of rotating joints with i == j or i an ancestor of j."""
    upper, lower = [], []
    for j in ROTATING:
        joint = j
        while joint >= 0:
            upper.append(joint)
            lower.append(j)
            joint = PARENTS[joint]
    return np.array(upper), np.array(lower)


_PAIRS = _ancestor_pairs()
_ROWS, _COLUMNS = np.searchsorted(ROTATING, _PAIRS[0]), np.searchsorted(ROTATING, _PAIRS[1])
_APART = _ROWS != _COLUMNS


def _flat_places(rows: np.ndarray, columns: np.ndarray, transpose: bool) -> np.ndarray:
    """Where the entries (a, b) of 3x3 blocks (row, column) land in a flattened normal matrix."""
    size = 3 * len(ROTATING)
    a, b = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    if transpose:
        a, b = b, a
        rows, columns = columns, rows
    return ((3 * rows[:, None, None] + a) * size + 3 * columns[:, None, None] + b).reshape(-1)


_BLOCK_AT = _flat_places(_ROWS, _COLUMNS, transpose=False)
_MIRROR_AT = _flat_places(_ROWS[_APART], _COLUMNS[_APART], transpose=True)


def _subtree_sums(positions: np.ndarray, residual: np.ndarray):
    """Over the joints strictly below each joint: count, sum p, sum p p^T, sum p x r, sum r."""
    frames = len(positions)
    n = np.zeros(NUM_JOINTS)
    total = np.zeros((frames, NUM_JOINTS, 3))
    moment = np.zeros((frames, NUM_JOINTS, 3, 3))
    torque = np.zeros((frames, NUM_JOINTS, 3))
    pull = np.zeros((frames, NUM_JOINTS, 3))
    own_moment = positions[..., :, None] * positions[..., None, :]
    own_torque = np.cross(positions, residual)
    for joint in range(NUM_JOINTS - 1, 0, -1):  # children come after their parents
        parent = PARENTS[joint]
        n[parent] += n[joint] + 1
        total[:, parent] += total[:, joint] + positions[:, joint]
        moment[:, parent] += moment[:, joint] + own_moment[:, joint]
        torque[:, parent] += torque[:, joint] + own_torque[:, joint]
        pull[:, parent] += pull[:, joint] + residual[:, joint]
    return n, total, moment, torque, pull


def forward_pose(local: np.ndarray, offsets: np.ndarray, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """World rotations (F, 22, 4) and positions (F, 22, 3) of SMPL-22 local rotations."""
    world = np.zeros_like(local)
    positions = np.zeros(local.shape[:-1] + (3,))
    frames = len(local)
    for joint, parent in enumerate(PARENTS):
        if parent < 0:
            world[:, joint] = local[:, joint]
            positions[:, joint] = root
        else:
            positions[:, joint] = positions[:, parent] + qrot(world[:, parent], np.broadcast_to(offsets[joint], (frames, 3)))
            world[:, joint] = qmul(world[:, parent], local[:, joint])
    return world, positions


def _world_to_local(world: np.ndarray) -> np.ndarray:
    local = np.empty_like(world)
    for joint, parent in enumerate(PARENTS):
        local[:, joint] = world[:, joint] if parent < 0 else qmul(qinv(world[:, parent]), world[:, joint])
    return qfix(local / np.linalg.norm(local, axis=-1, keepdims=True))


def _exp(rotvec: np.ndarray) -> np.ndarray:
    """Rotation vectors (..., 3) -> unit quaternions (..., 4) wxyz."""
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    half = 0.5 * angle
    scale = np.where(angle > 1e-12, np.sin(half) / np.maximum(angle, 1e-12), 0.5)
    return np.concatenate([np.cos(half), rotvec * scale], axis=-1)


def _log(quat: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) -> rotation vectors (..., 3), the short way round."""
    quat = np.where(quat[..., :1] < 0, -quat, quat)
    vector = quat[..., 1:]
    sine = np.linalg.norm(vector, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(sine, quat[..., :1])
    scale = np.where(sine > 1e-12, angle / np.maximum(sine, 1e-12), 2.0)
    return vector * scale


def _shortest_arc(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return _rotation_between(a, b)


def _kabsch_quat(rest: np.ndarray, posed: np.ndarray) -> np.ndarray:
    return _matrix_to_quat(_kabsch(rest, posed))


def _check_joints(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3) or len(joints) == 0:
        raise InvalidInputError(f"joints must be (frames, {NUM_JOINTS}, 3) metres, got shape {joints.shape}")
    if not np.isfinite(joints).all():
        raise InvalidInputError("joints contain NaN or infinite values")
    return joints

