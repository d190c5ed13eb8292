"""`amd convert` through the command line, on the reference clip and real BVH files."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.bvh import read_bvh
from amd_core.cli import main
from amd_core.features import features_to_joints
from amd_core.skeleton import JOINT_NAMES


def _bvh_joints(path):
    motion = read_bvh(path)
    return motion, motion.positions[:, [motion.names.index(n) for n in JOINT_NAMES]]


def _max_mm(a, b) -> float:
    return float(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=-1).max() * 1000)


def test_joints_npy_to_bvh_and_back(tmp_path, reference_clip, capsys):
    joints = reference_clip["joints"]
    np.save(tmp_path / "joints.npy", joints)
    assert main(["convert", str(tmp_path / "joints.npy"), str(tmp_path / "clip.bvh")]) == 0
    assert "170 frames" in capsys.readouterr().out
    motion, positions = _bvh_joints(tmp_path / "clip.bvh")
    assert motion.units == "m" and motion.fps == pytest.approx(20.0)  # metres: what Blender expects
    assert _max_mm(positions, joints) < 1.0

    assert main(["convert", str(tmp_path / "clip.bvh"), str(tmp_path / "back.npy")]) == 0
    back = np.load(tmp_path / "back.npy")
    assert back.shape == joints.shape and back.dtype == np.float32
    assert _max_mm(back, joints) < 1.0


def test_features_npy_to_bvh(tmp_path, reference_clip):
    features = reference_clip["features"]
    np.save(tmp_path / "features.npy", features[None])  # with a batch axis, as T2M-GPT saves
    assert main(["convert", str(tmp_path / "features.npy"), str(tmp_path / "clip.bvh"),
                 "--fps", "30", "--units", "m", "--euler", "xyz"]) == 0  # fmt: skip
    motion, positions = _bvh_joints(tmp_path / "clip.bvh")
    assert motion.units == "m" and motion.fps == pytest.approx(30.0)
    assert motion.channels[1] == ("Xrotation", "Yrotation", "Zrotation")
    decoded = features_to_joints(features.astype(np.float64))
    assert motion.num_frames == (len(decoded) - 1) * 3 // 2 + 1
    assert _max_mm(positions[::3], decoded[::2]) < 1.0


def test_normalised_features_with_stats(tmp_path, reference_clip):
    folder = tmp_path / "stats"
    folder.mkdir()
    np.save(folder / "Mean.npy", reference_clip["mean"])
    np.save(folder / "Std.npy", reference_clip["std"])
    normalised = (reference_clip["features"] - reference_clip["mean"]) / reference_clip["std"]
    np.save(tmp_path / "normalised.npy", normalised.astype(np.float32))
    assert main(["convert", str(tmp_path / "normalised.npy"), str(tmp_path / "joints.npy"),
                 "--stats", str(folder)]) == 0  # fmt: skip
    decoded = features_to_joints(reference_clip["features"].astype(np.float64))
    assert _max_mm(np.load(tmp_path / "joints.npy"), decoded) < 0.1


def test_mdm_results_file(tmp_path, reference_clip):
    joints = reference_clip["joints"].astype(np.float32)
    motion = np.zeros((2, 22, 3, 196), dtype=np.float32)
    motion[1, :, :, :120] = joints[:120].transpose(1, 2, 0)
    results = {"motion": motion, "text": ["a", "b"], "lengths": np.array([196, 120]),
               "num_samples": 2, "num_repetitions": 1}  # fmt: skip
    np.save(tmp_path / "results.npy", results)
    assert main(["convert", str(tmp_path / "results.npy"), str(tmp_path / "clip.bvh"), "--sample", "1"]) == 0
    bvh, positions = _bvh_joints(tmp_path / "clip.bvh")
    assert bvh.num_frames == 120
    assert _max_mm(positions, joints[:120]) < 1.0


def test_pickles_other_than_arrays_are_refused(tmp_path, capsys):
    # np.save of an object array writes a pickle; one that names a callable must not run.
    class Boom:
        def __reduce__(self):
            return (print, ("pwned",))

    path = tmp_path / "evil.npy"
    np.save(path, np.array({"motion": Boom()}, dtype=object), allow_pickle=True)
    assert main(["convert", str(path), str(tmp_path / "x.bvh")]) == 2
    captured = capsys.readouterr()
    assert "pwned" not in captured.out
    assert "builtins.print is not allowed" in captured.err and not (tmp_path / "x.bvh").exists()


def test_bvh_to_features(tmp_path, reference_clip):
    np.save(tmp_path / "joints.npy", reference_clip["joints"])
    main(["convert", str(tmp_path / "joints.npy"), str(tmp_path / "clip.bvh")])
    assert main(["convert", str(tmp_path / "clip.bvh"), str(tmp_path / "features.npy"), "--to", "features"]) == 0
    features = np.load(tmp_path / "features.npy")
    assert features.shape == (169, 263)
    # The BVH keeps the clip within a millimetre, so its features are the clip's own, as
    # closely as HumanML3D's pipeline re-encodes its joints (7 mm on local positions).
    expected = reference_clip["features"][:169]
    np.testing.assert_allclose(features[:, 4:67], expected[:, 4:67], atol=8e-3)
    np.testing.assert_allclose(features[:, 3], expected[:, 3], atol=1e-3)
    np.testing.assert_array_equal(features[:, 259:], expected[:, 259:])


def test_bandai_bvh_to_joints_at_20_fps(tmp_path, shared_data):
    source = shared_data / "bandai" / "Bandai-Namco-Research-Motiondataset-2" / "data" / "dataset-2_walk_normal_001.bvh"
    assert main(["convert", str(source), str(tmp_path / "walk.npy")]) == 0
    joints = np.load(tmp_path / "walk.npy")
    motion = read_bvh(source)
    assert joints.shape == (int((motion.num_frames - 1) * 20 / 30) + 1, 22, 3)
    # A walk: feet on the floor, head about 1.5 m up, moving forward over the clip.
    assert 1.3 < np.median(joints[:, 15, 1]) < 1.9
    assert np.linalg.norm(joints[-1, 0, [0, 2]] - joints[0, 0, [0, 2]]) > 1.0


def test_bandai_kick_resampled_with_rigid_bones(tmp_path, shared_data):
    # 30 -> 20 fps by slerping the file's rotations: bones and the pelvis and shoulder
    # triangles stay rigid even in a fast kick, so the clip round-trips through BVH exactly.
    from amd_core.features import canonicalize_joints
    from amd_core.skeleton import bone_lengths

    source = shared_data / "bandai" / "Bandai-Namco-Research-Motiondataset-1" / "data" / "dataset-1_kick_normal_001.bvh"
    assert main(["convert", str(source), str(tmp_path / "kick.npy")]) == 0
    joints = np.load(tmp_path / "kick.npy").astype(np.float64)
    assert bone_lengths(joints).std(axis=0).max() < 1e-5
    canonical = canonicalize_joints(joints)
    np.save(tmp_path / "canonical.npy", canonical)
    assert main(["convert", str(tmp_path / "canonical.npy"), str(tmp_path / "kick.bvh")]) == 0
    assert _max_mm(_bvh_joints(tmp_path / "kick.bvh")[1], canonical) < 0.1


@pytest.mark.parametrize(
    "make, arguments, message",
    [
        (lambda d: np.save(d / "bad.npy", np.zeros((10, 21, 3))), ["bad.npy", "x.bvh"], "shape \\(10, 21, 3\\)"),
        (lambda d: np.save(d / "bad.npy", np.zeros((10, 250))), ["bad.npy", "x.bvh"], "263-d features"),
        (lambda d: (d / "bad.npy").write_text("not numpy"), ["bad.npy", "x.bvh"], "not a NumPy .npy file"),
        (lambda d: np.save(d / "a.npy", np.zeros((10, 263))), ["a.npy", "x.txt"], "reads .npy and .bvh files and writes"),
        (lambda d: None, ["absent.npy", "x.bvh"], "no such file"),
        (lambda d: np.save(d / "a.npy", np.zeros((10, 22, 3))), ["a.npy", "b.npy", "--fps", "30"], "20 fps"),
        (lambda d: np.save(d / "a.npy", np.full((10, 22, 3), np.nan)), ["a.npy", "x.bvh"], "NaN"),
    ],
)
def test_bad_inputs_give_clear_errors(tmp_path, capsys, make, arguments, message):
    import re

    make(tmp_path)
    source, output, *options = arguments
    code = main(["convert", str(tmp_path / source), str(tmp_path / output), *options])
    assert code == 2
    assert re.search(message, capsys.readouterr().err)
    assert not (tmp_path / "x.bvh").exists()


def test_cmu_bvh_converts_through_its_skeleton_profile(tmp_path, shared_data, capsys):
    source = shared_data / "bvh_fixtures" / "cmu_12_01_walk.bvh"
    assert main(["convert", str(source), str(tmp_path / "walk.npy")]) == 0
    assert "(CMU, " in capsys.readouterr().out
    assert np.load(tmp_path / "walk.npy").shape[1:] == (22, 3)


def test_unmappable_skeleton_bvh_is_a_clear_error(tmp_path, shared_data, capsys):
    source = shared_data / "bvh_fixtures" / "rotation_first_root.bvh"  # Hips, Spine, Head, LeftLeg
    assert main(["convert", str(source), str(tmp_path / "x.npy")]) == 2
    err = capsys.readouterr().err
    assert "rotation_first_root.bvh" in err and "no mapping onto SMPL-22" in err
    assert "l_wrist" in err and "Hips, Spine, Head, LeftLeg" in err
    assert not (tmp_path / "x.npy").exists()


def test_help_says_features_are_denormalised(capsys):
    with pytest.raises(SystemExit):
        main(["convert", "--help"])
    assert "DENORMALISED" in capsys.readouterr().out


def test_results_file_without_dict_is_refused(tmp_path, capsys):
    path = tmp_path / "list.npy"
    np.save(path, np.array([np.zeros(3), "text"], dtype=object), allow_pickle=True)
    assert main(["convert", str(path), str(tmp_path / "x.bvh")]) == 2
    assert "MDM's results dict" in capsys.readouterr().err
