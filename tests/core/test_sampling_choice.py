"""Sampling steps, guidance and sampler chosen per project and per segment: document and file."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from amd_core.diffusion.sampler import SAMPLERS
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.generation.sampling_choice import SAMPLER_LABELS, SamplingChoice
from amd_core.project import load_project, save_project
from amd_core.timeline import SegmentState, Status, Take, Timeline


def done_timeline(count: int = 3) -> Timeline:
    timeline = Timeline()
    for number in range(count):
        timeline.add(f"a person walks {number}", frames=50)
        timeline.add_take(number, Take(np.zeros((50, 263), np.float32), number, f"a person walks {number}"))
    return timeline


def states(timeline: Timeline) -> list[str]:
    return [s.status.state.value for s in timeline.segments]


def test_the_sampler_names_are_the_samplers_that_exist():
    assert set(SAMPLER_LABELS) == set(SAMPLERS)


def test_a_segment_override_wins_over_the_project_and_says_what_it_chose():
    project = SamplingChoice(steps=20, sampler="amd")
    segment = SamplingChoice(guidance=4)
    assert segment.over(project) == SamplingChoice(20, 4.0, "amd")
    assert segment.describe() == "guidance 4" and SamplingChoice().empty
    assert SamplingChoice(10, 2.5, "ddim").describe() == "10 steps · guidance 2.5 · DDIM"
    assert SamplingChoice(prompt_snap=0.5).over(project) == SamplingChoice(20, None, "amd", 0.5)
    assert SamplingChoice(prompt_snap=0.5).describe() == "snap 50%"
    assert SamplingChoice(side_guidance=0).describe() == "side guidance 0"  # chosen off is a choice


@pytest.mark.parametrize("bad, message", [
    ({"steps": 0}, "1..1000"), ({"steps": 2.5}, "whole number"), ({"guidance": float("nan")}, "0..20"),
    ({"guidance": -1}, "0..20"), ({"sampler": "euler"}, "choose one of ddim, amd"),
    ({"prompt_snap": 1.5}, "share in 0..1"), ({"prompt_snap": True}, "share in 0..1"),
    ({"side_guidance": -0.5}, "0..4"), ({"side_guidance": float("inf")}, "0..4"),
])
def test_bad_settings_are_refused_with_what_is_allowed(bad, message):
    with pytest.raises(InvalidInputError, match=message):
        SamplingChoice(**bad)


def test_changing_the_project_sampling_stales_only_the_segments_that_inherit_it():
    timeline = done_timeline()
    timeline.set_segment_sampling(1, SamplingChoice(steps=30))
    assert states(timeline)[:2] == ["done", "stale"]
    timeline = done_timeline()
    timeline.set_segment_sampling(1, SamplingChoice(steps=30, guidance=2.0, sampler="ddim"))
    for index in range(3):
        timeline.set_status(index, Status(SegmentState.DONE))
    timeline.set_sampling(SamplingChoice(steps=12))
    assert timeline[0].status.state is SegmentState.STALE
    assert timeline[1].status.state is SegmentState.DONE  # its own steps did not change
    assert timeline.settings.sampling == SamplingChoice(steps=12)


def test_sampling_choices_survive_a_save_and_old_files_open_with_the_models_own(tmp_path: Path):
    timeline = done_timeline(2)
    timeline.set_sampling(SamplingChoice(steps=25, sampler="amd"))
    timeline.set_segment_sampling(1, SamplingChoice(guidance=3.5, prompt_snap=0.75, side_guidance=0.0))
    path = save_project(tmp_path / "s.amdproj", timeline)
    document = json.loads(path.read_text())
    assert document["version"] == 3
    assert document["settings"]["sampling"] == {"steps": 25, "sampler": "amd"}
    assert document["segments"][1]["sampling"] == {"guidance": 3.5, "prompt_snap": 0.75, "side_guidance": 0.0}
    reopened = load_project(path)
    assert reopened.settings.sampling == SamplingChoice(steps=25, sampler="amd")
    assert reopened[1].sampling == SamplingChoice(guidance=3.5, prompt_snap=0.75, side_guidance=0.0)
    assert reopened[0].sampling.empty

    for key in ("sampling",):
        del document["settings"][key]
        for segment in document["segments"]:
            del segment[key]
    document["version"] = 2
    path.write_text(json.dumps(document))
    old = load_project(path)
    assert old.settings.sampling.empty and all(s.sampling.empty for s in old.segments)


def test_a_damaged_sampling_field_names_the_segment_and_the_problem(tmp_path: Path):
    path = save_project(tmp_path / "s.amdproj", done_timeline(1))
    document = json.loads(path.read_text())
    document["segments"][0]["sampling"] = {"steps": -3}
    path.write_text(json.dumps(document))
    with pytest.raises(FileFormatError, match=r"segments\[0\]\.sampling: sampling steps must be"):
        load_project(path)
