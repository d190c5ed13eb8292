"""Condition annealing (CADS): noise on the prompt over the noisiest steps makes takes differ."""

from __future__ import annotations

import pytest
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.diffusion import sample_progressive
from amd_core.diffusion.sampler import CADS_FULL, CADS_NONE, condition_annealing, noised_text
from amd_core.errors import InvalidInputError
from amd_core.evaluation.adherence import take_distance_cm
from amd_core.features import features_to_joints
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest
from amd_core.model import AmdDenoiser, DenoiserCondition, DenoiserConfig

TINY = DenoiserConfig(text_dim=16, latent_dim=32, num_layers=2, num_heads=4, ff_dim=64, dropout=0.0,
                      max_past_frames=12)


def test_the_prompt_is_replaced_by_noise_at_the_noisiest_steps_and_kept_from_the_middle_on():
    total = 1000
    assert condition_annealing(total - 1, total) == 0.0
    assert condition_annealing(int(CADS_FULL * (total - 1)) + 1, total) == 0.0
    assert condition_annealing(int(CADS_NONE * (total - 1)), total) == 1.0
    assert condition_annealing(0, total) == 1.0
    middle = condition_annealing(int((CADS_NONE + CADS_FULL) / 2 * (total - 1)), total)
    assert 0.4 < middle < 0.6


def test_a_noised_prompt_keeps_each_row_s_mean_and_spread():
    text = torch.randn(3, 16, generator=torch.Generator().manual_seed(0)) * 2 + 1
    cond = DenoiserCondition.create(text, 24)
    noised = noised_text(cond, 0.3, 1.0, torch.Generator().manual_seed(1)).text
    assert not torch.allclose(noised, text)
    torch.testing.assert_close(noised.mean(-1), text.mean(-1), atol=1e-5, rtol=0)
    torch.testing.assert_close(noised.std(-1), text.std(-1), atol=1e-4, rtol=1e-4)
    torch.testing.assert_close(noised_text(cond, 1.0, 1.0, None).text, text, atol=1e-5, rtol=1e-5)


def test_no_condition_noise_samples_exactly_as_before_and_bad_values_are_refused():
    torch.manual_seed(0)
    model = AmdDenoiser(TINY).eval()
    cond = DenoiserCondition.create(torch.randn(1, 16, generator=torch.Generator().manual_seed(2)), 24)

    def last(**options):
        *_, final = sample_progressive(model, cond, 24, 6, 2.5, "ddim", torch.Generator().manual_seed(3), **options)
        return final.x0

    torch.testing.assert_close(last(condition_noise=0.0), last(), atol=0, rtol=0)
    assert not torch.allclose(last(condition_noise=1.0), last())
    with pytest.raises(InvalidInputError, match="condition noise"):
        last(condition_noise=-1.0)
    with pytest.raises(InvalidInputError, match="condition noise"):
        Generator.from_checkpoint(load_checkpoint("default"), condition_noise=9.0)


def test_two_takes_of_the_shipped_model_lie_further_apart_with_condition_noise():
    torch.set_num_threads(1)
    checkpoint = load_checkpoint("default")

    def takes_apart(noise: float) -> float:
        generator = Generator.from_checkpoint(checkpoint, steps=20, condition_noise=noise)
        takes = []
        for seed in (0, 1):
            *_, result = generator.generate_segment(SegmentRequest("someone lifts the left arm and waves it", 80, seed),
                                                     None, 0)
            takes.append(features_to_joints(result.features))
        return take_distance_cm(*takes)

    assert takes_apart(1.0) > 1.5 * takes_apart(0.0)


def test_few_steps_get_less_condition_noise_and_marks_read_the_pace_after_the_annealed_steps():
    from amd_core.diffusion.sampler import annealed_steps, effective_condition_noise

    assert effective_condition_noise(1.5, 50) == 1.5 and effective_condition_noise(1.5, 20) == 1.5
    assert effective_condition_noise(1.5, 6) == pytest.approx(0.45)
    assert annealed_steps(50, 0.0) == 0
    # of 50 evenly spaced steps from t = 999 down, those above t/T = 0.6 see a noised prompt
    assert annealed_steps(50, 1.5) == 20
