"""The diffusion process: schedule, losses, guidance, the samplers, inpainting, cancelling."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
import torch

from amd_core.diffusion import (GaussianSchedule, GuidedDenoiser, Inpaint, LossWeights,
                                combine_guidance, motion_loss_terms, sample, sample_progressive,
                                training_losses)
from amd_core.errors import InvalidInputError
from amd_core.features import FeatureLayout
from amd_core.model import AmdDenoiser, DenoiserCondition, DenoiserConfig

TEXT_DIM = 16
TINY = DenoiserConfig(text_dim=TEXT_DIM, latent_dim=32, num_layers=2, num_heads=4, ff_dim=64,
                      dropout=0.0, max_past_frames=12)


@pytest.fixture()
def model() -> AmdDenoiser:
    torch.manual_seed(0)
    return AmdDenoiser(TINY).eval()


@pytest.fixture()
def cond() -> DenoiserCondition:
    g = torch.Generator().manual_seed(1)
    return DenoiserCondition.create(torch.randn(2, TEXT_DIM, generator=g), 24,
                                    prev_text=torch.randn(2, TEXT_DIM, generator=g),
                                    prev_motion=torch.randn(2, 6, 263, generator=g))


def _gen(seed: int) -> torch.Generator:
    return torch.Generator().manual_seed(seed)


# --- schedule ---------------------------------------------------------------------------------

def test_linear_schedule_matches_the_closed_form():
    s = GaussianSchedule()
    assert s.betas[0] == pytest.approx(1e-4) and s.betas[-1] == pytest.approx(0.02)
    assert len(s.betas) == 1000
    assert s.alphas_cumprod[0] == pytest.approx(1 - 1e-4, abs=1e-15)
    betas = [1e-4 + (0.02 - 1e-4) * i / 999 for i in range(1000)]
    closed = math.exp(math.fsum(math.log1p(-b) for b in betas))
    assert s.alphas_cumprod[-1] == pytest.approx(closed, rel=1e-9)
    assert 3e-5 < s.alphas_cumprod[-1] < 5e-5  # the known 4.04e-5 of DDPM's schedule
    assert np.all(np.diff(s.alphas_cumprod) < 0)


def test_q_sample_has_the_mean_and_spread_of_q_x_t_given_x0():
    s = GaussianSchedule()
    x0 = torch.full((4000, 1, 263), 0.7, dtype=torch.float64)
    for t in (0, 250, 999):
        noise = torch.randn(x0.shape, generator=_gen(t), dtype=torch.float64)
        x_t = s.q_sample(x0, torch.full((4000,), t), noise)
        ab = s.alphas_cumprod[t]
        assert x_t.mean().item() == pytest.approx(math.sqrt(ab) * 0.7, abs=3e-3)
        assert x_t.std().item() == pytest.approx(math.sqrt(1 - ab), rel=5e-3, abs=2e-4)


def test_respaced_timesteps_are_even_and_span_the_schedule():
    s = GaussianSchedule()
    ts = s.timesteps(50)
    assert len(ts) == len(set(ts)) == 50 and ts[0] == 999 and ts[-1] == 0
    gaps = -np.diff(ts)
    assert gaps.min() >= 20 and gaps.max() <= 21
    assert s.timesteps(1000) == list(range(999, -1, -1))
    assert s.timesteps(1) == [999]
    assert s.timesteps(2) == [999, 0]
    for bad in (0, 1001, 2.5):
        with pytest.raises(InvalidInputError, match="sampling steps"):
            s.timesteps(bad)


# --- losses -------------------------------------------------------------------------------------

def test_loss_terms_are_zero_for_a_perfect_prediction_and_each_responds_to_its_part():
    target = torch.randn(2, 10, 263, generator=_gen(0))
    mask = torch.ones(2, 10, dtype=torch.bool)
    perfect = motion_loss_terms(target.clone(), target, mask)
    assert all(v.item() == 0 for v in perfect.values())
    parts = {"height": [FeatureLayout.root_y], "positions": [FeatureLayout.ric],
             "rotations": [FeatureLayout.rot6d], "foot": [FeatureLayout.foot_contact],
             "velocities": [FeatureLayout.root_rot_vel, FeatureLayout.root_lin_vel, FeatureLayout.local_vel]}
    for term, slices in parts.items():
        for part in slices:
            pred = target.clone()
            pred[..., part] += 0.5
            terms = motion_loss_terms(pred, target, mask)
            assert terms[term].item() == pytest.approx(0.25), (term, part)
            assert terms["total"].item() == pytest.approx(0.25)
            assert all(terms[o].item() == 0 for o in parts if o != term)


def test_loss_ignores_padding_and_follows_the_weights():
    target = torch.zeros(1, 10, 263)
    pred = torch.zeros(1, 10, 263)
    pred[:, 6:] = 9.0  # only padded frames are wrong
    mask = torch.arange(10)[None] < 6
    assert motion_loss_terms(pred, target, mask)["total"].item() == 0
    pred[:, :6, FeatureLayout.ric] = 1.0
    pred[:, :6, FeatureLayout.root_y] = 1.0
    weights = LossWeights(positions=3.0, height=0.5)
    assert motion_loss_terms(pred, target, mask, weights)["total"].item() == pytest.approx(3.5)
    with pytest.raises(InvalidInputError, match="LossWeights.foot"):
        LossWeights(foot=-1)


def test_training_drops_the_condition_for_its_share_of_rows():
    torch.manual_seed(0)
    model = AmdDenoiser(TINY).train()
    seen = []
    original = model.encode_context

    def spy(cond, generator=None):
        seen.append(cond.drop.clone())
        return original(cond, generator)

    model.encode_context = spy
    cond = DenoiserCondition.create(torch.randn(2000, TEXT_DIM), 4)
    terms = training_losses(model, GaussianSchedule(), torch.randn(2000, 4, 263), cond, generator=_gen(0))
    assert set(terms) == {"height", "positions", "rotations", "velocities", "foot", "total"}
    assert 0.08 < seen[0].float().mean().item() < 0.12


def test_tiny_model_overfits_one_real_batch(reference_clip):
    torch.manual_seed(0)
    features = (reference_clip["features"] - reference_clip["mean"]) / reference_clip["std"]
    clip = torch.as_tensor(features, dtype=torch.float32)
    # Four windows of 30 frames, each with the 8 frames before it as its past.
    starts = [10, 50, 90, 130]
    x0 = torch.stack([clip[s:s + 30] for s in starts])
    past = torch.stack([clip[s - 8:s] for s in starts])
    text = torch.randn(4, TEXT_DIM, generator=_gen(5))
    cond = DenoiserCondition.create(text, 30, prev_text=torch.randn(4, TEXT_DIM, generator=_gen(6)),
                                    prev_motion=past)
    model = AmdDenoiser(DenoiserConfig(**{**TINY.to_dict(), "latent_dim": 64, "ff_dim": 128}))
    schedule = GaussianSchedule()
    t_eval, noise_eval = torch.tensor([50, 300, 600, 900]), torch.randn(x0.shape, generator=_gen(7))

    def eval_loss():
        model.eval()
        with torch.no_grad():
            return training_losses(model, schedule, x0, cond, t=t_eval, noise=noise_eval,
                                   generator=_gen(8))["total"].item()

    before = eval_loss()
    opt = torch.optim.AdamW(model.parameters(), lr=2e-3)
    g = _gen(9)
    for _ in range(100):
        model.train()
        loss = training_losses(model, schedule, x0, cond, generator=g)["total"]
        opt.zero_grad()
        loss.backward()
        opt.step()
    after = eval_loss()
    assert after < 0.25 * before, (before, after)


# --- guidance ----------------------------------------------------------------------------------

def test_guidance_formula_is_eq_14():
    u, c = torch.tensor([1.0, -2.0]), torch.tensor([3.0, 0.0])
    torch.testing.assert_close(combine_guidance(u, c, 2.5), torch.tensor([6.0, 3.0]))
    torch.testing.assert_close(combine_guidance(u, c, 1.0), c)
    torch.testing.assert_close(combine_guidance(u, c, 0.0), u)


def test_guided_denoiser_combines_separate_conditional_and_unconditional_passes(model, cond):
    x_t = torch.randn(2, 24, 263, generator=_gen(3))
    t = torch.tensor([700, 40])
    with torch.no_grad():
        guided = GuidedDenoiser.prepare(model, cond, 2.5)(x_t, t)
        expected = -1.5 * model(x_t, t, cond.unconditional()) + 2.5 * model(x_t, t, cond)
        torch.testing.assert_close(guided, expected, atol=2e-5, rtol=1e-4)
        torch.testing.assert_close(GuidedDenoiser.prepare(model, cond, 1.0)(x_t, t), model(x_t, t, cond))


def test_guidance_away_from_a_second_condition_adds_what_the_prompt_has_over_it(model, cond):
    """x0 = CFG + gamma (x0_cond - x0_away), all three branches in one forward."""
    away = DenoiserCondition.create(torch.randn(2, TEXT_DIM, generator=_gen(5)), 24,
                                    prev_text=cond.prev_text, prev_motion=cond.prev_motion)
    x_t = torch.randn(2, 24, 263, generator=_gen(3))
    t = torch.tensor([700, 40])
    with torch.no_grad():
        guided = GuidedDenoiser.prepare(model, cond, 2.5, "keep_past", away=away, away_weight=1.5)
        assert guided.context.batch_size == 6  # prompt, prompt without its text, the other condition
        plain = -1.5 * model(x_t, t, cond.without_text()) + 2.5 * model(x_t, t, cond)
        expected = plain + 1.5 * (model(x_t, t, cond) - model(x_t, t, away))
        torch.testing.assert_close(guided(x_t, t), expected, atol=2e-5, rtol=1e-4)
        alone = GuidedDenoiser.prepare(model, cond, 1.0, away=away, away_weight=1.5)(x_t, t)
        torch.testing.assert_close(alone, 2.5 * model(x_t, t, cond) - 1.5 * model(x_t, t, away), atol=2e-5, rtol=1e-4)
        # Weight 0 is plain guidance, with no third branch to pay for.
        off = GuidedDenoiser.prepare(model, cond, 2.5, "keep_past", away=away, away_weight=0.0)
        assert off.away_weight == 0.0 and off.context.batch_size == 4
        torch.testing.assert_close(off(x_t, t), plain, atol=2e-5, rtol=1e-4)


def test_a_condition_to_guide_away_from_must_fit_the_segment(model, cond):
    shorter = DenoiserCondition.create(torch.randn(2, TEXT_DIM, generator=_gen(5)), 20)
    with pytest.raises(InvalidInputError, match="build both for the same segment"):
        GuidedDenoiser.prepare(model, cond, 2.5, away=shorter, away_weight=1.0)


# --- sampling ----------------------------------------------------------------------------------

@pytest.mark.parametrize("sampler", ["amd", "ddim"])
def test_same_seed_same_motion_bit_for_bit_other_seed_other_motion(model, cond, sampler):
    a = sample(model, cond, 24, steps=8, sampler=sampler, generator=_gen(11))
    b = sample(model, cond, 24, steps=8, sampler=sampler, generator=_gen(11))
    c = sample(model, cond, 24, steps=8, sampler=sampler, generator=_gen(12))
    assert a.shape == (2, 24, 263) and torch.isfinite(a).all()
    assert torch.equal(a, b)
    assert (a - c).abs().max() > 1e-3


def test_ddim_with_eta_zero_depends_only_on_the_initial_noise(model, cond):
    noise = torch.randn(2, 24, 263, generator=_gen(4))
    a = sample(model, cond, 24, steps=6, sampler="ddim", generator=_gen(1), noise=noise, eta=0.0)
    b = sample(model, cond, 24, steps=6, sampler="ddim", generator=_gen(2), noise=noise, eta=0.0)
    assert torch.equal(a, b)
    c = sample(model, cond, 24, steps=6, sampler="ddim", generator=_gen(1), noise=noise, eta=1.0)
    d = sample(model, cond, 24, steps=6, sampler="ddim", generator=_gen(2), noise=noise, eta=1.0)
    assert (c - d).abs().max() > 1e-3
    # The paper's sampler re-diffuses with fresh noise, so it depends on the generator too.
    e = sample(model, cond, 24, steps=6, sampler="amd", generator=_gen(1), noise=noise)
    f = sample(model, cond, 24, steps=6, sampler="amd", generator=_gen(2), noise=noise)
    assert (e - f).abs().max() > 1e-3


def test_amd_sampler_step_is_denoise_then_rediffuse(model, cond):
    """Two steps by hand: x0 at t=999, q_sample to t=0 with the generator's next draw, x0 again."""
    schedule = GaussianSchedule()
    g = _gen(21)
    x_T = torch.randn(2, 24, 263, generator=g)
    with torch.no_grad():
        guided = GuidedDenoiser.prepare(model, cond, 2.5)
        x0_hat = guided(x_T, torch.tensor([999, 999]))
        x_0 = schedule.q_sample(x0_hat, torch.tensor([0, 0]), torch.randn(x_T.shape, generator=g))
        expected = guided(x_0, torch.tensor([0, 0]))
    steps = list(sample_progressive(model, cond, 24, steps=2, generator=_gen(21)))
    assert [s.t for s in steps] == [999, 0]
    torch.testing.assert_close(steps[0].x0, x0_hat, atol=1e-5, rtol=1e-5)
    torch.testing.assert_close(steps[1].x0, expected, atol=1e-5, rtol=1e-5)


def test_progressive_loop_yields_every_step_and_ends_on_the_result(model, cond):
    steps = list(sample_progressive(model, cond, 24, steps=5, generator=_gen(0)))
    assert [(s.step, s.total) for s in steps] == [(i, 5) for i in range(1, 6)]
    assert [s.t for s in steps] == GaussianSchedule().timesteps(5)
    assert torch.equal(steps[-1].x0, sample(model, cond, 24, steps=5, generator=_gen(0)))
    steps[0].x0[0, 0, 0] = 1.0  # a preview is an ordinary tensor the consumer may edit


def test_closing_the_loop_mid_way_stops_the_model_work(model, cond):
    calls = []
    original = model.denoise

    def counting(*args):
        calls.append(1)
        return original(*args)

    model.denoise = counting
    loop = sample_progressive(model, cond, 24, steps=50, generator=_gen(0))
    for step in loop:
        if step.step == 3:
            break
    loop.close()
    assert len(calls) == 3
    with pytest.raises(StopIteration):
        next(loop)
    # Nothing of the loop's inference mode leaks into the caller.
    assert not torch.is_inference_mode_enabled()


@pytest.mark.parametrize("sampler", ["amd", "ddim"])
def test_inpainting_keeps_the_known_frames_exactly(model, cond, sampler):
    values = torch.randn(2, 24, 263, generator=_gen(30))
    known = torch.ones(2, 24, dtype=torch.bool)
    known[:, 10:14] = False  # a window to refill, as in the Fill baseline
    for step in sample_progressive(model, cond, 24, steps=6, sampler=sampler, generator=_gen(1),
                                   inpaint=Inpaint(known, values)):
        assert torch.equal(step.x0[known], values[known])
    assert (step.x0[~known] - values[~known]).abs().mean() > 0.1


def test_bf16_autocast_sampling_stays_close_to_fp32(model, cond):
    noise = torch.randn(2, 24, 263, generator=_gen(4))
    fp32 = sample(model, cond, 24, steps=4, sampler="ddim", noise=noise)
    bf16 = sample(model, cond, 24, steps=4, sampler="ddim", noise=noise, dtype=torch.bfloat16)
    assert bf16.dtype == torch.float32
    assert all(p.dtype == torch.float32 for p in model.parameters()), "the caller's model is left as it was"
    assert (bf16 - fp32).abs().mean() < 0.05 * fp32.abs().mean()


def test_padded_frames_of_a_mixed_batch_come_out_zero(model):
    cond = DenoiserCondition.create(torch.randn(2, TEXT_DIM), 24, lengths=[24, 15])
    out = sample(model, cond, 24, steps=3, generator=_gen(0))
    assert torch.all(out[1, 15:] == 0) and out[1, :15].abs().mean() > 0.1


def test_foot_slide_scores_feet_that_drift_in_the_decoded_motion():
    """A planted foot whose velocity channels read zero but whose decoded position creeps
    (the root steps while ric holds still) is sliding: foot_slide sees it, foot_skate cannot."""
    from amd_core.diffusion.losses import FeatureStatistics, LossWeights, motion_loss_terms
    from amd_core.features import FeatureLayout

    stats = FeatureStatistics(torch.zeros(263), torch.ones(263))
    target = torch.zeros(1, 12, 263)
    target[..., FeatureLayout.foot_contact] = 1.0  # every foot planted, standing still
    mask = torch.ones(1, 12, dtype=torch.bool)
    weights = LossWeights(foot_slide=1.0)
    assert float(motion_loss_terms(target.clone(), target, mask, weights, stats)["foot_slide"]) == 0.0
    creeping = target.clone()
    creeping[..., FeatureLayout.root_lin_vel.start] = 0.025  # the root steps 2.5 cm a frame: 0.5 m/s
    terms = motion_loss_terms(creeping, target, mask, weights, stats)
    assert float(terms["foot_skate"]) == 0.0  # its velocity channels still say the feet are still
    assert float(terms["foot_slide"]) == pytest.approx(4.0, rel=1e-4)  # (0.5 m/s / 0.25 m/s)^2 every foot
    # turning on the spot swings the feet round the root: that slides them too
    turning = target.clone()
    turning[..., FeatureLayout.ric] = 0.1
    turning[..., FeatureLayout.root_rot_vel] = 0.05
    assert float(motion_loss_terms(turning, target, mask, weights, stats)["foot_slide"]) > 0.1
    # only on predictions made from little noise, when foot_slide_below_t says so
    gated = LossWeights(foot_slide=1.0, foot_slide_below_t=200)
    assert float(motion_loss_terms(creeping, target, mask, gated, stats, torch.tensor([500]))["foot_slide"]) == 0.0
    assert float(motion_loss_terms(creeping, target, mask, gated, stats, torch.tensor([100]))["foot_slide"]) == pytest.approx(4.0, rel=1e-4)
    with pytest.raises(InvalidInputError, match="foot_slide_below_t"):
        LossWeights(foot_slide_below_t=0)
    assert LossWeights.from_dict({"foot_slide": 0.5, "foot_slide_below_t": 200}).foot_slide_below_t == 200
    # a foot in the air may move
    target[..., FeatureLayout.foot_contact] = 0.0
    assert float(motion_loss_terms(creeping, target, mask, weights, stats)["foot_slide"]) == 0.0


def test_foot_stance_scores_feet_the_prediction_itself_calls_planted():
    """foot_stance reads the prediction's own contacts, not the real motion's: a stride out of
    the real motion's phase is not punished, a foot the prediction plants and still moves is,
    and calling a foot airborne cannot lower it through the contact channel (detached)."""
    from amd_core.diffusion.losses import FeatureStatistics, LossWeights, motion_loss_terms
    from amd_core.features import FeatureLayout

    stats = FeatureStatistics(torch.zeros(263), torch.ones(263))
    target = torch.zeros(1, 12, 263)
    mask = torch.ones(1, 12, dtype=torch.bool)
    weights = LossWeights(foot_stance=1.0)
    moving = torch.zeros(1, 12, 263)
    moving[..., FeatureLayout.root_lin_vel.start] = 0.025  # 0.5 m/s: every foot moves with the root
    # the real motion plants every foot, the prediction says all feet are in the air: no penalty
    target[..., FeatureLayout.foot_contact] = 1.0
    assert float(motion_loss_terms(moving, target, mask, weights, stats)["foot_stance"]) == 0.0
    # the prediction plants its feet and moves them: (2 - 0.5 creep)^2 in units of 0.25 m/s
    planted = moving.clone()
    planted[..., FeatureLayout.foot_contact] = 1.0
    target[..., FeatureLayout.foot_contact] = 0.0
    assert float(motion_loss_terms(planted, target, mask, weights, stats)["foot_stance"]) == pytest.approx(2.25, rel=1e-4)
    # a planted foot creeping slower than 0.125 m/s is not sliding
    creeping = planted.clone()
    creeping[..., FeatureLayout.root_lin_vel.start] = 0.005  # 0.1 m/s
    assert float(motion_loss_terms(creeping, target, mask, weights, stats)["foot_stance"]) == 0.0
    # the gradient moves the motion, never the contact labels
    pred = planted.clone().requires_grad_(True)
    motion_loss_terms(pred, target, mask, weights, stats)["foot_stance"].backward()
    assert float(pred.grad[..., FeatureLayout.foot_contact].abs().sum()) == 0.0
    assert float(pred.grad[..., FeatureLayout.root_lin_vel.start].abs().sum()) > 0.0
    # held off the root, only the joints can keep a planted foot still
    pred = planted.clone()
    pred[..., FeatureLayout.ric] = 0.05  # feet off the root's spot, so their channels steer the step
    pred.requires_grad_(True)
    legs_only = LossWeights(foot_stance=1.0, foot_stance_moves_root=False)
    motion_loss_terms(pred, target, mask, legs_only, stats)["foot_stance"].backward()
    assert float(pred.grad[..., :4].abs().sum()) == 0.0
    assert float(pred.grad[..., FeatureLayout.ric].abs().sum()) > 0.0
    with pytest.raises(InvalidInputError, match="foot_stance_moves_root"):
        LossWeights(foot_stance_moves_root=1)
    assert LossWeights.from_dict({"foot_stance_moves_root": False}).foot_stance_moves_root is False
    # gated to predictions made from little noise
    gated = LossWeights(foot_stance=1.0, foot_stance_below_t=300)
    assert float(motion_loss_terms(planted, target, mask, gated, stats, torch.tensor([600]))["foot_stance"]) == 0.0
    assert float(motion_loss_terms(planted, target, mask, gated, stats, torch.tensor([100]))["foot_stance"]) == pytest.approx(2.25, rel=1e-4)
    with pytest.raises(InvalidInputError, match="foot_stance_below_t"):
        LossWeights(foot_stance_below_t=1001)
    with pytest.raises(InvalidInputError, match="feature statistics"):
        motion_loss_terms(planted, target, mask, weights)


def test_pace_holds_a_clips_travel_but_not_its_frame_by_frame_surge():
    """pace scores the clip's mean root velocity: a root that travels as far with a surging
    stride costs nothing, a slower one does, in units of 0.25 m/s; only the root's travel
    channels receive its gradient."""
    from amd_core.diffusion.losses import FeatureStatistics, LossWeights, motion_loss_terms
    from amd_core.features import FeatureLayout

    stats = FeatureStatistics(torch.zeros(263), torch.ones(263))
    forward = FeatureLayout.root_lin_vel.start + 1
    target = torch.zeros(1, 12, 263)
    target[..., forward] = 0.05  # 1 m/s
    mask = torch.ones(1, 12, dtype=torch.bool)
    weights = LossWeights(pace=1.0)
    surging = target.clone()
    surging[0, ::2, forward], surging[0, 1::2, forward] = 0.08, 0.02  # the same travel, uneven per frame
    assert float(motion_loss_terms(surging, target, mask, weights, stats)["pace"]) == pytest.approx(0.0, abs=1e-9)
    slower = target.clone()
    slower[..., forward] = 0.025  # 0.5 m/s: 2 units of 0.25 m/s short
    assert float(motion_loss_terms(slower, target, mask, weights, stats)["pace"]) == pytest.approx(4.0, rel=1e-4)
    # padded frames do not count toward the clip's travel
    padded = mask.clone()
    padded[0, 6:] = False
    late = target.clone()
    late[0, 6:, forward] = 0.0
    assert float(motion_loss_terms(late, target, padded, weights, stats)["pace"]) == pytest.approx(0.0, abs=1e-9)
    pred = slower.clone().requires_grad_(True)
    motion_loss_terms(pred, target, mask, weights, stats)["pace"].backward()
    touched = pred.grad.abs().sum(dim=(0, 1)).nonzero().flatten().tolist()
    assert set(touched) <= set(range(FeatureLayout.root_lin_vel.start, FeatureLayout.root_lin_vel.stop))
    with pytest.raises(InvalidInputError, match="pace"):
        motion_loss_terms(slower, target, mask, weights)


def test_pace_per_window_sees_a_walk_that_stands_half_the_clip():
    """Windowed pace: half the clip at twice the speed, half standing, matches the clip's mean
    (clip pace 0) but not each second's; a surge within a window still costs nothing."""
    from amd_core.diffusion.losses import FeatureStatistics, LossWeights, motion_loss_terms
    from amd_core.features import FeatureLayout

    stats = FeatureStatistics(torch.zeros(263), torch.ones(263))
    forward = FeatureLayout.root_lin_vel.start + 1
    target = torch.zeros(1, 40, 263)
    target[..., forward] = 0.05  # 1 m/s throughout
    mask = torch.ones(1, 40, dtype=torch.bool)
    halves = target.clone()
    halves[0, :20, forward], halves[0, 20:, forward] = 0.1, 0.0
    clip, windowed = LossWeights(pace=1.0), LossWeights(pace=1.0, pace_window=20)
    assert float(motion_loss_terms(halves, target, mask, clip, stats)["pace"]) == pytest.approx(0.0, abs=1e-9)
    # each window 4 units of 0.25 m/s off: 16
    assert float(motion_loss_terms(halves, target, mask, windowed, stats)["pace"]) == pytest.approx(16.0, rel=1e-4)
    surging = target.clone()
    surging[0, ::2, forward], surging[0, 1::2, forward] = 0.08, 0.02
    assert float(motion_loss_terms(surging, target, mask, windowed, stats)["pace"]) == pytest.approx(0.0, abs=1e-9)
    with pytest.raises(InvalidInputError, match="pace_window"):
        LossWeights(pace_window=-1)


def test_foot_slide_measures_the_feet_the_decoder_draws():
    """The loss decodes only the feet, row pair by row pair: the same steps as decoding the whole motion."""
    from amd_core.diffusion.losses import FeatureStatistics, _decoded_foot_steps
    from amd_core.features import features_to_joints
    from amd_core.skeleton import FOOT_JOINTS

    rng = np.random.default_rng(3)
    rows = torch.from_numpy(rng.normal(0, 0.05, (2, 30, 263))).float()
    rows[..., 0] = torch.linspace(-0.2, 0.3, 30)  # turning, so the facing frames differ row to row
    stats = FeatureStatistics(torch.zeros(263), torch.ones(263))
    feet = features_to_joints(rows.double())[..., list(FOOT_JOINTS), :][..., [0, 2]]
    speed = torch.linalg.norm(feet[:, 1:] - feet[:, :-1], dim=-1) * 20 / 0.25
    steps = torch.linalg.norm(_decoded_foot_steps(rows, stats), dim=-1)
    torch.testing.assert_close(steps.double(), speed, rtol=1e-4, atol=1e-4)


def test_sampling_refuses_bad_requests(model, cond):
    with pytest.raises(InvalidInputError, match="unknown sampler"):
        sample(model, cond, 24, sampler="euler")
    with pytest.raises(InvalidInputError, match="frames=30"):
        sample(model, cond, 30)
    with pytest.raises(InvalidInputError, match="Inpaint needs values"):
        sample(model, cond, 24, inpaint=Inpaint(torch.ones(2, 24, dtype=torch.bool), torch.zeros(2, 20, 263)))
    model.train()
    with pytest.raises(InvalidInputError, match="model.eval"):
        sample(model, cond, 24)


def test_foot_skate_scores_a_planted_foot_that_drifts():
    from amd_core.diffusion.losses import FeatureStatistics, LossWeights, motion_loss_terms
    from amd_core.features import FeatureLayout

    stats = FeatureStatistics(torch.zeros(263), torch.full((263,), 0.5))
    target = torch.zeros(1, 10, 263)
    target[..., FeatureLayout.foot_contact] = 2.0  # 1.0 once denormalised: every foot planted
    still, sliding = torch.zeros_like(target), torch.zeros_like(target)
    left_ankle_x = FeatureLayout.local_vel.start + 3 * 7
    sliding[..., left_ankle_x] = 1.0  # 0.5 m per frame: a planted ankle sliding along x
    mask = torch.ones(1, 10, dtype=torch.bool)
    weights = LossWeights(foot_skate=1.0)
    assert float(motion_loss_terms(still, target, mask, weights, stats)["foot_skate"]) == 0.0
    slid = motion_loss_terms(sliding, target, mask, weights, stats)
    assert float(slid["foot_skate"]) == pytest.approx(0.25)  # (1 std)^2 on one of four feet
    # a foot in the air may move: no contact, no penalty
    target[..., FeatureLayout.foot_contact] = 0.0
    assert float(motion_loss_terms(sliding, target, mask, weights, stats)["foot_skate"]) == 0.0
    with pytest.raises(InvalidInputError, match="statistics"):
        motion_loss_terms(sliding, target, mask, weights)


def test_preserve_holds_the_student_to_the_teacher_not_to_the_data(model, cond):
    """A student identical to its teacher reads zero however far both are from the data; a changed one does not."""
    schedule = GaussianSchedule()
    x0 = torch.randn(2, 24, 263, generator=_gen(3))
    teacher = AmdDenoiser(TINY).eval()
    teacher.load_state_dict(model.state_dict())
    student = model.train()
    weights = LossWeights(preserve=1.0)
    same = training_losses(student, schedule, x0, cond, weights, _gen(4), teacher=teacher)
    assert float(same["preserve"]) < 1e-10 and float(same["positions"]) > 0.1
    with torch.no_grad():
        student.motion_out.bias.add_(0.05)  # the output projection: every channel moves
    moved = training_losses(student, schedule, x0, cond, weights, _gen(4), teacher=teacher)
    assert float(moved["preserve"]) > 1e-4
    moved["total"].backward()
    assert student.motion_out.weight.grad is not None and teacher.motion_out.weight.grad is None
    with pytest.raises(InvalidInputError, match="teacher"):
        training_losses(student, schedule, x0, cond, weights, _gen(4))


def test_the_teacher_sees_the_students_text_mask():
    """Rows whose text the student's random mask dropped are dropped for the teacher too."""
    config = dataclasses.replace(TINY, text_mask_prob=0.5)
    torch.manual_seed(0)
    student = AmdDenoiser(config).train()
    teacher = AmdDenoiser(config).eval()
    teacher.load_state_dict(student.state_dict())
    g = _gen(9)
    cond = DenoiserCondition.create(torch.randn(8, TEXT_DIM, generator=g), 24)
    x0 = torch.randn(8, 24, 263, generator=g)
    terms = training_losses(student, GaussianSchedule(), x0, cond, LossWeights(preserve=1.0), _gen(5), teacher=teacher)
    assert float(terms["preserve"]) < 1e-10
    # The mask did drop rows: the same inputs with every text kept predict otherwise.
    t = torch.full((8,), 300)
    x_t = GaussianSchedule().q_sample(x0, t, torch.randn(x0.shape, generator=_gen(6)))
    with torch.no_grad():
        masked, kept = student(x_t, t, cond, generator=_gen(5)), teacher(x_t, t, cond)
    assert not torch.allclose(masked, kept)
