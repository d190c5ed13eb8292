"""Bandai-Namco-Research-Motiondataset 1 and 2: finding the clips and mapping them onto SMPL-22.

Layout: ``Bandai-Namco-Research-Motiondataset-N/data/dataset-N_{content}_{style}_{id}.bvh``
with a JSON beside each BVH (``{"content": i, "style": j}``, indices into the label lists
``cfg/content_label.txt`` and ``cfg/style_label.txt``, whose entries carry a ``dataset-N_``
prefix). The BVH files are Y up, centimetres, 30 fps; the actor faces +Z with the left side on
+X, as in SMPL, so no axis change is needed beyond centimetres -> metres (`read_bvh` does it).

The skeleton is ``joint_Root`` (a ground projection, not a body joint) plus 21 joints. SMPL-22
needs 22 body joints; the table below builds each one as a weighted sum of Bandai joint
positions. Bandai has one joint fewer along the spine (Spine, Chest where SMPL has spine1,
spine2, spine3), so spine2 is interpolated on the Spine -> Chest segment, 70% of the way up,
where SMPL's spine2 sits between spine1 and spine3 (HumanML3D's bone lengths 0.143 and
0.057 m). Chest is where Bandai's clavicles branch, as SMPL's collars branch at spine3, and
its Chest -> Shoulder_L direction matches SMPL's spine3 -> l_collar, so spine3 is Chest.

=============  ==========================  =============  ==========================
SMPL joint     Bandai joint(s)             SMPL joint     Bandai joint(s)
=============  ==========================  =============  ==========================
0 pelvis       Hips                        11 r_foot      Toes_R
1 l_hip        UpperLeg_L                  12 neck        Neck
2 r_hip        UpperLeg_R                  13 l_collar    Shoulder_L
3 spine1       Spine                       14 r_collar    Shoulder_R
4 l_knee       LowerLeg_L                  15 head        Head
5 r_knee       LowerLeg_R                  16 l_shoulder  UpperArm_L
6 spine2       0.3 Spine + 0.7 Chest       17 r_shoulder  UpperArm_R
7 l_ankle      Foot_L                      18 l_elbow     LowerArm_L
8 r_ankle      Foot_R                      19 r_elbow     LowerArm_R
9 spine3       Chest                       20 l_wrist     Hand_L
10 l_foot      Toes_L                      21 r_wrist     Hand_R
=============  ==========================  =============  ==========================
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np

from amd_core.bvh import BvhMotion, read_bvh
from amd_core.data.clips import TARGET_FPS, SourceClip, resample_positions
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.skeleton import JOINT_NAMES

# SMPL-22 joint -> ((Bandai joint, weight), ...); weights of a joint sum to 1. The table is the
# Bandai-Namco skeleton profile's (import and export share it).
from amd_core.skeleton_profiles.profiles import BANDAI_TO_SMPL  # noqa: E402

DATASET_FOLDER = re.compile(r"Bandai-Namco-Research-Motiondataset-(\d+)$")
LICENCE = "CC BY-NC 4.0"
ATTRIBUTION = "Bandai-Namco-Research-Motiondataset (c) 2022 Bandai Namco Research Inc."


def mapping_matrix(names: tuple[str, ...]) -> np.ndarray:
    """(22, J) weights turning a Bandai skeleton's joint positions into SMPL-22 positions."""
    matrix = np.zeros((len(JOINT_NAMES), len(names)))
    for row, smpl_name in enumerate(JOINT_NAMES):
        for bandai_name, weight in BANDAI_TO_SMPL[smpl_name]:
            if bandai_name not in names:
                raise InvalidInputError(
                    f"the skeleton has no joint {bandai_name!r}, which SMPL's {smpl_name} is made from; "
                    f"is this a Bandai-Namco BVH? Its joints: {', '.join(names)}"
                )
            matrix[row, names.index(bandai_name)] += weight
    return matrix


def bandai_to_smpl(motion: BvhMotion) -> np.ndarray:
    """SMPL-22 joint positions (F, 22, 3), metres, Y up, at the file's frame rate."""
    return np.einsum("sj,fjc->fsc", mapping_matrix(motion.names), motion.positions)


def _labels(path: Path) -> list[str]:
    if not path.is_file():
        raise FileFormatError(path, "the label list is missing; a Bandai dataset folder has cfg/content_label.txt and cfg/style_label.txt")
    return [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]


def _strip_prefix(label: str, dataset: str) -> str:
    prefix = f"dataset-{dataset}_"
    return label[len(prefix):] if label.startswith(prefix) else label


def dataset_folders(source: Path) -> list[Path]:
    """The Bandai dataset folders in `source` (or `source` itself when it is one)."""
    source = Path(source)
    if not source.is_dir():
        raise InvalidInputError(f"the Bandai source folder {source} does not exist")
    if (source / "cfg").is_dir() and (source / "data").is_dir():
        return [source]
    found = sorted(p for p in source.iterdir() if p.is_dir() and DATASET_FOLDER.match(p.name))
    if not found:
        raise InvalidInputError(
            f"{source} holds no Bandai-Namco-Research-Motiondataset-1 or -2 folder (each with cfg/ and data/); "
            "pass the folder that holds them, or one of them"
        )
    return found


def find_clips(source: Path) -> tuple[list[SourceClip], list[Path]]:
    """Every labelled clip under `source`, sorted by name, and label files that have no BVH."""
    clips: list[SourceClip] = []
    orphans: list[Path] = []
    for folder in dataset_folders(source):
        match = DATASET_FOLDER.match(folder.name)
        dataset = match.group(1) if match else folder.name.rsplit("-", 1)[-1]
        contents = _labels(folder / "cfg" / "content_label.txt")
        styles = _labels(folder / "cfg" / "style_label.txt")
        for label_path in sorted((folder / "data").glob("*.json")):
            bvh_path = label_path.with_suffix(".bvh")
            if not bvh_path.is_file():
                orphans.append(label_path)
                continue
            try:
                labels = json.loads(label_path.read_text(encoding="utf-8"))
                content = _strip_prefix(contents[int(labels["content"])], dataset)
                style = _strip_prefix(styles[int(labels["style"])], dataset)
            except (json.JSONDecodeError, KeyError, IndexError, ValueError, TypeError) as error:
                raise FileFormatError(label_path, f"expected {{\"content\": i, \"style\": j}} indexing cfg/'s label lists ({error})") from None
            clips.append(SourceClip(bvh_path.stem, bvh_path, content, style, f"bandai-{dataset}"))
    return sorted(clips, key=lambda clip: clip.name), orphans


def load_joints(clip: SourceClip) -> np.ndarray:
    """A Bandai clip as SMPL-22 joints (F, 22, 3): metres, Y up, resampled from 30 to 20 fps."""
    motion = read_bvh(clip.path, units="cm")
    return resample_positions(bandai_to_smpl(motion), motion.fps, TARGET_FPS)
