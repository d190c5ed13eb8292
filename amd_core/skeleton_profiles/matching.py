"""Mapping any humanoid skeleton onto SMPL-22, by joint names and the hierarchy.

Each SMPL-22 joint becomes one joint of the file, a point on one of its bones (a blend of two
neighbouring joints), or an End Site. Names find the ends of the limbs and the hierarchy does
the rest, so a rig's own spelling of the middle joints does not matter:

* **arms**: the hand (the highest joint of that side named hand or wrist) is the wrist; the
  elbow, shoulder and collar are the next three joints above it (joints named twist or roll
  are stepped over), each on the same side;
* **legs**: the foot (the highest joint of that side named foot or ankle) is the ankle; knee
  and hip are the next two joints above it; the toe is its child named toe or ball, else its
  first child, else its End Site;
* **spine**: the pelvis is where the two legs meet, spine3 where the two collars meet; spine1
  and spine2 are the points 40% and 83% of the way up the chain between them (SMPL's
  proportions), taken at a joint of the chain when one lies within 15% of the spine's length,
  else on the bone there; the neck is the first joint from spine3 towards the head (the highest
  joint named head) that is not at spine3's place, or 68% of the way from spine3 to the head
  when there is none;
* **joints on top of each other**: a collar at spine3's place (CMU's LeftShoulder has a zero
  offset) is put 51% of the way to the shoulder, as SMPL's collar sits between the two.

Rigs that the rules cannot read have an explicit table in their profile (Bandai-Namco's). A
skeleton that lacks any of the 22 is refused with the names of the SMPL joints not found and
what each was looked for as, and the file's joints.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import FileFormatError
from amd_core.skeleton import JOINT_NAMES, NUM_JOINTS, TARGET_BONE_LENGTHS
from amd_core.skeleton_profiles.naming import ANKLE, HAND, HEAD, TOE, parse_joint_name
from amd_core.skeleton_profiles.profiles import SkeletonProfile, recognise

_LENGTH = dict(zip(JOINT_NAMES[1:], TARGET_BONE_LENGTHS))
SPINE1_AT = _LENGTH["spine1"] / (_LENGTH["spine1"] + _LENGTH["spine2"] + _LENGTH["spine3"])
SPINE2_AT = (_LENGTH["spine1"] + _LENGTH["spine2"]) / (_LENGTH["spine1"] + _LENGTH["spine2"] + _LENGTH["spine3"])
NECK_AT = _LENGTH["neck"] / (_LENGTH["neck"] + _LENGTH["head"])
COLLAR_AT = _LENGTH["l_collar"] / (_LENGTH["l_collar"] + _LENGTH["l_shoulder"])
SNAP = 0.15

_LOOKED_FOR = {
    "wrist": "the hand: a joint named like LeftHand, hand_l, LeftWrist",
    "elbow": "the joint above the hand",
    "shoulder": "the second joint above the hand",
    "collar": "the third joint above the hand, on the same side (a shoulder or clavicle)",
    "ankle": "the foot: a joint named like LeftFoot, foot_l, LeftAnkle",
    "knee": "the joint above the foot",
    "hip": "the second joint above the foot",
    "foot": "the toe: a child of the foot (LeftToeBase, ball_l) or the foot's End Site",
    "pelvis": "the joint where the two legs meet",
    "spine3": "the joint where the two collars meet, above the pelvis",
    "spine1": "a spine joint between the pelvis and spine3",
    "spine2": "a spine joint between the pelvis and spine3",
    "neck": "the joints between spine3 and the head",
    "head": "a joint named Head above spine3",
}


@dataclass(frozen=True, eq=False)
class SkeletonDescription:
    """What the mapping reads of a skeleton: names, hierarchy, rest offsets and End Sites."""

    names: tuple[str, ...]
    parents: tuple[int, ...]          # -1 for the root; parents precede children
    offsets: np.ndarray               # (J, 3), any unit
    end_site_parents: tuple[int, ...] = ()
    end_site_offsets: np.ndarray | None = None  # (E, 3)

    @classmethod
    def of_bvh(cls, motion) -> SkeletonDescription:
        return cls(tuple(motion.names), tuple(int(p) for p in motion.parents), np.asarray(motion.offsets),
                   tuple(int(p) for p in motion.end_site_parents), np.asarray(motion.end_site_offsets))

    def rest_positions(self) -> np.ndarray:
        """(J + E, 3) joints then End Sites in the rest pose (every rotation the identity)."""
        rest = np.zeros((len(self.names), 3))
        for joint, parent in enumerate(self.parents):
            rest[joint] = np.asarray(self.offsets[joint], dtype=np.float64) + (rest[parent] if parent >= 0 else 0.0)
        ends = np.zeros((0, 3)) if self.end_site_offsets is None else np.asarray(self.end_site_offsets)
        return np.concatenate([rest, rest[list(self.end_site_parents)] + ends.reshape(-1, 3)])


@dataclass(frozen=True, eq=False)
class SmplMapping:
    """How a skeleton's joints (and End Sites) make the 22 SMPL joints."""

    rig: str                       # the rig recognised, for messages ("CMU", "Mixamo", ...)
    weights: np.ndarray            # (22, J + E): each row sums to 1
    sources: tuple[str, ...]       # per SMPL joint, what it was made from

    def apply(self, positions: np.ndarray, end_site_positions: np.ndarray | None = None) -> np.ndarray:
        """SMPL-22 positions (F, 22, 3) from the skeleton's positions (F, J, 3) and End Sites (F, E, 3)."""
        points = positions
        if self.weights.shape[1] > positions.shape[1]:
            if end_site_positions is None:
                raise ValueError("this mapping uses End Sites; pass their positions")
            points = np.concatenate([positions, end_site_positions], axis=1)
        return np.einsum("sj,fjc->fsc", self.weights, points[:, : self.weights.shape[1]])


class SkeletonMappingError(FileFormatError):
    """A skeleton lacks joints SMPL-22 needs; names them and what each was looked for as."""

    def __init__(self, path, missing: tuple[str, ...], names: tuple[str, ...], rig: str | None = None,
                 problem: str | None = None):
        self.missing = tuple(missing)
        self.names = tuple(names)
        self.rig = rig
        if problem is None:
            hints = list(dict.fromkeys(_LOOKED_FOR.get(m.split("_", 1)[-1], "a joint of that name") for m in missing))
            rig_text = f"a {rig} skeleton" if rig else "its skeleton"
            problem = (f"{rig_text} has no mapping onto SMPL-22: no joint found for {', '.join(missing)} "
                       f"(looked for {'; '.join(hints)}). The file's {len(names)} joints: {', '.join(names)}")
        super().__init__(path, problem)

    def __reduce__(self):
        return (type(self), (self.path, self.missing, self.names, self.rig, self.problem))


def map_onto_smpl(skeleton: SkeletonDescription, path="the skeleton") -> SmplMapping:
    """The mapping of `skeleton` onto SMPL-22, or `SkeletonMappingError` naming what is missing."""
    profile = recognise(skeleton.names)
    columns = len(skeleton.names) + len(skeleton.end_site_parents)
    if profile is not None and profile.key == "smpl":
        weights = np.zeros((NUM_JOINTS, columns))
        weights[np.arange(NUM_JOINTS), [skeleton.names.index(n) for n in JOINT_NAMES]] = 1.0
        return SmplMapping("SMPL-22", weights, JOINT_NAMES)
    if profile is not None and profile.import_table is not None:
        return _from_table(profile, skeleton, columns, path)
    rig = profile.title if profile is not None else None
    picks, missing = _Matcher(skeleton).match()
    if missing:
        raise SkeletonMappingError(path, tuple(missing), skeleton.names, rig)
    weights = np.zeros((NUM_JOINTS, columns))
    sources = []
    labels = list(skeleton.names) + [f"End Site of {skeleton.names[p]}" for p in skeleton.end_site_parents]
    for row, name in enumerate(JOINT_NAMES):
        for column, weight in picks[name]:
            weights[row, column] += weight
        sources.append(" + ".join(labels[c] if w == 1.0 else f"{w:.2f} {labels[c]}" for c, w in picks[name]))
    return SmplMapping(rig or "named-joint", weights, tuple(sources))


def _from_table(profile: SkeletonProfile, skeleton: SkeletonDescription, columns: int, path) -> SmplMapping:
    weights = np.zeros((NUM_JOINTS, columns))
    missing = []
    for row, smpl_name in enumerate(JOINT_NAMES):
        for name, weight in profile.import_table[smpl_name]:
            if name not in skeleton.names:
                missing.append(smpl_name)
                break
            weights[row, skeleton.names.index(name)] += weight
    if missing:
        needed = sorted({n for m in missing for n, _ in profile.import_table[m] if n not in skeleton.names})
        raise SkeletonMappingError(
            path, tuple(missing), skeleton.names, profile.title,
            problem=f"a {profile.title} skeleton needs the joints {', '.join(needed)} for SMPL's "
                    f"{', '.join(missing)}; its joints: {', '.join(skeleton.names)}")
    sources = tuple(" + ".join(n if w == 1.0 else f"{w:g} {n}" for n, w in profile.import_table[s]) for s in JOINT_NAMES)
    return SmplMapping(profile.title, weights, sources)


Pick = list[tuple[int, float]]


class _Matcher:
    def __init__(self, skeleton: SkeletonDescription):
        self.skeleton = skeleton
        self.parsed = [parse_joint_name(n) for n in skeleton.names]
        self.parents = skeleton.parents
        self.children = [[c for c, p in enumerate(self.parents) if p == j] for j in range(len(self.parents))]
        self.depth = []
        for parent in self.parents:
            self.depth.append(0 if parent < 0 else self.depth[parent] + 1)
        self.rest = skeleton.rest_positions()
        self.joints = len(skeleton.names)

    # ----- hierarchy helpers
    def ancestors(self, joint: int) -> list[int]:
        out = []
        while self.parents[joint] >= 0:
            joint = self.parents[joint]
            out.append(joint)
        return out

    def _above(self, joint: int | None, side: str) -> int | None:
        """The first joint above `joint` on `side`, stepping over twist and roll joints."""
        if joint is None:
            return None
        for ancestor in self.ancestors(joint):
            parsed = self.parsed[ancestor]
            if "twist" in parsed.part or "roll" in parsed.part:
                continue
            return ancestor if parsed.side == side else None
        return None

    def _highest(self, side: str | None, parts: frozenset[str]) -> int | None:
        found = [j for j, p in enumerate(self.parsed) if p.side == side and p.part in parts]
        return min(found, key=lambda j: (self.depth[j], j)) if found else None

    def _common_ancestor(self, a: int | None, b: int | None) -> int | None:
        if a is None or b is None:
            return None
        above_a = [a] + self.ancestors(a)
        for joint in [b] + self.ancestors(b):
            if joint in above_a:
                return joint
        return None

    def _same_place(self, a: int, b: int) -> bool:
        size = float(np.ptp(self.rest, axis=0).max()) if len(self.rest) else 0.0
        return float(np.linalg.norm(self.rest[a] - self.rest[b])) <= 1e-6 * max(size, 1e-9)

    def _toe(self, ankle: int | None) -> Pick | None:
        if ankle is None:
            return None
        kids = self.children[ankle]
        named = [c for c in kids if self.parsed[c].part in TOE]
        if named or kids:
            return [((named or kids)[0], 1.0)]
        ends = [self.joints + e for e, p in enumerate(self.skeleton.end_site_parents) if p == ankle]
        ends = [e for e in ends if np.linalg.norm(self.rest[e] - self.rest[ankle]) > 1e-9]
        return [(ends[0], 1.0)] if ends else None

    def _point_on_chain(self, chain: list[int], fraction: float, taken: set[int]) -> Pick:
        points = self.rest[chain]
        steps = np.linalg.norm(np.diff(points, axis=0), axis=-1)
        along = np.concatenate([[0.0], np.cumsum(steps)])
        total = along[-1]
        if total <= 1e-12:
            return [(chain[-1], 1.0)]
        at = along / total
        inner = [k for k in range(1, len(chain) - 1) if chain[k] not in taken and abs(at[k] - fraction) <= SNAP]
        if inner:
            k = min(inner, key=lambda k: abs(at[k] - fraction))
            return [(chain[k], 1.0)]
        k = int(np.clip(np.searchsorted(at, fraction, side="right") - 1, 0, len(chain) - 2))
        span = at[k + 1] - at[k]
        t = 0.0 if span <= 1e-12 else float((fraction - at[k]) / span)
        return [(chain[k], round(1.0 - t, 6)), (chain[k + 1], round(t, 6))]

    # ----- the rules
    def match(self) -> tuple[dict[str, Pick], list[str]]:
        picks: dict[str, Pick | None] = {}
        limb: dict[str, int | None] = {}
        for side, prefix in (("L", "l_"), ("R", "r_")):
            wrist = self._highest(side, HAND)
            elbow = self._above(wrist, side)
            shoulder = self._above(elbow, side)
            collar = self._above(shoulder, side)
            ankle = self._highest(side, ANKLE)
            knee = self._above(ankle, side)
            hip = self._above(knee, side)
            for name, joint in (("wrist", wrist), ("elbow", elbow), ("shoulder", shoulder), ("collar", collar),
                                ("ankle", ankle), ("knee", knee), ("hip", hip)):
                limb[prefix + name] = joint
                picks[prefix + name] = None if joint is None else [(joint, 1.0)]
            picks[prefix + "foot"] = self._toe(ankle)

        pelvis = self._common_ancestor(limb["l_hip"], limb["r_hip"])
        spine3 = self._common_ancestor(limb["l_collar"], limb["r_collar"])
        if spine3 is not None and (pelvis is None or spine3 == pelvis or pelvis not in self.ancestors(spine3)):
            spine3 = None
        picks["pelvis"] = None if pelvis is None else [(pelvis, 1.0)]
        picks["spine3"] = None if spine3 is None else [(spine3, 1.0)]
        picks["spine1"] = picks["spine2"] = picks["neck"] = picks["head"] = None
        if spine3 is not None:
            chain = [spine3] + [j for j in self.ancestors(spine3)]
            chain = chain[: chain.index(pelvis) + 1][::-1]
            picks["spine1"] = self._point_on_chain(chain, SPINE1_AT, set())
            taken = {picks["spine1"][0][0]} if len(picks["spine1"]) == 1 else set()
            picks["spine2"] = self._point_on_chain(chain, SPINE2_AT, taken)
            heads = [j for j, p in enumerate(self.parsed) if p.side is None and p.part in HEAD
                     and spine3 in self.ancestors(j)]
            if heads:
                head = min(heads, key=lambda j: (self.depth[j], j))
                picks["head"] = [(head, 1.0)]
                between = [j for j in self.ancestors(head) if spine3 in self.ancestors(j)
                           and not self._same_place(j, spine3)]
                picks["neck"] = ([(between[-1], 1.0)] if between
                                 else [(spine3, round(1.0 - NECK_AT, 6)), (head, round(NECK_AT, 6))])
            for prefix in ("l_", "r_"):
                collar, shoulder = limb[prefix + "collar"], limb[prefix + "shoulder"]
                if collar is not None and shoulder is not None and self._same_place(collar, spine3):
                    picks[prefix + "collar"] = [(collar, round(1.0 - COLLAR_AT, 6)), (shoulder, round(COLLAR_AT, 6))]
        missing = [name for name in JOINT_NAMES if picks.get(name) is None]
        return {k: v for k, v in picks.items() if v is not None}, missing
