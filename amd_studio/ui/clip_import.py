"""A BVH clip -> HumanML3D features, to put it on the timeline as a locked segment (Qt-free).

The skeleton is mapped onto SMPL-22 by `amd_core.skeleton_profiles`, as `amd convert` reads
it: SMPL-22 names joint for joint, Bandai-Namco by its table, CMU, Mixamo, Rokoko, Unreal
mannequin and other humanoids by joint names and hierarchy; one that cannot be mapped is
refused naming the SMPL joints it lacks. The clip is resampled to 20 fps and run through the full
feature pipeline, so the next segment continues from it exactly as from a generated one.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from amd_core.bvh import read_bvh
from amd_core.convert import smpl_joints_from_bvh
from amd_core.data.clips import resample_positions
from amd_core.errors import FileFormatError
from amd_core.features import joints_to_features
from amd_core.timeline import FPS, Segment, SegmentState, Status, Take

MIN_CLIP_FRAMES = 10  # half a second: anything shorter gives the next segment no motion to continue


def clip_features(path: str | Path) -> np.ndarray:
    """Features (F-1, 263) of the clip at 20 fps."""
    motion = read_bvh(path)
    joints, _skeleton = smpl_joints_from_bvh(motion)
    if abs(motion.fps - FPS) > 1e-3:
        joints = resample_positions(joints, motion.fps, FPS)
    if len(joints) < MIN_CLIP_FRAMES + 1:
        raise FileFormatError(
            path, f"the clip lasts {len(joints)} frames at {FPS} fps; at least {MIN_CLIP_FRAMES + 1} are needed"
        )
    features = joints_to_features(joints).astype(np.float32)
    if not np.isfinite(features).all():
        raise FileFormatError(path, "its motion converts to NaN or infinite numbers (a bone of the clip may "
                                    "point exactly against its rest direction); it cannot be imported")
    return features


def imported_segment(path: str | Path, seed: int = 0) -> Segment:
    """A locked segment holding the clip as its only take."""
    path = Path(path)
    features = clip_features(path)
    prompt = path.stem.replace("_", " ").replace("-", " ")
    take = Take(features=features, seed=seed, prompt=prompt)
    return Segment(
        prompt=prompt,
        seed=seed,
        locked=True,
        status=Status(SegmentState.DONE),
        takes=(take,),
        active_take=0,
        source=str(path),
    )
