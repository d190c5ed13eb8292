"""The shipped default model: its sampling settings, its training captions, and what it tells a user."""

from __future__ import annotations

import numpy as np
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.cli import main
from amd_core.generation.generator import Generator


def test_the_default_samples_with_the_settings_its_card_measured():
    torch.set_num_threads(1)
    generator = Generator.from_checkpoint(load_checkpoint("default"))
    assert (generator.sampler, generator.eta, generator.guidance_mode, generator.seam, generator.condition_noise) == (
        "ddim", 0.5, "keep_past", "inertialize", 0.0)
    # Planted feet that never slow a segment's travel, and a regenerated take kept 1.4 apart.
    assert (generator.plant_feet, generator.plant_pace, generator.take_spread, generator.stance_hold) == (
        1.0, 1.0, 1.4, 0.0)
    assert Generator.from_checkpoint(load_checkpoint("default"), sampler="amd").sampler == "amd"  # a flag wins
    # A segment after another follows its prompt harder; a weight asked for is every segment's.
    assert (generator.guidance, generator.past_guidance) == (2.5, 3.5)
    asked = Generator.from_checkpoint(load_checkpoint("default"), guidance=2.0)
    assert (asked.guidance, asked.past_guidance) == (2.0, None)
    # A prompt that names a side is guided away from its mirror; 0 turns that off.
    assert generator.side_guidance == 1.0
    assert Generator.from_checkpoint(load_checkpoint("default"), side_guidance=0.0).side_guidance == 0.0


def test_a_prompt_far_from_the_training_captions_is_flagged(tmp_path, capsys):
    out = tmp_path / "x.npy"
    assert main(["generate", "plays the violin", "--frames", "40", "--steps", "2", "--out", str(out), "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "far from anything the model was trained on" in printed and "nearest" in printed
    assert "--snap 1 performs its nearest captions instead" in printed
    assert main(["generate", "somebody strolls forward", "--frames", "40", "--steps", "2", "--out", str(out),
                 "--no-progress"]) == 0
    assert "far from anything" not in capsys.readouterr().out
    assert np.load(out).shape == (40, 22, 3)


def test_amd_eval_samples_continuations_as_the_studio_does_unless_a_weight_is_asked_for():
    import argparse

    from amd_core.commands.eval import _sampling_choices

    flags = dict(model="default", guidance=None, past_guidance=None, sampler=None, eta=None, guidance_mode=None,
                 seam=None, smoothing=None, side_guidance=None)
    stored = _sampling_choices(argparse.Namespace(**flags))
    assert (stored["past_guidance"], stored["side_guidance"]) == (3.5, 1.0)
    asked = _sampling_choices(argparse.Namespace(**{**flags, "guidance": 2.0}))
    assert asked["guidance"] == 2.0 and "past_guidance" not in asked
