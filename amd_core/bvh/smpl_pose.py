"""Hierarchical (BVH) rotations of an SMPL-22 skeleton solved from joint positions.

A BVH joint's rotation turns the offsets of its children. Positions fix each bone's direction
but not its twist about itself. Every single-child joint starts from the twist-free guess (its
parent's orientation turned by the shortest arc onto the bone, as HumanML3D's IK does), which
points the bone exactly at its child; where the neighbouring bones reveal the twist, it is
turned about the bone to agree with them:

* a bent knee puts the shin in the thigh's bending plane (hips), a bent elbow the forearm in
  the upper arm's (shoulders), and the foot shows which way the shin faces (knees);
* each cue counts by how bent the limb is, since a straight limb says nothing about twist, and
  neighbouring frames are tied together, so passing through straight keeps the twist instead
  of snapping or flipping.

The two joints with several children, pelvis and spine3, get the least-squares rotation of
all their child bones (Wahba's problem, solved with Kabsch's SVD). Their rest offsets are the
motion's own mean child bone vectors: SMPL's pelvis and spine3 triangles are rigid but are not
the target skeleton's right angles (the hips sit 20 degrees below the pelvis), so the target's
offsets could not reproduce the positions; every chain bone keeps the target's offset.
"""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from amd_core.rotations import qfix, qinv, qmul, qrot
from amd_core.skeleton import NUM_JOINTS, PARENTS, REST_DIRECTIONS, target_offsets

BRANCHES = MappingProxyType({0: (1, 2, 3), 9: (12, 13, 14)})  # pelvis -> hips, spine1; spine3 -> neck, collars
LEAVES = (10, 11, 15, 20, 21)
CHILDREN = MappingProxyType({j: tuple(c for c, p in enumerate(PARENTS) if p == j) for j in range(NUM_JOINTS)})

# Twist cues of single-child joints: joint -> (end of the next bone, the rest direction that
# bone leans to from this one, in the joint's rest frame). Knees bend the shin backwards (-Z),
# elbows the forearm forwards (+Z) with the arms hanging as in the rest pose, and the ankle
# swings the foot forwards (+Z) from the shin. All three are hinges: the next bone moves in one
# plane through this bone, and that plane is what sets this bone's twist.
BACKWARDS, FORWARDS = (0.0, 0.0, -1.0), (0.0, 0.0, 1.0)
TWIST_CUES: MappingProxyType[int, tuple[int, tuple[float, float, float]]] = MappingProxyType({
    1: (7, BACKWARDS),  # l_hip: knee bend plane from the l_ankle
    2: (8, BACKWARDS),
    4: (10, FORWARDS),  # l_knee: ankle plane from the l_foot
    5: (11, FORWARDS),
    16: (20, FORWARDS),  # l_shoulder: elbow bend plane from the l_wrist
    17: (21, FORWARDS),
})
# A cue's weight is sin^2 of the bend (1 at a right angle). TWIST_PULL draws the twist back to
# the twist-free guess when no cue speaks for many frames; TWIST_SMOOTH ties neighbouring frames.
TWIST_PULL = 1e-3
TWIST_SMOOTH = 0.2
TWIST_NEWTON_STEPS = 8


def smpl_offsets(joints: np.ndarray, lengths: np.ndarray | None = None) -> np.ndarray:
    """Rest offsets (22, 3): the target skeleton's, with the branch triangles taken from the motion.

    Each branch joint's child vectors are expressed in the frame that best aligns the target's
    offsets with them (Kabsch, per frame), averaged over the clip and scaled to the bone
    lengths, so the rest pose stays the familiar one while matching the motion's shape.
    `lengths` (21,) replaces the target's bone lengths (joints 1..21) when given.
    """
    offsets = target_offsets()
    if lengths is not None:
        offsets[1:] = REST_DIRECTIONS[1:] * np.asarray(lengths, dtype=np.float64)[:, None]
    for joint, children in BRANCHES.items():
        rest = offsets[list(children)]
        posed = joints[:, list(children)] - joints[:, joint : joint + 1]
        frames = _kabsch(rest, posed)  # (F, 3, 3)
        local = np.einsum("fji,fkj->fki", frames, posed).mean(axis=0)  # R^T v, averaged
        lengths = np.linalg.norm(rest, axis=-1, keepdims=True)
        offsets[list(children)] = local / np.linalg.norm(local, axis=-1, keepdims=True) * lengths
    return offsets


def solve_local_rotations(joints: np.ndarray, offsets: np.ndarray) -> np.ndarray:
    """Local rotations (F, 22, 4) w,x,y,z, sign-continuous over time, for BVH joints 0..21.

    Each bone is aimed from where the file's kinematics put its joint (`placed`) at the
    child's true position, so when the motion's bones are not exactly the offsets' lengths
    (generated motion drifts by millimetres) the error stays local instead of piling up
    along the chain; for a rigid motion `placed` is the joints themselves.
    """
    joints = np.asarray(joints, dtype=np.float64)
    frames = joints.shape[0]
    world = np.zeros((frames, NUM_JOINTS, 4))
    local = np.zeros((frames, NUM_JOINTS, 4))
    placed = np.zeros_like(joints)
    placed[:, 0] = joints[:, 0]
    identity = np.zeros((frames, 4))
    identity[:, 0] = 1.0
    for joint, parent in enumerate(PARENTS):
        parent_world = identity if parent < 0 else world[:, parent]
        children = CHILDREN[joint]
        if joint in BRANCHES:
            posed = joints[:, list(children)] - placed[:, joint : joint + 1]
            world[:, joint] = _matrix_to_quat(_kabsch(offsets[list(children)], posed))
        elif joint in LEAVES:
            world[:, joint] = parent_world  # nothing hangs below: keep the parent's frame
        else:
            world[:, joint] = _single_child_rotation(joints, placed, offsets, joint, children[0], parent_world)
        for child in children:
            placed[:, child] = placed[:, joint] + qrot(world[:, joint], np.broadcast_to(offsets[child], (frames, 3)))
        local[:, joint] = qmul(qinv(parent_world), world[:, joint])
    return qfix(local / np.linalg.norm(local, axis=-1, keepdims=True))


def _single_child_rotation(
    joints: np.ndarray,
    placed: np.ndarray,
    offsets: np.ndarray,
    joint: int,
    child: int,
    parent_world: np.ndarray,
) -> np.ndarray:
    """World rotation pointing offsets[child] at the child, twisted as the cues say."""
    bone = joints[:, child] - placed[:, joint]
    axis = bone / np.linalg.norm(bone, axis=-1, keepdims=True)
    rest = np.broadcast_to(offsets[child], bone.shape)
    guess = qmul(_rotation_between(qrot(parent_world, rest), axis), parent_world)
    if joint not in TWIST_CUES:
        return guess
    end, lean = TWIST_CUES[joint]
    seen = joints[:, end] - joints[:, child]
    across = seen - np.sum(seen * axis, -1, keepdims=True) * axis
    weight = np.sum(across * across, -1) / np.sum(seen * seen, -1)  # sin^2 of the bend
    leaning = qrot(guess, np.broadcast_to(np.asarray(lean), bone.shape))  # where the guess puts the lean
    cue = np.arctan2(np.sum(axis * np.cross(leaning, across), -1), np.sum(leaning * across, -1))
    theta = _smooth_twist(cue, weight)
    twist = np.concatenate([np.cos(theta / 2)[:, None], np.sin(theta / 2)[:, None] * axis], axis=-1)
    return qmul(twist, guess)


def _smooth_twist(cue: np.ndarray, weight: np.ndarray) -> np.ndarray:
    """Twist angles (F,) that follow the cue where it is reliable and stay smooth where it is not.

    A hinge's plane is a line, not a direction: a limb passing through straight (or a pointed
    foot passing the shin's line) seems to bend the other way, which is the same plane. So the
    angle is doubled, phi = 2 cue, and the doubled twist psi(t) minimises

        sum w (1 - cos(psi - phi)) + PULL (1 - cos psi) + SMOOTH sum (psi(t+1) - psi(t))^2

    The smoothness acts on the angle itself, so across frames where no cue speaks the twist
    turns evenly from one reliable value to the next instead of jumping midway. Newton steps
    (tridiagonal systems) solve it from the complex least-squares estimate. Halving psi gives
    the plane; the side is the one that bends the limb the anatomical way over most of the clip.
    """
    frames = len(cue)
    phi = 2.0 * cue
    laplacian_diagonal = np.full(frames, 2.0)
    laplacian_diagonal[[0, -1]] = 1.0
    if frames == 1:
        laplacian_diagonal[:] = 0.0

    def solve(diagonal: np.ndarray, right: np.ndarray) -> np.ndarray:
        bands = np.zeros((3, frames), dtype=right.dtype)
        bands[0, 1:] = -TWIST_SMOOTH
        bands[1] = diagonal + TWIST_SMOOTH * laplacian_diagonal
        bands[2, :-1] = -TWIST_SMOOTH
        from scipy.linalg import solve_banded  # here: scipy takes long to import, a window opens first

        return solve_banded((1, 1), bands, right)

    z = solve((weight + TWIST_PULL).astype(complex), weight * np.exp(1j * phi) + TWIST_PULL)
    psi = np.unwrap(np.angle(z))
    for _ in range(TWIST_NEWTON_STEPS):
        smooth_gradient = TWIST_SMOOTH * (laplacian_diagonal * psi - np.r_[psi[1:], 0.0] - np.r_[0.0, psi[:-1]])
        gradient = weight * np.sin(psi - phi) + TWIST_PULL * np.sin(psi) + smooth_gradient
        curvature = weight * np.maximum(np.cos(psi - phi), 0.0) + TWIST_PULL * np.maximum(np.cos(psi), 0.0)
        psi = psi - solve(curvature + 1e-9, gradient)
    theta = psi / 2.0
    if np.sum(weight * np.cos(theta - cue)) < 0:
        theta = theta + np.pi  # theta and theta + pi describe the same plane
    return theta


def _rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Shortest-arc quaternions (F, 4) turning a onto b, defined for opposite vectors too."""
    a = a / np.linalg.norm(a, axis=-1, keepdims=True)
    b = b / np.linalg.norm(b, axis=-1, keepdims=True)
    quat = np.concatenate([1.0 + np.sum(a * b, -1, keepdims=True), np.cross(a, b)], axis=-1)
    opposite = np.linalg.norm(quat, axis=-1) < 1e-6
    if opposite.any():  # half a turn about any axis perpendicular to a
        helper = np.where(np.abs(a[opposite, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
        perpendicular = np.cross(a[opposite], helper)
        quat[opposite] = np.concatenate([np.zeros((int(opposite.sum()), 1)), perpendicular], axis=-1)
    return quat / np.linalg.norm(quat, axis=-1, keepdims=True)


def _kabsch(rest: np.ndarray, posed: np.ndarray) -> np.ndarray:
    """Rotation matrices (F, 3, 3) minimising sum |R rest_k - posed_k|^2 (Wahba's problem)."""
    covariance = np.einsum("fki,kj->fij", posed, rest)  # sum_k posed_k rest_k^T
    u, _, vt = np.linalg.svd(covariance)
    sign = np.sign(np.linalg.det(u @ vt))
    u[..., :, 2] *= sign[:, None]  # a proper rotation, never a reflection
    return u @ vt


def _matrix_to_quat(matrices: np.ndarray) -> np.ndarray:
    from scipy.spatial.transform import Rotation  # here: scipy.spatial takes long to import

    return Rotation.from_matrix(matrices).as_quat(scalar_first=True)
