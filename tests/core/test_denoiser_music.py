"""Music in the AMD denoiser: frame-aligned, optional, dropped cleanly, and harmless to text models."""

from __future__ import annotations

import dataclasses

import pytest
import torch

from amd_core.errors import InvalidInputError
from amd_core.model import AmdDenoiser, DenoiserCondition, DenoiserConfig

TEXT_DIM = 16
MUSIC_DIM = 438
TEXT_ONLY = DenoiserConfig(text_dim=TEXT_DIM, latent_dim=32, num_layers=2, num_heads=4, ff_dim=64,
                           dropout=0.0, max_past_frames=12)
WITH_MUSIC = dataclasses.replace(TEXT_ONLY, music_dim=MUSIC_DIM)


def _music_model(seed: int = 0, trained_music: bool = True) -> AmdDenoiser:
    torch.manual_seed(seed)
    model = AmdDenoiser(WITH_MUSIC).eval()
    if trained_music:  # a fresh music layer is zero; give it weights as training would
        g = torch.Generator().manual_seed(seed + 1)
        with torch.no_grad():
            model.music_in.weight.copy_(torch.randn(model.music_in.weight.shape, generator=g) * 0.05)
    return model


def _inputs(batch: int = 2, frames: int = 24, past: int = 8, seed: int = 0):
    g = torch.Generator().manual_seed(seed)
    return dict(
        x_t=torch.randn(batch, frames, 263, generator=g),
        t=torch.randint(0, 1000, (batch,), generator=g),
        text=torch.randn(batch, TEXT_DIM, generator=g),
        prev_text=torch.randn(batch, TEXT_DIM, generator=g),
        prev_motion=torch.randn(batch, past, 263, generator=g),
        music=torch.randn(batch, frames, MUSIC_DIM, generator=g),
    )


def _x0(model, inp, **cond_args):
    cond = DenoiserCondition.create(inp["text"], inp["x_t"].shape[1], prev_text=inp["prev_text"],
                                    prev_motion=inp["prev_motion"], **cond_args)
    with torch.no_grad():
        return model(inp["x_t"], inp["t"], cond)


def test_text_only_config_has_no_music_layer_and_old_configs_load():
    assert "music_in.weight" not in AmdDenoiser(TEXT_ONLY).state_dict()
    old = {k: v for k, v in TEXT_ONLY.to_dict().items() if not k.startswith("music")}
    assert DenoiserConfig.from_dict(old) == TEXT_ONLY
    with pytest.raises(InvalidInputError, match="music_dim"):
        DenoiserConfig(music_dim=-1)


def test_music_dropped_equals_the_same_model_without_music():
    music_model = _music_model()
    text_model = AmdDenoiser(TEXT_ONLY).eval()
    text_model.load_state_dict({k: v for k, v in music_model.state_dict().items()
                                if not k.startswith("music_")})
    inp = _inputs()
    reference = _x0(text_model, inp)
    no_music = _x0(music_model, inp)
    hidden = _x0(music_model, inp, music=inp["music"], has_music=torch.zeros(2, dtype=torch.bool))
    torch.testing.assert_close(no_music, reference)
    torch.testing.assert_close(hidden, reference)


def test_a_fresh_music_layer_leaves_a_fine_tuned_text_model_unchanged():
    model = _music_model(trained_music=False)
    inp = _inputs()
    torch.testing.assert_close(_x0(model, inp, music=inp["music"]), _x0(model, inp))


def test_music_changes_the_output_and_each_row_follows_its_own_music():
    model = _music_model()
    inp = _inputs()
    with_music = _x0(model, inp, music=inp["music"])
    assert (with_music - _x0(model, inp)).abs().mean() > 1e-3
    other = inp["music"].clone()
    other[1] = torch.randn(other[1].shape, generator=torch.Generator().manual_seed(9))
    changed = _x0(model, inp, music=other)
    torch.testing.assert_close(changed[0], with_music[0])
    assert (changed[1] - with_music[1]).abs().mean() > 1e-3


def test_unconditional_rows_ignore_the_music():
    model = _music_model()
    inp = _inputs()
    cond = DenoiserCondition.create(inp["text"], 24, prev_text=inp["prev_text"], prev_motion=inp["prev_motion"],
                                    music=inp["music"])
    silent = DenoiserCondition.create(inp["text"], 24, prev_text=inp["prev_text"], prev_motion=inp["prev_motion"])
    with torch.no_grad():
        a = model(inp["x_t"], inp["t"], cond.unconditional())
        b = model(inp["x_t"], inp["t"], silent.unconditional())
    torch.testing.assert_close(a, b)


def test_music_only_rows_ignore_their_text():
    model = _music_model()
    inp = _inputs()
    no_text = torch.zeros(2, dtype=torch.bool)
    a = _x0(model, inp, music=inp["music"], has_text=no_text)
    inp_other = dict(inp, text=torch.randn(2, TEXT_DIM, generator=torch.Generator().manual_seed(5)))
    b = _x0(model, inp_other, music=inp["music"], has_text=no_text)
    torch.testing.assert_close(a, b)
    assert (a - _x0(model, inp, music=inp["music"])).abs().mean() > 1e-4


def test_music_is_frame_aligned_with_the_motion():
    """Music changed only at late frames changes early frames less than late ones, and padding holds."""
    model = _music_model()
    inp = _inputs(batch=1, frames=40)
    base = _x0(model, inp, music=inp["music"])
    late = inp["music"].clone()
    late[:, 30:] += 3.0
    moved = _x0(model, inp, music=late)
    diff = (moved - base).abs().mean(dim=-1)[0]
    assert diff[30:].mean() > 2 * diff[:20].mean()


def test_padding_still_holds_with_music():
    model = _music_model()
    inp = _inputs(batch=2, frames=30)
    lengths = torch.tensor([30, 18])
    cond = DenoiserCondition.create(inp["text"], 30, lengths=lengths, music=inp["music"])
    with torch.no_grad():
        x0 = model(inp["x_t"], inp["t"], cond)
    assert torch.all(x0[1, 18:] == 0)
    # what lies under the padding (motion or music) never reaches the valid frames
    x_t, music = inp["x_t"].clone(), inp["music"].clone()
    x_t[1, 18:] = 5.0
    music[1, 18:] = -7.0
    cond2 = DenoiserCondition.create(inp["text"], 30, lengths=lengths, music=music)
    with torch.no_grad():
        x0_2 = model(x_t, inp["t"], cond2)
    torch.testing.assert_close(x0_2[1, :18], x0[1, :18])


def test_context_is_encoded_once_with_the_music():
    model = _music_model()
    inp = _inputs()
    cond = DenoiserCondition.create(inp["text"], 24, music=inp["music"])
    with torch.no_grad():
        context = model.encode_context(cond)
        a = model.denoise(inp["x_t"], inp["t"], context)
        b = model(inp["x_t"], inp["t"], cond)
    torch.testing.assert_close(a, b)


def test_conditions_with_and_without_music_batch_together():
    inp = _inputs()
    with_music = DenoiserCondition.create(inp["text"], 24, music=inp["music"])
    without = DenoiserCondition.create(inp["text"], 24)
    both = DenoiserCondition.cat([with_music, without])
    assert both.music.shape == (4, 24, MUSIC_DIM)
    assert both.has_music.tolist() == [True, True, False, False]
    both.validate(WITH_MUSIC)


def test_bad_music_input_says_what_is_wrong():
    inp = _inputs()
    with pytest.raises(InvalidInputError, match="trained without music"):
        DenoiserCondition.create(inp["text"], 24, music=inp["music"]).validate(TEXT_ONLY)
    with pytest.raises(InvalidInputError, match="music has shape"):
        DenoiserCondition.create(inp["text"], 24, music=inp["music"][:, :20]).validate(WITH_MUSIC)
    bad = inp["music"].clone()
    bad[0, 3, 7] = float("nan")
    with pytest.raises(InvalidInputError, match="music contains NaN"):
        DenoiserCondition.create(inp["text"], 24, music=bad).validate(WITH_MUSIC)
