"""One export for every consumer: SMPL-22 joints -> a rigid pose -> a rig -> a file.

`export_motion` is what `amd generate --out`, `amd convert` and the studio's export dialog
call. The joints become one `RigidMotion` on fixed bones (`amd_core.pose`'s solve, feet locked
on contact when asked), which is retargeted onto the chosen skeleton profile and written:

=========  ===============================================================================
format     what is written
=========  ===============================================================================
.bvh       the rig's hierarchy in its rest pose, Y up, in cm, m or mm, at the chosen rate
.glb       glTF 2.0: the skeleton as a skin, a small bone mesh, one animation (always metres)
.fbx       the .glb converted by Blender's FBX exporter (needs `blender` on the PATH)
.npy       SMPL-22 joints (N, 22, 3) in metres, and the features (N, 263) beside them when known
=========  ===============================================================================
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.pose import RigidMotion

FORMATS = (".bvh", ".glb", ".fbx", ".npy")
from amd_core.motion_format import FPS as HUMANML3D_FPS


@dataclass(frozen=True)
class ExportResult:
    path: Path
    format: str      # the suffix written
    rig: str         # the profile's key
    frames: int      # frames in the file
    fps: float
    extra: tuple[Path, ...] = ()  # other files written (the features .npy)


def rigid_motion_from_joints(joints: np.ndarray, fps: float = HUMANML3D_FPS, features: np.ndarray | None = None,
                             foot_lock: bool = False) -> RigidMotion:
    """SMPL-22 joints (F, 22, 3) as a RigidMotion on fixed bones, feet pinned when `foot_lock`.

    The one motion of `amd_core.pose.pipeline.posed_motion` (the rigid solve, then contacts
    from the model's channels confirmed by height and speed, and foot lock). `features` (F-1 or
    F rows of 263) give the contact channels; without them HumanML3D's rule finds contacts.
    """
    from amd_core.pose.pipeline import posed_motion

    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (22, 3) or len(joints) == 0:
        raise InvalidInputError(f"joints must have shape (frames, 22, 3) in metres, got {joints.shape}")
    rows = None
    if features is not None:
        rows = np.asarray(features, dtype=np.float64)
        if len(rows) == len(joints) - 1:
            rows = np.concatenate([rows, rows[-1:]], axis=0)
        if rows.shape != (len(joints), 263):
            rows = None  # features of another clip length: contacts from the positions alone
    return posed_motion(joints, rows, foot_lock=foot_lock, fps=fps).motion


def foot_lock_available() -> bool:
    try:
        from amd_core.pose.foot_lock import detect_contacts, lock_feet  # noqa: F401
    except ImportError:
        return False
    return True


def export_motion(
    path: str | Path,
    joints: np.ndarray | RigidMotion,
    *,
    source_fps: float = HUMANML3D_FPS,
    rig: str = "smpl",
    fps: float | None = None,
    units: str = "cm",
    euler_order: str = "ZXY",
    foot_lock: bool = False,
    features: np.ndarray | None = None,
) -> ExportResult:
    """Write SMPL-22 `joints` (F, 22, 3, metres, at `source_fps`) to `path`; the suffix picks the format.

    `joints` may be a solved SMPL-22 RigidMotion instead (what the studio shows): it is written
    as it is, at its own frame rate, and `foot_lock` and `features` only name what it holds.

    `rig` is a skeleton profile (`amd_core.skeleton_profiles.RIGS`); `fps` the file's frame rate
    (default 20; .npy files stay at HumanML3D's 20 fps); `units` the BVH's length unit.
    """
    from amd_core.skeleton_profiles import get_profile, retarget

    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise InvalidInputError(f"{path.name}: exports are {', '.join(FORMATS)}; the suffix says which")
    profile = get_profile(rig)
    fps_out = HUMANML3D_FPS if fps is None else float(fps)
    if suffix == ".npy":
        if profile.key != "smpl":
            raise InvalidInputError(f".npy exports hold SMPL-22 joints (HumanML3D's format); --rig {rig} applies "
                                    "to .bvh, .glb and .fbx")
        if fps_out != HUMANML3D_FPS or source_fps != HUMANML3D_FPS:
            raise InvalidInputError(".npy exports are HumanML3D joints at 20 fps; choose 20 fps")
        return _write_npy(path, joints, features, foot_lock)
    if isinstance(joints, RigidMotion):
        source_fps = joints.fps
        motion = retarget(joints, profile)
    else:
        motion = retarget(rigid_motion_from_joints(joints, source_fps, features, foot_lock), profile)
    if suffix == ".bvh":
        from amd_core.export.bvh import write_rigid_bvh

        write_rigid_bvh(path, motion, fps=fps_out, units=units, euler_order=euler_order, end_sites=profile.end_sites)
    elif suffix == ".glb":
        from amd_core.export.gltf import write_glb

        write_glb(path, motion, fps=fps_out, name=path.stem)
    else:
        from amd_core.export.fbx import write_fbx

        write_fbx(path, motion, fps=fps_out)
    frames = _frames_at(motion.frames, source_fps, fps_out)
    return ExportResult(path, suffix, profile.key, frames, fps_out)


def _write_npy(path: Path, joints, features, foot_lock: bool) -> ExportResult:
    if isinstance(joints, RigidMotion):
        joints = joints.joints()
    elif foot_lock:
        joints = rigid_motion_from_joints(joints, HUMANML3D_FPS, features, foot_lock=True).joints()
    joints = np.asarray(joints, dtype=np.float64)
    np.save(path, joints.astype(np.float32))
    extra: tuple[Path, ...] = ()
    if features is not None:
        features_path = path.with_name(f"{path.stem}_features.npy")
        np.save(features_path, np.asarray(features, dtype=np.float32))
        extra = (features_path,)
    return ExportResult(path, ".npy", "smpl", len(joints), HUMANML3D_FPS, extra)


def _frames_at(frames: int, source_fps: float, fps: float) -> int:
    from amd_core.bvh.resample import resampled_times

    return len(resampled_times(frames, source_fps, fps))
