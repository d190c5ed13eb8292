"""The AMD denoiser: its config, its shapes, and what each part of the condition does."""

from __future__ import annotations

import json

import pytest
import torch

from amd_core.errors import InvalidInputError
from amd_core.model import PRESETS, AmdDenoiser, DenoiserCondition, DenoiserConfig

TEXT_DIM = 16
TINY = DenoiserConfig(text_dim=TEXT_DIM, latent_dim=32, num_layers=2, num_heads=4, ff_dim=64,
                      dropout=0.0, max_past_frames=12)


@pytest.fixture()
def model() -> AmdDenoiser:
    torch.manual_seed(0)
    return AmdDenoiser(TINY).eval()


def _inputs(batch: int = 2, frames: int = 20, past: int = 8, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    return dict(
        x_t=torch.randn(batch, frames, 263, generator=g),
        t=torch.randint(0, 1000, (batch,), generator=g),
        text=torch.randn(batch, TEXT_DIM, generator=g),
        prev_text=torch.randn(batch, TEXT_DIM, generator=g),
        prev_motion=torch.randn(batch, past, 263, generator=g),
    )


def _run(model, x_t, t, cond):
    with torch.no_grad():
        return model(x_t, t, cond)


# --- config -------------------------------------------------------------------------------

def test_presets_have_the_documented_sizes():
    assert (PRESETS["paper"].latent_dim, PRESETS["paper"].num_layers) == (512, 6)
    assert (PRESETS["mdm_reference"].latent_dim, PRESETS["mdm_reference"].num_layers,
            PRESETS["mdm_reference"].num_heads) == (512, 8, 4)
    small = DenoiserConfig.preset("default_small")
    assert small.latent_dim * small.num_layers < 512 * 6
    assert small.max_frames == 196 and small.feature_dim == 263
    assert DenoiserConfig.preset("paper", text_dim=512).text_dim == 512


def test_config_round_trips_through_json():
    cfg = DenoiserConfig.preset("paper", text_dim=512, dropout=0.2)
    assert DenoiserConfig.from_dict(json.loads(json.dumps(cfg.to_dict()))) == cfg


@pytest.mark.parametrize("bad, words", [
    (dict(latent_dim=512, num_heads=6), "does not divide"),
    (dict(dropout=1.5), "dropout"),
    (dict(activation="tanh"), "activation"),
    (dict(num_layers=0), "num_layers"),
])
def test_bad_config_is_rejected_with_the_reason(bad, words):
    with pytest.raises(InvalidInputError, match=words):
        DenoiserConfig(**bad)


def test_unknown_config_keys_are_named():
    with pytest.raises(InvalidInputError, match="latent_size"):
        DenoiserConfig.from_dict({"latent_size": 3})
    with pytest.raises(InvalidInputError, match="unknown denoiser preset"):
        DenoiserConfig.preset("huge")


# --- shapes and masks ----------------------------------------------------------------------

def test_output_has_the_shape_of_the_noisy_motion(model):
    inp = _inputs(batch=3, frames=25)
    cond = DenoiserCondition.create(inp["text"], 25, prev_text=inp["prev_text"],
                                    prev_motion=inp["prev_motion"])
    out = _run(model, inp["x_t"], inp["t"], cond)
    assert out.shape == (3, 25, 263) and torch.isfinite(out).all()


def test_padded_batch_gives_each_row_what_it_gets_alone(model):
    """Rows of 20 and 13 frames, pasts of 8 and 5 frames, batched with padding."""
    inp = _inputs(batch=2, frames=20, past=8)
    lengths, past_lengths = [20, 13], [8, 5]
    prev_mask = torch.arange(8)[None, :] >= torch.tensor([8 - p for p in past_lengths])[:, None]
    cond = DenoiserCondition.create(inp["text"], 20, lengths=lengths, prev_text=inp["prev_text"],
                                    prev_motion=inp["prev_motion"], prev_mask=prev_mask)
    batched = _run(model, inp["x_t"], inp["t"], cond)
    for row in range(2):
        f, p = lengths[row], past_lengths[row]
        alone = DenoiserCondition.create(inp["text"][row:row + 1], f,
                                         prev_text=inp["prev_text"][row:row + 1],
                                         prev_motion=inp["prev_motion"][row:row + 1, 8 - p:])
        single = _run(model, inp["x_t"][row:row + 1, :f], inp["t"][row:row + 1], alone)
        torch.testing.assert_close(batched[row, :f], single[0], atol=2e-5, rtol=1e-4)
    assert torch.all(batched[1, 13:] == 0), "padded frames get no output"


def test_padding_content_does_not_leak_into_valid_frames(model):
    inp = _inputs(batch=1, frames=20, past=8)
    prev_mask = torch.arange(8)[None, :] >= 3
    cond = DenoiserCondition.create(inp["text"], 20, lengths=[12], prev_text=inp["prev_text"],
                                    prev_motion=inp["prev_motion"], prev_mask=prev_mask)
    base = _run(model, inp["x_t"], inp["t"], cond)
    x_t = inp["x_t"].clone()
    x_t[:, 12:] = 100.0
    prev_motion = inp["prev_motion"].clone()
    prev_motion[:, :3] = -50.0
    cond2 = DenoiserCondition.create(inp["text"], 20, lengths=[12], prev_text=inp["prev_text"],
                                     prev_motion=prev_motion, prev_mask=prev_mask)
    torch.testing.assert_close(_run(model, x_t, inp["t"], cond2)[:, :12], base[:, :12])


def test_segment_length_is_part_of_the_condition(model):
    """The same 12 valid frames denoise differently when the segment is said to be longer."""
    inp = _inputs(batch=1, frames=12)
    short = DenoiserCondition.create(inp["text"], 12)
    x_t = torch.cat([inp["x_t"], torch.randn(1, 8, 263)], dim=1)
    padded = DenoiserCondition.create(inp["text"], 20, lengths=[12])
    torch.testing.assert_close(_run(model, x_t, inp["t"], padded)[:, :12],
                               _run(model, inp["x_t"], inp["t"], short), atol=2e-5, rtol=1e-4)
    said_longer = DenoiserCondition.create(inp["text"], 20, lengths=[16])
    diff = (_run(model, x_t, inp["t"], said_longer)[:, :12] - _run(model, inp["x_t"], inp["t"], short))
    assert diff.abs().max() > 1e-3


# --- what the condition does ------------------------------------------------------------------

def test_text_past_and_timestep_each_change_the_prediction(model):
    inp = _inputs()
    cond = DenoiserCondition.create(inp["text"], 20, prev_text=inp["prev_text"], prev_motion=inp["prev_motion"])
    base = _run(model, inp["x_t"], inp["t"], cond)
    variants = {
        "text": DenoiserCondition.create(inp["text"] + 1, 20, prev_text=inp["prev_text"],
                                         prev_motion=inp["prev_motion"]),
        "prev_text": DenoiserCondition.create(inp["text"], 20, prev_text=inp["prev_text"] + 1,
                                              prev_motion=inp["prev_motion"]),
        "prev_motion": DenoiserCondition.create(inp["text"], 20, prev_text=inp["prev_text"],
                                                prev_motion=inp["prev_motion"] + 1),
    }
    for name, other in variants.items():
        assert (_run(model, inp["x_t"], inp["t"], other) - base).abs().max() > 1e-3, name
    assert (_run(model, inp["x_t"], (inp["t"] + 300) % 1000, cond) - base).abs().max() > 1e-3


def test_first_segment_ignores_whatever_sits_in_the_past_fields(model):
    inp = _inputs()
    first = DenoiserCondition.create(inp["text"], 20, prev_text=inp["prev_text"],
                                     prev_motion=inp["prev_motion"], has_past=torch.tensor([False, False]))
    other = DenoiserCondition.create(inp["text"], 20, prev_text=-inp["prev_text"],
                                     prev_motion=inp["prev_motion"] * 3, has_past=torch.tensor([False, False]))
    no_past = DenoiserCondition.create(inp["text"], 20)
    a = _run(model, inp["x_t"], inp["t"], first)
    torch.testing.assert_close(a, _run(model, inp["x_t"], inp["t"], other))
    torch.testing.assert_close(a, _run(model, inp["x_t"], inp["t"], no_past), atol=2e-5, rtol=1e-4)


def test_unconditional_rows_ignore_text_and_past(model):
    inp = _inputs()
    cond = DenoiserCondition.create(inp["text"], 20, prev_text=inp["prev_text"], prev_motion=inp["prev_motion"])
    other = DenoiserCondition.create(inp["text"] * -2, 20, prev_text=inp["prev_text"] + 5,
                                     prev_motion=-inp["prev_motion"])
    u1 = _run(model, inp["x_t"], inp["t"], cond.unconditional())
    u2 = _run(model, inp["x_t"], inp["t"], other.unconditional())
    torch.testing.assert_close(u1, u2)
    assert (u1 - _run(model, inp["x_t"], inp["t"], cond)).abs().max() > 1e-3
    assert cond.unconditional().drop.all() and not cond.drop.any()


def test_random_text_mask_hides_the_text_of_about_its_share_of_rows_in_training_only():
    torch.manual_seed(0)
    model = AmdDenoiser(DenoiserConfig(**{**TINY.to_dict(), "text_mask_prob": 0.5})).train()
    inp = _inputs(batch=64)
    same = DenoiserCondition.create(inp["text"][:1].expand(64, -1), 20)
    other = DenoiserCondition.create(-inp["text"][:1].expand(64, -1), 20)
    x_t, t = inp["x_t"][:1].expand(64, -1, -1), inp["t"][:1].expand(64)
    with torch.no_grad():
        a = model(x_t, t, same, generator=torch.Generator().manual_seed(3))
        b = model(x_t, t, other, generator=torch.Generator().manual_seed(3))
    masked = (a - b).abs().amax(dim=(1, 2)) < 1e-6
    assert 16 <= int(masked.sum()) <= 48
    model.eval()
    assert (_run(model, x_t, t, same) - _run(model, x_t, t, other)).abs().amax(dim=(1, 2)).min() > 1e-4


def test_cached_context_gives_the_full_forward_at_every_timestep(model):
    inp = _inputs()
    cond = DenoiserCondition.create(inp["text"], 20, prev_text=inp["prev_text"], prev_motion=inp["prev_motion"])
    with torch.no_grad():
        context = model.encode_context(cond)
        for t in (torch.tensor([999, 0]), torch.tensor([500, 20])):
            torch.testing.assert_close(model.denoise(inp["x_t"], t, context), model(inp["x_t"], t, cond))


def test_model_trains_end_to_end_through_every_input():
    torch.manual_seed(0)
    model = AmdDenoiser(TINY).train()
    inp = _inputs()
    cond = DenoiserCondition.create(inp["text"], 20, prev_text=inp["prev_text"], prev_motion=inp["prev_motion"])
    model(inp["x_t"], inp["t"], cond).square().mean().backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or not p.grad.abs().sum() > 0]
    # null_text only gets a gradient on masked rows; every other parameter must learn.
    assert set(missing) <= {"null_text", "no_past_text"}, missing


# --- bad input --------------------------------------------------------------------------------

def test_wrong_text_width_says_which_field_and_what_was_expected(model):
    inp = _inputs()
    cond = DenoiserCondition.create(torch.randn(2, 512), 20)
    with pytest.raises(InvalidInputError, match=r"text has shape \(2, 512\), expected \(2, 16\)"):
        _run(model, inp["x_t"], inp["t"], cond)


def test_too_long_segment_and_past_are_refused(model):
    too_long = DenoiserCondition.create(torch.randn(1, TEXT_DIM), 197)
    with pytest.raises(InvalidInputError, match="max_frames=196"):
        _run(model, torch.randn(1, 197, 263), torch.tensor([5]), too_long)
    long_past = DenoiserCondition.create(torch.randn(1, TEXT_DIM), 10, prev_text=torch.randn(1, TEXT_DIM),
                                         prev_motion=torch.randn(1, 13, 263))
    with pytest.raises(InvalidInputError, match="at most 12"):
        _run(model, torch.randn(1, 10, 263), torch.tensor([5]), long_past)


def test_noisy_motion_must_match_the_condition(model):
    cond = DenoiserCondition.create(torch.randn(1, TEXT_DIM), 10)
    with pytest.raises(InvalidInputError, match="noisy motion has shape"):
        _run(model, torch.randn(1, 11, 263), torch.tensor([5]), cond)


def test_nan_in_the_past_is_reported(model):
    prev = torch.randn(1, 4, 263)
    prev[0, 2, 7] = float("nan")
    cond = DenoiserCondition.create(torch.randn(1, TEXT_DIM), 10, prev_text=torch.randn(1, TEXT_DIM), prev_motion=prev)
    with pytest.raises(InvalidInputError, match="prev_motion contains NaN"):
        _run(model, torch.randn(1, 10, 263), torch.tensor([5]), cond)
