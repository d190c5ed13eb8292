"""The stage, marks and floor paths in the timeline document and in project files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.project import FORMAT_VERSION, load_project, save_project
from amd_core.stage import Mark, Stage, StageReport
from amd_core.timeline import SegmentState, Take, Timeline


def done_timeline(count: int = 3) -> Timeline:
    timeline = Timeline()
    for index in range(count):
        timeline.add(f"a person walks forward {index}", frames=60)
        timeline.add_take(index, Take(np.zeros((60, 263), np.float32), index, timeline[index].prompt))
    return timeline


def states(timeline: Timeline) -> list[SegmentState]:
    return [segment.status.state for segment in timeline.segments]


def test_the_default_stage_is_8_by_6_metres_centred_where_the_timeline_starts():
    stage = Timeline().settings.stage
    assert (stage.width, stage.depth, stage.x, stage.z) == (8.0, 6.0, 0.0, 0.0)
    assert stage.rotation == 0.0 and stage.front_centre().tolist() == [0.0, 3.0]  # the side the dancer faces
    corners = stage.corners()
    assert corners[:2, 1].tolist() == [3.0, 3.0] and sorted(corners[:, 0].tolist()) == [-4, -4, 4, 4]
    np.testing.assert_allclose(stage.distance_outside([[0, 0], [4, 3], [5, 0], [0, -4], [7, 7]]),
                               [0, 0, 1, 1, 5])
    for bad in ((0.1, 6), (8, math.inf), (8, -2)):
        with pytest.raises(InvalidInputError, match="stage"):
            Stage(*bad)


def test_a_turned_stage_has_its_corners_and_edges_where_its_front_faces():
    # 4 x 2 m centred on (1, -1), its front edge turned to face +x (90 degrees, the way a facing turns)
    stage = Stage(4.0, 2.0, 1.0, -1.0, rotation=90.0)
    np.testing.assert_allclose(stage.front_direction, [1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(stage.front_centre(), [2.0, -1.0], atol=1e-12)
    # the front edge's two corners first: x = 2, from z = -3 to z = 1; the back edge at x = 0
    np.testing.assert_allclose(stage.corners(), [[2, -3], [2, 1], [0, 1], [0, -3]], atol=1e-12)
    # a point 0.5 m past the old (+z) front is on this stage; 1 m past its new front is not
    np.testing.assert_allclose(stage.distance_outside([[1, -1], [1.5, 0.5], [3, -1], [1, 1.5], [3, 2]]),
                               [0, 0, 1, 0.5, math.hypot(1, 1)], atol=1e-12)
    # 45 degrees: the corner (+across, front) of a 2 x 2 stage lies on +x at sqrt(2)
    diagonal = Stage(2.0, 2.0, rotation=45.0)
    np.testing.assert_allclose(diagonal.corners()[0], [math.sqrt(2), 0.0], atol=1e-12)
    assert diagonal.distance_outside([[1.2, 0.0]])[0] == 0.0  # inside the diamond
    assert diagonal.distance_outside([[1.0, 1.0]])[0] == pytest.approx(math.sqrt(2) - 1.0)
    # turns are kept in (-180, 180]: a turn and the same turn plus 360 are one stage
    assert Stage(rotation=270.0) == Stage(rotation=-90.0) and Stage(rotation=-180.0).rotation == 180.0
    with pytest.raises(InvalidInputError, match="turn"):
        Stage(rotation=math.nan)


def test_a_mark_or_path_edit_marks_the_segment_and_what_follows_stale():
    timeline = done_timeline()
    timeline.set_mark(1, Mark(1.0, 2.0))
    assert states(timeline) == [SegmentState.DONE, SegmentState.STALE, SegmentState.STALE]
    assert timeline[1].mark == Mark(1.0, 2.0)

    timeline = done_timeline()
    timeline.set_path(2, [(0, 0), (1, 1)])
    assert states(timeline) == [SegmentState.DONE, SegmentState.DONE, SegmentState.STALE]
    assert timeline[2].path == ((0.0, 0.0), (1.0, 1.0))

    # the same value again is no edit; a locked segment stops the chain as for any edit
    timeline = done_timeline()
    timeline.set_locked(2, True)
    timeline.set_mark(0, None)
    assert states(timeline) == [SegmentState.DONE] * 3
    timeline.set_mark(0, Mark(0.5, 0.5, math.pi))
    assert states(timeline) == [SegmentState.STALE, SegmentState.STALE, SegmentState.DONE]


def test_the_stage_is_a_setting_that_stales_nothing():
    timeline = done_timeline()
    seen = []
    timeline.settings_changed.connect(lambda: seen.append("settings"))
    timeline.set_stage(Stage(10, 8, 1.0, -1.0))
    assert timeline.settings.stage == Stage(10, 8, 1.0, -1.0) and seen == ["settings"]
    assert states(timeline) == [SegmentState.DONE] * 3


def test_bad_marks_and_paths_are_refused_with_a_reason():
    timeline = done_timeline(1)
    with pytest.raises(InvalidInputError, match="Mark"):
        timeline.set_mark(0, (1.0, 2.0))
    with pytest.raises(InvalidInputError, match="finite"):
        timeline.set_path(0, [(0, 0), (math.nan, 1)])
    with pytest.raises(InvalidInputError, match="stage"):
        timeline.set_stage("8x6")


def test_snapshots_undo_mark_path_and_stage_edits():
    timeline = done_timeline(2)
    before = timeline.snapshot()
    timeline.set_mark(0, Mark(1, 1))
    timeline.set_path(1, [(0, 0), (2, 2), (3, 1)])
    timeline.set_stage(Stage(5, 5))
    timeline.restore(before)
    assert timeline[0].mark is None and timeline[1].path == () and timeline.settings.stage == Stage()
    assert states(timeline) == [SegmentState.DONE] * 2


def test_stage_reports_are_kept_with_their_take():
    report = StageReport.from_dict({"reachable": False, "end_error": 3.2, "message": "the mark is 10.0 m away"})
    assert report.summary().startswith("ended 3.20 m from its mark") and "10.0 m away" in report.summary()
    path_report = StageReport.from_dict({"reachable": True, "end_error": 0.1, "path_deviation": 0.05})
    assert "end of its path" in path_report.summary()
    assert StageReport.from_dict(None) is None and StageReport.from_dict({}) is None
    take = Take(np.zeros((40, 263), np.float32), 1, "a person walks", stage=report)
    assert take == Take(take.features, 1, "a person walks", take.created, stage=report)
    assert take != Take(take.features, 1, "a person walks", take.created)


def blocked_timeline() -> Timeline:
    timeline = done_timeline()
    timeline.set_mark(0, Mark(1.5, 2.0, math.radians(90)))
    timeline.set_mark(1, Mark(-1.0, 0.5))
    timeline.set_path(1, [(1.5, 2.0), (0.2, 1.5), (-1.0, 0.5)])
    timeline.set_stage(Stage(10.0, 7.0, 0.5, 1.0))
    report = StageReport(reachable=False, end_error=0.8, facing_error_degrees=12.5,
                         message="the mark is 9.0 m away")
    timeline.add_take(0, Take(np.ones((50, 263), np.float32), 4, timeline[0].prompt, stage=report))
    return timeline


def test_stage_marks_paths_and_reports_survive_a_save(tmp_path: Path):
    timeline = blocked_timeline()
    path = save_project(tmp_path / "blocked.amdproj", timeline)
    document = json.loads(path.read_text())
    assert document["version"] == FORMAT_VERSION >= 2
    assert document["settings"]["stage"] == {"width": 10.0, "depth": 7.0, "x": 0.5, "z": 1.0, "front": "+z"}
    assert document["segments"][0]["mark"] == {"x": 1.5, "z": 2.0, "facing": math.radians(90)}
    assert document["segments"][1]["path"] == [[1.5, 2.0], [0.2, 1.5], [-1.0, 0.5]]
    assert document["segments"][0]["takes"][1]["stage"]["message"] == "the mark is 9.0 m away"
    reopened = load_project(path)
    assert reopened.settings == timeline.settings and reopened.segments == timeline.segments
    assert reopened[0].take.stage == timeline[0].take.stage and reopened[0].takes[0].stage is None


def test_a_turned_stage_survives_a_save_in_the_same_format(tmp_path: Path):
    timeline = blocked_timeline()
    timeline.set_stage(Stage(10.0, 7.0, 0.5, 1.0, rotation=-30.0))
    path = save_project(tmp_path / "turned.amdproj", timeline)
    document = json.loads(path.read_text())
    assert document["version"] == FORMAT_VERSION == 3
    stage = document["settings"]["stage"]
    # a studio from before turned stages refuses this front instead of drawing the stage unturned
    assert stage["rotation"] == -30.0 and stage["front"] != "+z"
    assert load_project(path).settings.stage == Stage(10.0, 7.0, 0.5, 1.0, -30.0)
    # an unturned stage is written as before: older studios of this format open it
    timeline.set_stage(Stage(10.0, 7.0, 0.5, 1.0))
    unturned = json.loads(save_project(tmp_path / "unturned.amdproj", timeline).read_text())["settings"]["stage"]
    assert unturned == {"width": 10.0, "depth": 7.0, "x": 0.5, "z": 1.0, "front": "+z"}


def test_projects_from_before_turned_stages_open_unturned(tmp_path: Path):
    path = save_project(tmp_path / "old.amdproj", blocked_timeline())
    document = json.loads(path.read_text())
    assert "rotation" not in document["settings"]["stage"]
    document["version"] = 2  # stages were saved since version 2, unturned
    path.write_text(json.dumps(document))
    assert load_project(path).settings.stage == Stage(10.0, 7.0, 0.5, 1.0, 0.0)


def test_version_1_files_open_without_a_stage(tmp_path: Path):
    path = tmp_path / "old.amdproj"
    path.write_text(json.dumps({"format": "amdproj", "version": 1, "settings": {"fps": 20},
                                "segments": [{"id": "a", "prompt": "a person bows", "frames": 60}]}))
    timeline = load_project(path)
    assert timeline.settings.stage == Stage() and timeline[0].mark is None and timeline[0].path == ()


@pytest.mark.parametrize("damage, message", [
    (lambda d: d["segments"][0]["mark"].update(x="left"), "mark.x should be"),
    (lambda d: d["segments"][0]["mark"].pop("z"), "lacks the field 'z'"),
    (lambda d: d["segments"][1]["path"].append([1.0]), r"path\[3\] should be \[x, z\]"),
    (lambda d: d["settings"]["stage"].update(width=0), "0.5 to 200 m"),
    (lambda d: d["settings"]["stage"].update(front="-x"), "front edge"),
    (lambda d: d["settings"]["stage"].update(rotation="left"), "stage.rotation should be"),
    (lambda d: d["segments"][0]["takes"][1]["stage"].update(end_error="far"), "end_error should be"),
])
def test_damaged_stage_data_is_reported_with_its_place(tmp_path: Path, damage, message):
    path = save_project(tmp_path / "blocked.amdproj", blocked_timeline())
    document = json.loads(path.read_text())
    damage(document)
    path.write_text(json.dumps(document))
    with pytest.raises(FileFormatError, match=message):
        load_project(path)


def test_amd_generate_keeps_marks_and_reports_in_the_project_it_writes(tmp_path: Path):
    from types import SimpleNamespace

    from amd_core.commands.generate import _write
    from amd_core.generation.requests import SegmentResult

    results = [SegmentResult(0, "a person walks forward", 1, 40, np.zeros((40, 263), np.float32),
                             extra={"stage": {"reachable": True, "end_error": 0.1, "facing_error_degrees": 4.0}}),
               SegmentResult(1, "a person bows", 2, 40, np.zeros((40, 263), np.float32))]
    args = SimpleNamespace(frames=["40"], to=["1,2,90", "-"], model="default", music=None, start=None, foot_lock=True)
    path = tmp_path / "marked.amdproj"
    _write(path, results, None, SimpleNamespace(content_hash="abc"), args)
    timeline = load_project(path)
    assert timeline[0].mark == Mark(1.0, 2.0, math.radians(90)) and timeline[1].mark is None
    assert timeline[0].take.stage == StageReport(True, 0.1, 4.0) and timeline[1].take.stage is None
