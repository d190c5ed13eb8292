"""Pairs of real dance and its music laid out as AIST++ does, for users who have such data.

Expected folder:

    FOLDER/
      motions/NAME.npy | NAME.bvh     joints (F, 22, 3) in metres, Y up (SMPL-22 order), or
                                      a BVH this project can read as SMPL-22
      music/MUSIC_ID.wav | .mp3 | ...

AIST++ names a sequence like `gBR_sBM_cAll_d04_mBR0_ch01`: the `m...` part is the music id,
so `motions/gBR_sBM_cAll_d04_mBR0_ch01.npy` pairs with `music/mBR0.wav`. A motion whose name
holds no music id pairs with `music/NAME.*`. AIST++'s own SMPL pickles are not read: a pickle
can run code, so convert them to joints first (e.g. with the SMPL body model) and save .npy.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.audio.loading import SUPPORTED_SUFFIXES
from amd_core.errors import FileFormatError
from amd_core.resampling import resample_uniform

MUSIC_ID = re.compile(r"(?:^|_)(m[A-Z]{2}\d+)(?:_|$)")


@dataclass(frozen=True)
class MusicDancePair:
    name: str
    motion_path: Path
    music_path: Path


def music_id_for(motion_name: str) -> str:
    match = MUSIC_ID.search(motion_name)
    return match.group(1) if match else motion_name


def find_music_dance_pairs(folder: str | Path) -> list[MusicDancePair]:
    """Every motion in `folder/motions` with its music file; clear errors for what's missing."""
    folder = Path(folder)
    motions_dir, music_dir = folder / "motions", folder / "music"
    for required in (motions_dir, music_dir):
        if not required.is_dir():
            raise FileFormatError(folder, f"missing the {required.name}/ folder of an AIST++-style layout")
    music_files = {p.stem: p for p in sorted(music_dir.iterdir()) if p.suffix.lower() in SUPPORTED_SUFFIXES}
    pairs, unmatched = [], []
    for motion in sorted(motions_dir.iterdir()):
        if motion.suffix.lower() not in (".npy", ".bvh"):
            continue
        music = music_files.get(music_id_for(motion.stem))
        if music is None:
            unmatched.append(motion.name)
            continue
        pairs.append(MusicDancePair(motion.stem, motion, music))
    if unmatched:
        raise FileFormatError(
            music_dir, f"no music for {len(unmatched)} motion(s), e.g. {unmatched[0]} "
            f"(looked for music/{music_id_for(Path(unmatched[0]).stem)}.wav or another audio type)"
        )
    if not pairs:
        raise FileFormatError(motions_dir, "no .npy or .bvh motions found")
    return pairs


def load_pair_joints(pair: MusicDancePair, source_fps: float, target_fps: float = 20.0) -> np.ndarray:
    """The pair's joints (F, 22, 3) resampled from `source_fps` to `target_fps`."""
    if pair.motion_path.suffix.lower() == ".bvh":
        from amd_core.bvh import read_bvh

        motion = read_bvh(pair.motion_path)
        joints, source_fps = motion.positions, motion.fps
    else:
        joints = np.load(pair.motion_path, allow_pickle=False)
    if joints.ndim != 3 or joints.shape[1:] != (22, 3):
        raise FileFormatError(pair.motion_path, f"expected joints of shape (frames, 22, 3), got {joints.shape}")
    return resample_joints(joints, source_fps, target_fps)


def resample_joints(joints: np.ndarray, source_fps: float, target_fps: float) -> np.ndarray:
    """Linear resampling of joint positions in time."""
    if source_fps == target_fps:
        return np.asarray(joints, dtype=np.float64)
    return resample_uniform(joints, source_fps, target_fps)
