"""Generated joints -> the one motion every consumer shows: rigid, feet locked on contact.

`posed_motion` is what the studio's viewport and plots, its NPY and BVH export, `amd generate`
and `amd convert` all call, so a file holds exactly what was previewed:

1. the rigid solve (`amd_core.pose.solve`) on one skeleton for the whole motion: the target's
   bone lengths, with the branch triangles of the motion's first segment (so appending or
   regenerating later segments leaves the skeleton, and so the earlier frames, as they were);
2. contacts from the model's channels confirmed by height and speed, and foot lock
   (`amd_core.pose.foot_lock`), unless it is turned off.

The solve is per frame, so a timeline is solved segment by segment (with the last frames of
the segment before as context, so the twist smoothing sees across the seam); a `SolveCache`
remembers each segment's rotations, and the studio re-solves only the segments whose joints
(or whose predecessor's last frames) changed: a new segment at the end costs one solve.
"""

from __future__ import annotations

import hashlib
import threading
from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.features import FEATURE_DIM, LAYOUT
from amd_core.pose.foot_lock import DEFAULT_SETTINGS, FootLockSettings, detect_contacts, lock_feet
from amd_core.pose.rigid_motion import RigidMotion
from amd_core.pose.solve import rig_offsets, solve_rigid_motion
from amd_core.rotations import qfix
from amd_core.skeleton import JOINT_NAMES, NUM_JOINTS, PARENTS

CONTEXT_FRAMES = 10  # frames of the segment before solved with each segment, then dropped


@dataclass(frozen=True, eq=False)
class PosedMotion:
    """The motion as shown and exported, and the contacts foot lock held (or would hold)."""

    motion: RigidMotion
    contacts: np.ndarray  # (F, 4) bool: l_ankle, l_foot, r_ankle, r_foot touching the floor
    foot_lock: bool

    def joints(self) -> np.ndarray:
        return self.motion.joints()


class SolveCache:
    """Rotations of recently solved segments, keyed by their joints, context and skeleton.

    Safe to share between threads (the studio poses on a worker thread while it generates).
    """

    def __init__(self, capacity: int = 256):
        self.capacity = capacity
        self._items: OrderedDict[bytes, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()
        self.hits = 0
        self.misses = 0

    def get(self, key: bytes) -> np.ndarray | None:
        with self._lock:
            found = self._items.get(key)
            if found is not None:
                self._items.move_to_end(key)
                self.hits += 1
            else:
                self.misses += 1
            return found

    def put(self, key: bytes, rotations: np.ndarray) -> None:
        with self._lock:
            self._items[key] = rotations
            self._items.move_to_end(key)
            while len(self._items) > self.capacity:
                self._items.popitem(last=False)


def posed_motion(
    joints: np.ndarray,
    features: np.ndarray | None = None,
    seams: Sequence[int] = (),
    foot_lock: bool = True,
    fps: float = 20.0,
    cache: SolveCache | None = None,
    settings: FootLockSettings = DEFAULT_SETTINGS,
) -> PosedMotion:
    """Joints (F, 22, 3) metres (and the features they came from, F x 263) -> the posed motion.

    `seams` are the first frames of every segment after the first (`StitchedMotion.seam_frames`).
    Without features, contacts come from HumanML3D's rule on the joints.
    """
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (NUM_JOINTS, 3) or len(joints) == 0:
        raise InvalidInputError(f"joints must be (frames, {NUM_JOINTS}, 3) metres, got shape {joints.shape}")
    frames = len(joints)
    if features is not None:
        features = np.asarray(features, dtype=np.float64)
        if features.shape != (frames, FEATURE_DIM):
            raise InvalidInputError(
                f"features must be ({frames}, {FEATURE_DIM}), one row per joint frame, got {features.shape}")
    bounds = [0] + sorted(int(s) for s in seams if 0 < int(s) < frames) + [frames]
    offsets = rig_offsets(joints[bounds[0] : bounds[1]])
    local = np.empty((frames, NUM_JOINTS, 4))
    for start, stop in zip(bounds[:-1], bounds[1:]):
        low, high = max(start - CONTEXT_FRAMES, 0), stop  # context before only: appending leaves it
        key = _key(joints[low:high], offsets, start - low, stop - low)
        solved = cache.get(key) if cache is not None else None
        if solved is None:
            solved = solve_rigid_motion(joints[low:high], offsets=offsets, fps=fps).local_rotations[start - low : stop - low]
            if cache is not None:
                cache.put(key, solved)
        local[start:stop] = solved
    rigid = RigidMotion(JOINT_NAMES, PARENTS, offsets, qfix(local), joints[:, 0].copy(), fps=float(fps))
    channels = features[:, LAYOUT.foot_contact] if features is not None else None
    contacts = detect_contacts(rigid.joints(), channels, fps=fps, settings=settings)
    motion = lock_feet(rigid, contacts, settings) if foot_lock else rigid
    return PosedMotion(motion, contacts, bool(foot_lock))


def _key(joints: np.ndarray, offsets: np.ndarray, start: int, stop: int) -> bytes:
    digest = hashlib.blake2b(digest_size=20)
    for part in (np.ascontiguousarray(joints), np.ascontiguousarray(offsets), np.array([start, stop])):
        digest.update(part.tobytes())
    return digest.digest()
