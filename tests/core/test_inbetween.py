"""In-between: a segment regenerated between two held neighbours ends where the next one begins."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.errors import InvalidInputError
from amd_core.features import features_to_joints
from amd_core.generation.generator import Generator
from amd_core.generation.inbetween import blend_into, end_seam_jump, generate_inbetween
from amd_core.generation.requests import Progress, SegmentRequest, SegmentResult
from amd_core.generation.sampling_choice import SamplingChoice

ROUTINES = (
    ("a person walks forward", "a person waves the right hand", "a person walks backward"),
    ("a person raises both hands", "a person jumps", "a person bows"),
    ("a person stands still", "a person kicks with the right leg", "a person waves both hands"),
)


@pytest.fixture(scope="module")
def generator() -> Generator:
    torch.set_num_threads(1)
    return Generator.from_checkpoint(load_checkpoint("default"), steps=8)


def _last(stream):
    item = None
    for item in stream:
        pass
    return item


def _frame_step(features: np.ndarray) -> float:
    """The largest joint displacement of the last two frames: what one frame of motion moves."""
    joints = features_to_joints(features)
    return float(np.linalg.norm(joints[-1] - joints[-2], axis=-1).max())


def test_the_end_seam_jump_is_much_smaller_with_the_end_constraint(generator):
    plain_jumps, held_jumps = [], []
    for number, (first, middle, last) in enumerate(ROUTINES):
        a = _last(generator.generate_segment(SegmentRequest(first, 60, seed=1 + number)))
        b = _last(generator.generate_segment(SegmentRequest(middle, 60, seed=2 + number), a, 1))
        c = _last(generator.generate_segment(SegmentRequest(last, 60, seed=3 + number), b, 2))
        request = SegmentRequest(middle, 60, seed=70 + number)  # a new take of the middle segment
        plain = _last(generator.generate_segment(request, a, 1))
        stream = list(generate_inbetween(generator, request, a, c, 1))
        held = stream[-1]
        assert isinstance(held, SegmentResult) and held.frames == 60 and held.extra["inbetween"] == 10
        assert all(isinstance(item, Progress) for item in stream[:-1]) and len(stream) == 9
        plain_jumps.append(end_seam_jump(plain.features, c.features, a.features))
        held_jumps.append(end_seam_jump(held.features, c.features, a.features))
        # no more than one frame of the next segment's own motion (plus 1.5 cm)
        own_step = _frame_step(np.concatenate([a.features, held.features, c.features[:2]]))
        assert held_jumps[-1] <= own_step + 0.015, (middle, held_jumps[-1], own_step)
    assert sum(held_jumps) < 0.35 * sum(plain_jumps), (held_jumps, plain_jumps)


def test_an_inbetween_honours_its_sampling_choice_and_a_first_segment(generator):
    c = _last(generator.generate_segment(SegmentRequest("a person bows", 50, seed=4)))
    request = SegmentRequest("a person walks forward", 50, seed=5, sampling=SamplingChoice(steps=3, sampler="amd"))
    stream = list(generate_inbetween(generator, request, None, c, 0))
    assert stream[-2].total_steps == 3
    assert end_seam_jump(stream[-1].features, c.features) < 0.1


def test_an_inbetween_too_long_for_the_window_says_how_long_it_may_be(generator):
    c = _last(generator.generate_segment(SegmentRequest("a person bows", 40, seed=4)))
    with pytest.raises(InvalidInputError, match="shorten the segment to at most"):
        next(generate_inbetween(generator, SegmentRequest("a person walks forward", 196), None, c))


def test_blend_into_leads_the_last_row_into_the_next_segment():
    rng = np.random.default_rng(0)
    features = rng.normal(size=(40, 263)).cumsum(axis=0) * 0.01
    following = rng.normal(size=(20, 263)).cumsum(axis=0) * 0.01 + 1.0
    blended = blend_into(features, following, 10)
    ric = slice(4, 67)
    step = following[1, ric] - following[0, ric]
    np.testing.assert_allclose(blended[-1, ric], following[0, ric] - step, atol=1e-5)
    np.testing.assert_allclose(blended[:-10], features[:-10], atol=1e-6)  # only the last rows move
