"""A prompt in words of its own is conditioned on the training captions nearest to it, on its own side."""

from __future__ import annotations

import re

import numpy as np
import pytest
import torch

from amd_core.errors import InvalidInputError
from amd_core.text.familiarity import CaptionIndex
from amd_core.text.prompt_snap import sides_named, snap_prompt

CAPTIONS = ["a person waves the left hand", "a person waves the right hand", "a person walks forward"]


def toy_index() -> CaptionIndex:
    return CaptionIndex.build(CAPTIONS, np.eye(3, 8, dtype=np.float32))


def test_sides_are_whole_words():
    assert sides_named("Waves the LEFT hand") == (True, False)
    assert sides_named("turns right, then left") == (True, True)
    assert sides_named("a person walks upright") == (False, False)  # 'upright' names no side


def test_a_prompt_naming_the_left_is_pulled_toward_left_captions_even_when_nearer_a_right_one():
    near_the_right_caption = np.array([0.3, 0.9, 0.1, 0, 0, 0, 0, 0], dtype=np.float32)
    snapped = snap_prompt(near_the_right_caption, "she flutters her left hand", toy_index(), 1.0)
    assert [caption for caption, _ in snapped.toward] == ["a person waves the left hand"]
    unit = snapped.embedding / np.linalg.norm(snapped.embedding)
    np.testing.assert_allclose(unit, np.eye(3, 8)[0], atol=1e-6)
    # the embedding keeps the prompt's own length: only its direction moves
    assert np.linalg.norm(snapped.embedding) == pytest.approx(np.linalg.norm(near_the_right_caption), rel=1e-5)


def test_a_prompt_naming_no_side_is_pulled_toward_captions_naming_none():
    between = np.array([0.6, 0.6, 0.5, 0, 0, 0, 0, 0], dtype=np.float32)
    snapped = snap_prompt(between, "someone strides on", toy_index(), 1.0)
    assert [caption for caption, _ in snapped.toward] == ["a person walks forward"]


def test_where_no_caption_names_the_sides_every_caption_is_a_candidate():
    index = CaptionIndex.build(["a person walks forward", "a person bows"], np.eye(2, 8, dtype=np.float32))
    snapped = snap_prompt(np.array([0.2, 0.9, 0, 0, 0, 0, 0, 0], dtype=np.float32), "bows to the left", index, 1.0)
    assert snapped.toward[0][0] == "a person bows"
    assert sum(weight for _, weight in snapped.toward) == pytest.approx(1.0)


def test_strength_blends_between_the_prompt_and_its_captions():
    prompt = np.array([0.0, 0.0, 0.0, 1.0, 0, 0, 0, 0], dtype=np.float32)
    index = toy_index()
    as_written = snap_prompt(prompt, "walks", index, 0.0).embedding
    np.testing.assert_allclose(as_written, prompt, atol=1e-6)
    half = snap_prompt(prompt, "walks", index, 0.5).embedding
    assert half[2] > 0.5 and half[3] > 0.5  # on the way from the prompt to 'a person walks forward'
    with pytest.raises(InvalidInputError, match="0..1"):
        snap_prompt(prompt, "walks", index, 1.5)
    with pytest.raises(InvalidInputError, match="own text encoder"):
        snap_prompt(np.ones(5, dtype=np.float32), "walks", index, 1.0)


def test_the_generator_conditions_on_the_snapped_prompt_and_reports_the_captions(tmp_path):
    from amd_core.checkpoint import create_untrained_checkpoint, load_checkpoint
    from amd_core.generation.generator import Generator

    torch.set_num_threads(1)
    create_untrained_checkpoint(tmp_path / "untrained", "default_small", latent_dim=64, num_layers=1, ff_dim=128)
    checkpoint = load_checkpoint(tmp_path / "untrained")
    plain = Generator.from_checkpoint(checkpoint)
    raw = plain.embed(CAPTIONS).float().cpu().numpy()
    index = CaptionIndex.build(CAPTIONS, raw)
    plain.caption_index = index
    assert plain.snapped("somebody flutters the right palm") is None  # off unless asked for
    snapping = Generator.from_checkpoint(checkpoint, prompt_snap=1.0)
    snapping.caption_index = index
    prompt = "somebody flutters the right palm"
    conditioned = snapping.embed([prompt])[0].float().cpu().numpy()
    assert np.allclose(conditioned / np.linalg.norm(conditioned), raw[1] / np.linalg.norm(raw[1]), atol=1e-3)
    assert snapping.snapped(prompt).toward[0][0] == "a person waves the right hand"
    # a segment's own snap wins over the generator's, so one block can be snapped alone
    as_written = snapping.condition(prompt, 20, None, snap=0.0).text[0].float().cpu().numpy()
    np.testing.assert_allclose(as_written, snapping._encode([prompt])[0].float().cpu().numpy(), atol=1e-6)
    snapped_alone = plain.condition(prompt, 20, None, snap=1.0).text[0].float().cpu().numpy()
    np.testing.assert_allclose(snapped_alone, conditioned, atol=1e-5)
    # the familiarity check still measures the prompt as written
    assert snapping.familiarity(prompt).similarity < 0.999
    with pytest.raises(InvalidInputError, match="prompt_snap"):
        Generator.from_checkpoint(checkpoint, prompt_snap=2.0)


def test_amd_generate_snaps_a_paraphrased_left_wave_to_the_default_models_left_wave_captions(tmp_path, capsys):
    from amd_core.cli import main
    from amd_core.checkpoint import load_checkpoint
    from amd_core.generation.generator import Generator

    torch.set_num_threads(1)
    # Off for the default: it costs prompts worded near the captions more than it gains (model card).
    assert Generator.from_checkpoint(load_checkpoint("default")).prompt_snap == 0.0
    prompt = "the girl flutters her left hand in greeting"
    out = tmp_path / "wave.npy"
    assert main(["generate", prompt, "--snap", "1", "--frames", "40", "--steps", "2", "--out", str(out),
                 "--no-progress"]) == 0
    printed = capsys.readouterr().out.splitlines()
    assert any(l.startswith(f"segment 1 '{prompt}' reads as: ") for l in printed)  # the probe's words for it
    line = next(l for l in printed if "is performed toward:" in l)
    toward = re.findall(r"'([^']+)' \d+%", line.split("is performed toward: ", 1)[1])
    assert toward and all("left" in c and "wave" in c and "right" not in c for c in toward)
    from amd_core.project import load_project

    project = tmp_path / "wave.amdproj"
    assert main(["generate", prompt, "--snap", "1", "--frames", "40", "--steps", "2", "--out", str(project),
                 "--no-progress"]) == 0
    assert load_project(project).settings.sampling.prompt_snap == 1.0  # the studio regenerates it snapped
    assert main(["generate", prompt, "--snap", "1.5", "--frames", "40", "--steps", "2", "--out", str(out),
                 "--no-progress"]) != 0
    assert "prompt_snap must lie in 0..1" in capsys.readouterr().err
