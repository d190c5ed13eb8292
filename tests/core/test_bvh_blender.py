"""A real client: Blender's own BVH importer reads the exported file back as the viewport shows it.

Blender runs headless in a subprocess (`tests/core/blender/bvh_joint_positions.py`) and writes
its armature's joint world positions frame by frame; they must match the motion the studio
draws (`amd_core.pose.pipeline.posed_motion`) within a millimetre, and the importer must set
the scene to the file's frame rate. `scripts/setup_env.sh` installs Debian's Blender.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest
from pose_data import PROMPTS, STEPS, generated_timeline

from amd_core.export import export_motion
from amd_core.pose.pipeline import posed_motion
from amd_core.skeleton import JOINT_NAMES, bone_lengths

SCRIPT = Path(__file__).parent / "blender" / "bvh_joint_positions.py"


def blender_joints(path: Path, tmp_path: Path) -> tuple[np.ndarray, dict]:
    """SMPL-22 joint positions (frames, 22, 3) of the armature Blender imports from `path`."""
    blender = shutil.which("blender")
    if blender is None:
        pytest.fail("Blender is not installed: scripts/setup_env.sh installs Debian's blender and python3-numpy")
    out = tmp_path / f"{path.stem}_blender.npy"
    run = subprocess.run([blender, "-b", "--factory-startup", "--python", str(SCRIPT), "--", str(path), str(out)],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode == 0 and out.exists(), run.stdout[-2000:] + run.stderr[-2000:]
    info = json.loads(out.with_suffix(".json").read_text())
    positions = np.load(out)
    return positions[:, [info["names"].index(name) for name in JOINT_NAMES]], info


def test_blender_reads_the_exported_bvh_as_the_viewport_shows_it(tmp_path):
    timeline = generated_timeline()
    shown = posed_motion(timeline.joints, timeline.features, timeline.seam_frames)  # what the viewport draws
    path = tmp_path / "take.bvh"
    export_motion(path, shown.motion, units="m")
    imported, scene = blender_joints(path, tmp_path)
    assert scene["fps"] == pytest.approx(20.0)
    # Blender's importer makes the scene one frame longer than the file (it holds the last pose)
    assert scene["frame_end"] - scene["frame_start"] in (shown.motion.frames - 1, shown.motion.frames)
    errors = np.linalg.norm(imported[: shown.motion.frames] - shown.joints(), axis=-1)
    assert errors.max() < 1e-3  # measured: 0.005 mm at most
    # ... and so does the .npy export of the same motion
    npy = tmp_path / "take.npy"
    export_motion(npy, shown.motion)
    np.testing.assert_allclose(np.load(npy), imported[: shown.motion.frames], atol=1e-3)


def test_amd_generate_bvh_and_npy_are_one_motion_in_blender(tmp_path):
    from amd_core.cli import main

    base = ["generate", *PROMPTS[:2], "--frames", "60", "--steps", str(STEPS // 2), "--seed", "3", "--no-progress"]
    assert main(base + ["--out", str(tmp_path / "take.bvh")]) == 0  # metres by default
    assert main(base + ["--out", str(tmp_path / "take.npy")]) == 0
    imported, scene = blender_joints(tmp_path / "take.bvh", tmp_path)
    joints = np.load(tmp_path / "take.npy")
    assert scene["fps"] == pytest.approx(20.0)
    assert np.linalg.norm(imported[: len(joints)] - joints, axis=-1).max() < 1e-3
    # bones of one length in every frame, as the file's skeleton has them
    assert np.ptp(bone_lengths(imported), axis=0).max() < 1e-4
