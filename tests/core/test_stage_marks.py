"""Marks and paths on the stage floor, and generation that ends on them."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.cli import main
from amd_core.errors import InvalidInputError
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.root_guidance import RootGuidance
from amd_core.generation.stitching import stitch
from amd_core.normalizer import Normalizer
from amd_core.stage import Mark, smooth_path


@pytest.fixture(scope="module")
def default_checkpoint():
    torch.set_num_threads(1)
    return load_checkpoint("default")


def test_marks_parse_from_the_command_line_form():
    assert Mark.parse("2,3") == Mark(2.0, 3.0)
    assert Mark.parse("2,3,90").facing == pytest.approx(math.pi / 2)
    assert Mark.parse("-") is None
    for bad in ("2", "a,b", "1,2,3,4"):
        with pytest.raises(InvalidInputError, match="X,Z"):
            Mark.parse(bad)


def test_a_smooth_path_runs_through_its_points_evenly():
    points = [[0, 0], [1, 2], [0, 4]]
    curve = smooth_path(points)
    assert np.linalg.norm(curve[0] - points[0]) < 1e-9 and np.linalg.norm(curve[-1] - points[-1]) < 1e-9
    assert np.min(np.linalg.norm(curve - [1, 2], axis=-1)) < 0.03
    steps = np.linalg.norm(np.diff(curve, axis=0), axis=-1)
    assert steps.max() < 1.05 * steps.min()
    with pytest.raises(InvalidInputError):
        smooth_path([[0, 0]])


def test_guidance_replans_a_real_walk_onto_its_mark_and_facing(shared_data):
    folder = shared_data / "humanml3d_reference"
    features = np.load(next((folder / "new_joint_vecs").glob("*.npy")))[:120]
    normalizer = Normalizer.from_folder(folder)
    mark = Mark(-1.0, 2.0, math.pi / 2)
    guidance = RootGuidance(np.zeros((0, 4)), normalizer, len(features), mark=mark)
    assert guidance.report(features)["end_error"] > 0.5
    x0 = torch.from_numpy(normalizer.normalize(features)).float()[None]
    report = guidance.report(normalizer.denormalize(guidance.correct(x0)[0]).numpy())
    assert report["end_error"] < 0.01 and report["facing_error_degrees"] < 1.0
    path = smooth_path([[0, 0], [0.5, 1.0], [0, 2.0]])
    along = RootGuidance(np.zeros((0, 4)), normalizer, len(features), path=path)
    report = along.report(normalizer.denormalize(along.correct(x0)[0]).numpy())
    assert report["path_deviation"] < 0.05 and report["end_error"] < 0.01


def test_generated_segments_end_on_their_marks_with_a_smooth_seam(default_checkpoint):
    generator = Generator.from_checkpoint(default_checkpoint, steps=6)
    requests = [SegmentRequest("a person walks forward", 100, 1, mark=Mark(1.5, 3.0)),
                SegmentRequest("a person walks forward", 100, 2, mark=Mark(-1.0, 5.0, math.pi)),
                SegmentRequest("a person waves the right hand", 80, 3)]
    results = [r for r in generator.generate_timeline(requests) if isinstance(r, SegmentResult)]
    motion = stitch(results)
    root = motion.joints[:, 0, [0, 2]]
    assert np.linalg.norm(root[99] - [1.5, 3.0]) < 0.25 and np.linalg.norm(root[199] - [-1.0, 5.0]) < 0.25
    assert results[1].extra["stage"]["facing_error_degrees"] < 20 and "stage" not in results[2].extra
    steps = np.linalg.norm(np.diff(motion.joints[:, 0], axis=0), axis=-1)
    for seam in motion.seam_frames:
        assert steps[seam - 1] <= 1.5 * np.percentile(steps, 99)  # the root does not jump onto its mark


def test_an_unreachable_mark_is_reported_and_approached(default_checkpoint):
    generator = Generator.from_checkpoint(default_checkpoint, steps=4)
    request = SegmentRequest("a person walks forward", 40, 1, mark=Mark(0.0, 10.0))
    result = [r for r in generator.generate_segment(request) if isinstance(r, SegmentResult)][0]
    stage = result.extra["stage"]
    assert not stage["reachable"] and "farther than" in stage["message"]
    end = stitch([result]).joints[-1, 0, [0, 2]]
    own = stage["own_speed"]
    assert 0.6 < own < 3.0  # a walk's pace, not a standing one's
    # As far as the walk may stride out (twice its own pace) in the guided frames, toward the mark.
    assert 1.5 * own < end[1] < 10.0 and abs(end[0]) < 0.5


def test_a_standing_prompt_is_not_dragged_to_a_distant_mark(default_checkpoint):
    """A wave pulled 4 m across the floor would slide on planted feet: it stays near its place and says why."""
    generator = Generator.from_checkpoint(default_checkpoint, steps=10)
    request = SegmentRequest("a person waves the right hand", 100, 2, mark=Mark(3.0, 3.0))
    result = [r for r in generator.generate_segment(request) if isinstance(r, SegmentResult)][0]
    stage = result.extra["stage"]
    assert not stage["reachable"] and stage["own_speed"] < 0.3
    assert "travelling prompt" in stage["message"] and "feet would slide" in stage["message"]
    root = stitch([result]).joints[:, 0, [0, 2]]
    travelled = np.linalg.norm(root[-1] - root[0])
    assert 0.2 < travelled < 1.0  # a step or two toward the mark, not 4 m
    assert np.dot(root[-1] - root[0], [1, 1]) > 0  # and toward it


def test_amd_generate_to_marks(tmp_path, capsys):
    out = tmp_path / "blocked.npy"
    assert main(["generate", "a person walks forward", "a person walks backward", "--frames", "60",
                 "--steps", "3", "--to", "1,2", "-", "--out", str(out), "--no-progress"]) == 0
    assert "segment 1: ends 0.0" in capsys.readouterr().out
    joints = np.load(out)
    assert np.linalg.norm(joints[59, 0, [0, 2]] - [1, 2]) < 0.25
    assert main(["generate", "a person walks forward", "--to", "1,2", "3,4", "--out", str(out)]) == 2
    assert "one mark per prompt" in capsys.readouterr().err


def test_a_path_leaving_sideways_turns_the_dancer_after_the_seam_not_inside_it(shared_data):
    """The frames the seam's jerk is measured over (its first 0.7 s) keep the motion's own heading:
    the turn onto the path comes after them, not as a jolt at the join."""
    folder = shared_data / "humanml3d_reference"
    features = np.load(next((folder / "new_joint_vecs").glob("*.npy")))[:120]
    normalizer = Normalizer.from_folder(folder)
    sideways = smooth_path([[0, 0], [1.0, 0.3], [2.5, 0.5]])  # the reference clip walks along +Z
    guidance = RootGuidance(np.zeros((0, 4)), normalizer, len(features), path=sideways)
    _, own_heading = guidance.trajectory(features[:, :4].astype(np.float64))
    replanned = guidance.replan(features[:, :4].astype(np.float64))
    _, new_heading = guidance.trajectory(replanned)
    turned = np.degrees(np.abs(new_heading - own_heading))
    assert turned[:15].max() < 3.0, turned[:15]
    assert guidance.report(replanned)["path_deviation"] < 0.2
