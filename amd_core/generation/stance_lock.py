"""Planted feet held still on the floor: in the denoising estimates of guided segments, and in
every finished segment.

Root guidance (`root_guidance`) moves an estimate's root toward a mark or along a path and
leaves the legs as the network drew them for its own, unguided travel: the strides no longer
match the root's new pace, and every foot the model calls planted slides with the difference.
Here each planted foot joint's floor position is held at one spot per stance (its position
averaged over the stance, weighted by how surely it is planted) and written back into the
joint's root-relative channels, so the network's next step sees feet that stay where they
landed on the guided root and draws the legs reaching for them. The knees follow the held
ankles (`bend_leg`: thigh and shin keep the lengths the network drew, the leg bends in the
plane it was drawn in) and each foot keeps its drawn length from ankle to toe, so a held foot
does not stretch the leg by up to the hold's distance.

The generator also holds the feet of every finished segment (with its planted-feet setting,
`plant_feet`; 0 leaves the model's own feet). Measured on tuning timelines: planted frames
sliding faster than 0.25 m/s 21% -> 12%; the feet's peak acceleration 59 -> 85 m/s^2, inside
captured motion's (up to 102 m/s^2): a held foot stops on landing as a real one does.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from amd_core.easing import smoothstep
from amd_core.features import LAYOUT, features_to_joints, root_trajectory
from amd_core.generation.foot_guidance import contact_weights
from amd_core.rotations import qinv, qrot
from amd_core.skeleton import FOOT_JOINTS, LEGS
from amd_core.two_bone import knee_position

PLANTED = 0.5      # contact weight from which a frame belongs to a stance
RAMP_FRAMES = 4    # frames of the swing either side over which a held foot eases back to its drawn path
MERGE_GAP = 4      # stances fewer frames apart than this are one stance (a foot lifted for a frame)
# The model's feet are labelled planted while still moving fast (up to 4 m/s at the first
# planted frame), so a hold that starts there stops the foot dead within one frame: the worst
# foot jerk of a timeline (1,300 m/s^3 at one joint) and the peaks of its seam jerk. Moves
# low-passed by this Gaussian (frames) ease each landing and lift-off over two or three frames.
# Tuning timelines (3 x 20 segments): peak seam jerk 135 -> 128 m/s^3, sliding 8.9% -> 10.0%
# (unmasked, sigma 0.5: 125, 10.0%; 0.7: 125, 11.1%; 1.0: 123, 12.8%).
# A foot beyond a stance's ramps is left as drawn (the low-pass does not widen the ramps).
SHIFT_SMOOTHING = 0.5
MAX_HOLD = 0.2     # metres a foot is moved at most: a stance drifting farther is a pivot or a shuffle
# The hold eases in over a segment's first SEAM_FRAMES after SEAM_START. A stance that goes on
# from the previous segment is held where the seam finds it, so the seam does not move; eased in
# only after the seam blend's 10 frames, those frames slid twice as often as the rest (own
# tuning paths: 48% of planted frames against 9%).
SEAM_START = 0
SEAM_FRAMES = 5
SOFT_REACH = 0.05  # share of a leg's length over which a held ankle eases onto full extension
SOFT_FROM = 0.03   # metres an ankle is moved from which that easing (and the solved knee) is full
POLE_FORWARD = 0.05  # metres the knee's bend direction leans toward the body's facing
KNEE_SMOOTHING = 1.5  # frames (Gaussian sigma) over which the knees' bend directions are smoothed


def lock_stance_feet(rows: np.ndarray, strength: float | np.ndarray = 1.0, max_hold: float = MAX_HOLD) -> np.ndarray:
    """Features (F, 263), denormalised, with each planted foot joint held still during its stances.

    `strength` (a number, or one per frame) is how far toward the held spot: 0 leaves a frame alone;
    `max_hold` is how far (metres) a foot may be moved.
    """
    out = np.array(rows, dtype=np.float64, copy=True)
    if np.all(np.asarray(strength) <= 0) or len(out) < 3:
        return out
    quat, root = root_trajectory(out)
    joints = features_to_joints(out)
    weights = contact_weights(out)  # (F, 4) in FOOT_JOINTS order
    ric = out[:, LAYOUT.ric].reshape(len(out), -1, 3)
    strength = np.broadcast_to(np.asarray(strength, dtype=np.float64), (len(out),))
    held = joints.copy()
    for column, joint in enumerate(FOOT_JOINTS):
        floor = joints[:, joint, [0, 2]]
        shift = _held_offsets(floor, weights[:, column], max_hold)
        eased = np.any(shift != 0, axis=-1, keepdims=True)
        shift = np.where(eased, gaussian_filter1d(shift, SHIFT_SMOOTHING, axis=0, mode="nearest"), 0.0)
        held[:, joint, [0, 2]] = floor + strength[:, None] * shift
    forward = qrot(qinv(quat), np.broadcast_to([0.0, 0.0, 1.0], (len(out), 3)))
    for hip, knee, ankle, toe in LEGS:
        # The solve takes over from the drawn knee over the ankle's first SOFT_FROM of movement.
        moved = smoothstep(np.linalg.norm(held[:, ankle] - joints[:, ankle], axis=-1, keepdims=True) / SOFT_FROM)
        drawn = (joints[:, hip], joints[:, knee], joints[:, ankle], held[:, ankle], moved)
        # The knee bends the way it was drawn, off the drawn hip-ankle line, leaning toward the
        # body's facing: a near-straight drawn leg's own offset is millimetres whose direction
        # swings from frame to frame. That first solve's knee path, smoothed over time, is then
        # the direction of the final one, which keeps the lengths exactly.
        line = joints[:, ankle] - joints[:, hip]
        line /= np.maximum(np.linalg.norm(line, axis=-1, keepdims=True), 1e-9)
        offset = joints[:, knee] - joints[:, hip]
        first, _ = bend_leg(*drawn, offset - (offset * line).sum(-1, keepdims=True) * line + POLE_FORWARD * forward)
        correction = moved * (first - joints[:, knee])  # none where the foot is not moved
        steady = gaussian_filter1d(correction, KNEE_SMOOTHING, axis=0, mode="nearest") + offset
        held[:, knee], reached = bend_leg(*drawn, steady)
        held[:, toe] += reached - held[:, ankle]  # the toe stays with an ankle that fell short
        held[:, ankle] = reached
        # Ankle and toe are held at spots of their own: keep the foot as long as it was drawn.
        foot = held[:, toe] - reached
        foot_length = np.linalg.norm(joints[:, toe] - joints[:, ankle], axis=-1, keepdims=True)
        held[:, toe] = reached + foot * foot_length / np.maximum(np.linalg.norm(foot, axis=-1, keepdims=True), 1e-9)
    floor_root = np.stack([root[:, 0], np.zeros(len(out)), root[:, 2]], -1)
    for joint in (*FOOT_JOINTS, *(knee for _, knee, _, _ in LEGS)):
        ric[:, joint - 1] = qrot(quat, held[:, joint] - floor_root)  # back into the root's frame
    out[:, LAYOUT.ric] = ric.reshape(len(out), -1)
    return out


def bend_leg(hip: np.ndarray, knee: np.ndarray, ankle: np.ndarray, target: np.ndarray, moved: np.ndarray,
             pole: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(knee, ankle), each (F, 3), for ankles moved toward `target`: two-bone IK keeping each
    frame's drawn thigh and shin lengths, the knee bent toward `pole` (a direction from the hip).
    An ankle moved toward the leg's full reach stops short of it on the line to its target
    (`_soft_reach`: the leg straightens rather than stretches, and the knee does not snap
    straight) by the share `moved` (F, 1) of the ankle's movement: an ankle left where it was
    drawn, with the drawn knee's direction as the pole, gets its drawn knee back exactly."""
    thigh = np.linalg.norm(knee - hip, axis=-1, keepdims=True)
    shin = np.linalg.norm(ankle - knee, axis=-1, keepdims=True)
    reach = target - hip
    distance = np.maximum(np.linalg.norm(reach, axis=-1, keepdims=True), 1e-9)
    along = reach / distance
    bend = pole - (pole * along).sum(-1, keepdims=True) * along
    bend_length = np.linalg.norm(bend, axis=-1, keepdims=True)
    bend = bend / np.maximum(bend_length, 1e-9)
    hard = np.minimum(distance, thigh + shin)
    span = (1 - moved) * hard + moved * _soft_reach(distance, thigh + shin)
    span = np.maximum(span, np.abs(thigh - shin) + 1e-6)
    bendable = bend_length > 1e-6
    new_knee = np.where(bendable, knee_position(hip, along, span, thigh, shin, bend), knee)
    new_ankle = np.where(bendable, hip + span * along, ankle)
    return new_knee, new_ankle


def _soft_reach(distance: np.ndarray, chain: np.ndarray) -> np.ndarray:
    """Hip-to-ankle distances eased onto the leg's length in its last SOFT_REACH share: near full
    extension a plain solve swings the knee a long way for a little reach (a visible snap)."""
    soft = SOFT_REACH * chain
    start = chain - soft
    eased = start + soft * (1.0 - np.exp(-(distance - start) / np.maximum(soft, 1e-9)))
    return np.where(distance > start, eased, distance)


def lock_segment_feet(rows: np.ndarray, strength: float = 1.0, max_hold: float = MAX_HOLD) -> np.ndarray:
    """`lock_stance_feet` on one segment, eased in over its first frames (SEAM_START, SEAM_FRAMES)."""
    ease = smoothstep((np.arange(len(rows)) - SEAM_START) / SEAM_FRAMES)
    return lock_stance_feet(rows, strength * ease, max_hold).astype(np.float32)


def _held_offsets(floor: np.ndarray, weight: np.ndarray, max_hold: float) -> np.ndarray:
    """(F, 2) how far to move one foot joint: onto its stance's spot while planted, easing back
    to nothing over the swing's first and last RAMP_FRAMES, so no frame jumps."""
    frames = len(floor)
    shift = np.zeros_like(floor)
    runs = _merged(_runs(weight >= PLANTED), MERGE_GAP)
    for start, end in runs:
        share = np.maximum(weight[start:end, None], 1e-3)  # a merged gap's frames count a little
        spot = (share * floor[start:end]).sum(0) / share.sum()
        if start == 0:  # a stance going on from the previous segment stays where it was planted
            spot = floor[0]
        offset = spot - floor[start:end]
        far = np.linalg.norm(offset, axis=-1).max()
        shift[start:end] = offset * min(1.0, max_hold / far) if far > 0 else offset
    # The swing frames next to a stance carry part of its offset: before it, the foot comes onto
    # its spot; after it, it leaves. Gaps shorter than two ramps share them.
    fades = smoothstep(1.0 - np.arange(1, RAMP_FRAMES + 1) / (RAMP_FRAMES + 1))
    for index, (start, end) in enumerate(runs):
        gap_before = runs[index - 1][1] if index > 0 else 0
        gap_after = runs[index + 1][0] if index + 1 < len(runs) else frames
        for step, fade in enumerate(fades, 1):
            if start - step >= gap_before:
                shift[start - step] += fade * shift[start]
            if end - 1 + step < gap_after:
                shift[end - 1 + step] += fade * shift[end - 1]
    return shift


def _merged(runs: list[tuple[int, int]], gap: int) -> list[tuple[int, int]]:
    """Runs closer than `gap` frames joined: a foot lifted for a frame or two has not stepped, and
    two spots that near each other would make it jump between them."""
    joined: list[tuple[int, int]] = []
    for start, end in runs:
        if joined and start - joined[-1][1] < gap:
            joined[-1] = (joined[-1][0], end)
        else:
            joined.append((start, end))
    return joined


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) of every run of True in a boolean array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))
