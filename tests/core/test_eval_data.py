"""What the evaluation reads from a dataset, how the evaluator learns from it, and the duration scores."""

from __future__ import annotations

import fnmatch
from pathlib import Path

import numpy as np
import pytest
import torch

from amd_core.data.build import build_dataset
from amd_core.errors import AmdError, InvalidInputError
from amd_core.data.mirror import mirror_label
from amd_core.evaluation.dataset import clip_label, crop_window, load_pairs, load_split
from amd_core.evaluation.duration_cv import cross_validated_duration, duration_samples
from amd_core.evaluation.evaluator_model import Evaluator, EvaluatorConfig
from amd_core.evaluation.train_evaluator import EvaluatorTraining, _validation_top3, retrieval_accuracy, train_evaluator
from amd_core.evaluation.dataset import caption_table
from amd_core.text import make_text_encoder

# Ten actions in the normal style (raising a hand lasts under 2 s, so three of them are left
# out), a 0.65 s dash (too short for a segment) and a 63 s dance (longer than one).
PATTERNS = ("dataset-2_*_normal_00[1-5]", "dataset-1_dash_normal_001", "dataset-1_dance-short_normal_001",
            "dataset-1_bow_normal_001", "dataset-1_walk-back_normal_001", "dataset-1_guide_normal_001")


@pytest.fixture(scope="module")
def folder(shared_data: Path, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("eval_data_hml")
    build_dataset("bandai", shared_data / "bandai", out, seed=0, workers=1, progress=False,
                  include=lambda clip: any(fnmatch.fnmatch(clip.name, p) for p in PATTERNS))
    return out


@pytest.fixture(scope="module")
def clips(folder):
    return [clip for split in ("train", "val", "test") for clip in load_split(folder, split)]


@pytest.fixture(scope="module")
def encoder():
    return make_text_encoder("minilm")


def test_clips_carry_their_raw_features_captions_and_action(folder, clips):
    names = {clip.name for clip in clips}
    assert "dataset-1_dash_normal_001" not in names          # shorter than 40 rows
    dance = next(c for c in clips if c.name == "dataset-1_dance-short_normal_001")
    assert dance.frames > 1000 and dance.label == "dance-short"
    walk = next(c for c in clips if c.name == "dataset-2_walk_normal_001")
    np.testing.assert_array_equal(walk.features, np.load(folder / "new_joint_vecs" / f"{walk.name}.npy"))
    assert walk.label == "walk" and len(walk.captions) >= 3 and all(walk.captions)
    window = crop_window(dance.features, np.random.default_rng(3))
    assert window.shape == (196, 263)
    np.testing.assert_array_equal(window, crop_window(dance.features, np.random.default_rng(3)))
    assert crop_window(walk.features, np.random.default_rng(3)) is walk.features


def test_pairs_are_consecutive_rows_with_each_clips_action(folder):
    pairs = [p for split in ("train", "val", "test") for p in load_pairs(folder, split)]
    assert {p.kind for p in pairs} == {"window", "transition"}
    for pair in pairs:
        motion, start, end = pair.previous.name.rsplit("@", 1)[0], *map(int, pair.previous.name.rsplit("@", 1)[1].split("-"))
        raw = np.load(folder / "new_joint_vecs" / f"{motion}.npy")
        np.testing.assert_array_equal(pair.features[: pair.previous.frames], raw[start:end])
        np.testing.assert_array_equal(pair.features[pair.previous.frames :], raw[end : end + pair.current.frames])
        if pair.kind == "transition":
            first, second = motion.split("__")
            # Each segment has its own clip's action (a mirror image the other side's).
            assert pair.previous.label == clip_label(first) and pair.current.label == clip_label(second)
            assert pair.previous.label in (first if not first.startswith("mirror-") else mirror_label(first))


def test_a_folder_that_is_no_dataset_is_refused(tmp_path, folder):
    with pytest.raises(AmdError, match="does not exist"):
        load_split(tmp_path / "missing", "test")
    with pytest.raises(InvalidInputError, match="unknown split"):
        load_split(folder, "holdout")


def test_contrastive_training_teaches_the_evaluator_to_retrieve(clips, encoder):
    config = EvaluatorConfig(embedding_dim=64, hidden_dim=48, text_hidden_dim=96, conv_layers=1)
    captions, sentences = caption_table(encoder, clips)
    rows = {caption: row for row, caption in enumerate(captions)}
    stacked = np.concatenate([c.features for c in clips])
    torch.manual_seed(0)
    untrained = Evaluator(config, stacked.mean(0), stacked.std(0) + 1e-4)
    before = _validation_top3(untrained, clips, rows, sentences, seed=0)
    settings = EvaluatorTraining(epochs=20, batch_size=16, learning_rate=3e-3, val_every=4, seed=0)
    trained = train_evaluator(clips, clips, encoder, settings, config=config)
    assert trained.best_val_top3 > before[2] + 0.2
    assert trained.best_epoch in (4, 8, 12, 16, 20)
    assert trained.history[-1]["loss"] < trained.history[0]["loss"]
    accuracy = retrieval_accuracy(trained.evaluator, clips, encoder, repeats=5)
    assert accuracy.top3.mean >= accuracy.top1.mean and accuracy.top3.runs == 5
    assert accuracy.top3.mean > 4 * 3 / 32   # four times chance


def test_duration_cross_validation_beats_a_uniform_guess(clips, encoder):
    samples = duration_samples(clips, encoder)
    assert samples.frames.max() == 196                     # the long dance is capped at a segment's length
    assert len(samples.frames) == sum(len(c.captions) for c in clips)
    result = cross_validated_duration(clips, encoder, max_epochs=60, patience=10)
    assert len(result.folds) == 4
    uniform_brier = 1 - 1 / 41
    assert result.mean("brier") < uniform_brier
    assert result.mean("cross_entropy") < np.log(41)
