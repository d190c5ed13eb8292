"""Skeleton profiles: every rig's real (or fixture) file maps onto SMPL-22, unmappable ones are
refused naming what is missing, and retargeted BVH keeps the motion's bone directions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from amd_core.bvh import read_bvh, write_bvh
from amd_core.cli import main
from amd_core.convert import smpl_joints_from_bvh
from amd_core.export import export_motion, rigid_motion_from_joints
from amd_core.features import joints_to_features
from amd_core.skeleton import JOINT_NAMES, PARENTS
from amd_core.skeleton_profiles import (
    RIGS,
    SkeletonDescription,
    SkeletonMappingError,
    get_profile,
    map_onto_smpl,
    retarget,
)
from amd_core.skeleton_profiles.naming import parse_joint_name

RIG_FIXTURES = Path(__file__).parent / "fixtures" / "rigs"
J = {name: i for i, name in enumerate(JOINT_NAMES)}


def _file(shared_data: Path, where: str) -> Path:
    if where.startswith("fixtures/"):
        return RIG_FIXTURES / where.split("/", 1)[1]
    if where == "bandai":
        return sorted((shared_data / "bandai").glob("*/data/*.bvh"))[0]
    return shared_data / "bvh_fixtures" / where


# file, rig recognised, a few SMPL joints and the file's joint each comes from
CASES = [
    ("cmu_12_01_walk.bvh", "CMU", {"l_hip": "LeftUpLeg", "spine3": "Spine1", "neck": "Neck1",
                                    "l_collar": "0.49 LeftShoulder + 0.51 LeftArm"}),
    ("cmu_05_06_dance.bvh", "CMU", {"r_ankle": "RightFoot", "head": "Head", "r_wrist": "RightHand"}),
    ("mocapbank_19_joints.bvh", "CMU", {"l_hip": "LeftHip", "l_shoulder": "LeftShoulder", "l_collar": "LeftCollar",
                                         "l_foot": "End Site of LeftAnkle"}),
    ("mixamo_names.bvh", "Mixamo", {"pelvis": "mixamorig:Hips", "l_collar": "mixamorig:LeftShoulder",
                                     "l_shoulder": "mixamorig:LeftArm", "spine3": "mixamorig:Spine2"}),
    ("pymo_walk_23_joints.bvh", "Mixamo", {"l_knee": "LeftLeg", "spine3": "Spine"}),
    ("fixtures/rokoko_newton_walk.bvh", "Rokoko", {"l_hip": "LeftThigh", "l_knee": "LeftShin", "spine3": "Spine4",
                                                   "l_foot": "LeftToe"}),
    ("fixtures/unreal_mannequin_walk.bvh", "Unreal mannequin", {"pelvis": "pelvis", "spine3": "spine_05",
                                                                "neck": "neck_01", "l_elbow": "lowerarm_l",
                                                                "l_knee": "calf_l"}),
    ("bandai", "Bandai-Namco", {"spine2": "0.3 Spine + 0.7 Chest", "l_foot": "Toes_L"}),
]


@pytest.mark.parametrize("where, rig, expected", CASES, ids=[c[0].split("/")[-1] for c in CASES])
def test_each_rig_maps_onto_smpl_as_a_person(shared_data, where, rig, expected):
    motion = read_bvh(_file(shared_data, where))
    mapping = map_onto_smpl(SkeletonDescription.of_bvh(motion), motion.path)
    assert mapping.rig == rig
    for smpl, source in expected.items():
        assert mapping.sources[J[smpl]] == source, smpl
    joints, name = smpl_joints_from_bvh(motion, fps=20)
    assert name == rig and joints.shape[1:] == (22, 3) and np.isfinite(joints).all()
    # A person: head over the pelvis, knees over the ankles, and the left side on the left of
    # where the feet point (so no side was swapped).
    up = np.array([0.0, 1.0, 0.0])
    height = joints[..., 1]
    assert (height[:, J["head"]] > height[:, J["spine3"]]).mean() > 0.75
    assert (height[:, J["spine3"]] > height[:, J["pelvis"]]).mean() > 0.75
    assert (height[:, J["l_knee"]] > height[:, J["l_ankle"]]).mean() > 0.75
    forward = (joints[:, J["l_foot"]] - joints[:, J["l_ankle"]]) + (joints[:, J["r_foot"]] - joints[:, J["r_ankle"]])
    left = np.cross(up, forward)
    across = joints[:, J["l_hip"]] - joints[:, J["r_hip"]]
    assert (np.sum(across * left, axis=-1) > 0).mean() > 0.75
    assert np.isfinite(joints_to_features(joints)).all()


def test_smpl_named_files_map_joint_for_joint(tmp_path, reference_clip):
    path = write_bvh(tmp_path / "smpl.bvh", reference_clip["joints"])
    joints, rig = smpl_joints_from_bvh(read_bvh(path))
    assert rig == "SMPL-22"
    np.testing.assert_allclose(joints, reference_clip["joints"], atol=2e-4)


@pytest.mark.parametrize("name", ["full_precision_frame_time.bvh", "rotation_first_root.bvh"])
def test_a_skeleton_that_cannot_be_mapped_is_refused_naming_the_joints(shared_data, name):
    motion = read_bvh(shared_data / "bvh_fixtures" / name)
    with pytest.raises(SkeletonMappingError) as caught:
        smpl_joints_from_bvh(motion)
    error = caught.value
    assert "l_wrist" in error.missing and "pelvis" in error.missing
    assert name in str(error) and "no mapping onto SMPL-22" in str(error)
    assert ", ".join(motion.names) in str(error)  # the file's joints, to see what it has


def test_only_the_joints_that_are_missing_are_named():
    profile = get_profile("mixamo")
    keep = [j for j, n in enumerate(profile.names) if "ToeBase" not in n]
    index = {old: new for new, old in enumerate(keep)}
    skeleton = SkeletonDescription(tuple(profile.names[j] for j in keep),
                                   tuple(index.get(profile.parents[j], -1) for j in keep), profile.offsets[keep])
    with pytest.raises(SkeletonMappingError, match="a Mixamo skeleton") as caught:
        map_onto_smpl(skeleton, "toeless.bvh")
    assert caught.value.missing == ("l_foot", "r_foot")


@pytest.mark.parametrize("name, side, part", [
    ("mixamorig:LeftUpLeg", "L", "upleg"), ("thigh_l", "L", "thigh"), ("UpperLeg_R", "R", "upperleg"),
    ("LHipJoint", "L", "hipjoint"), ("r_wrist", "R", "wrist"), ("spine_03", None, "spine"),
    ("mixamorig1:Head", None, "head"), ("lShldr", "L", "shldr"),
])
def test_joint_names_are_read_whatever_rig_spelled_them(name, side, part):
    parsed = parse_joint_name(name)
    assert (parsed.side, parsed.part) == (side, part)


def _source_motion(reference_clip):
    return rigid_motion_from_joints(reference_clip["joints"], fps=20.0)


def _angles(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    cos = np.sum(a * b, -1) / (np.linalg.norm(a, axis=-1) * np.linalg.norm(b, axis=-1))
    return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))


def test_retargeted_mixamo_bvh_keeps_the_world_bone_directions(tmp_path, reference_clip):
    source = _source_motion(reference_clip)
    expected = source.joints()
    result = export_motion(tmp_path / "take.bvh", reference_clip["joints"], rig="mixamo", fps=20)
    assert result.frames == len(expected)
    motion = read_bvh(tmp_path / "take.bvh", units="cm")
    profile = get_profile("mixamo")
    assert motion.names[0] == "mixamorig:Hips" and set(motion.names) == set(profile.names)
    # The file's rest pose is Mixamo's T-pose: the arms along +-X.
    arm = motion.offsets[motion.index("mixamorig:LeftForeArm")]
    assert arm[0] > 0.2 and abs(arm[1]) < 1e-6
    worst = 0.0
    branch = {J["pelvis"], J["spine3"]}  # their child offsets are the rigs' own rigid shapes
    for joint, parent in enumerate(profile.parents):
        child_driver, parent_driver = profile.drivers[joint], profile.drivers[max(parent, 0)]
        if parent < 0 or PARENTS[child_driver] != parent_driver or parent_driver in branch:
            continue
        bone = motion.positions[:, motion.index(profile.names[joint])] - motion.positions[:, motion.index(profile.names[parent])]
        worst = max(worst, float(_angles(bone, expected[:, child_driver] - expected[:, parent_driver]).max()))
    assert worst < 0.1, f"a bone turned {worst:.3f} degrees away from the motion's"
    # Bones are Mixamo's lengths, and the feet stay on the motion's floor.
    shin = np.linalg.norm(motion.positions[:, motion.index("mixamorig:LeftFoot")]
                          - motion.positions[:, motion.index("mixamorig:LeftLeg")], axis=-1)
    np.testing.assert_allclose(shin, np.linalg.norm(profile.offsets[profile.names.index("mixamorig:LeftFoot")]), atol=1e-6)
    assert abs(motion.positions[..., 1].min() - expected[..., 1].min()) < 1e-4


@pytest.mark.parametrize("rig", RIGS)
def test_every_rig_round_trips_through_its_own_profile(tmp_path, reference_clip, rig):
    source = _source_motion(reference_clip)
    retargeted = retarget(source, rig)
    export_motion(tmp_path / f"{rig}.bvh", reference_clip["joints"], rig=rig, units="m")
    motion = read_bvh(tmp_path / f"{rig}.bvh", units="m")
    np.testing.assert_allclose(motion.positions[:, [motion.index(n) for n in retargeted.names]],
                               retargeted.joints(), atol=1e-5)
    joints, recognised = smpl_joints_from_bvh(motion)
    assert recognised == get_profile(rig).title
    # Read back onto SMPL-22 the limbs point where the motion's do (within the rigs' shapes).
    expected = source.joints()
    for child, parent in ((J["l_knee"], J["l_hip"]), (J["r_elbow"], J["r_shoulder"]), (J["l_ankle"], J["l_knee"])):
        assert _angles(joints[:, child] - joints[:, parent], expected[:, child] - expected[:, parent]).max() < 0.1


def test_amd_convert_retargets_a_cmu_bvh_onto_another_rig(tmp_path, shared_data, capsys):
    source = shared_data / "bvh_fixtures" / "cmu_12_01_walk.bvh"
    assert main(["convert", str(source), str(tmp_path / "walk.bvh"), "--rig", "unreal", "--fps", "30"]) == 0
    assert "(CMU, 524 frames)" in capsys.readouterr().out
    motion = read_bvh(tmp_path / "walk.bvh")
    assert motion.names[0] == "pelvis" and "clavicle_l" in motion.names and round(motion.fps) == 30
    assert smpl_joints_from_bvh(motion)[1] == "Unreal mannequin"


def test_npy_outputs_refuse_another_rig(tmp_path, reference_clip, capsys):
    np.save(tmp_path / "a.npy", reference_clip["joints"].astype(np.float32))
    assert main(["convert", str(tmp_path / "a.npy"), str(tmp_path / "b.npy"), "--rig", "mixamo"]) == 2
    assert "SMPL-22 joints" in capsys.readouterr().err
