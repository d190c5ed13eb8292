"""Music-dance training pairs: rhythmic motions chosen, music on their beats, features aligned."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from amd_core.audio.beats import beat_align_score, motion_beats
from amd_core.data.music import (
    build_music_pairs,
    content_of,
    is_rhythmic,
    load_track_features,
    music_statistics,
    read_music_tracks,
)
from amd_core.errors import InvalidInputError


def make_music_dataset(folder: Path, reference: Path) -> Path:
    """Crops of the real reference clip with their joints, captioned as walks, plus one bow."""
    joints = np.load(reference / "new_joints" / "012314.npy")
    features = np.load(reference / "new_joint_vecs" / "012314.npy")
    for sub in ("new_joints", "new_joint_vecs", "texts"):
        (folder / sub).mkdir(parents=True)
    crops = {"walk_a": (0, 150, "a person walks forward"), "walk_b": (20, 140, "someone walks ahead"),
             "walk_c": (10, 120, "a person walks slowly"), "bow_a": (0, 100, "someone bows politely")}
    for name, (start, end, caption) in crops.items():
        np.save(folder / "new_joints" / f"{name}.npy", joints[start:end])
        np.save(folder / "new_joint_vecs" / f"{name}.npy", features[start : end - 1])
        (folder / "texts" / f"{name}.txt").write_text(f"{caption}#x/NOUN#0.0#0.0\n")
    (folder / "train.txt").write_text("walk_a\nwalk_b\nbow_a\n")
    (folder / "val.txt").write_text("walk_c\n")
    for name in ("Mean.npy", "Std.npy"):
        (folder / name).write_bytes((reference / name).read_bytes())
    (folder / "dataset.json").write_text(json.dumps({"id": "reference-music", "license": "MIT"}))
    return folder


@pytest.fixture(scope="module")
def music_dataset(tmp_path_factory, shared_data) -> Path:
    folder = make_music_dataset(tmp_path_factory.mktemp("music") / "hml", shared_data / "humanml3d_reference")
    build_music_pairs(folder, seeds_per_motion=2, seed=0, audio=True)
    return folder


def test_rhythmic_motion_is_chosen_by_content_label_or_caption():
    assert content_of("dataset-2_wave-right-hand_not-confident_009") == "wave-right-hand"
    assert is_rhythmic("dataset-2_walk-turn-left_active_003")
    assert not is_rhythmic("dataset-1_bow_active_001", ["a person walks"])  # the label decides
    assert not is_rhythmic("dataset-1_bow_active_001__dataset-2_walk_active_002")
    assert is_rhythmic("dataset-1_run_active_001__dataset-2_walk_active_002")
    assert is_rhythmic("012314", ["a man dances in circles"])
    assert not is_rhythmic("012314", ["a man sits down"])


def test_every_rhythmic_motion_gets_tracks_with_aligned_features(music_dataset):
    tracks = read_music_tracks(music_dataset)
    assert sorted({t.motion for t in tracks}) == ["walk_a", "walk_b", "walk_c"]  # the bow has no music
    assert {t.motion: t.split for t in tracks}["walk_c"] == "val"
    for track in tracks:
        features = load_track_features(music_dataset, track)
        motion_rows = np.load(music_dataset / "new_joint_vecs" / f"{track.motion}.npy").shape[0]
        assert features.shape == (motion_rows, 438) == (track.rows, 438)
        assert np.isfinite(features).all()
        assert (music_dataset / "music" / f"{track.name}.wav").is_file()
    mean, std = music_statistics(music_dataset)
    assert mean.shape == std.shape == (438,) and (std > 0).all()


def test_the_music_beats_fall_on_the_motion_beats(music_dataset):
    for track in read_music_tracks(music_dataset):
        joints = np.load(music_dataset / "new_joints" / f"{track.motion}.npy")
        beats = motion_beats(joints)
        score = beat_align_score(np.asarray(track.beats), beats)
        assert score > 0.9, (track.name, score)
        # the onset channel of the features peaks on the written beats, not elsewhere
        onset = load_track_features(music_dataset, track)[:, 436]
        near = np.zeros(len(onset), bool)
        for b in track.beats:
            near[max(0, b - 2) : b + 3] = True
        assert onset[near].mean() > 2 * onset[~near].mean()


def test_the_tracks_of_one_motion_differ_and_a_rebuild_is_identical(music_dataset, tmp_path, shared_data):
    tracks = [t for t in read_music_tracks(music_dataset) if t.motion == "walk_a"]
    a, b = (load_track_features(music_dataset, t) for t in tracks)
    assert np.abs(a[:, :40] - b[:, :40]).mean() > 1.0  # different timbre: different MFCCs
    again = make_music_dataset(tmp_path / "again", shared_data / "humanml3d_reference")
    build_music_pairs(again, seeds_per_motion=2, seed=0)
    np.testing.assert_array_equal(load_track_features(again, tracks[0]), a)


def test_a_folder_without_rhythmic_motion_is_refused(tmp_path, shared_data):
    folder = make_music_dataset(tmp_path / "hml", shared_data / "humanml3d_reference")
    (folder / "train.txt").write_text("bow_a\n")
    (folder / "val.txt").write_text("")
    with pytest.raises(InvalidInputError, match="no rhythmic motion"):
        build_music_pairs(folder)


def test_amd_data_music_writes_the_pairs(tmp_path, shared_data, capsys):
    from amd_core.cli import main

    folder = make_music_dataset(tmp_path / "hml", shared_data / "humanml3d_reference")
    assert main(["data", "music", "--data", str(folder), "--tracks-per-motion", "1", "--no-progress"]) == 0
    assert len(read_music_tracks(folder)) == 3
    assert "tracks under 3 rhythmic motions" in capsys.readouterr().out


def test_an_interrupted_build_is_listed_or_finished_from_its_files(tmp_path, shared_data):
    folder = make_music_dataset(tmp_path / "hml", shared_data / "humanml3d_reference")
    build_music_pairs(folder, seeds_per_motion=2, seed=0)
    full = (folder / "music.jsonl").read_text()
    (folder / "music_features" / "walk_b__s1.npy").unlink()
    build_music_pairs(folder, seeds_per_motion=2, seed=0, only_existing=True)
    assert [t.name for t in read_music_tracks(folder)] == ["walk_a__s0", "walk_a__s1", "walk_b__s0", "walk_c__s0",
                                                          "walk_c__s1"]
    build_music_pairs(folder, seeds_per_motion=2, seed=0, reuse=True)
    assert (folder / "music.jsonl").read_text() == full
