"""The duration predictor: classes, metrics against hand values, training, cross-validation."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch

from amd_core.duration import (
    CLASS_FRAMES,
    NUM_CLASSES,
    DurationPredictor,
    DurationPredictorConfig,
    brier_score,
    class_to_frames,
    cross_entropy,
    cross_validate_duration,
    frames_to_class,
    train_duration_predictor,
)
from amd_core.duration.train import group_folds
from amd_core.errors import InvalidInputError

LENGTHS = np.array([48, 80, 120, 160, 192])


pytestmark = pytest.mark.usefixtures("one_torch_thread")


def clustered(n: int, seed: int = 0, dim: int = 32):
    """Embeddings around one centre per length, lengths jittered within their class."""
    g = torch.Generator().manual_seed(seed)
    centres = torch.randn(len(LENGTHS), dim, generator=g)
    labels = torch.randint(0, len(LENGTHS), (n,), generator=g)
    x = centres[labels] + 0.3 * torch.randn(n, dim, generator=g)
    frames = LENGTHS[labels.numpy()] + np.random.default_rng(seed).integers(-1, 2, n)
    return x, frames, centres


# -- classes ----------------------------------------------------------------------------------


def test_classes_cover_40_to_200_frames_in_units_of_4():
    assert NUM_CLASSES == 41
    assert CLASS_FRAMES[0] == 40 and CLASS_FRAMES[-1] == 200
    assert np.all(np.diff(CLASS_FRAMES) == 4)
    assert class_to_frames(0) == 40 and class_to_frames(40) == 200


def test_lengths_map_to_the_nearest_class_and_clamp():
    frames = np.array([1, 39, 40, 41, 42, 43, 44, 120, 196, 198, 200, 600])
    expected = np.array([0, 0, 0, 0, 1, 1, 1, 20, 39, 40, 40, 40])
    assert np.array_equal(frames_to_class(frames), expected)
    assert torch.equal(frames_to_class(torch.as_tensor(frames)), torch.as_tensor(expected))
    assert frames_to_class(120) == 20


# -- metrics ----------------------------------------------------------------------------------


def test_brier_and_cross_entropy_match_hand_values():
    probs = np.array([[0.7, 0.2, 0.1], [0.1, 0.3, 0.6]])
    targets = np.array([0, 2])
    # (0.3^2 + 0.2^2 + 0.1^2 + 0.1^2 + 0.3^2 + 0.4^2) / 2
    assert brier_score(probs, targets) == pytest.approx(0.20, abs=1e-12)
    assert cross_entropy(probs, targets) == pytest.approx(-(math.log(0.7) + math.log(0.6)) / 2, abs=1e-12)
    assert brier_score(torch.as_tensor(probs), torch.as_tensor(targets)) == pytest.approx(0.20, abs=1e-12)


def test_metrics_of_uniform_and_perfect_predictions():
    uniform = np.full((3, NUM_CLASSES), 1.0 / NUM_CLASSES)
    targets = np.array([0, 17, 40])
    assert brier_score(uniform, targets) == pytest.approx(1 - 1 / NUM_CLASSES)
    assert cross_entropy(uniform, targets) == pytest.approx(math.log(NUM_CLASSES))
    perfect = np.eye(NUM_CLASSES)[targets]
    assert brier_score(perfect, targets) == 0.0
    assert cross_entropy(perfect, targets) == pytest.approx(0.0, abs=1e-12)
    wrong = np.eye(NUM_CLASSES)[[1, 18, 0]]
    assert brier_score(wrong, targets) == 2.0
    assert math.isfinite(cross_entropy(wrong, targets))


def test_metrics_refuse_mismatched_inputs():
    with pytest.raises(InvalidInputError, match="targets"):
        brier_score(np.full((2, 3), 1 / 3), np.array([0]))
    with pytest.raises(InvalidInputError, match="class indices"):
        cross_entropy(np.full((2, 3), 1 / 3), np.array([0, 3]))


# -- training ---------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def trained():
    torch.manual_seed(123)
    x, frames, centres = clustered(500)
    state_before = torch.random.get_rng_state()
    result = train_duration_predictor(x, frames, seed=0, max_epochs=80, patience=10)
    return result, centres, state_before, torch.random.get_rng_state()


def test_training_learns_a_mapping_from_embedding_to_length(trained):
    result, centres, _, _ = trained
    assert result.metrics.accuracy > 0.95
    assert result.metrics.brier < 0.1
    assert result.metrics.cross_entropy < 0.2 < math.log(NUM_CLASSES)
    for centre, length in zip(centres, LENGTHS):
        estimate = result.model.predict(centre)
        assert estimate.frames == length
        assert estimate.probabilities.shape == (41,)
        assert estimate.probabilities.sum() == pytest.approx(1.0, abs=1e-5)
        assert estimate.expected_frames == pytest.approx(float(estimate.probabilities @ CLASS_FRAMES), rel=1e-6)
        assert abs(estimate.expected_frames - length) < 8


def test_training_leaves_the_global_random_state_alone(trained):
    _, _, before, after = trained
    assert torch.equal(before, after)


def test_same_seed_same_model_other_seed_other_model():
    x, frames, _ = clustered(120)
    options = dict(max_epochs=5, patience=5)
    a = train_duration_predictor(x, frames, seed=3, **options).model.state_dict()
    b = train_duration_predictor(x, frames, seed=3, **options).model.state_dict()
    c = train_duration_predictor(x, frames, seed=4, **options).model.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert not all(torch.equal(a[k], c[k]) for k in a)


def test_early_stopping_keeps_the_best_validation_epoch():
    # Lengths unrelated to the embeddings: the validation loss soon stops improving.
    g = torch.Generator().manual_seed(1)
    x = torch.randn(300, 16, generator=g)
    frames = np.random.default_rng(1).integers(40, 197, 300)
    result = train_duration_predictor(x, frames, seed=0, max_epochs=500, patience=5)
    assert result.epochs_run < 500
    assert result.epochs_run - result.best_epoch == 5
    best = min(h["val_cross_entropy"] for h in result.history)
    assert result.history[result.best_epoch - 1]["val_cross_entropy"] == best
    assert result.metrics.cross_entropy == pytest.approx(best, rel=1e-4)


def test_predict_clamps_to_the_longest_segment():
    model = DurationPredictor(DurationPredictorConfig(input_dim=4, num_layers=1))
    with torch.no_grad():
        model.net[-1].bias.zero_()
        model.net[-1].bias[40] = 50.0  # all mass on 200 frames
    estimate = model.predict(torch.zeros(4))
    assert estimate.frames == 196
    assert estimate.expected_frames == pytest.approx(200.0, abs=1e-3)
    assert model.predict(torch.zeros(4), max_frames=120).frames == 120


def test_predictor_refuses_embeddings_of_another_encoder():
    model = DurationPredictor(DurationPredictorConfig(input_dim=384))
    with pytest.raises(InvalidInputError, match="384-d"):
        model.predict(torch.zeros(512))
    with pytest.raises(InvalidInputError, match="predict_batch"):
        model.predict(torch.zeros(2, 384))


def test_training_refuses_bad_inputs():
    x = torch.randn(10, 8)
    with pytest.raises(InvalidInputError, match="one length per embedding"):
        train_duration_predictor(x, np.full(9, 60))
    with pytest.raises(InvalidInputError, match="positive integers"):
        train_duration_predictor(x, np.full(10, 60.5))
    x[0, 0] = float("nan")
    with pytest.raises(InvalidInputError, match="NaN"):
        train_duration_predictor(x, np.full(10, 60))


# -- cross-validation -------------------------------------------------------------------------


def test_folds_keep_each_group_together():
    groups = np.repeat(np.arange(20), 3)  # e.g. three captions per clip
    folds = group_folds(groups, 4, seed=0)
    assert sorted(np.concatenate(folds).tolist()) == list(range(60))
    owners = [set(groups[f]) for f in folds]
    assert all(owners[i].isdisjoint(owners[j]) for i in range(4) for j in range(i + 1, 4))
    with pytest.raises(InvalidInputError, match="groups"):
        group_folds(np.zeros(10, int), 4, seed=0)


def test_four_fold_cross_validation_scores_every_fold():
    x, frames, _ = clustered(240, seed=2)
    groups = np.arange(240) // 2
    result = cross_validate_duration(x, frames, folds=4, groups=groups, seed=0, max_epochs=40, patience=5)
    assert len(result.folds) == 4
    assert sum(m.samples for m in result.folds) == 240
    summary = result.summary()
    assert summary["brier"]["mean"] < 0.2 < 1 - 1 / NUM_CLASSES
    assert summary["cross_entropy"]["mean"] < math.log(NUM_CLASSES)
    assert summary["brier"]["std"] >= 0.0


# -- with real prompts ------------------------------------------------------------------------


def test_predictor_generalises_to_unseen_phrasings():
    from amd_core.text import make_text_encoder

    walks = ["a person walks forward for a while", "someone walks a long way ahead",
             "a man keeps walking forward slowly", "the person takes many steps forward",
             "a woman walks straight ahead at a steady pace"]
    jumps = ["a person jumps once", "someone hops up", "a man does a quick jump",
             "the person leaps in place", "a woman jumps up and lands"]
    encoder = make_text_encoder("minilm")
    x = encoder.encode(walks + jumps).embeddings.repeat(8, 1)
    x = x + 0.01 * torch.randn(x.shape, generator=torch.Generator().manual_seed(0))
    frames = np.array([180] * 5 + [48] * 5)[np.tile(np.arange(10), 8)]
    result = train_duration_predictor(x, frames, seed=0, max_epochs=150, patience=20)
    unseen = encoder.encode(["a person strolls forward for a long time", "someone jumps up quickly"]).embeddings
    long_walk, short_jump = result.model.predict_batch(unseen)
    assert long_walk.frames > 120 > short_jump.frames
