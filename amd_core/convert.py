"""Conversion between HumanML3D `.npy` motions and BVH files.

HumanML3D-format tools (MDM, MoMask, T2M-GPT) save motions as `.npy` arrays of one of:

* joints (F, 22, 3): metres, Y up, 20 fps (T2M-GPT adds a leading batch axis of 1);
* features (F, 263): the *denormalised* 263-d vectors (`new_joint_vecs`); normalised ones
  need the dataset's Mean.npy/Std.npy, given as `stats`;
* MDM's `results.npy`: a dict whose `motion` is (N, 22, 3, F) with `lengths` (N,); one sample
  is taken. It is a pickle, read by an unpickler that only admits arrays and plain containers,
  so such a file cannot run code.

BVH files this project writes (SMPL-22 joint names) convert back exactly; other skeletons
(Bandai-Namco, CMU, Mixamo, Rokoko, Unreal mannequin, ...) are mapped onto SMPL-22 by
`amd_core.skeleton_profiles`, and one that cannot be mapped is refused naming what is missing.
"""

from __future__ import annotations

import io
import pickle
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from amd_core.bvh import BvhMotion, read_bvh
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.features import FEATURE_DIM, features_to_joints, joints_to_features
from amd_core.skeleton import JOINT_NAMES, NUM_JOINTS

from amd_core.motion_format import FPS as HUMANML3D_FPS
Target = Literal["joints", "features"]


@dataclass(frozen=True)
class Conversion:
    """What a conversion read and wrote, for the command line to report."""

    source_kind: str  # "joints", "features", "mdm results" or the BVH skeleton's description
    frames_in: int
    frames_out: int
    fps_out: float
    output: Path


def load_npy_motion(path: str | Path, sample: int = 0, stats: str | Path | None = None) -> tuple[np.ndarray, str]:
    """Joints (F, 22, 3) at 20 fps from a HumanML3D-format `.npy`, and what the file held."""
    path = Path(path)
    array = _load_npy(path)
    if isinstance(array, dict):
        return _mdm_sample(array, path, sample), "mdm results"
    array = np.asarray(array)
    if not np.issubdtype(array.dtype, np.number):
        raise FileFormatError(path, f"holds {array.dtype} data, not motion numbers")
    while array.ndim > 2 and array.shape[0] == 1 and array.shape[1:] not in ((NUM_JOINTS, 3),):
        array = array[0]  # T2M-GPT and MoMask keep a batch axis of one
    if array.ndim == 3 and array.shape[1:] == (NUM_JOINTS, 3):
        if stats is not None:
            raise InvalidInputError("stats denormalise features; this file holds joints, drop the option")
        joints = array.astype(np.float64)
        kind = "joints"
    elif array.ndim == 2 and array.shape[1] == FEATURE_DIM:
        features = array.astype(np.float64)
        if stats is not None:
            from amd_core.normalizer import Normalizer

            features = Normalizer.from_folder(stats).denormalize(features.astype(np.float32)).astype(np.float64)
        joints = features_to_joints(features)
        kind = "features"
    else:
        raise FileFormatError(
            path,
            f"holds an array of shape {array.shape}; expected HumanML3D joints (frames, 22, 3) or "
            f"263-d features (frames, 263), as MDM, MoMask and T2M-GPT write them",
        )
    if len(joints) < 1 or not np.isfinite(joints).all():
        raise FileFormatError(path, "the motion is empty or holds NaN/inf values")
    return joints, kind


def smpl_joints_from_bvh(motion: BvhMotion, fps: float | None = None) -> tuple[np.ndarray, str]:
    """SMPL-22 joint positions (F, 22, 3) at `fps` (default: the file's), and the rig's name.

    The skeleton is mapped onto SMPL-22 by `amd_core.skeleton_profiles` (SMPL-22 names, Bandai-Namco,
    CMU, Mixamo, Rokoko, Unreal mannequin, or any humanoid named like them); one it cannot map is
    refused with the SMPL joints it found no joint for. Resampling slerps the file's own rotations
    before kinematics, so bones stay rigid.
    """
    from amd_core.skeleton_profiles import SkeletonDescription, map_onto_smpl

    mapping = map_onto_smpl(SkeletonDescription.of_bvh(motion), motion.path)
    if fps is not None and abs(fps - motion.fps) > 1e-6 * fps:
        positions, end_sites = _resampled_positions(motion, fps)
    else:
        positions, end_sites = motion.positions, motion.end_site_positions
    return mapping.apply(positions, end_sites), mapping.rig


def _resampled_positions(motion: BvhMotion, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Joint and End Site positions at `fps`: rotations slerped, translations blended, then kinematics."""
    from amd_core.bvh.reader import forward_kinematics
    from amd_core.bvh.resample import resample_motion, resample_positions
    from amd_core.rotations import qrot

    rotations, _ = resample_motion(motion.local_rotations, motion.positions[:, 0], motion.fps, fps)
    translations = resample_positions(motion.local_translations, motion.fps, fps)
    positions, world = forward_kinematics(motion.parents, rotations, translations)
    parents = list(motion.end_site_parents)
    offsets = np.broadcast_to(motion.end_site_offsets, (len(positions), len(parents), 3))
    return positions, positions[:, parents] + qrot(world[:, parents], offsets)


OUTPUTS = (".npy", ".bvh", ".glb", ".fbx")


def convert(
    source: str | Path,
    output: str | Path,
    fps: float | None = None,
    units: str = "auto",
    euler_order: str = "ZXY",
    to: Target | None = None,
    sample: int = 0,
    stats: str | Path | None = None,
    rig: str = "smpl",
    foot_lock: bool = False,
) -> Conversion:
    """Convert a `.npy` or `.bvh` motion to `.npy`, `.bvh`, `.glb` or `.fbx`.

    `units` is the BVH file's: written (metres for "auto") or read ("auto" guesses). `to` picks
    what a `.npy` output holds (joints by default). `.npy` outputs are at HumanML3D's 20 fps.
    `rig` is the skeleton profile a .bvh, .glb or .fbx output is retargeted onto (a BVH of
    one rig converts to another this way); `foot_lock` pins the feet on contact.
    """
    from amd_core.export import export_motion

    source, output = Path(source), Path(output)
    suffixes = (source.suffix.lower(), output.suffix.lower())
    if suffixes[0] not in (".npy", ".bvh") or suffixes[1] not in OUTPUTS:
        raise InvalidInputError(
            f"convert reads .npy and .bvh files and writes {', '.join(OUTPUTS)}, got {source.name} -> {output.name}")
    if not source.exists():
        raise FileFormatError(source, "no such file; check the path")
    if suffixes[1] != ".npy" and to is not None:
        raise InvalidInputError(f"--to chooses what a .npy output holds; a {suffixes[1]} output always holds rotations")
    if suffixes[1] == ".npy" and fps not in (None, HUMANML3D_FPS):
        raise InvalidInputError(f".npy outputs are at HumanML3D's 20 fps; --fps {fps:g} applies to BVH outputs")
    if suffixes[1] == ".npy" and rig != "smpl":
        raise InvalidInputError(f".npy outputs hold SMPL-22 joints; --rig {rig} applies to .bvh, .glb and .fbx outputs")

    if suffixes[0] == ".npy":
        joints, kind = load_npy_motion(source, sample=sample, stats=stats)
        source_fps = HUMANML3D_FPS
    else:
        if stats is not None:
            raise InvalidInputError("stats denormalise .npy features; a BVH input needs none")
        motion = read_bvh(source, units=units)
        joints, kind = smpl_joints_from_bvh(motion, fps=HUMANML3D_FPS if suffixes[1] == ".npy" else None)
        source_fps = HUMANML3D_FPS if suffixes[1] == ".npy" else motion.fps
    frames_in = len(joints)

    if suffixes[1] != ".npy":
        fps_out = HUMANML3D_FPS if fps is None else fps
        result = export_motion(output, joints, source_fps=source_fps, rig=rig, fps=fps_out,
                               units="m" if units == "auto" else units, euler_order=euler_order,
                               foot_lock=foot_lock)
        frames_out = read_frame_count(output) if suffixes[1] == ".bvh" else result.frames
    else:
        fps_out = HUMANML3D_FPS
        if foot_lock:
            from amd_core.export import rigid_motion_from_joints

            joints = rigid_motion_from_joints(joints, HUMANML3D_FPS, foot_lock=True).joints()
        result = joints_to_features(joints) if (to or "joints") == "features" else joints
        np.save(output, result.astype(np.float32))
        frames_out = len(result)
    return Conversion(kind, frames_in, frames_out, fps_out, output)


def read_frame_count(path: Path) -> int:
    with open(path, encoding="ascii") as handle:
        for line in handle:
            if line.startswith("Frames:"):
                return int(line.split()[1])
    raise FileFormatError(path, "written without a 'Frames:' line")  # pragma: no cover


def _mdm_sample(results: dict, path: Path, sample: int) -> np.ndarray:
    motion = results.get("motion")
    if not isinstance(motion, np.ndarray) or motion.ndim != 4 or motion.shape[1:3] != (NUM_JOINTS, 3):
        shape = getattr(motion, "shape", None)
        raise FileFormatError(path, f"an MDM results file needs 'motion' of shape (N, 22, 3, frames), got {shape}")
    count = motion.shape[0]
    if not 0 <= sample < count:
        raise InvalidInputError(f"{path} holds samples 0..{count - 1}; --sample {sample} is out of range")
    lengths = np.asarray(results.get("lengths", np.full(count, motion.shape[-1]))).reshape(-1)
    length = int(lengths[sample]) if len(lengths) == count else motion.shape[-1]
    joints = np.transpose(motion[sample, :, :, :length], (2, 0, 1)).astype(np.float64)
    if not np.isfinite(joints).all():
        raise FileFormatError(path, f"sample {sample} holds NaN/inf values")
    return joints


def _load_npy(path: Path):
    """An array, or the dict of an MDM results file, without letting a pickle run code."""
    try:
        with open(path, "rb") as handle:
            version = np.lib.format.read_magic(handle)
            read_header = (
                np.lib.format.read_array_header_1_0 if version == (1, 0) else np.lib.format.read_array_header_2_0
            )
            _, _, dtype = read_header(handle)
            if not dtype.hasobject:
                handle.seek(0)
                return np.load(handle, allow_pickle=False)
            payload = handle.read()
    except FileNotFoundError:
        raise FileFormatError(path, "no such file; check the path") from None
    except (ValueError, OSError, EOFError) as error:
        if zipfile.is_zipfile(path):
            raise FileFormatError(path, "is an .npz archive; extract the motion array and save it as .npy") from None
        raise FileFormatError(path, f"is not a NumPy .npy file ({error})") from None
    try:
        loaded = _ArraysOnlyUnpickler(io.BytesIO(payload)).load()
    except pickle.UnpicklingError as error:
        raise FileFormatError(path, f"holds pickled objects other than arrays ({error}); refusing to load it") from None
    if isinstance(loaded, np.ndarray) and loaded.shape == () and isinstance(loaded.item(), dict):
        return loaded.item()
    if isinstance(loaded, dict):
        return loaded
    raise FileFormatError(path, "holds Python objects but not MDM's results dict ('motion', 'lengths', 'text')")


class _ArraysOnlyUnpickler(pickle.Unpickler):
    """Unpickles numpy arrays, scalars and builtin containers; anything else is refused."""

    ALLOWED = frozenset({
        ("numpy.core.multiarray", "_reconstruct"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "scalar"),
        ("numpy._core.multiarray", "scalar"),
        ("numpy", "ndarray"),
        ("numpy", "dtype"),
    })

    def find_class(self, module: str, name: str):
        if (module, name) in self.ALLOWED:
            # Files pickled by NumPy 1 name numpy.core, which NumPy 2 keeps as numpy._core.
            return super().find_class(module.replace("numpy.core", "numpy._core"), name)
        raise pickle.UnpicklingError(f"{module}.{name} is not allowed")
