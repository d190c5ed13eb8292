"""The evaluation protocol end to end on real clips: real motion against a freshly initialised model.

A small dataset is built from real Bandai clips (ten actions); the shipped evaluator embeds
them. A model of the real architecture with untrained weights makes noise-like motion, so
every metric must tell it apart from the real motion: that is what the metrics are for.
"""

from __future__ import annotations

import dataclasses

import fnmatch
import json
from pathlib import Path

import numpy as np
import pytest
import torch
from PIL import Image

from amd_core.checkpoint import create_untrained_checkpoint, load_checkpoint
from amd_core.cli import main as amd
from amd_core.data.build import build_dataset
from amd_core.evaluation.compound import CompoundSettings, evaluate_compound, usable_pairs
from amd_core.evaluation.dataset import load_pairs, load_split
from amd_core.evaluation.evaluator_model import load_evaluator
from amd_core.evaluation.pipeline import bundled_evaluator_dir
from amd_core.errors import InvalidInputError
from amd_core.evaluation.dataset import clip_label
from amd_core.evaluation.protocol import (
    EmbeddingSpace,
    ProtocolSettings,
    evaluate_single_segments,
    source_of,
    split_halves,
)
from amd_core.evaluation.report import EvaluationResults, write_report
from amd_core.evaluation.sampling import SamplingSettings, generate_segments
from amd_core.normalizer import Normalizer

# Seven actions of dataset 2 (its hand raising lasts under 2 s, too short for a segment) and three of dataset 1.
PATTERNS = ("dataset-2_*_normal_00[1-5]", "dataset-1_bow_normal_001", "dataset-1_walk-back_normal_001",
            "dataset-1_guide_normal_001")
FAST = SamplingSettings(steps=2, batch_size=64)


@pytest.fixture(scope="module")
def folder(shared_data: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval_hml")
    build_dataset("bandai", shared_data / "bandai", out, seed=0, workers=1, progress=False,
                  include=lambda clip: any(fnmatch.fnmatch(clip.name, p) for p in PATTERNS))
    return out


@pytest.fixture(scope="module")
def clips(folder):
    # Every split together: the protocol needs 32 distinct clips for one R-precision batch.
    return [clip for split in ("train", "val", "test") for clip in load_split(folder, split)]


@pytest.fixture(scope="module")
def checkpoint(folder, tmp_path_factory):
    path = tmp_path_factory.mktemp("untrained")
    create_untrained_checkpoint(path, normalizer=Normalizer.from_folder(folder), seed=0,
                                latent_dim=64, num_layers=2, num_heads=4, ff_dim=128)
    return load_checkpoint(path)


@pytest.fixture(scope="module")
def space(checkpoint):
    return EmbeddingSpace(load_evaluator(bundled_evaluator_dir()), checkpoint.text_encoder)


@pytest.fixture(scope="module")
def single(checkpoint, space, clips):
    settings = ProtocolSettings(repeats=2, mm_runs=1, mm_texts=3, mm_repeats=10, mm_pairs=5, sampling=FAST)
    return evaluate_single_segments(checkpoint, space, clips, settings, name="untrained")


def test_batched_generation_keeps_each_caption_its_length(checkpoint):
    captions = ["a person walks forward", "someone waves the right hand", "a person walks forward"]
    lengths = [40, 120, 77]
    motions = generate_segments(checkpoint, captions, lengths, FAST, torch.Generator().manual_seed(0))
    assert [m.shape for m in motions] == [(40, 263), (120, 263), (77, 263)]
    again = generate_segments(checkpoint, captions, lengths, FAST, torch.Generator().manual_seed(0))
    for first, second in zip(motions, again):
        np.testing.assert_array_equal(first, second)
    with pytest.raises(Exception, match="1..196"):
        generate_segments(checkpoint, ["a person bows"], [197], FAST, torch.Generator())


def test_batched_generation_guides_a_caption_naming_a_side_away_from_its_mirror_as_the_studio_does(checkpoint):
    captions = ["a person walks forward", "someone waves the right hand"]
    plain = generate_segments(checkpoint, captions, [60, 60], FAST, torch.Generator().manual_seed(0))
    sided = generate_segments(checkpoint, captions, [60, 60], dataclasses.replace(FAST, side_guidance=1.0),
                              torch.Generator().manual_seed(0))
    np.testing.assert_allclose(sided[0], plain[0], atol=1e-4)  # no side named: its own mirror, unchanged
    assert np.abs(sided[1] - plain[1]).max() > 1e-3


def test_real_motion_beats_an_untrained_model_on_every_metric(single, clips):
    truth, model = single
    # Above 0.70 with the builder's v2 phrasings, which the bundled evaluator was trained on;
    # 0.695 with v3's, half of whose phrasings it has not read.
    assert truth.metrics["r_precision_top3"].mean > 0.65
    assert model.metrics["r_precision_top3"].mean < truth.metrics["r_precision_top3"].mean - 0.3
    # Real motion of one half against the other half's: a floor above zero (two disjoint sets
    # of real motion differ), and noise far above it.
    assert 0.005 < truth.metrics["fid"].mean < 0.3
    assert model.metrics["fid"].mean > 10 * truth.metrics["fid"].mean
    assert model.metrics["mm_dist"].mean > truth.metrics["mm_dist"].mean
    assert truth.metrics["fid"].runs == 2 and model.metrics["multimodality"].runs == 1
    assert "multimodality" not in truth.metrics   # one take per caption: nothing to compare
    # Per-label R-precision covers the actions with clips in both halves (a label of one captured
    # clip is scored only in the runs that put it in the scored half).
    sources = {}
    for clip in clips:
        sources.setdefault(clip.label, set()).add(clip.name.removeprefix("mirror-"))
    assert {label for label, names in sources.items() if label and len(names) > 1} <= set(truth.per_label_top3)
    assert set(truth.per_label_top3) <= {c.label for c in clips}
    assert np.mean(list(truth.per_label_top3.values())) > 0.6
    # The kinematic probe sees the real clips' actions, sides and gestures, and none in noise.
    assert truth.probe.groups["action class"][0] >= 0.9 * truth.probe.groups["action class"][1]
    for group in ("hand side (left / right / both)", "wave vs raise"):
        right, total = truth.probe.groups[group]
        assert total > 0 and right >= 0.9 * total
    assert model.probe.groups["action class"][0] < 0.5 * model.probe.groups["action class"][1]
    assert {"wave_left_hand", "wave_right_hand", "turn_left", "walk"} <= set(truth.probe.classes)


def test_the_real_floor_compares_two_disjoint_halves_of_the_clips(clips):
    first, second = split_halves(clips, np.random.default_rng(0))
    assert sorted(first + second) == list(range(len(clips))) and not set(first) & set(second)
    names = [{source_of(clips[i].name) for i in half} for half in (first, second)]
    assert not names[0] & names[1]        # a clip and its mirror image stay in one half
    assert source_of("mirror-dataset-2_walk_normal_001@0-80") == "dataset-2_walk_normal_001"
    for label in {c.label for c in clips if c.label}:
        counts = [len({n for n in half if clip_label(n) == label}) for half in names]
        assert abs(counts[0] - counts[1]) <= 1, label     # every action divided evenly
    again = split_halves(clips, np.random.default_rng(1))
    assert again != (first, second)       # a fresh split each run
    with pytest.raises(InvalidInputError, match="cannot be split"):
        split_halves(clips[:1], np.random.default_rng(0))


def test_compound_comparison_flags_the_jerky_seams_of_noise(checkpoint, space, folder):
    pairs = [p for split in ("train", "val", "test") for p in load_pairs(folder, split)]
    kept, left_out = usable_pairs(pairs, 196)
    assert left_out == sum(p.previous.frames + p.current.frames > 196 for p in pairs)
    settings = CompoundSettings(repeats=1, pairs=16, sampling=FAST, modes=("amd", "interpolation"))
    result = evaluate_compound(checkpoint, space, pairs, settings)
    assert set(result.rows) == {"truth", "amd", "interpolation"}
    assert result.pairs_used == 16
    real, amd_row = result.rows["truth"], result.rows["amd"]
    assert amd_row.seams.peak_jerk > 2 * real.seams.peak_jerk
    assert amd_row.seams.skating_ratio > real.seams.skating_ratio
    assert len(real.seams.jerk_curve) == 2 * settings.window + 1
    assert real.single.metrics["r_precision_top3"].mean > amd_row.single.metrics["r_precision_top3"].mean


def test_report_writes_tables_plots_and_numbers(tmp_path, single):
    results = EvaluationResults({"model": "untrained", "steps": 2, "sampler": "amd", "guidance": 2.5}, single=single)
    readme = write_report(tmp_path / "report", results)
    text = readme.read_text()
    truth, model = single
    assert "| **Real motion** |" in text and "| untrained |" in text
    assert truth.metrics["r_precision_top3"].format() in text
    assert "two disjoint halves" in text
    assert "| Probe label | Real motion | untrained |" in text and "| **wave vs raise** |" in text
    image = Image.open(tmp_path / "report" / "per_label_r_precision.png")
    assert image.size[0] > 300 and image.size[1] > 200
    saved = json.loads((tmp_path / "report" / "results.json").read_text())
    assert saved["single"][1]["metrics"]["fid"]["mean"] == pytest.approx(model.metrics["fid"].mean)
    assert saved["single"][0]["probe"]["groups"]["action class"] == list(truth.probe.groups["action class"])


def test_amd_eval_command_writes_a_report_and_refuses_missing_data(tmp_path, folder, checkpoint, capsys):
    code = amd(["eval", "--model", str(checkpoint.path), "--data", str(folder), "--report", str(tmp_path / "r"),
                "--repeats", "1", "--steps", "1", "--mm-runs", "0", "--only", "duration"])
    assert code == 0
    text = (tmp_path / "r" / "README.md").read_text()
    assert "4-fold cross-validation" in text and "Brier" in text
    assert amd(["eval", "--model", str(checkpoint.path), "--data", str(tmp_path / "none"), "--only", "duration"]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert amd(["eval", "--model", str(checkpoint.path), "--data", str(folder), "--repeats", "0"]) == 2
    assert "--repeats must be at least 1" in capsys.readouterr().err


def test_batched_modes_reproduce_the_studios_own_generation(checkpoint):
    """One pair made by the evaluation's batched code equals `generate_compound`'s, mode by mode."""
    from amd_core.generation.baselines import blend_seam, generate_compound, joint_prompt, seam_half_window
    from amd_core.generation.generator import Generator
    from amd_core.generation.requests import SegmentRequest, SegmentResult
    from amd_core.evaluation.sampling import Past, fill_seams

    settings = SamplingSettings(steps=3)
    studio = Generator.from_checkpoint(checkpoint, steps=3, guidance=settings.guidance, sampler=settings.sampler)
    prompts, lengths, seed = ("a person walks forward", "someone bows politely"), (60, 72), 11
    requests = [SegmentRequest(prompts[0], lengths[0], seed), SegmentRequest(prompts[1], lengths[1], seed + 1)]

    def studio_pair(mode):
        results = [i for i in generate_compound(studio, requests, mode) if isinstance(i, SegmentResult)]
        return results[0].features, results[1].features

    def seeded(value):
        return torch.Generator().manual_seed(value)

    first = generate_segments(checkpoint, [prompts[0]], [lengths[0]], settings, seeded(seed))[0]
    second = generate_segments(checkpoint, [prompts[1]], [lengths[1]], settings, seeded(seed + 1))[0]
    after = generate_segments(checkpoint, [prompts[1]], [lengths[1]], settings, seeded(seed + 1),
                              past=[Past(prompts[0], first)])[0]
    whole = generate_segments(checkpoint, [joint_prompt(list(prompts))], [sum(lengths)], settings, seeded(seed))[0]
    filled = fill_seams(checkpoint, [(first, second)], [joint_prompt(list(prompts))], settings, seeded(seed + 1))[0]
    ours = {
        "amd": (first, after),
        "joint": (whole[: lengths[0]], whole[lengths[0]:]),
        "interpolation": blend_seam(first, second, seam_half_window(*lengths)),
        "fill": filled,
    }
    for mode, (a, b) in ours.items():
        theirs = studio_pair(mode)
        np.testing.assert_allclose(a, theirs[0], atol=1e-5, err_msg=mode)
        np.testing.assert_allclose(b, theirs[1], atol=1e-5, err_msg=mode)
    # Fill changes only the window around the seam.
    half = seam_half_window(*lengths)
    np.testing.assert_array_equal(filled[0][: lengths[0] - half], first[: lengths[0] - half])
    np.testing.assert_array_equal(filled[1][half:], second[half:])
    assert not np.allclose(filled[1][:half], second[:half])


def test_the_evaluation_continues_a_past_with_the_studios_weight_after_a_segment(checkpoint):
    from amd_core.evaluation.sampling import Past
    from amd_core.generation.generator import Generator
    from amd_core.generation.requests import SegmentRequest, SegmentResult

    settings = SamplingSettings(steps=3, past_guidance=5.0)
    studio = Generator.from_checkpoint(checkpoint, steps=3, guidance=settings.guidance, past_guidance=5.0,
                                       sampler=settings.sampler)
    requests = [SegmentRequest("a person walks forward", 60, 11), SegmentRequest("someone bows politely", 72, 12)]
    theirs = [i.features for i in studio.generate_timeline(requests) if isinstance(i, SegmentResult)]
    first = generate_segments(checkpoint, [requests[0].prompt], [60], settings, torch.Generator().manual_seed(11))[0]
    after = generate_segments(checkpoint, [requests[1].prompt], [72], settings, torch.Generator().manual_seed(12),
                              past=[Past(requests[0].prompt, first)])[0]
    np.testing.assert_allclose(first, theirs[0], atol=1e-5)
    np.testing.assert_allclose(after, theirs[1], atol=1e-5)
    plain = generate_segments(checkpoint, [requests[1].prompt], [72], SamplingSettings(steps=3),
                              torch.Generator().manual_seed(12), past=[Past(requests[0].prompt, first)])[0]
    assert not np.allclose(after, plain, atol=1e-4)
