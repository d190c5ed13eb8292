"""A kinematic action probe: what a motion's joints do, and which action class that is.

    measured = measure(joints)            # joints (F, 22, 3), metres, Y up, 20 fps
    label = classify(measured)            # e.g. "wave_right_hand"
    label = probe(joints).label           # both at once

The probe reads only joint positions, so it judges real and generated motion alike and needs
no trained network. Everything is measured in the motion's own starting frame: the origin at
the pelvis of its first frame, +Z the way the body faces there (from hips and shoulders,
averaged over the first frames), +X the body's left. A segment cut out of a stitched timeline
(starting wherever the previous one ended, facing any way) is judged as a clip on its own.

Measured (see `Measurements`): forward and sideways travel speed, path speed, the direction
of travel, heading change, each wrist's height above its shoulder and above the head (held
for at least half a second), side-to-side wrist swings while the hand is up, head and chest
drop and the forward lean of a bow, pelvis drop (crouching), time with both feet off the
floor (jumping, running) and the highest foot (kicking).

Action classes (`CLASSES`) are those the Bandai-Namco captures hold well; `CONTENT_CLASSES`
maps their content labels onto them. A mirrored clip (``mirror-...``) performs the other
side's action. Walk-left / walk-right clips walk forward bearing about 30 degrees to one side
without turning the body; they are classes of their own (`walk_left`, `walk_right`), apart
from turns, which turn the body (about 90 degrees in the data). Contents too rare in the
captures to calibrate on (kick, punch, slash, call, guide, dance) map to no class; a motion
that is none of the classes (standing still, say) is labelled `other`.

The decision rules are fixed; their thresholds (`THRESHOLDS`) were fitted by `calibrate` on
the train split of the Bandai-Namco dataset only (`benchmarks/calibrate_probe.py` refits them
and prints the held-out accuracy).
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import asdict, dataclass, fields, replace

import numpy as np
from scipy.ndimage import gaussian_filter1d

from amd_core.errors import InvalidInputError

from amd_core.motion_format import FPS

# SMPL-22 joints the probe reads.
PELVIS, L_HIP, R_HIP, L_ANKLE, R_ANKLE, SPINE3, L_FOOT, R_FOOT, NECK, HEAD = 0, 1, 2, 7, 8, 9, 10, 11, 12, 15
L_SHOULDER, R_SHOULDER, L_WRIST, R_WRIST = 16, 17, 20, 21

TRAVEL_CLASSES = ("walk", "run", "walk_backward", "walk_left", "walk_right", "turn_left", "turn_right")
HAND_CLASSES = ("raise_left_hand", "raise_right_hand", "raise_both_hands",
                "wave_left_hand", "wave_right_hand", "wave_both_hands")
CLASSES = (*TRAVEL_CLASSES, "bow", *HAND_CLASSES)
OTHER = "other"

# Bandai-Namco content labels -> action classes (None: too rare in the captures to judge).
CONTENT_CLASSES: dict[str, str | None] = {
    "walk": "walk", "run": "run", "dash": "run", "walk-back": "walk_backward",
    "walk-left": "walk_left", "walk-right": "walk_right",
    "walk-turn-left": "turn_left", "walk-turn-right": "turn_right", "bow": "bow",
    "raise-up-left-hand": "raise_left_hand", "raise-up-right-hand": "raise_right_hand",
    "raise-up-both-hands": "raise_both_hands", "respond": "raise_left_hand",
    "wave-left-hand": "wave_left_hand", "wave-right-hand": "wave_right_hand",
    "wave-both-hands": "wave_both_hands", "bye": "wave_right_hand", "byebye": "wave_both_hands",
    "guide": None, "call": None, "kick": None, "punch": None, "slash": None,
    "dance-short": None, "dance-long": None,
}  # fmt: skip

_CLIP_NAME = re.compile(r"^(mirror-)?dataset-\d+_([^_]+)_[^_]+_\d+")


def kind_of(label: str) -> str:
    """The coarse kind of an action class: travel, hand or bow (and other)."""
    if label in TRAVEL_CLASSES:
        return "travel"
    if label in HAND_CLASSES:
        return "hand"
    return label


def side_of(label: str) -> str | None:
    """left / right / both for a hand class, else None."""
    for side in ("left", "right", "both"):
        if label in HAND_CLASSES and f"_{side}_" in label:
            return side
    return None


def gesture_of(label: str) -> str | None:
    """raise / wave for a hand class, else None."""
    return label.split("_", 1)[0] if label in HAND_CLASSES else None


def mirror_class(label: str) -> str:
    """The class of the left-right mirror image of a motion of class `label`."""
    return re.sub(r"(left|right)", lambda m: "right" if m.group(1) == "left" else "left", label)


def class_of_clip(name: str) -> str | None:
    """The action class of a Bandai-Namco clip by its name (``[mirror-]dataset-N_content_style_NNN``,
    optionally with an ``@start-end`` span), or None when the content maps to no class."""
    match = _CLIP_NAME.match(name)
    if match is None:
        return None
    label = CONTENT_CLASSES.get(match.group(2))
    if label is None:
        return None
    return mirror_class(label) if match.group(1) else label


@dataclass(frozen=True)
class Measurements:
    """What a motion's joints do, in its own starting frame (metres, seconds, degrees; +left)."""

    seconds: float
    forward_speed: float          # net displacement along the starting heading / duration (m/s)
    sideways_speed: float         # net displacement to the starting left / duration (m/s)
    path_speed: float             # length of the (smoothed) pelvis path on the floor / duration
    travel_angle: float           # direction of the net displacement, 0 ahead, +90 left, 180 back
    heading_change: float         # how far the body turned, + = to its left (counterclockwise from above)
    left_hand_height: float       # left wrist above the left shoulder, held >= 0.5 s (m)
    right_hand_height: float
    left_hand_over_head: float    # left wrist above the head, held >= 0.5 s (m)
    right_hand_over_head: float
    left_swings: int              # side-to-side reversals of the raised left wrist (>= SWING_AMPLITUDE)
    right_swings: int
    head_drop: float              # standing head height minus the lowest (m)
    chest_drop: float             # the same for the chest (spine3)
    lean: float                   # how far the head comes forward of the pelvis, beyond its start (m)
    pelvis_drop: float            # standing pelvis height minus the lowest (m): crouching
    airborne: float               # share of frames with both feet off the floor
    foot_lift: float              # highest foot above the floor (m): kicking

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> "Measurements":
        return cls(**{f.name: data[f.name] for f in fields(cls)})


SWING_AMPLITUDE = 0.05    # metres a wrist must travel sideways between two reversals
HELD_SECONDS = 0.5        # a hand height counts when held at least this long
UPRIGHT_DROP = 0.15       # metres below its standing height the head may be for the body to count as upright
_START_FRAMES = 5


def _facing(joints: np.ndarray) -> np.ndarray:
    """Unit forward directions (F, 3) on the floor from hips and shoulders."""
    across = (joints[:, R_HIP] - joints[:, L_HIP]) + (joints[:, R_SHOULDER] - joints[:, L_SHOULDER])
    forward = np.cross(np.array([0.0, 1.0, 0.0]), across)
    forward[:, 1] = 0.0
    return forward / np.maximum(np.linalg.norm(forward, axis=-1, keepdims=True), 1e-9)


def to_start_frame(joints: np.ndarray) -> np.ndarray:
    """Joints moved and turned so the first frame's pelvis is at the origin facing +Z."""
    joints = np.asarray(joints, dtype=np.float64)
    start = _facing(joints[:_START_FRAMES]).mean(0)
    yaw = np.arctan2(start[0], start[2])
    c, s = np.cos(yaw), np.sin(yaw)
    x = joints[..., 0] - joints[0, PELVIS, 0]
    z = joints[..., 2] - joints[0, PELVIS, 2]
    local = joints.copy()
    local[..., 0] = c * x - s * z
    local[..., 2] = s * x + c * z
    return local


def count_swings(values: np.ndarray, amplitude: float = SWING_AMPLITUDE) -> int:
    """Reversals of a 1-d signal, each at least `amplitude` from the extreme before it (hysteresis)."""
    if len(values) < 3:
        return 0
    count, state = 0, 0
    high = low = extreme = float(values[0])
    for value in values[1:]:
        value = float(value)
        if state == 0:
            high, low = max(high, value), min(low, value)
            if high - value > amplitude:
                state, extreme = -1, value
            elif value - low > amplitude:
                state, extreme = 1, value
        elif state == 1:
            if value > extreme:
                extreme = value
            elif extreme - value > amplitude:
                count, state, extreme = count + 1, -1, value
        else:
            if value < extreme:
                extreme = value
            elif value - extreme > amplitude:
                count, state, extreme = count + 1, 1, value
    return count


def _held(values: np.ndarray, frames: int) -> float:
    """The highest level the values stay at or above for `frames` frames in all (not only in a row)."""
    k = min(frames, len(values))
    return float(np.sort(values)[-k])


def _check(joints) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (22, 3):
        raise InvalidInputError(f"the probe reads SMPL-22 joints (frames, 22, 3), got shape {joints.shape}")
    if joints.shape[0] < 2:
        raise InvalidInputError("the probe needs at least 2 frames of motion")
    if not np.isfinite(joints).all():
        raise InvalidInputError("the joints contain NaN or infinite values")
    return joints


def measure(joints, fps: float = FPS) -> Measurements:
    """The probe's measurements of one motion (or one segment of a longer one)."""
    joints = to_start_frame(_check(joints))
    frames = joints.shape[0]
    seconds = (frames - 1) / fps
    pelvis = joints[:, PELVIS]
    displacement = pelvis[-1] - pelvis[0]
    floor_path = gaussian_filter1d(pelvis[:, [0, 2]], 2.0, axis=0, mode="nearest")
    path = float(np.linalg.norm(np.diff(floor_path, axis=0), axis=-1).sum())
    facing = _facing(joints)
    heading = gaussian_filter1d(np.unwrap(np.arctan2(facing[:, 0], facing[:, 2])), 2.0, mode="nearest")
    held = max(1, int(round(HELD_SECONDS * fps)))
    left_of_body = np.cross(facing, np.array([0.0, 1.0, 0.0]))  # the body's left on the floor, per frame
    head, chest, hips = joints[:, HEAD, 1], joints[:, SPINE3, 1], pelvis[:, 1]
    # Hands are judged while the body stands upright: in a deep bow the shoulders sink to the
    # hands' level, which says nothing about raising them.
    upright = head > np.percentile(head, 95) - UPRIGHT_DROP
    if upright.sum() < held:
        upright = np.ones_like(upright)
    hands = {}
    for side, wrist, shoulder in (("left", L_WRIST, L_SHOULDER), ("right", R_WRIST, R_SHOULDER)):
        above_shoulder = joints[:, wrist, 1] - joints[:, shoulder, 1]
        above_head = joints[:, wrist, 1] - joints[:, HEAD, 1]
        sideways = ((joints[:, wrist] - joints[:, NECK]) * left_of_body).sum(-1)
        sideways = gaussian_filter1d(sideways, 1.0, mode="nearest")
        # Side-to-side swings only count while the hand is up (arms swing fore and aft in a walk).
        raised = upright & (above_shoulder > -0.15)
        hands[side] = (_held(above_shoulder[upright], held), _held(above_head[upright], held),
                       count_swings(sideways[raised]))
    lean = ((joints[:, HEAD] - pelvis) * facing).sum(-1)
    feet = joints[:, [L_ANKLE, L_FOOT, R_ANKLE, R_FOOT], 1]
    left_foot, right_foot = feet[:, :2].min(1), feet[:, 2:].min(1)
    floor = float(np.percentile(np.minimum(left_foot, right_foot), 5))
    start = max(1, min(_START_FRAMES, frames // 10))
    return Measurements(
        seconds=float(seconds),
        forward_speed=float(displacement[2] / seconds),
        sideways_speed=float(displacement[0] / seconds),
        path_speed=path / seconds,
        travel_angle=float(np.degrees(np.arctan2(displacement[0], displacement[2]))),
        heading_change=float(np.degrees(heading[-1] - heading[0])),
        left_hand_height=hands["left"][0], right_hand_height=hands["right"][0],
        left_hand_over_head=hands["left"][1], right_hand_over_head=hands["right"][1],
        left_swings=int(hands["left"][2]), right_swings=int(hands["right"][2]),
        head_drop=float(np.percentile(head, 95) - head.min()),
        chest_drop=float(np.percentile(chest, 95) - chest.min()),
        lean=float(lean.max() - np.median(lean[:start])),
        pelvis_drop=float(np.percentile(hips, 95) - hips.min()),
        airborne=float(((np.minimum(left_foot, right_foot) - floor) > 0.05).mean()),
        foot_lift=float(max(left_foot.max(), right_foot.max()) - floor),
    )


@dataclass(frozen=True)
class Thresholds:
    """The numbers the decision rules compare measurements with (see `classify`)."""

    travel_speed: float = 0.35      # path speed (m/s) above which a motion travels
    turn: float = 45.0              # heading change (deg) that makes a walk a turn
    backward_angle: float = 120.0   # |travel angle| (deg) beyond which travel is backwards
    diagonal_angle: float = 18.0    # |travel angle| (deg) beyond which a walk bears to one side
    run_speed: float = 1.9          # path speed (m/s) of a run
    run_airborne: float = 0.12      # share of frames with both feet up that makes a run
    hand_up: float = -0.08          # wrist height above the shoulder (m) of a raised hand
    swings: int = 3                 # side-to-side reversals that make a raised hand a wave
    bow_lean: float = 0.2           # forward lean of the head (m) in a bow
    bow_drop: float = 0.06          # head drop (m) in a bow

    def to_dict(self) -> dict:
        return asdict(self)


def classify(m: Measurements, thresholds: "Thresholds | None" = None) -> str:
    """The action class of a measured motion (one of `CLASSES`, or `OTHER`).

    Travelling motions (path speed above `travel_speed`) are turns when the body turns far
    enough, else backwards / bearing left or right / forward by the direction of travel, and
    runs when fast or often airborne. Motions in place are hand actions by which wrists are
    up (waves when a raised wrist swings side to side, raises otherwise); with both hands
    down, bows when the head comes forward and down.
    """
    t = thresholds or THRESHOLDS
    if m.path_speed > t.travel_speed:
        if m.heading_change > t.turn:
            return "turn_left"
        if m.heading_change < -t.turn:
            return "turn_right"
        if abs(m.travel_angle) > t.backward_angle:
            return "walk_backward"
        if m.path_speed > t.run_speed or m.airborne > t.run_airborne:
            return "run"
        if m.travel_angle > t.diagonal_angle:
            return "walk_left"
        if m.travel_angle < -t.diagonal_angle:
            return "walk_right"
        return "walk"
    left, right = m.left_hand_height > t.hand_up, m.right_hand_height > t.hand_up
    if not (left or right):
        return "bow" if m.lean > t.bow_lean and m.head_drop > t.bow_drop else OTHER
    swings = max(m.left_swings if left else 0, m.right_swings if right else 0)
    gesture = "wave" if swings >= t.swings else "raise"
    side = "both" if left and right else "left" if left else "right"
    return f"{gesture}_{side}_hand" + ("s" if side == "both" else "")


@dataclass(frozen=True)
class ProbeResult:
    label: str
    measurements: Measurements


def probe(joints, thresholds: Thresholds | None = None, fps: float = FPS) -> ProbeResult:
    measured = measure(joints, fps)
    return ProbeResult(classify(measured, thresholds), measured)


def probe_features(features, thresholds: Thresholds | None = None) -> ProbeResult:
    """The probe of a motion given as HumanML3D features (F, 263), decoded to joints first."""
    from amd_core.features import features_to_joints

    return probe(features_to_joints(np.asarray(features, dtype=np.float32)), thresholds)


# -- calibration --------------------------------------------------------------------------------

_GRIDS: dict[str, Sequence[float]] = {
    "travel_speed": np.round(np.arange(0.15, 0.71, 0.025), 3),
    "turn": np.arange(20.0, 76.0, 2.5),
    "backward_angle": np.arange(95.0, 166.0, 5.0),
    "diagonal_angle": np.arange(8.0, 31.0, 1.0),
    "run_speed": np.round(np.arange(1.3, 2.61, 0.05), 3),
    "run_airborne": np.round(np.arange(0.02, 0.41, 0.02), 3),
    "hand_up": np.round(np.arange(-0.25, 0.16, 0.01), 3),
    "swings": np.arange(1, 9),
    "bow_lean": np.round(np.arange(0.05, 0.41, 0.01), 3),
    "bow_drop": np.round(np.arange(0.0, 0.21, 0.01), 3),
}


def balanced_accuracy(truth: Sequence[str], predicted: Sequence[str]) -> float:
    """Mean over classes of the share of that class's motions labelled right."""
    truth, predicted = np.asarray(truth), np.asarray(predicted)
    return float(np.mean([(predicted[truth == label] == label).mean() for label in np.unique(truth)]))


def calibrate(samples: Iterable[tuple[Measurements, str]], start: Thresholds | None = None,
              rounds: int = 6) -> Thresholds:
    """Thresholds that label `samples` (measurements, true class) best.

    Coordinate descent: each threshold in turn is set to the middle of the widest stretch of
    its grid where the balanced accuracy is highest (the others held), until nothing moves.
    The middle of a stretch, not its edge, keeps a margin on both sides of the training clips.
    """
    samples = list(samples)
    if not samples:
        raise InvalidInputError("calibration needs labelled motions")
    measured = [m for m, _ in samples]
    truth = [label for _, label in samples]
    current = start or Thresholds()
    for _ in range(rounds):
        moved = False
        for field in fields(Thresholds):
            kind = type(getattr(current, field.name))
            grid = [kind(v) for v in _GRIDS[field.name]]
            scores = np.array([balanced_accuracy(truth, [classify(m, replace(current, **{field.name: v}))
                                                         for m in measured]) for v in grid])
            best = np.flatnonzero(scores >= scores.max() - 1e-12)
            runs = np.split(best, np.flatnonzero(np.diff(best) > 1) + 1)
            widest = max(runs, key=len)
            value = grid[int(widest[(len(widest) - 1) // 2])]
            if value != getattr(current, field.name):
                current, moved = replace(current, **{field.name: value}), True
        if not moved:
            break
    return current


# Fitted by `calibrate` on the train split of the Bandai-Namco dataset (bandai-hml3d-seed0-v2,
# originals and mirrors, clips of 24 frames or more) with benchmarks/calibrate_probe.py.
THRESHOLDS = Thresholds(travel_speed=0.275, turn=60.0, backward_angle=125.0, diagonal_angle=14.0, run_speed=1.6,
                        run_airborne=0.2, hand_up=-0.05, swings=3, bow_lean=0.15, bow_drop=0.04)


# -- labelled real motion -------------------------------------------------------------------------

MIN_CLIP_FRAMES = 24


@dataclass(frozen=True)
class LabelledMotion:
    name: str
    label: str
    measurements: Measurements


def labelled_joints(root, split: str, min_frames: int = MIN_CLIP_FRAMES) -> Iterator[tuple[str, str, np.ndarray]]:
    """(name, class, joints) of every clip of a split of a Bandai-Namco HumanML3D folder whose
    content maps to a class (whole clips, decoded from their features; shorter than `min_frames` left out)."""
    from amd_core.data.folder import HumanML3DFolder
    from amd_core.features import features_to_joints

    folder = HumanML3DFolder(root)
    for name in folder.split(split):
        label = class_of_clip(name)
        if label is None or folder.motion_rows(name) < min_frames:
            continue
        yield name, label, features_to_joints(np.asarray(folder.features(name), dtype=np.float64))


def labelled_motions(root, split: str, min_frames: int = MIN_CLIP_FRAMES) -> list[LabelledMotion]:
    """`labelled_joints`, measured."""
    return [LabelledMotion(name, label, measure(joints)) for name, label, joints in labelled_joints(root, split, min_frames)]


def grouped_accuracy(truth: Sequence[str | None], predicted: Sequence[str]) -> dict[str, tuple[int, int]]:
    """(correct, total) of the distinctions the probe makes, over the motions with a true class:
    the hand's side (left / right / both) and gesture (wave / raise) of hand motions, the kind of
    action (travel / hand / bow), and the class itself."""
    pairs = [(t, p) for t, p in zip(truth, predicted) if t is not None]
    hands = [(t, p) for t, p in pairs if side_of(t)]
    return {
        "hand side (left / right / both)": (sum(side_of(p) == side_of(t) for t, p in hands), len(hands)),
        "wave vs raise": (sum(gesture_of(p) == gesture_of(t) for t, p in hands), len(hands)),
        "kind (travel / hand / bow)": (sum(kind_of(p) == kind_of(t) for t, p in pairs), len(pairs)),
        "action class": (sum(p == t for t, p in pairs), len(pairs)),
    }


def accuracy_by_class(truth: Sequence[str], predicted: Sequence[str]) -> dict[str, tuple[int, int]]:
    """(correct, total) per true class, in `CLASSES` order."""
    table: dict[str, tuple[int, int]] = {}
    for label in (*CLASSES, OTHER):
        rows = [p for t, p in zip(truth, predicted) if t == label]
        if rows:
            table[label] = (sum(p == label for p in rows), len(rows))
    return table
