"""Foot lock: feet that touch the floor stay where they touched it.

Generated feet slide: the model says a foot is planted while the foot drifts at half a metre a
second. Foot lock finds the contacts and pins them on a `RigidMotion`:

* **Contacts** (`detect_contacts`): the model's foot-contact channels (HumanML3D's four, for
  l_ankle, l_foot, r_ankle, r_foot; without channels HumanML3D's rule on the joints), each
  confirmed by height (the joint near the floor) and speed (a foot in its swing crosses the
  floor at metres a second; a planted one, even sliding, moves far slower). Gaps of a frame or
  two are closed and single frames dropped, so a contact does not flicker.
* **Targets**: during each contact the joint is held where it landed; a held toe carries
  the ankle at the motion's own foot vector, an ankle held alone (a heel strike) the toe. Over
  `ease_frames` before a contact and after it the offset from the motion to the pin fades in
  and out with a smootherstep (inertialization), so the foot arrives and leaves without a pop.
* **Pinning**: analytic two-bone IK puts hip-knee-ankle on the target ankle with the knee in
  its own bending plane, then the ankle turns so the toe points at its target. Hips, knees
  and ankles change rotation; bone lengths and the root path stay exactly as they were.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.bvh.smpl_pose import _rotation_between
from amd_core.errors import InvalidInputError
from amd_core.features import FOOT_CONTACT_THRESHOLD, foot_contacts
from amd_core.pose.rigid_motion import RigidMotion
from amd_core.pose.solve import forward_pose
from amd_core.rotations import qinv, qmul, qrot
from amd_core.skeleton import FOOT_JOINTS, PARENTS
from amd_core.two_bone import knee_position

# hip, knee, ankle, toe of each leg, and the contact columns of its ankle and toe (FOOT_JOINTS order)
LEGS = ((1, 4, 7, 10, 0, 1), (2, 5, 8, 11, 2, 3))


@dataclass(frozen=True)
class FootLockSettings:
    """Thresholds of contact detection and the length of the blend."""

    ankle_height: float = 0.15  # metres above the floor: ankles sit about 0.1 m up when planted
    toe_height: float = 0.07
    max_speed: float = 0.9  # m/s on the ground plane: HumanML3D's contact rule (0.002 m^2 a frame at 20 fps)
    ease_frames: int = 4  # frames to blend in before a contact and out after it (at least)
    max_ease_frames: int = 12  # ... and at most, however far the foot is taken from its path
    blend_speed: float = 1.0  # m/s the blend may add to the foot's own speed, within those bounds
    fps: float = 20.0
    min_frames: int = 2  # shorter contacts are not held
    gap_frames: int = 2  # gaps of at most this many frames inside a contact are closed
    floor_height: float = 0.0
    max_drift: float = 0.3  # metres a held contact may wander before it is held anew further on
    reach: float = 0.999  # of the leg's length: a pin further from the hip is pulled back towards the motion


DEFAULT_SETTINGS = FootLockSettings()


def detect_contacts(
    joints: np.ndarray,
    channels: np.ndarray | None = None,
    fps: float = 20.0,
    settings: FootLockSettings = DEFAULT_SETTINGS,
) -> np.ndarray:
    """(F, 4) bool contacts of l_ankle, l_foot, r_ankle, r_foot, confirmed by height and speed.

    `channels` (F, 4) are the model's foot-contact values (contact above 0.5); without them
    HumanML3D's rule on the joints (squared displacement below 0.002 m^2 a frame) stands in.
    """
    joints = np.asarray(joints, dtype=np.float64)
    frames = len(joints)
    if channels is None:
        if frames > 1:
            still = foot_contacts(joints, FOOT_CONTACT_THRESHOLD) > 0.5
            claimed = np.concatenate([still, still[-1:]], axis=0)
        else:
            claimed = np.ones((frames, len(FOOT_JOINTS)), dtype=bool)
    else:
        channels = np.asarray(channels)
        if channels.shape != (frames, len(FOOT_JOINTS)):
            raise InvalidInputError(
                f"foot-contact channels must be ({frames}, {len(FOOT_JOINTS)}), one row per frame, got {channels.shape}")
        claimed = channels > 0.5
    feet = joints[:, list(FOOT_JOINTS)]
    heights = np.array([settings.ankle_height, settings.toe_height] * 2)
    low = feet[..., 1] - settings.floor_height < heights
    if frames > 1:
        speed = np.linalg.norm(np.gradient(feet[..., [0, 2]], axis=0), axis=-1) * fps
    else:
        speed = np.zeros((frames, len(FOOT_JOINTS)))
    confirmed = claimed & low & (speed < settings.max_speed)
    return np.stack([_clean_runs(confirmed[:, k], settings.gap_frames, settings.min_frames)
                     for k in range(len(FOOT_JOINTS))], axis=1)


def lock_feet(
    motion: RigidMotion,
    contacts: np.ndarray,
    settings: FootLockSettings = DEFAULT_SETTINGS,
) -> RigidMotion:
    """The motion with each contact's joints held still, blended in and out (SMPL-22 rigs)."""
    if tuple(motion.parents) != PARENTS:
        raise InvalidInputError("foot lock works on SMPL-22 rigid motions (amd_core.skeleton.PARENTS)")
    contacts = np.asarray(contacts, dtype=bool)
    if contacts.shape != (motion.frames, len(FOOT_JOINTS)):
        raise InvalidInputError(
            f"contacts must be ({motion.frames}, {len(FOOT_JOINTS)}) bool, got {contacts.dtype} {contacts.shape}")
    if not contacts.any():
        return motion
    offsets = np.asarray(motion.offsets, dtype=np.float64)
    local = np.array(motion.local_rotations, dtype=np.float64)
    world, positions = forward_pose(local, offsets, np.asarray(motion.root_positions, dtype=np.float64))
    for hip, knee, ankle, toe, ankle_column, toe_column in LEGS:
        h = positions[:, hip]
        leg = np.linalg.norm(offsets[knee]) + np.linalg.norm(offsets[ankle])
        foot = np.linalg.norm(offsets[toe])
        _, pinned_a = _pin_targets(positions[:, ankle], contacts[:, ankle_column], settings)
        # a toe the hip moves out of reach of is held anew further on (the foot steps after the body)
        weight_t, pinned_t = _pin_targets(positions[:, toe], contacts[:, toe_column], settings,
                                          h, settings.reach * (leg + foot))
        if not (contacts[:, ankle_column].any() or contacts[:, toe_column].any()):
            continue
        # The toe leads: where it is held the ankle follows it at the motion's own foot vector
        # (the heel turns as the motion turns it); where only the ankle is held (a heel
        # strike) the toe follows the ankle. Either way the two stay a foot apart.
        foot_vector = positions[:, ankle] - positions[:, toe]
        ankle_target = weight_t[:, None] * (pinned_t + foot_vector) + (1.0 - weight_t)[:, None] * pinned_a
        toe_target = weight_t[:, None] * pinned_t + (1.0 - weight_t)[:, None] * (pinned_a - foot_vector)
        # what the leg can reach: a toe beyond it is pulled back towards the motion's toe, an
        # ankle beyond it rises about the toe (the heel comes off the floor, as in a push-off)
        limit = np.maximum(np.linalg.norm(positions[:, ankle] - h, axis=-1), settings.reach * leg)
        shift = _within_reach(h, positions[:, toe], toe_target, limit + foot) - toe_target
        toe_target, ankle_target = toe_target + shift, ankle_target + shift
        ankle_target = _heel_raised(h, toe_target, ankle_target, foot, limit)
        _two_bone_ik(world, positions, offsets, (hip, knee, ankle, toe), ankle_target, toe_target)
        for joint in (hip, knee, ankle):
            local[:, joint] = qmul(qinv(world[:, PARENTS[joint]]), world[:, joint])
    local = local / np.linalg.norm(local, axis=-1, keepdims=True)
    return RigidMotion(motion.names, motion.parents, offsets, local, motion.root_positions, fps=motion.fps)


def _pin_targets(
    track: np.ndarray,
    contact: np.ndarray,
    settings: FootLockSettings,
    hip: np.ndarray | None = None,
    radius: float = np.inf,
) -> tuple[np.ndarray, np.ndarray]:
    """Blend weight (F,) and target positions (F, 3) of one joint, held during its contacts.

    A contact is held where it landed (the mean of its first fifth, so one noisy frame does not
    decide); one that drifts further than `max_drift` on the ground (a long stand in which the
    body wanders), or that the `hip` track moves further than `radius` from, is held piecewise,
    each piece where it began, with a smootherstep between. Around a contact the offset from the
    motion to the pin, frozen at the contact's first and last frame, eases in and out
    (inertialization): the foot keeps its own swing and only the offset fades, so a foot that
    swings away fast is not dragged after it; between two contacts too close for both fades
    the one offset cross-fades into the other over the gap.
    """
    frames = len(track)
    weights = np.zeros(frames)
    offset = np.zeros((frames, 3))
    held = np.full((frames, 3), np.nan)
    contacts = []
    for start, stop in _runs(contact):
        # contact on frame i means still from frame i to i + 1 (HumanML3D's rule): hold the next too
        stop = min(stop + 1, frames)
        if contacts and start <= contacts[-1][1]:
            start = contacts[-1][1]  # touching the one before: it ends where this begins
        if start >= stop:
            continue
        anchors = _piecewise_anchors(track[start:stop], settings.max_drift, settings.ease_frames,
                                     None if hip is None else hip[start:stop], radius)
        held[start:stop] = anchors
        contacts.append((start, stop, anchors[0] - track[start], anchors[-1] - track[stop - 1]))
    # Between contacts the offsets fade: the last one's out, the next one's in. Where the gap is
    # too short for both fades, one cross-fades into the other over the whole gap instead.
    for (before, after) in zip([None] + contacts, contacts + [None]):
        first = 0 if before is None else before[1]
        last = frames if after is None else after[0]
        gap = last - first
        if gap <= 0:
            continue
        leave = None if before is None else (before[3], _blend_frames(before[3], settings))
        arrive = None if after is None else (after[2], _blend_frames(after[2], settings))
        if leave is not None and arrive is not None and gap < leave[1] + arrive[1]:
            for frame in range(first, last):
                value = _smootherstep((frame - first + 1) / (gap + 1))
                offset[frame] = (1.0 - value) * leave[0] + value * arrive[0]
                weights[frame] = 1.0
            continue
        if leave is not None:
            for step in range(1, min(leave[1], gap) + 1):
                value = _smootherstep(1.0 - step / (leave[1] + 1))
                offset[first + step - 1] += value * leave[0]
                weights[first + step - 1] += value
        if arrive is not None:
            for step in range(1, min(arrive[1], gap) + 1):
                value = _smootherstep(1.0 - step / (arrive[1] + 1))
                offset[last - step] += value * arrive[0]
                weights[last - step] += value
    inside = ~np.isnan(held[:, 0])
    pinned = np.where(inside[:, None], np.nan_to_num(held), track + offset)
    weights = np.where(inside, 1.0, np.minimum(weights, 1.0))
    return weights, pinned


def _blend_frames(shift: np.ndarray, settings: FootLockSettings) -> int:
    """Frames to fade an offset over: `ease_frames`, longer for a large one, so the foot gains
    at most `blend_speed` from the fade (a smootherstep's peak rate is 1.875 times its mean)."""
    needed = 1.875 * float(np.linalg.norm(shift)) * settings.fps / settings.blend_speed
    return int(min(max(settings.ease_frames, np.ceil(needed)), settings.max_ease_frames))


def _piecewise_anchors(track: np.ndarray, max_drift: float, ease: int, hip: np.ndarray | None,
                       radius: float) -> np.ndarray:
    """(n, 3) held positions for one contact: where it landed, or piecewise where it drifts."""
    count = len(track)
    running = np.concatenate([np.zeros((1, 3)), np.cumsum(track, axis=0)])  # sums of the first k frames
    pieces, start = [], 0
    while start < count:
        # where the piece that begins at `start` would hold, seen from each later frame: the
        # mean of the first fifth of the frames before it
        later = np.arange(start + 1, count)
        first = np.maximum((later - start) // LANDING_SHARE, 1)
        landing = (running[start + first] - running[start]) / first[:, None]
        drifted = np.linalg.norm((track[later] - landing)[:, [0, 2]], axis=-1) > max_drift
        if hip is not None:
            drifted |= np.linalg.norm(landing - hip[later], axis=-1) > radius
        stop = int(later[np.argmax(drifted)]) if drifted.any() else count
        pieces.append((start, stop))
        start = stop
    anchors = np.concatenate([np.repeat(_landing(track[a:b]), b - a, axis=0) for a, b in pieces])
    if len(pieces) > 1:  # cross-fade between neighbouring pieces over `ease` frames
        blended = anchors.copy()
        half = max(ease // 2, 1)
        for (_, split), _ in zip(pieces[:-1], pieces[1:]):
            before, after = anchors[split - 1], anchors[split]
            for frame in range(max(split - half, 0), min(split + half, len(track))):
                value = _smootherstep((frame - (split - half) + 0.5) / (2 * half))
                blended[frame] = (1 - value) * before + value * after
        anchors = blended
    return anchors


def _within_reach(hip: np.ndarray, joint: np.ndarray, target: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The target, pulled back towards the motion's own joint where it lies beyond `reach` of the hip."""
    u, v = joint - hip, target - joint
    limit = np.maximum(np.linalg.norm(u, axis=-1), reach)
    uu, uv, vv = np.sum(u * u, -1), np.sum(u * v, -1), np.sum(v * v, -1)
    root = np.sqrt(np.maximum(uv * uv - vv * (uu - limit * limit), 0.0))
    fraction = np.where(vv > 1e-12, (-uv + root) / np.maximum(vv, 1e-12), 1.0)
    fraction = np.clip(fraction, 0.0, 1.0)
    return joint + fraction[:, None] * v


def _heel_raised(hip, toe, ankle, foot: float, limit: np.ndarray, margin: float = 0.03) -> np.ndarray:
    """The ankle target, turned about the toe until it lies within `limit` of the hip.

    The limit is approached softly over the last `margin` metres (an exponential knee), so the
    heel starts to rise smoothly instead of at once when the leg comes to its full length.
    """
    reach = np.linalg.norm(ankle - hip, axis=-1)
    soft = np.where(reach > limit - margin, limit - margin * np.exp(-(reach - limit + margin) / margin), reach)
    far = soft < reach - 1e-9
    if not far.any():
        return ankle
    to_hip = hip - toe
    distance = np.linalg.norm(to_hip, axis=-1, keepdims=True)
    along = to_hip / np.maximum(distance, 1e-9)
    want = ankle - toe
    across = want - np.sum(want * along, -1, keepdims=True) * along
    across = across / np.maximum(np.linalg.norm(across, axis=-1, keepdims=True), 1e-9)
    cosine = np.clip((distance[:, 0] ** 2 + foot**2 - soft**2) / (2 * distance[:, 0] * foot), -1.0, 1.0)
    raised = toe + foot * (cosine[:, None] * along + np.sqrt(1.0 - cosine**2)[:, None] * across)
    return np.where(far[:, None], raised, ankle)


def _two_bone_ik(world, positions, offsets, leg, ankle_target, toe_target) -> None:
    """Turn hip, knee and ankle (in place, world rotations) to put the ankle and toe on target."""
    hip, knee, ankle, toe = leg
    frames = len(world)
    thigh, shin = np.linalg.norm(offsets[knee]), np.linalg.norm(offsets[ankle])
    h, k, a = positions[:, hip], positions[:, knee], positions[:, ankle]
    reach = ankle_target - h
    distance = np.linalg.norm(reach, axis=-1, keepdims=True)
    axis = reach / np.maximum(distance, 1e-9)
    distance = np.clip(distance, abs(thigh - shin) + 1e-6, thigh + shin - 1e-6)
    # the knee stays in its own bending plane: the side of the hip-ankle line it was on
    bend = (k - h) - np.sum((k - h) * axis, -1, keepdims=True) * axis
    fallback = qrot(world[:, knee], np.broadcast_to([0.0, 0.0, 1.0], (frames, 3)))  # the knee's forward
    fallback = fallback - np.sum(fallback * axis, -1, keepdims=True) * axis
    bend = np.where(np.linalg.norm(bend, axis=-1, keepdims=True) > 1e-6, bend, fallback)
    bend = bend / np.maximum(np.linalg.norm(bend, axis=-1, keepdims=True), 1e-12)
    new_knee = knee_position(h, axis, distance, thigh, shin, bend)
    new_ankle = h + distance * axis

    turn_hip = _rotation_between(k - h, new_knee - h)
    world[:, hip] = qmul(turn_hip, world[:, hip])
    knee_world = qmul(turn_hip, world[:, knee])
    turn_knee = _rotation_between(qrot(turn_hip, a - k), new_ankle - new_knee)
    world[:, knee] = qmul(turn_knee, knee_world)
    ankle_world = qmul(turn_knee, qmul(turn_hip, world[:, ankle]))
    foot = qrot(ankle_world, np.broadcast_to(offsets[toe], (frames, 3)))
    world[:, ankle] = qmul(_rotation_between(foot, toe_target - new_ankle), ankle_world)
    world[:, toe] = world[:, ankle]  # the toe is a leaf: it keeps its parent's frame


def _landing(piece: np.ndarray) -> np.ndarray:
    """Where a contact holds its joint: where it landed (the mean of its first fifth)."""
    return piece[: max(len(piece) // LANDING_SHARE, 1)].mean(axis=0, keepdims=True)


# A fifth: far enough into the contact that one noisy frame does not decide, near enough to
# the landing that a foot sliding on is not taken forward before it arrives (a third did, and
# the heel then rose over the last frames of the swing, a jerk of twice the motion's own).
LANDING_SHARE = 5


def _smootherstep(x: float) -> float:
    x = min(max(x, 0.0), 1.0)
    return x * x * x * (x * (6 * x - 15) + 10)


def _runs(flags: np.ndarray) -> list[tuple[int, int]]:
    """[start, stop) of every run of True."""
    padded = np.concatenate([[False], np.asarray(flags, dtype=bool), [False]])
    edges = np.flatnonzero(padded[1:] != padded[:-1])
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def _clean_runs(flags: np.ndarray, gap: int, minimum: int) -> np.ndarray:
    """Close gaps of at most `gap` frames between runs, then drop runs shorter than `minimum`."""
    flags = np.asarray(flags, dtype=bool).copy()
    runs = _runs(flags)
    for (_, stop), (start, _) in zip(runs[:-1], runs[1:]):
        if start - stop <= gap:
            flags[stop:start] = True
    for start, stop in _runs(flags):
        if stop - start < minimum:
            flags[start:stop] = False
    return flags

