"""`RigidMotion`: a motion as rotations on fixed bones, the form every consumer shares.

Generated joint positions stretch their bones from frame to frame; a rig cannot. A
RigidMotion holds one skeleton (joint names, parents, rest offsets in metres, Y up) and, per
frame, each joint's local rotation (quaternion w, x, y, z, turning its children's offsets;
the root's is global) and the root's position. Its joints are forward kinematics of those,
so bone lengths are the rest offsets' lengths in every frame, exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.skeleton import forward_kinematics


@dataclass(frozen=True, eq=False)
class RigidMotion:
    names: tuple[str, ...]
    parents: tuple[int, ...]
    offsets: np.ndarray          # (J, 3) metres: each joint's rest offset from its parent
    local_rotations: np.ndarray  # (F, J, 4) wxyz
    root_positions: np.ndarray   # (F, 3) metres
    fps: float = 20.0

    def __post_init__(self) -> None:
        joints = len(self.names)
        if len(self.parents) != joints or np.shape(self.offsets) != (joints, 3):
            raise InvalidInputError(
                f"a rigid motion needs one parent and one (3,) offset per joint name; got {joints} names, "
                f"{len(self.parents)} parents and offsets of shape {np.shape(self.offsets)}")
        frames = np.shape(self.root_positions)[0] if np.ndim(self.root_positions) == 2 else -1
        if np.shape(self.local_rotations) != (frames, joints, 4) or np.shape(self.root_positions) != (frames, 3):
            raise InvalidInputError(
                f"rotations must be (frames, {joints}, 4) and root positions (frames, 3); got "
                f"{np.shape(self.local_rotations)} and {np.shape(self.root_positions)}")
        if not (np.isfinite(self.local_rotations).all() and np.isfinite(self.root_positions).all()):
            raise InvalidInputError("the rigid motion contains NaN or infinite rotations or positions")
        if not self.fps > 0:
            raise InvalidInputError(f"the frame rate must be positive, got {self.fps}")

    @property
    def frames(self) -> int:
        return int(self.root_positions.shape[0])

    def joints(self) -> np.ndarray:
        """World joint positions (F, J, 3) by forward kinematics."""
        return np.asarray(forward_kinematics(self.parents, np.asarray(self.offsets, dtype=np.float64),
                                             np.asarray(self.local_rotations, dtype=np.float64),
                                             np.asarray(self.root_positions, dtype=np.float64)))

    def select(self, frames) -> "RigidMotion":
        """The motion at some of its frames: a slice, or an index or boolean array."""
        index = np.arange(self.frames)[frames]
        return RigidMotion(self.names, self.parents, self.offsets, np.asarray(self.local_rotations)[index],
                           np.asarray(self.root_positions)[index], fps=self.fps)

    def bone_lengths(self) -> np.ndarray:
        """Length of the bone ending at each non-root joint (J-1,): the same in every frame."""
        return np.linalg.norm(np.asarray(self.offsets)[1:], axis=-1)
