"""Planted feet held in the sampler's estimates (`amd_core.generation.stance_hold`)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.diffusion.sampler import sample_progressive
from amd_core.errors import InvalidInputError
from amd_core.features import LAYOUT
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.stance_hold import StanceHold
from amd_core.generation.stitching import stitch
from tests.core.test_stance_lock import sliding_share


@pytest.fixture(scope="module")
def checkpoint():
    return load_checkpoint("default")


def test_a_held_estimate_keeps_its_root_rotations_and_contacts(checkpoint, reference_clip):
    features = reference_clip["features"].astype(np.float64).copy()
    features[:, 1:3] *= 1.6  # the root outruns the strides: planted feet glide
    normalizer = checkpoint.normalizer
    x0 = torch.from_numpy(np.asarray(normalizer.normalize(features), dtype=np.float32))[None]
    held = StanceHold(normalizer).apply(x0)
    back = normalizer.denormalize(held[0].double().numpy())
    assert sliding_share(back) < 0.5 * sliding_share(features)
    outside = np.ones(held.shape[-1], dtype=bool)
    outside[LAYOUT.ric] = False
    np.testing.assert_array_equal(held[0, :, outside].numpy(), x0[0, :, outside].numpy())


def test_the_hold_reaches_the_next_noisy_state_and_leaves_the_last_steps_alone(checkpoint):
    """A hold that moves every estimate by a constant: DDIM's next state carries the move (the noise
    estimate is the network's own), and the estimates of the last steps are the network's."""
    model = checkpoint.model.eval()

    class Shift:
        seen: list[float] = []

        def applies_at(self, share):
            self.seen.append(share)
            return share >= 0.03

        def apply(self, x0):
            return x0 + 1.0

    from amd_core.model.condition import DenoiserCondition

    cond = DenoiserCondition.create(torch.zeros(1, model.config.text_dim), 40)
    noise = torch.randn(1, 40, model.config.feature_dim, generator=torch.Generator().manual_seed(0))
    plain = [s.x0 for s in sample_progressive(model, cond, 40, steps=4, sampler="ddim", noise=noise.clone())]
    shift = Shift()
    shifted = [s.x0 for s in sample_progressive(model, cond, 40, steps=4, sampler="ddim", noise=noise.clone(),
                                                hold=shift)]
    assert len(shift.seen) == 4 and shift.seen[-1] == 0.0
    torch.testing.assert_close(shifted[0], plain[0] + 1.0)          # held
    assert (shifted[1] - plain[1]).mean() > 0.3                      # the network drew from a moved state
    assert not torch.allclose(shifted[-1], plain[-1] + 1.0)          # t = 0: the network's own


def _own_sliding(generator: Generator) -> float:
    prompts = ("a person walks forward", "a person runs forward", "a person walks backward")
    requests = [SegmentRequest(prompt, 80, seed) for seed, prompt in enumerate(prompts)]
    results = [r for r in generator.generate_timeline(requests) if isinstance(r, SegmentResult)]
    return sliding_share(stitch(results).features.astype(np.float64))


def test_walks_sampled_with_held_estimates_slide_less_on_their_own_feet(checkpoint):
    # plant_feet 0: the finished segments' feet are the network's own drawing.
    free = Generator.from_checkpoint(checkpoint, steps=20, plant_feet=0.0, stance_hold=0.0)
    held = Generator.from_checkpoint(checkpoint, steps=20, plant_feet=0.0, stance_hold=1.0)
    # The default's own feet slide less since its foot-term stage, so the hold takes out less
    # than it did (0.89x here; under 0.85x on the model before it); it must still take some out.
    assert _own_sliding(held) < 0.93 * _own_sliding(free)


def test_a_bad_stance_hold_is_refused(checkpoint):
    with pytest.raises(InvalidInputError, match="stance_hold must lie in 0..1"):
        Generator.from_checkpoint(checkpoint, stance_hold=1.5)
    with pytest.raises(InvalidInputError, match="strength must lie in"):
        StanceHold(checkpoint.normalizer, strength=0.0)
