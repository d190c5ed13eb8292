"""Side guidance: a prompt naming left or right is steered away from its mirror, at no cost to others."""

from __future__ import annotations

import pytest
import torch

from amd_core.errors import InvalidInputError
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.sampling_choice import SamplingChoice
from tests.core.test_generation import checkpoint  # noqa: F401  (a small untrained model, the real MiniLM)

STEPS = 3


def denoised_batches(generator: Generator, requests) -> tuple[list[int], list[SegmentResult]]:
    """The batch size of every forward the sampler makes, and the results."""
    sizes: list[int] = []
    denoise = generator.model.denoise

    def counting(x_t, t, context):
        sizes.append(x_t.shape[0])
        return denoise(x_t, t, context)

    generator.model.denoise = counting
    try:
        results = [item for item in generator.generate_timeline(requests) if isinstance(item, SegmentResult)]
    finally:
        del generator.model.denoise
    return sizes, results


def test_the_mirror_is_the_same_prompt_with_its_sides_swapped_and_the_same_past(checkpoint):
    generator = Generator.from_checkpoint(checkpoint, steps=STEPS, side_guidance=1.0)
    first = next(r for r in generator.generate_timeline([SegmentRequest("a person walks", 40, seed=0)])
                 if isinstance(r, SegmentResult))
    prompt = "a person waves the right hand"
    mirror = generator.mirror_condition(prompt, generator.condition(prompt, 40, first))
    expected = generator.condition("a person waves the left hand", 40, first)
    assert torch.equal(mirror.text, expected.text)
    assert torch.equal(mirror.prev_motion, expected.prev_motion) and torch.equal(mirror.prev_text, expected.prev_text)
    own = generator.condition(prompt, 40, first)
    assert generator.mirror_condition("a person bows", own) is None  # no side: nothing to guide away from
    assert generator.mirror_condition("", own) is None  # a music-only segment
    assert generator.mirror_condition(prompt, own, SamplingChoice(side_guidance=0)) is None


def test_only_a_prompt_naming_a_side_pays_for_a_third_branch_and_its_motion_changes(checkpoint):
    sided = [SegmentRequest("a person walks", 40, seed=0), SegmentRequest("a person turns left", 40, seed=1)]
    on = Generator.from_checkpoint(checkpoint, steps=STEPS, guidance=2.5, side_guidance=1.0)
    sizes, guided = denoised_batches(on, sided)
    assert sizes == [2] * STEPS + [3] * STEPS  # prompt + no text; then also the mirror ("turns right")
    off = Generator.from_checkpoint(checkpoint, steps=STEPS, guidance=2.5, side_guidance=0.0)
    sizes, plain = denoised_batches(off, sided)
    assert sizes == [2] * (2 * STEPS)
    assert (guided[0].features == plain[0].features).all()  # the sideless first segment is untouched
    assert abs(guided[1].features - plain[1].features).max() > 1e-4
    # A segment may turn it off for itself.
    quiet = [sided[0], SegmentRequest("a person turns left", 40, seed=1, sampling=SamplingChoice(side_guidance=0))]
    sizes, own = denoised_batches(on, quiet)
    assert sizes == [2] * (2 * STEPS) and (own[1].features == plain[1].features).all()


def test_the_side_guidance_is_a_checkpoint_default_and_bad_weights_say_what_is_allowed(checkpoint):
    assert Generator.from_checkpoint(checkpoint).sampling_defaults()["side_guidance"] == 0.0
    with pytest.raises(InvalidInputError, match="0..4"):
        Generator.from_checkpoint(checkpoint, side_guidance=-1)
    with pytest.raises(InvalidInputError, match="0..4"):
        SamplingChoice(side_guidance=9)
