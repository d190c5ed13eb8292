"""glTF 2.0 export: the .glb reads back (pygltflib) as the motion's skeleton, skin and animation,
and Blender's glTF importer, where Blender is installed, puts every joint within 1 mm of the
motion's; FBX goes through Blender or says why it cannot."""

from __future__ import annotations

import json
import functools
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pygltflib
import pytest

from amd_core.cli import main
from amd_core.errors import InvalidInputError
from amd_core.export import export_motion, rigid_motion_from_joints
from amd_core.export.gltf import write_glb
from amd_core.rotations import qmul, qrot
from amd_core.skeleton_profiles import get_profile, retarget

BLENDER_SCRIPT = Path(__file__).parent / "blender" / "gltf_joint_positions.py"
BLENDER = shutil.which("blender")


def needs_blender(test):
    """The test command installs Blender (scripts/setup_env.sh): a machine without it fails, not skips."""
    @functools.wraps(test)
    def run(*args, **kwargs):
        assert BLENDER is not None, "Blender is not installed: run scripts/test.sh, which installs it"
        return test(*args, **kwargs)
    return run


@pytest.fixture(scope="module")
def motion(shared_data):
    joints = np.load(shared_data / "humanml3d_reference" / "new_joints" / "012314.npy")
    return rigid_motion_from_joints(joints, fps=20.0)


def _accessor(document: pygltflib.GLTF2, index: int) -> np.ndarray:
    accessor = document.accessors[index]
    view = document.bufferViews[accessor.bufferView]
    blob = document.binary_blob()
    width = {"SCALAR": 1, "VEC3": 3, "VEC4": 4, "MAT4": 16}[accessor.type]
    dtype = {5126: np.float32, 5123: np.uint16, 5125: np.uint32}[accessor.componentType]
    data = np.frombuffer(blob, dtype=dtype, count=accessor.count * width, offset=view.byteOffset)
    return data.reshape(accessor.count, width) if width > 1 else data


def _joints_from_glb(document: pygltflib.GLTF2) -> tuple[list[str], np.ndarray]:
    """World joint positions (F, J, 3) by the glTF node hierarchy and its animation."""
    skin = document.skins[0]
    names = [document.nodes[j].name for j in skin.joints]
    index = {node: k for k, node in enumerate(skin.joints)}
    parents = [-1] * len(names)
    for node, k in index.items():
        for child in document.nodes[node].children or []:
            parents[index[child]] = k
    channels = {(c.target.node, c.target.path): document.animations[0].samplers[c.sampler]
                for c in document.animations[0].channels}
    frames = document.accessors[channels[(skin.joints[0], "rotation")].input].count
    world_rot = [None] * len(names)
    world_pos = [None] * len(names)
    for node, k in sorted(index.items(), key=lambda item: item[1]):
        rotation = _accessor(document, channels[(node, "rotation")].output).astype(np.float64)[:, [3, 0, 1, 2]]
        if (node, "translation") in channels:
            translation = _accessor(document, channels[(node, "translation")].output).astype(np.float64)
        else:
            translation = np.broadcast_to(np.asarray(document.nodes[node].translation, dtype=np.float64), (frames, 3))
        if parents[k] < 0:
            world_rot[k], world_pos[k] = rotation, translation
        else:
            world_pos[k] = world_pos[parents[k]] + qrot(world_rot[parents[k]], translation)
            world_rot[k] = qmul(world_rot[parents[k]], rotation)
    return names, np.stack(world_pos, axis=1)


@pytest.mark.parametrize("rig", ["smpl", "mixamo"])
def test_glb_reads_back_as_the_skinned_animated_skeleton(tmp_path, motion, rig):
    target = retarget(motion, rig)
    path = write_glb(tmp_path / "take.glb", target)
    assert path.read_bytes()[:4] == b"glTF"
    document = pygltflib.GLTF2().load(path)
    skin = document.skins[0]
    names, positions = _joints_from_glb(document)
    assert names == list(target.names)
    np.testing.assert_allclose(positions, target.joints(), atol=1e-5)  # float32 in the file
    # The inverse bind matrices undo the rest pose, and the bone mesh is skinned to the joints.
    bind = _accessor(document, skin.inverseBindMatrices).reshape(-1, 4, 4).transpose(0, 2, 1)
    rest = positions[0] * 0
    for k, parent in enumerate(target.parents):
        rest[k] = target.offsets[k] + (rest[parent] if parent >= 0 else 0)
    np.testing.assert_allclose(bind[:, :3, 3], -rest, atol=1e-6)
    mesh_node = next(n for n in document.nodes if n.mesh is not None)
    assert mesh_node.skin == 0
    times = _accessor(document, document.animations[0].samplers[0].input)
    np.testing.assert_allclose(np.diff(times), 1 / 20, atol=1e-6)


def test_glb_is_resampled_to_the_chosen_rate(tmp_path, motion):
    document = pygltflib.GLTF2().load(write_glb(tmp_path / "take.glb", motion, fps=60))
    times = _accessor(document, document.animations[0].samplers[0].input)
    assert len(times) == (motion.frames - 1) * 3 + 1
    np.testing.assert_allclose(times[-1], (motion.frames - 1) / 20, atol=1e-5)


def _blender_positions(path: Path, fps: float, tmp_path: Path) -> np.ndarray:
    document = pygltflib.GLTF2().load(path)
    (Path(str(path) + ".names.json")).write_text(json.dumps([document.nodes[j].name for j in document.skins[0].joints]))
    out = tmp_path / "blender_joints.npy"
    done = subprocess.run([BLENDER, "-b", "--factory-startup", "--python", str(BLENDER_SCRIPT), "--", str(path),
                           str(fps), str(out)], capture_output=True, text=True, timeout=240)
    assert done.returncode == 0 and out.exists(), done.stdout[-2000:] + done.stderr[-2000:]
    return np.load(out)


@needs_blender
@pytest.mark.parametrize("rig", ["smpl", "mixamo"])
def test_blender_imports_the_glb_as_an_armature_within_a_millimetre(tmp_path, motion, rig):
    target = retarget(motion, rig)
    path = write_glb(tmp_path / f"{rig}.glb", target)
    imported = _blender_positions(path, 20.0, tmp_path)
    expected = target.joints()
    assert imported.shape == expected.shape
    error = np.linalg.norm(imported - expected, axis=-1).max()
    assert error < 1e-3, f"Blender's joints are up to {error * 1000:.2f} mm from the motion's"


@needs_blender
def test_fbx_export_goes_through_blender(tmp_path, shared_data):
    joints = np.load(shared_data / "humanml3d_reference" / "new_joints" / "012314.npy")[:40]
    result = export_motion(tmp_path / "take.fbx", joints, rig="mixamo")
    assert result.path.read_bytes()[:18] == b"Kaydara FBX Binary"


def test_fbx_without_blender_says_what_to_do(tmp_path, shared_data, monkeypatch):
    monkeypatch.setenv("AMD_BLENDER", str(tmp_path / "no-blender-here"))
    monkeypatch.setenv("PATH", str(tmp_path))
    joints = np.load(shared_data / "humanml3d_reference" / "new_joints" / "012314.npy")[:40]
    with pytest.raises(InvalidInputError, match="Blender was not found.*export .glb or .bvh"):
        export_motion(tmp_path / "take.fbx", joints)
    assert not (tmp_path / "take.fbx").exists()


def test_amd_convert_writes_a_glb_of_a_rig(tmp_path, shared_data, capsys):
    source = shared_data / "bvh_fixtures" / "mixamo_names.bvh"
    assert main(["convert", str(source), str(tmp_path / "take.glb"), "--rig", "unreal", "--fps", "30"]) == 0
    assert "(Mixamo, 69 frames)" in capsys.readouterr().out
    document = pygltflib.GLTF2().load(tmp_path / "take.glb")
    names = [document.nodes[j].name for j in document.skins[0].joints]
    assert names == list(get_profile("unreal").names)
