"""The BVH reader against an independent reader (bvhio), on real files of several skeletons."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from amd_core.bvh import read_bvh
from amd_core.bvh.parser import parse_bvh_file
from amd_core.errors import FileFormatError

bvhio = pytest.importorskip("bvhio")

SMALL = """HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Chest
  {
    OFFSET 0 20 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 30 0
    }
  }
  JOINT Leg
  {
    OFFSET 10 -5 0
    CHANNELS 3 Xrotation Yrotation Zrotation
    End Site
    {
      OFFSET 0 -80 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.05
1 90 2 10 20 30 40 50 60 70 80 90
3 91 4 -10 -20 -30 5 15 25 35 45 55
"""


def _bvhio_world_positions(path: Path, scale: float) -> np.ndarray:
    """World joint positions (F, J, 3) from bvhio's parse, composed here with scipy.

    bvhio parses the channels into a position (the offset with position channels written over
    it) and an intrinsic-Euler quaternion per joint and frame; kinematics are done with scipy
    so nothing of amd_core's rotation code is involved.
    """
    container = bvhio.readAsBvh(str(path))
    layout = container.Root.layout()
    index = {id(joint): i for i, (joint, _, _) in enumerate(layout)}
    parents = [-1] * len(layout)
    for joint, _, _ in layout:
        for child in joint.Children:
            parents[index[id(child)]] = index[id(joint)]
    frames = container.FrameCount
    translations = np.array(
        [[tuple(key.Position) for key in joint.Keyframes] for joint, _, _ in layout]
    ).transpose(1, 0, 2) * scale
    wxyz = np.array(
        [[(key.Rotation.w, key.Rotation.x, key.Rotation.y, key.Rotation.z) for key in joint.Keyframes]
         for joint, _, _ in layout]
    ).transpose(1, 0, 2)
    world_rot = [None] * len(layout)
    positions = np.zeros((frames, len(layout), 3))
    for j, p in enumerate(parents):
        local = Rotation.from_quat(wxyz[:, j].reshape(-1, 4), scalar_first=True)
        if p < 0:
            world_rot[j] = local
            positions[:, j] = translations[:, j]
        else:
            positions[:, j] = positions[:, p] + world_rot[p].apply(translations[:, j])
            world_rot[j] = world_rot[p] * local
    return positions


def _bandai_files(shared_data: Path) -> list[Path]:
    files = sorted((shared_data / "bandai").glob("*/data/*.bvh"))
    assert len(files) > 800, "the Bandai-Namco folder should hold ~874 BVH clips"
    return files


@pytest.mark.parametrize(
    "name",
    [
        "cmu_05_06_dance.bvh",
        "cmu_12_01_walk.bvh",
        "full_precision_frame_time.bvh",
        "mixamo_names.bvh",
        "mocapbank_19_joints.bvh",
        "pymo_walk_23_joints.bvh",
        "rotation_first_root.bvh",
    ],
)
def test_fixture_positions_match_independent_reader(shared_data, name):
    path = shared_data / "bvh_fixtures" / name
    motion = read_bvh(path, units="cm")
    expected = _bvhio_world_positions(path, scale=0.01)
    assert motion.positions.shape == expected.shape
    np.testing.assert_allclose(motion.positions, expected, atol=1e-6)


def test_every_fixture_file_is_covered(shared_data):
    # A new fixture dropped into the folder must be added to the comparison above.
    names = {p.name for p in (shared_data / "bvh_fixtures").glob("*.bvh")}
    assert names == {
        "cmu_05_06_dance.bvh", "cmu_12_01_walk.bvh", "full_precision_frame_time.bvh",
        "mixamo_names.bvh", "mocapbank_19_joints.bvh", "pymo_walk_23_joints.bvh",
        "rotation_first_root.bvh",
    }  # fmt: skip


def test_frame_time_kept_at_full_precision(shared_data):
    motion = read_bvh(shared_data / "bvh_fixtures" / "full_precision_frame_time.bvh")
    assert motion.frame_time == 0.0417083750417
    assert motion.fps == pytest.approx(23.976, abs=1e-6)


def test_rotation_channels_before_position_channels(shared_data):
    motion = read_bvh(shared_data / "bvh_fixtures" / "rotation_first_root.bvh", units="cm")
    # Root channels are "Zrotation Xrotation Yrotation Xposition Yposition Zposition".
    np.testing.assert_allclose(motion.positions[:, 0], [[0.10, 0.50, -0.20], [0.11, 0.51, -0.19],
                                                        [0.12, 0.52, -0.18], [0.13, 0.53, -0.17]])
    expected = Rotation.from_euler("ZXY", [5.0, -3.0, 0.0], degrees=True).as_quat(scalar_first=True)
    np.testing.assert_allclose(motion.local_rotations[0, 0], expected, atol=1e-12)


def test_all_bandai_files_load_as_plausible_people(shared_data):
    files = _bandai_files(shared_data)
    for path in files:
        motion = read_bvh(path)
        assert motion.units == "cm", path
        assert motion.num_joints == 22 and motion.fps == pytest.approx(30.0, rel=1e-4), path
        assert np.isfinite(motion.positions).all(), path
        height = motion.positions[:, :, 1].max(axis=1) - motion.positions[:, :, 1].min(axis=1)
        # Standing, bowing or crouching, a person stays between knee height and 2.2 m tall.
        assert 0.3 < height.max() < 2.2, (path, height.max())
        # Bones below the hips do not stretch (joint_Root -> Hips is the capture's root motion).
        limbs = np.flatnonzero(motion.parents > 0)
        bones = np.linalg.norm(motion.positions[:, limbs] - motion.positions[:, motion.parents[limbs]], axis=-1)
        assert bones.std(axis=0).max() < 1e-6, path


def test_bandai_positions_match_independent_reader(shared_data):
    # bvhio parses in pure Python (~25 ms per file), so compare a spread of clips from both
    # datasets and all contents; the reader itself is run on every file above.
    files = _bandai_files(shared_data)[::12]
    assert len({p.parent.parent.name for p in files}) == 2
    for path in files:
        motion = read_bvh(path)
        np.testing.assert_allclose(motion.positions, _bvhio_world_positions(path, 0.01), atol=1e-6)


def test_local_rotations_match_scipy_euler_for_every_order(tmp_path):
    rng = np.random.default_rng(3)
    angles = rng.uniform(-180, 180, size=(5, 3))
    for order in ("XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"):
        channels = " ".join(f"{axis}rotation" for axis in order)
        rows = "\n".join("0 0 0 " + " ".join(f"{a:.9f}" for a in row) for row in angles)
        text = (
            "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition "
            f"{channels}\nEnd Site\n{{\nOFFSET 0 1 0\n}}\n}}\nMOTION\nFrames: 5\nFrame Time: 0.05\n{rows}\n"
        )
        path = tmp_path / f"{order}.bvh"
        path.write_text(text)
        motion = read_bvh(path, units="m")
        expected = Rotation.from_euler(order, angles, degrees=True)
        got = Rotation.from_quat(motion.local_rotations[:, 0], scalar_first=True)
        assert (got.inv() * expected).magnitude().max() < 1e-9, order
        # The end site turns with the joint: the file's rotation really is intrinsic `order`.
        np.testing.assert_allclose(motion.end_site_positions[:, 0], expected.apply([0, 1, 0]), atol=1e-9)


def test_crlf_tabs_and_scientific_notation_read_the_same(tmp_path):
    plain = tmp_path / "plain.bvh"
    plain.write_text(SMALL)
    messy = tmp_path / "messy.bvh"
    text = SMALL.replace("  ", "\t").replace("OFFSET 10 -5 0", "OFFSET 1.0E+01 -5e0 0.0e-3")
    text = text.replace("1 90 2", "1.000e0\t9.0E1  2")
    messy.write_bytes(text.replace("\n", "\r\n").encode())
    a, b = read_bvh(plain), read_bvh(messy)
    np.testing.assert_allclose(a.positions, b.positions, atol=1e-12)
    np.testing.assert_allclose(a.end_site_positions, b.end_site_positions, atol=1e-12)


def test_units_auto_detects_metres_and_centimetres(tmp_path):
    cm = tmp_path / "cm.bvh"
    cm.write_text(SMALL)
    metres = tmp_path / "m.bvh"
    metres.write_text(
        SMALL.replace("OFFSET 0 20 0", "OFFSET 0 0.2 0").replace("OFFSET 0 30 0", "OFFSET 0 0.3 0")
        .replace("OFFSET 10 -5 0", "OFFSET 0.1 -0.05 0").replace("OFFSET 0 -80 0", "OFFSET 0 -0.8 0")
        .replace("1 90 2 ", "0.01 0.9 0.02 ").replace("3 91 4 ", "0.03 0.91 0.04 ")
    )
    from_cm, from_m = read_bvh(cm), read_bvh(metres)
    assert (from_cm.units, from_m.units) == ("cm", "m")
    np.testing.assert_allclose(from_cm.positions, from_m.positions, atol=1e-12)
    # Forcing the units overrides the guess.
    assert read_bvh(cm, units="m").positions[0, 0, 1] == pytest.approx(90.0)
    # The Chest sits 20 cm above the hips whatever the frame's rotation.
    chest = from_cm.positions[:, 1] - from_cm.positions[:, 0]
    np.testing.assert_allclose(np.linalg.norm(chest, axis=-1), 0.2)


def test_structure_of_a_small_file(tmp_path):
    path = tmp_path / "small.bvh"
    path.write_text(SMALL)
    motion = read_bvh(path)
    assert motion.names == ("Hips", "Chest", "Leg")
    assert motion.parents.tolist() == [-1, 0, 0]
    assert motion.channels[2] == ("Xrotation", "Yrotation", "Zrotation")
    assert motion.end_site_parents.tolist() == [1, 2]
    np.testing.assert_allclose(motion.end_site_offsets, [[0, 0.3, 0], [0, -0.8, 0]])
    np.testing.assert_allclose(motion.local_translations[1, 0], [0.03, 0.91, 0.04])
    np.testing.assert_allclose(motion.local_translations[:, 2], [[0.1, -0.05, 0]] * 2)
    assert motion.num_frames == 2 and motion.fps == pytest.approx(20.0)
    # Quaternions are unit, w-first, and consecutive frames share a hemisphere.
    np.testing.assert_allclose(np.linalg.norm(motion.local_rotations, axis=-1), 1.0)
    assert (np.sum(motion.local_rotations[1:] * motion.local_rotations[:-1], -1) >= 0).all()


def _line_of(fragment: str, text: str = SMALL) -> int:
    return next(n for n, line in enumerate(text.splitlines(), 1) if fragment in line)


def _malformed(tmp_path: Path, text: str) -> FileFormatError:
    path = tmp_path / "broken.bvh"
    path.write_text(text)
    with pytest.raises(FileFormatError) as caught:
        read_bvh(path)
    assert str(path) in str(caught.value)
    return caught.value


def test_truncated_file_names_line(tmp_path):
    lines = SMALL.splitlines()
    error = _malformed(tmp_path, "\n".join(lines[:-1]) + "\n" + lines[-1][:12])
    assert error.line == len(lines)
    assert "truncated" in error.problem


def test_missing_frames_is_truncated(tmp_path):
    error = _malformed(tmp_path, "\n".join(SMALL.splitlines()[:-1]) + "\n")
    assert "declares 2 frames but holds only 1" in error.problem and "truncated" in error.problem


def test_hierarchy_cut_short(tmp_path):
    error = _malformed(tmp_path, SMALL[: SMALL.index("JOINT Leg")])
    assert "ends early" in error.problem and "truncated" in error.problem


def test_wrong_channel_count_in_frame(tmp_path):
    text = SMALL.replace("3 91 4 -10 -20 -30 5 15 25 35 45 55", "3 91 4 -10 -20 -30 5 15 25 35 45")
    error = _malformed(tmp_path, text)
    assert error.line == _line_of("3 91 4 -10 -20 -30 5 15 25 35 45 55")
    assert "frame 2 has 11 values but the hierarchy declares 12 channels" in error.problem


def test_declared_channel_count_disagrees_with_list(tmp_path):
    error = _malformed(tmp_path, SMALL.replace("CHANNELS 3 Zrotation Xrotation Yrotation", "CHANNELS 2 Zrotation Xrotation Yrotation"))
    assert error.line == _line_of("CHANNELS 3 Zrotation Xrotation Yrotation")
    assert "declares 2 channels but lists 3" in error.problem


def test_bad_number_in_frame(tmp_path):
    error = _malformed(tmp_path, SMALL.replace("-10 -20 -30", "-10 -2O -30"))
    assert error.line == len(SMALL.splitlines())
    assert "'-2O' is not a number" in error.problem


def test_bad_number_in_offset(tmp_path):
    error = _malformed(tmp_path, SMALL.replace("OFFSET 0 20 0", "OFFSET 0 2,0 0"))
    assert error.line == _line_of("OFFSET 0 20 0") and "'2,0' is not a number" in error.problem


def test_missing_motion(tmp_path):
    error = _malformed(tmp_path, SMALL[: SMALL.index("MOTION")])
    assert "expected MOTION" in error.problem


def test_unknown_keyword(tmp_path):
    error = _malformed(tmp_path, SMALL.replace("  JOINT Leg", "  BONE Leg"))
    assert error.line == _line_of("JOINT Leg") and "unknown keyword 'BONE'" in error.problem


def test_unknown_channel(tmp_path):
    error = _malformed(tmp_path, SMALL.replace("Xrotation Yrotation Zrotation", "Xrotation Yrotation Wrotation"))
    assert error.line == _line_of("Xrotation Yrotation Zrotation") and "unknown channel 'Wrotation'" in error.problem


def test_extra_frames_beyond_declared_count(tmp_path):
    error = _malformed(tmp_path, SMALL + "3 91 4 -10 -20 -30 5 15 25 35 45 55\n")
    assert error.line == len(SMALL.splitlines()) + 1 and "holds 3 frame lines" in error.problem


def test_not_a_bvh_file(tmp_path):
    error = _malformed(tmp_path, "{\"motion\": []}\n")
    assert error.line == 1 and "expected 'HIERARCHY'" in error.problem


def test_missing_file_is_a_clear_error(tmp_path):
    with pytest.raises(FileFormatError, match="no such file"):
        read_bvh(tmp_path / "absent.bvh")


def test_parser_keeps_file_units(tmp_path):
    path = tmp_path / "small.bvh"
    path.write_text(SMALL)
    parsed = parse_bvh_file(path)
    np.testing.assert_allclose(parsed.offsets[2], [10, -5, 0])
    assert parsed.values.shape == (2, 12) and parsed.num_channels == 12


def test_units_auto_reads_millimetres_and_sizes_zero_offset_files_by_their_first_frame(tmp_path):
    scaled = SMALL
    for old, new in (("OFFSET 0 20 0", "OFFSET 0 200 0"), ("OFFSET 0 30 0", "OFFSET 0 300 0"),
                     ("OFFSET 10 -5 0", "OFFSET 100 -50 0"), ("OFFSET 0 -80 0", "OFFSET 0 -800 0"),
                     ("1 90 2 ", "10 900 20 "), ("3 91 4 ", "30 910 40 ")):  # fmt: skip
        scaled = scaled.replace(old, new)
    millimetres = tmp_path / "mm.bvh"
    millimetres.write_text(scaled)
    centimetres = tmp_path / "cm.bvh"
    centimetres.write_text(SMALL)
    assert read_bvh(millimetres).units == "mm"
    np.testing.assert_allclose(read_bvh(millimetres).positions, read_bvh(centimetres).positions, atol=1e-12)
    # Every OFFSET zero, positions carried by 6-channel joints only: sized by frame 0.
    zero = (
        "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "JOINT B\n{\nOFFSET 0 0 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
        "End Site\n{\nOFFSET 0 0 0\n}\n}\n}\nMOTION\nFrames: 1\nFrame Time: 0.0333333\n"
        "0 95 0 0 0 0 0 75 0 0 0 0\n"
    )
    path = tmp_path / "zero.bvh"
    path.write_text(zero)
    motion = read_bvh(path)
    assert motion.units == "cm"
    np.testing.assert_allclose(motion.positions[0], [[0, 0.95, 0], [0, 1.70, 0]])
