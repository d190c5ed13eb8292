"""Checkpoints: round trip, verification on load (hash, names, shapes, NaN, version), search."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file, save_file

from amd_core.checkpoint import (
    CONFIG_FILE,
    MODELS_ENV,
    WEIGHTS_FILE,
    content_hash,
    create_untrained_checkpoint,
    find_checkpoint,
    list_checkpoints,
    load_checkpoint,
    save_checkpoint,
)
from amd_core.checkpoint.files import sha256_of
from amd_core.duration import DurationPredictor, DurationPredictorConfig
from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.model import AmdDenoiser, DenoiserCondition, DenoiserConfig
from amd_core.normalizer import Normalizer

# A narrow model of the real architecture keeps each test fast.
TINY = dict(latent_dim=64, num_layers=2, num_heads=2, ff_dim=128)


pytestmark = pytest.mark.usefixtures("one_torch_thread")


@pytest.fixture(autouse=True)
def isolated_user_models(tmp_path, monkeypatch):
    """Point the user model folder at an empty folder, never at the real one."""
    folder = tmp_path / "user-models"
    monkeypatch.setenv(MODELS_ENV, str(folder))
    return folder


def tiny_modules(seed: int = 0):
    torch.manual_seed(seed)
    denoiser = AmdDenoiser(DenoiserConfig.preset("default_small", **TINY))
    duration = DurationPredictor(DurationPredictorConfig(input_dim=384))
    return denoiser.eval(), duration.eval()


def statistics(seed: int = 0) -> Normalizer:
    rng = np.random.default_rng(seed)
    return Normalizer(rng.normal(size=263).astype(np.float32), rng.uniform(0.1, 2.0, 263).astype(np.float32))


def save_tiny(folder: Path, seed: int = 0, **options):
    denoiser, duration = tiny_modules(seed)
    save_checkpoint(folder, denoiser=denoiser, duration_predictor=duration, normalizer=statistics(seed),
                    text_encoder="minilm", data_id="bandai-v1", licence="CC BY-NC 4.0", step=1234,
                    metrics={"val_loss": 0.25}, **options)
    return denoiser, duration


def denoise(denoiser, seed: int = 1) -> torch.Tensor:
    g = torch.Generator().manual_seed(seed)
    text = torch.randn(2, 384, generator=g)
    cond = DenoiserCondition.create(text, frames=30, prev_text=torch.randn(2, 384, generator=g),
                                    prev_motion=torch.randn(2, 40, 263, generator=g))
    x_t = torch.randn(2, 30, 263, generator=g)
    with torch.no_grad():
        return denoiser(x_t, torch.tensor([10, 900]), cond)


def rewrite_config(folder: Path, change) -> None:
    data = json.loads((folder / CONFIG_FILE).read_text())
    change(data)
    (folder / CONFIG_FILE).write_text(json.dumps(data))


def replace_weights(folder: Path, change) -> None:
    """Change the tensors and record the new file's hash, as a consistent but different save."""
    tensors = load_file(str(folder / WEIGHTS_FILE))
    change(tensors)
    save_file(tensors, str(folder / WEIGHTS_FILE))
    rewrite_config(folder, lambda d: d["files"][WEIGHTS_FILE].update(sha256=sha256_of(folder / WEIGHTS_FILE)))


# -- round trip -------------------------------------------------------------------------------


def test_round_trip_gives_identical_outputs(tmp_path):
    denoiser, duration = save_tiny(tmp_path / "model")
    loaded = load_checkpoint(tmp_path / "model", load_text_encoder=False)
    assert torch.equal(denoise(loaded.denoiser), denoise(denoiser))
    assert loaded.model is loaded.denoiser
    embedding = torch.randn(384, generator=torch.Generator().manual_seed(5))
    a, b = loaded.duration_predictor.predict(embedding), duration.predict(embedding)
    assert a.frames == b.frames and np.array_equal(a.probabilities, b.probabilities)
    assert np.array_equal(loaded.normalizer.mean, statistics().mean)
    assert np.array_equal(loaded.normalizer.std, statistics().std)
    assert not loaded.denoiser.training and not loaded.duration_predictor.training


def test_config_records_what_the_model_card_needs(tmp_path):
    save_tiny(tmp_path / "model")
    config = json.loads((tmp_path / "model" / CONFIG_FILE).read_text())
    assert config["format_version"] == 1
    assert config["denoiser"]["latent_dim"] == 64
    assert config["text_encoder"] == {"id": "minilm"}
    assert (config["fps"], config["max_frames"], config["step"]) == (20, 196, 1234)
    assert config["data"] == {"id": "bandai-v1", "licence": "CC BY-NC 4.0"}
    assert config["metrics"] == {"val_loss": 0.25}
    assert config["diffusion"]["num_timesteps"] == 1000
    assert len(config["normalizer"]["mean"]) == 263
    assert config["files"][WEIGHTS_FILE]["sha256"] == sha256_of(tmp_path / "model" / WEIGHTS_FILE)
    # Nothing that could hold a pickle: two files, tensors by name only.
    assert sorted(p.name for p in (tmp_path / "model").iterdir()) == [CONFIG_FILE, WEIGHTS_FILE]
    names = load_file(str(tmp_path / "model" / WEIGHTS_FILE)).keys()
    assert all(n.startswith(("denoiser.", "duration.")) for n in names)


def test_content_hash_identifies_the_weights(tmp_path):
    save_tiny(tmp_path / "a", seed=0)
    save_tiny(tmp_path / "b", seed=0)
    save_tiny(tmp_path / "c", seed=1)
    hashes = [load_checkpoint(tmp_path / n, load_text_encoder=False).content_hash for n in "abc"]
    assert hashes[0] == hashes[1] != hashes[2]
    assert content_hash(load_checkpoint(tmp_path / "a", load_text_encoder=False).config) == hashes[0]


def test_untrained_checkpoint_has_the_real_architecture_and_loads_with_its_encoder(tmp_path):
    create_untrained_checkpoint(tmp_path / "fresh", "default_small", "minilm", seed=7)
    loaded = load_checkpoint(tmp_path / "fresh")
    assert loaded.denoiser.config == DenoiserConfig.preset("default_small")
    assert loaded.text_encoder.id == "minilm" and loaded.text_encoder.dim == 384
    assert loaded.config.data_id == "untrained" and loaded.config.step == 0
    embedding = loaded.text_encoder.encode(["a person walks"]).embeddings
    cond = DenoiserCondition.create(embedding, frames=40)
    with torch.no_grad():
        x0 = loaded.denoiser(torch.randn(1, 40, 263), torch.tensor([500]), cond)
    assert x0.shape == (1, 40, 263) and torch.isfinite(x0).all()
    assert 40 <= loaded.duration_predictor.predict(embedding[0]).frames <= 196
    # Same seed, same weights; and the caller's random stream is untouched.
    state = torch.random.get_rng_state()
    create_untrained_checkpoint(tmp_path / "again", "default_small", "minilm", seed=7)
    assert torch.equal(torch.random.get_rng_state(), state)
    assert sha256_of(tmp_path / "again" / WEIGHTS_FILE) == sha256_of(tmp_path / "fresh" / WEIGHTS_FILE)


def test_untrained_checkpoint_for_clip_takes_512_d_text(tmp_path):
    config = create_untrained_checkpoint(tmp_path / "clip", "default_small", {"id": "clip"}, **TINY)
    assert config.denoiser["text_dim"] == 512
    assert config.duration_predictor["input_dim"] == 512
    assert config.text_encoder == {"id": "clip"}


def test_a_given_text_encoder_must_match_the_checkpoint(tmp_path):
    from amd_core.text import make_text_encoder

    save_tiny(tmp_path / "model")
    encoder = make_text_encoder("minilm")
    loaded = load_checkpoint(tmp_path / "model", text_encoder=encoder)
    assert loaded.text_encoder is encoder
    rewrite_config(tmp_path / "model", lambda d: d.update(text_encoder={"id": "clip"}))
    with pytest.raises(CheckpointError, match="clip text encoder, not minilm"):
        load_checkpoint(tmp_path / "model", text_encoder=encoder)


def test_saving_refuses_a_denoiser_sized_for_another_encoder(tmp_path):
    denoiser, duration = tiny_modules()
    with pytest.raises(InvalidInputError, match="text_dim=512"):
        save_checkpoint(tmp_path / "x", denoiser=denoiser, normalizer=statistics(), text_encoder={"id": "clip"})


# -- verification -----------------------------------------------------------------------------


def test_tampered_weights_fail_the_hash_check(tmp_path):
    save_tiny(tmp_path / "model")
    path = tmp_path / "model" / WEIGHTS_FILE
    data = bytearray(path.read_bytes())
    data[-1] ^= 0xFF
    path.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match=r"model\.safetensors: its sha256 .* changed or damaged"):
        load_checkpoint(tmp_path / "model", load_text_encoder=False)


def test_weights_of_another_architecture_are_refused_with_the_shapes(tmp_path):
    save_tiny(tmp_path / "model")
    rewrite_config(tmp_path / "model", lambda d: d["denoiser"].update(ff_dim=256))
    with pytest.raises(CheckpointError) as error:
        load_checkpoint(tmp_path / "model", load_text_encoder=False)
    message = str(error.value)
    assert "does not match the architecture" in message
    assert "wrong shape" in message and "(128, 64), expected (256, 64)" in message


def test_missing_and_unexpected_tensors_are_named(tmp_path):
    save_tiny(tmp_path / "model")
    replace_weights(tmp_path / "model", lambda t: t.update({"denoiser.extra": torch.zeros(2)}) or
                    t.pop("duration.net.0.weight"))
    with pytest.raises(CheckpointError, match=r"1 tensors are missing \(duration\.net\.0\.weight\).*"
                                              r"1 tensors are unexpected \(denoiser\.extra\)"):
        load_checkpoint(tmp_path / "model", load_text_encoder=False)


def test_nan_weights_are_refused(tmp_path):
    save_tiny(tmp_path / "model")
    replace_weights(tmp_path / "model", lambda t: t["denoiser.motion_out.weight"].fill_(float("nan")))
    with pytest.raises(CheckpointError, match="NaN.*denoiser.motion_out.weight"):
        load_checkpoint(tmp_path / "model", load_text_encoder=False)


def test_a_newer_format_asks_for_an_update(tmp_path):
    save_tiny(tmp_path / "model")
    rewrite_config(tmp_path / "model", lambda d: d.update(format_version=2))
    with pytest.raises(CheckpointError, match="newer than this AMD Studio reads .* update AMD Studio"):
        load_checkpoint(tmp_path / "model", load_text_encoder=False)


def test_broken_config_names_the_file_and_line(tmp_path):
    save_tiny(tmp_path / "model")
    (tmp_path / "model" / CONFIG_FILE).write_text('{\n  "format": "amd-studio-checkpoint",\n  oops\n}')
    with pytest.raises(CheckpointError, match=r"config\.json, line 3: not valid JSON"):
        load_checkpoint(tmp_path / "model", load_text_encoder=False)
    rewrite_target = tmp_path / "model2"
    save_tiny(rewrite_target)
    rewrite_config(rewrite_target, lambda d: d.pop("normalizer"))
    with pytest.raises(CheckpointError, match="'normalizer' is missing"):
        load_checkpoint(rewrite_target, load_text_encoder=False)


def test_missing_weights_file_is_reported(tmp_path):
    save_tiny(tmp_path / "model")
    (tmp_path / "model" / WEIGHTS_FILE).unlink()
    with pytest.raises(CheckpointError, match="model.safetensors: missing"):
        load_checkpoint(tmp_path / "model", load_text_encoder=False)


# -- search -----------------------------------------------------------------------------------


def test_missing_name_lists_where_it_searched(isolated_user_models):
    save_tiny(isolated_user_models / "mine")
    with pytest.raises(CheckpointError) as error:
        find_checkpoint("no-such-model")
    message = str(error.value)
    repo_models = Path(__file__).resolve().parents[2] / "amd_core" / "assets" / "models"
    assert str(repo_models / "no-such-model") in message
    assert str(isolated_user_models / "no-such-model") in message
    assert "mine" in message and MODELS_ENV in message


def test_checkpoints_are_found_by_name_in_the_user_folder(isolated_user_models):
    save_tiny(isolated_user_models / "mine")
    assert find_checkpoint("mine") == isolated_user_models / "mine"
    listed = {info.name: info for info in list_checkpoints()}
    assert listed["mine"].source == "user" and listed["mine"].path == isolated_user_models / "mine"
    loaded = load_checkpoint("mine", load_text_encoder=False)
    assert loaded.name == "mine" and loaded.config.step == 1234


def test_a_path_that_is_no_checkpoint_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(CheckpointError, match="not a checkpoint folder"):
        find_checkpoint(tmp_path / "empty")


def test_relative_paths_load_and_bare_names_search_only_the_model_folders(tmp_path, monkeypatch):
    save_tiny(tmp_path / "here")
    monkeypatch.chdir(tmp_path)
    assert find_checkpoint("./here") == Path("./here")
    with pytest.raises(CheckpointError, match=r"no checkpoint named 'here'.*\./my-model"):
        find_checkpoint("here")


def test_a_checkpoint_carries_its_training_captions_and_flags_far_prompts(tmp_path):
    from amd_core.checkpoint import create_untrained_checkpoint, load_checkpoint, save_checkpoint
    from amd_core.text import make_text_encoder
    from amd_core.text.familiarity import CAPTIONS_FILE, CaptionIndex

    encoder = make_text_encoder("minilm")
    captions = ["a person walks forward", "someone waves the left hand", "a person bows politely",
                "a person runs forward", "someone raises both hands"]
    index = CaptionIndex.build(captions, encoder.encode(captions).embeddings.numpy())
    create_untrained_checkpoint(tmp_path / "u", "default_small", latent_dim=64, num_layers=2, num_heads=4, ff_dim=128)
    base = load_checkpoint(tmp_path / "u", load_text_encoder=False)
    save_checkpoint(tmp_path / "c", denoiser=base.denoiser, normalizer=base.normalizer, text_encoder="minilm",
                    caption_index=index, diffusion={"guidance_mode": "keep_past"})
    loaded = load_checkpoint(tmp_path / "c")
    assert loaded.config.diffusion["guidance_mode"] == "keep_past" and loaded.config.diffusion["num_timesteps"] == 1000
    near = loaded.caption_index.nearest(encoder.encode(["somebody lifts the left arm and waves it"]).embeddings[0],
                                        "somebody lifts the left arm and waves it")
    assert near.nearest[0][0] == "someone waves the left hand" and near.familiar and near.warning() is None
    far = loaded.caption_index.nearest(encoder.encode(["plays the violin"]).embeddings[0], "plays the violin")
    assert not far.familiar and "far from anything" in far.warning()
    from amd_core.generation.generator import Generator

    generator = Generator.from_checkpoint(loaded)
    assert generator.guidance_mode == "keep_past"  # the checkpoint's own sampling default
    assert not generator.familiarity("plays the violin").familiar
    assert generator.familiarity("a person jogs ahead").nearest[0][0] == "a person runs forward"
    # the index is covered by the checkpoint's hashes: a changed file is refused
    (tmp_path / "c" / CAPTIONS_FILE).write_bytes(b"tampered")
    with pytest.raises(Exception, match="hash|sha256|changed|modified"):
        load_checkpoint(tmp_path / "c")
