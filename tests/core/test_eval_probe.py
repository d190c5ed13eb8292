"""The kinematic action probe on real Bandai-Namco clips it was not calibrated on.

The probe's thresholds were fitted on the train split of the full Bandai-Namco dataset; the
clips here are all from its test split (held out), built afresh from the captures with their
mirror images, which perform the other side's action.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from amd_core.data.build import build_dataset
from amd_core.data.folder import HumanML3DFolder
from amd_core.data.mirror import mirror_joints
from amd_core.errors import InvalidInputError
from amd_core.evaluation.probe import (
    CLASSES,
    OTHER,
    THRESHOLDS,
    accuracy_by_class,
    calibrate,
    class_of_clip,
    classify,
    count_swings,
    labelled_motions,
    measure,
    mirror_class,
    probe,
)
from amd_core.features import features_to_joints
from amd_core.generation.requests import SegmentResult
from amd_core.generation.stitching import stitch

# Test-split clips of the full dataset (bandai-hml3d-seed0-v2): one or two of every class.
HELD_OUT = (
    "dataset-2_walk_normal_010", "dataset-1_walk_sad_001", "dataset-2_run_active_003",
    "dataset-1_dash_masculinity_001", "dataset-1_walk-back_giant_001", "dataset-1_walk-left_active_001",
    "dataset-1_walk-right_sad_001", "dataset-2_walk-turn-left_normal_001", "dataset-2_walk-turn-right_active_008",
    "dataset-1_bow_old_001", "dataset-1_bow_childish_001", "dataset-2_raise-up-left-hand_normal_002",
    "dataset-2_raise-up-right-hand_active_004", "dataset-2_raise-up-both-hands_normal_004",
    "dataset-2_wave-left-hand_active_003", "dataset-2_wave-right-hand_elderly_002",
    "dataset-2_wave-both-hands_normal_001", "dataset-1_byebye_proud_001", "dataset-1_bye_old_001",
)  # fmt: skip


@pytest.fixture(scope="module")
def folder(shared_data: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("probe_hml")
    build_dataset("bandai", shared_data / "bandai", out, seed=0, workers=1, progress=False, partners=1,
                  include=lambda clip: clip.name in HELD_OUT)
    return out


@pytest.fixture(scope="module")
def motions(folder):
    """name -> (class, joints) of every clip built, originals and mirrors."""
    data = HumanML3DFolder(folder)
    names = [n for split in ("train", "val", "test") for n in data.split(split)]
    return {n: (class_of_clip(n), features_to_joints(data.features(n).astype(np.float64))) for n in names}


def test_clip_names_map_to_classes_and_mirrors_to_the_other_side():
    assert class_of_clip("dataset-2_wave-left-hand_normal_001") == "wave_left_hand"
    assert class_of_clip("mirror-dataset-2_wave-left-hand_normal_001") == "wave_right_hand"
    assert class_of_clip("mirror-dataset-1_bye_old_001") == "wave_left_hand"      # bye waves the right hand
    assert class_of_clip("dataset-1_dash_active_001@0-80") == "run"
    assert class_of_clip("mirror-dataset-1_walk-left_sad_001") == "walk_right"
    assert class_of_clip("dataset-1_kick_normal_001") is None and class_of_clip("012314") is None
    assert mirror_class("raise_both_hands") == "raise_both_hands" and mirror_class("turn_left") == "turn_right"


def test_probe_labels_held_out_real_clips_at_least_90_percent(motions):
    assert len(motions) == 2 * len(HELD_OUT)
    truth = [label for label, _ in motions.values()]
    predicted = [probe(joints).label for _, joints in motions.values()]
    table = accuracy_by_class(truth, predicted)
    assert set(table) == set(CLASSES)     # every class is among the held-out clips
    right = sum(r for r, _ in table.values())
    assert right / len(truth) >= 0.9, table


def test_mirrored_clips_flip_the_left_and_right_labels(motions):
    sided = 0
    for name, (label, joints) in motions.items():
        if name.startswith("mirror-"):
            continue
        seen = probe(joints).label
        assert probe(motions["mirror-" + name][1]).label == mirror_class(seen), name
        # Mirroring the decoded joints directly gives the same answer.
        assert probe(mirror_joints(joints)).label == mirror_class(seen), name
        sided += mirror_class(seen) != seen
    assert sided >= 8


def test_measurements_are_in_the_motions_own_starting_frame(motions):
    _, joints = motions["dataset-2_walk-turn-left_normal_001"]
    yaw = np.radians(130.0)
    turn = np.array([[np.cos(yaw), 0, np.sin(yaw)], [0, 1, 0], [-np.sin(yaw), 0, np.cos(yaw)]])
    moved = joints @ turn.T + np.array([3.0, 0.0, -7.5])
    a, b = measure(joints).to_dict(), measure(moved).to_dict()
    for key in a:
        assert a[key] == pytest.approx(b[key], abs=1e-6), key
    assert a["heading_change"] > 60 and probe(moved).label == "turn_left"


def test_segments_of_a_stitched_timeline_are_judged_each_in_its_own_frame(folder):
    data = HumanML3DFolder(folder)
    names = ["dataset-2_walk-turn-right_active_008", "dataset-2_wave-left-hand_active_003",
             "dataset-1_walk-back_giant_001", "mirror-dataset-2_raise-up-left-hand_normal_002"]
    results = [SegmentResult(i, n, 0, data.motion_rows(n), data.features(n)) for i, n in enumerate(names)]
    stitched = stitch(results)
    labels = [probe(stitched.joints[stitched.segment_of_frame == i]).label for i in range(len(names))]
    assert labels == ["turn_right", "wave_left_hand", "walk_backward", "raise_right_hand"]


def test_swings_count_reversals_beyond_the_amplitude():
    t = np.arange(100) / 20.0
    assert count_swings(0.1 * np.sin(2 * np.pi * 1.5 * t)) == 15       # 7.5 cycles: 15 turning points
    assert count_swings(0.01 * np.sin(2 * np.pi * 1.5 * t)) == 0       # too small to be a wave
    assert count_swings(np.linspace(0, 1, 50)) == 0


def test_calibration_fits_thresholds_on_labelled_clips(folder):
    clips = [m for split in ("train", "val", "test") for m in labelled_motions(folder, split)]
    assert {m.label for m in clips} == set(CLASSES)
    fitted = calibrate([(m.measurements, m.label) for m in clips], start=THRESHOLDS, rounds=1)
    right = sum(classify(m.measurements, fitted) == m.label for m in clips)
    assert right >= sum(classify(m.measurements, THRESHOLDS) == m.label for m in clips)


def test_standing_still_is_no_action_and_bad_input_is_refused(motions):
    _, joints = motions["dataset-1_bow_old_001"]
    still = np.repeat(joints[:1], 80, axis=0)
    assert probe(still).label == OTHER
    with pytest.raises(InvalidInputError, match="22, 3"):
        probe(np.zeros((10, 21, 3)))
    with pytest.raises(InvalidInputError, match="NaN"):
        probe(np.full((10, 22, 3), np.nan))


def test_a_take_reads_in_words_with_the_measurement_that_decided_it(folder):
    from amd_core.evaluation.reading import read_take

    data = HumanML3DFolder(folder)
    wave = data.features("dataset-2_wave-right-hand_elderly_002")
    assert re.fullmatch(r"waves the right hand \(\d+ swings\)", read_take(wave))
    walk = read_take(data.features("dataset-2_walk_normal_010"))
    speed = float(re.fullmatch(r"walks forward \((\d\.\d) m/s\)", walk).group(1))
    assert 0.5 < speed < 2.0
    standing = np.tile(wave[:1], (60, 1))
    standing[:, :4] = [0.0, 0.0, 0.0, wave[0, 3]]  # no root motion at all
    assert read_take(standing).startswith("none of the actions it knows")
