"""`.amdproj` files: round trip, atomic writes, damaged and newer files, autosave recovery."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import numpy as np
import pytest

from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.project import (
    FORMAT_VERSION,
    autosave_path,
    discard_autosave,
    find_recoveries,
    load_project,
    save_project,
    write_autosave,
)
from amd_core.timeline import SegmentState, Settings, Status, Take, Timeline


def sample_timeline() -> Timeline:
    rng = np.random.default_rng(3)
    timeline = Timeline(settings=Settings(model="default", model_hash="abc123"))
    timeline.add("a person walks forward", frames=80)
    timeline.add("then bows politely")
    timeline.add("then waves the right hand", seed=7)
    timeline.set_prediction(1, 100, [(96, 0.25), (100, 0.75)])
    for index in range(2):
        features = rng.standard_normal((79 + index, 263)).astype(np.float32)
        timeline.add_take(index, Take(features=features, seed=index, prompt=timeline[index].prompt))
    second = rng.standard_normal((50, 263)).astype(np.float32)
    timeline.add_take(0, Take(features=second, seed=11, prompt="a person walks forward"))
    timeline.select_take(0, 0)
    timeline.set_locked(0, True)
    timeline.set_status(2, Status(SegmentState.FAILED, reason="the model produced NaN"))
    return timeline


def test_save_then_open_gives_the_identical_document(tmp_path: Path):
    timeline = sample_timeline()
    path = save_project(tmp_path / "dance.amdproj", timeline)
    reopened = load_project(path)
    assert reopened.settings == timeline.settings
    assert reopened.segments == timeline.segments
    # the motions are bit-identical, not just close
    for before, after in zip(timeline.segments, reopened.segments):
        for take_before, take_after in zip(before.takes, after.takes):
            assert take_before.features.tobytes() == take_after.features.tobytes()
    # and saving again writes the same bytes
    again = save_project(tmp_path / "again.amdproj", reopened)
    assert again.read_bytes() == path.read_bytes()
    assert not [p for p in tmp_path.iterdir() if p.suffix == ".tmp"]


def test_a_running_job_is_saved_as_stale_or_empty(tmp_path: Path):
    timeline = sample_timeline()
    timeline.set_status(1, Status(SegmentState.GENERATING, progress=0.4))
    timeline.set_status(2, Status(SegmentState.QUEUED))
    reopened = load_project(save_project(tmp_path / "p.amdproj", timeline))
    assert reopened[1].status.state is SegmentState.STALE  # has a motion from before
    assert reopened[2].status.state is SegmentState.EMPTY


def test_motions_may_be_written_as_lists(tmp_path: Path):
    path = tmp_path / "hand.amdproj"
    features = np.arange(2 * 263, dtype=np.float32).reshape(2, 263) / 100
    document = {
        "format": "amdproj",
        "version": 1,
        "segments": [
            {
                "id": "s1",
                "prompt": "a person jumps",
                "active_take": 0,
                "status": {"state": "done"},
                "takes": [{"seed": 1, "prompt": "a person jumps", "created": 0,
                           "features": {"shape": [2, 263], "data": features.tolist()}}],
            }
        ],
    }
    path.write_text(json.dumps(document))
    timeline = load_project(path)
    np.testing.assert_array_equal(timeline[0].take.features, features)
    assert timeline[0].frames is None


@pytest.mark.parametrize(
    "damage, message",
    [
        (lambda text: text[: len(text) // 2], "damaged JSON"),
        (lambda text: text.replace(f'"version": {FORMAT_VERSION}', '"version": 99'), "newer AMD Studio"),
        (lambda text: text.replace('"format": "amdproj"', '"format": "other"'), "not an AMD Studio project"),
        (lambda text: text.replace('"prompt": "then bows politely"', '"prompt": 5'), "prompt should be text"),
        (lambda text: text.replace('"state": "done"', '"state": "sleeping"', 1), "sleeping"),
        (lambda text: text.replace('"frames": 80', '"frames": 3'), "40..196"),
    ],
)
def test_damaged_or_newer_files_say_so_and_change_nothing(tmp_path: Path, damage, message):
    path = save_project(tmp_path / "p.amdproj", sample_timeline())
    path.write_text(damage(path.read_text()))
    before = path.read_bytes(), sorted(tmp_path.iterdir())
    with pytest.raises(FileFormatError, match=message) as caught:
        load_project(path)
    assert str(path) in str(caught.value)
    assert (path.read_bytes(), sorted(tmp_path.iterdir())) == before


def test_truncated_motion_is_reported(tmp_path: Path):
    path = save_project(tmp_path / "p.amdproj", sample_timeline())
    document = json.loads(path.read_text())
    encoded = document["segments"][0]["takes"][0]["features"]["base64"]
    document["segments"][0]["takes"][0]["features"]["base64"] = encoded[: len(encoded) // 2 // 4 * 4]
    path.write_text(json.dumps(document))
    with pytest.raises(FileFormatError, match=r"segments\[0\].takes\[0\].features holds .* truncated"):
        load_project(path)


def test_damaged_json_names_the_line(tmp_path: Path):
    path = save_project(tmp_path / "p.amdproj", sample_timeline())
    lines = path.read_text().splitlines()
    lines[3] = lines[3] + " ]]"
    path.write_text("\n".join(lines))
    with pytest.raises(FileFormatError) as caught:
        load_project(path)
    assert caught.value.line == 4


def test_missing_file_and_folder(tmp_path: Path):
    with pytest.raises(FileFormatError, match="does not exist"):
        load_project(tmp_path / "nowhere.amdproj")
    with pytest.raises(ValueError, match="folder"):
        save_project(tmp_path / "no" / "such" / "p.amdproj", sample_timeline())


def test_a_failed_write_leaves_the_old_file(tmp_path: Path, monkeypatch):
    path = save_project(tmp_path / "p.amdproj", sample_timeline())
    old = path.read_bytes()

    def crash(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(os, "fsync", crash)
    with pytest.raises(OSError, match="disk full"):
        save_project(path, Timeline())
    assert path.read_bytes() == old
    assert sorted(p.name for p in tmp_path.iterdir()) == ["p.amdproj"]


def test_autosave_is_offered_for_recovery_until_the_project_is_saved(tmp_path: Path):
    folder = tmp_path / "autosave"
    project = save_project(tmp_path / "dance.amdproj", sample_timeline())
    edited = load_project(project)
    edited.set_prompt(1, "then bows deeply")
    time.sleep(0.01)
    written = write_autosave(folder, edited, project, session="s1")
    assert written == autosave_path(folder, project, "s1")

    recoveries = find_recoveries(folder)
    assert [r.autosave for r in recoveries] == [written]
    assert recoveries[0].original == project.resolve()
    assert load_project(recoveries[0].autosave)[1].prompt == "then bows deeply"

    # saving the project afterwards makes the autosave obsolete
    time.sleep(0.01)
    save_project(project, edited)
    os.utime(project, None)
    assert find_recoveries(folder) == []

    untitled = write_autosave(folder, edited, None, session="s2")
    assert [r.autosave for r in find_recoveries(folder)] == [untitled]
    discard_autosave(untitled)
    assert find_recoveries(folder) == []


def test_format_version_is_written(tmp_path: Path):
    path = save_project(tmp_path / "p.amdproj", Timeline())
    document = json.loads(path.read_text())
    assert document["format"] == "amdproj" and document["version"] == FORMAT_VERSION
    assert document["checkpoint"] == {"name": "default", "hash": ""}


def _poison_take(path: Path, segment: int, take: int) -> None:
    """Turn one stored motion into NaN, as an imported clip whose conversion divided 0 by 0 was."""
    import base64

    document = json.loads(path.read_text())
    features = document["segments"][segment]["takes"][take]["features"]
    array = np.frombuffer(base64.b64decode(features["base64"]), "<f4").copy()
    array[5] = np.nan
    features["base64"] = base64.b64encode(array.tobytes()).decode("ascii")
    path.write_text(json.dumps(document))


def test_a_take_with_nan_is_never_made_so_never_saved():
    features = np.zeros((10, 263), np.float32)
    features[3, 7] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        Take(features=features, seed=0, prompt="x")


def test_a_project_holding_a_take_with_nan_opens_without_it_and_says_so(tmp_path: Path):
    timeline = sample_timeline()  # segment 1: takes 1 (active) and 2; segment 2: one take
    timeline.set_status(1, Status(SegmentState.DONE))
    path = save_project(tmp_path / "p.amdproj", timeline)
    _poison_take(path, 0, 0)  # segment 1's active take
    notes: list[str] = []
    opened = load_project(path, notes)
    assert notes == ["segment 1, take 1 held NaN or infinite numbers and was left out"]
    first = opened[0]
    assert len(first.takes) == 1 and first.take == timeline[0].takes[1]
    assert first.status.state is SegmentState.STALE  # the motion it showed is gone
    assert opened[1].status.state is SegmentState.STALE  # it was made on the dropped motion
    # the file itself is left as it was: the user decides whether to save without the take
    assert load_project(path, []) is not None

    # a take that is not the active one just goes; the active one keeps pointing at its motion
    path = save_project(tmp_path / "q.amdproj", timeline)
    _poison_take(path, 0, 1)
    notes = []
    opened = load_project(path, notes)
    assert len(notes) == 1 and opened[0].take == timeline[0].take
    assert opened[0].status == timeline[0].status
