"""Regenerate gives a new take, not a copy: a new seed kept apart from the segment's earlier takes."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.diffusion.take_spread import BODY_CHANNELS, TakeSpread
from amd_core.errors import InvalidInputError
from amd_core.evaluation.adherence import take_distance_cm
from amd_core.evaluation.probe import classify, measure
from amd_core.features import features_to_joints
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult


def _rms(a: torch.Tensor, b: torch.Tensor) -> float:
    return float((a - b)[..., BODY_CHANNELS].pow(2).mean().sqrt())


def test_an_estimate_close_to_an_earlier_take_is_pushed_out_to_the_separation_and_the_root_is_left_alone():
    g = torch.Generator().manual_seed(0)
    earlier = torch.randn(30, 263, generator=g)
    close = earlier[None] + 0.1 * torch.randn(1, 30, 263, generator=g)
    spread = TakeSpread.from_takes([earlier], 30, separation=1.0)
    pushed = spread.apply(close)
    assert _rms(pushed, earlier[None]) == pytest.approx(1.0, rel=1e-4)
    torch.testing.assert_close(pushed[..., :4], close[..., :4])        # travel speed and heading kept
    torch.testing.assert_close(pushed[..., 259:], close[..., 259:])    # foot contacts kept
    far = earlier[None] + 2.0 * torch.randn(1, 30, 263, generator=g)
    torch.testing.assert_close(spread.apply(far), far)                  # already a different take


def test_the_nearest_of_several_takes_decides_and_takes_of_another_length_compare_over_their_shared_frames():
    g = torch.Generator().manual_seed(1)
    first, second = torch.randn(40, 263, generator=g), torch.randn(20, 263, generator=g)
    estimate = first[None, :30] + 0.05 * torch.randn(1, 30, 263, generator=g)
    spread = TakeSpread.from_takes([first, second], 30, separation=0.8)
    pushed = spread.apply(estimate)
    assert _rms(pushed, first[None, :30]) == pytest.approx(0.8, rel=1e-4)
    assert TakeSpread.from_takes([], 30) is None and TakeSpread.from_takes([first], 30, separation=0) is None
    with pytest.raises(InvalidInputError, match="separation"):
        TakeSpread.from_takes([first], 30, separation=-1)
    with pytest.raises(InvalidInputError, match="frames, 263"):
        SegmentRequest("a person waves", 40, 1, away_from=(np.zeros((40, 12), np.float32),))


@pytest.fixture(scope="module")
def wave_takes():
    torch.set_num_threads(1)
    generator = Generator.from_checkpoint(load_checkpoint("default"), steps=20)
    prompt = "someone puts the right hand up and keeps it there"

    def take(seed: int, away=()) -> SegmentResult:
        *_, result = generator.generate_segment(SegmentRequest(prompt, 100, seed, away_from=away), None, 0)
        return result

    first = take(0)
    return generator, first, take(1), take(1, (first.features,)), take(1, (first.features,))


def test_a_regenerated_take_of_the_shipped_model_differs_visibly_from_the_one_before_and_still_does_the_gesture(wave_takes):
    generator, first, new_seed, regenerated, again = wave_takes
    assert generator.take_spread > 0, "the shipped model keeps regenerated takes apart"
    joints = [features_to_joints(r.features) for r in (first, new_seed, regenerated)]
    plain, apart = take_distance_cm(joints[0], joints[1]), take_distance_cm(joints[0], joints[2])
    assert apart > 1.5 * plain and apart > 5.0, (plain, apart)
    # still the right hand up (whether it also swings is the adherence benchmark's to count)
    for motion in (joints[0], joints[2]):
        assert classify(measure(motion)) in ("raise_right_hand", "wave_right_hand")
    # the same request gives the same take: Regenerate is reproducible from what it was given
    np.testing.assert_array_equal(regenerated.features, again.features)


def test_a_take_spread_of_zero_samples_exactly_as_a_plain_new_seed(wave_takes):
    _, first, new_seed, _, _ = wave_takes
    generator = Generator.from_checkpoint(load_checkpoint("default"), steps=20, take_spread=0.0)
    *_, result = generator.generate_segment(
        SegmentRequest("someone puts the right hand up and keeps it there", 100, 1, away_from=(first.features,)), None, 0)
    np.testing.assert_array_equal(result.features, new_seed.features)
    with pytest.raises(InvalidInputError, match="take_spread"):
        Generator.from_checkpoint(load_checkpoint("default"), take_spread=-0.5)
