"""The evaluation metrics against values worked out by hand or in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_core.evaluation.metrics import (
    confidence_interval,
    diversity,
    euclidean_distance_matrix,
    frechet_distance,
    multimodal_distance,
    multimodality,
    r_precision,
    retrieval_ranks,
)


def test_fid_of_identical_sets_is_zero():
    points = np.random.default_rng(0).normal(size=(500, 16))
    assert frechet_distance(points, points) == pytest.approx(0.0, abs=1e-8)


def test_fid_of_shifted_gaussians_matches_the_closed_form():
    # Two Gaussians with covariances s1^2 I and s2^2 I, means d apart:
    # FID = |d|^2 + D (s1 - s2)^2. Sample statistics are whitened so the closed form is exact.
    rng = np.random.default_rng(1)
    dim, count = 8, 4000
    base = rng.normal(size=(count, dim))
    base = (base - base.mean(0)) @ np.linalg.inv(np.linalg.cholesky(np.cov(base, rowvar=False))).T
    shift = np.full(dim, 0.5)
    first, second = 1.0 * base, 2.0 * base + shift
    expected = shift @ shift + dim * (1.0 - 2.0) ** 2
    assert frechet_distance(first, second) == pytest.approx(expected, rel=1e-6)


def test_fid_of_sampled_gaussians_approaches_the_closed_form():
    rng = np.random.default_rng(2)
    dim = 4
    cov_a = np.diag([1.0, 2.0, 0.5, 1.5])
    cov_b = np.diag([2.0, 1.0, 0.5, 0.5])
    mean_b = np.array([1.0, -1.0, 0.0, 2.0])
    a = rng.multivariate_normal(np.zeros(dim), cov_a, size=200_000)
    b = rng.multivariate_normal(mean_b, cov_b, size=200_000)
    # Diagonal covariances commute: Tr(sqrt(A B)) = sum sqrt(a_i b_i).
    expected = mean_b @ mean_b + np.trace(cov_a + cov_b) - 2 * np.sqrt(np.diag(cov_a) * np.diag(cov_b)).sum()
    assert frechet_distance(a, b) == pytest.approx(expected, rel=0.02)


def test_fid_refuses_broken_embeddings():
    good = np.zeros((10, 3))
    bad = good.copy()
    bad[2, 1] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        frechet_distance(good, bad)
    with pytest.raises(InvalidInputError, match="dimensions"):
        frechet_distance(np.random.rand(10, 3), np.random.rand(10, 4))


def test_r_precision_of_a_perfect_encoder_is_one():
    points = np.random.default_rng(3).normal(size=(96, 32))
    result = r_precision(points, points, np.random.default_rng(0))
    np.testing.assert_array_equal(result.top_k, [1.0, 1.0, 1.0])
    assert (result.ranks == 0).all()


def test_r_precision_of_a_collapsed_encoder_is_zero():
    text = np.random.default_rng(4).normal(size=(64, 8))
    motion = np.ones((64, 8))
    result = r_precision(text, motion, np.random.default_rng(0))
    np.testing.assert_array_equal(result.top_k, [0.0, 0.0, 0.0])


def test_r_precision_of_an_uninformed_encoder_is_chance():
    rng = np.random.default_rng(5)
    text = rng.normal(size=(32 * 300, 16))
    motion = rng.normal(size=(32 * 300, 16))
    result = r_precision(text, motion, np.random.default_rng(0))
    np.testing.assert_allclose(result.top_k, [1 / 32, 2 / 32, 3 / 32], atol=0.006)


def test_r_precision_ranks_by_hand():
    # Text 0's own motion (1.5 away) is beaten by motion 3 (1 away); text 3's own motion, at 1,
    # is the farthest of all four from 30.
    text = np.array([[0.0], [10.0], [20.0], [30.0]])
    motion = np.array([[1.5], [10.0], [20.0], [1.0]])
    np.testing.assert_array_equal(retrieval_ranks(text, motion), [1, 0, 0, 3])
    result = r_precision(text, motion, np.random.default_rng(0), batch_size=4)
    np.testing.assert_allclose(result.top_k, [0.5, 0.75, 0.75])


def test_r_precision_leaves_out_the_incomplete_last_batch():
    points = np.random.default_rng(6).normal(size=(70, 4))
    result = r_precision(points, points, np.random.default_rng(0))
    assert (result.ranks >= 0).sum() == 64
    with pytest.raises(InvalidInputError, match="at least 32"):
        r_precision(points[:31], points[:31], np.random.default_rng(0))


def test_multimodal_distance_by_hand():
    text = np.array([[0.0, 0.0], [1.0, 1.0]])
    motion = np.array([[3.0, 4.0], [1.0, 2.0]])
    assert multimodal_distance(text, motion) == pytest.approx((5.0 + 1.0) / 2)


def test_distance_matrix_matches_a_direct_computation():
    rng = np.random.default_rng(7)
    a, b = rng.normal(size=(5, 3)), rng.normal(size=(4, 3))
    direct = np.linalg.norm(a[:, None] - b[None], axis=-1)
    np.testing.assert_allclose(euclidean_distance_matrix(a, b), direct, atol=1e-12)


def test_diversity_of_known_points():
    # Points on two opposite corners: a pair is 0 apart (same corner) or 2*sqrt(2) apart.
    points = np.repeat(np.array([[1.0, 1.0], [-1.0, -1.0]]), 300, axis=0)
    value = diversity(points, np.random.default_rng(0), pairs=300)
    rng = np.random.default_rng(0)
    first, second = rng.choice(600, 300, replace=False), rng.choice(600, 300, replace=False)
    assert value == pytest.approx(np.sqrt(8) * ((first < 300) != (second < 300)).mean())
    assert 0.4 * np.sqrt(8) < value < 0.6 * np.sqrt(8)
    assert diversity(np.zeros((300, 3)), np.random.default_rng(0)) == 0.0
    with pytest.raises(InvalidInputError, match="at least 300"):
        diversity(np.zeros((299, 3)), np.random.default_rng(0))


def test_diversity_of_two_points_is_zero_or_their_distance():
    # Both index sets are permutations of (0, 1): the pairs either all match or all differ.
    points = np.array([[0.0, 0.0], [0.0, 3.0]])
    values = {diversity(points, np.random.default_rng(seed), pairs=2) for seed in range(20)}
    assert values == {0.0, 3.0}


def test_multimodality_of_known_groups():
    # Text 0's generations are all identical; text 1's alternate between two points 4 apart.
    same = np.zeros((30, 2))
    alternating = np.array([[0.0, 0.0], [0.0, 4.0]] * 15)
    groups = np.stack([same, alternating])
    value = multimodality(groups, np.random.default_rng(0), pairs=10)
    rng = np.random.default_rng(0)
    first, second = rng.choice(30, 10, replace=False), rng.choice(30, 10, replace=False)
    # Text 0 contributes 0, text 1 contributes 4 for each pair of generations of different parity.
    expected = (0.0 + 4.0 * ((first % 2) != (second % 2)).mean()) / 2
    assert value == pytest.approx(expected)
    assert value > 0
    with pytest.raises(InvalidInputError, match="at least 10 generations"):
        multimodality(groups[:, :9], np.random.default_rng(0))


def test_confidence_interval_formula():
    values = [1.0, 2.0, 3.0, 4.0]
    interval = confidence_interval(values)
    assert interval.mean == pytest.approx(2.5)
    # sample std of 1..4 is sqrt(5/3); t(0.975, 3 degrees of freedom) = 3.182
    assert interval.half_width == pytest.approx(3.1824 * np.sqrt(5 / 3) / 2, rel=1e-4)
    assert interval.runs == 4
    assert confidence_interval([7.0]).half_width == 0.0
    assert interval.format(2) == "2.50 ± 2.05"
    # with many runs it approaches T2M's 1.96 sigma / sqrt(n)
    many = np.random.default_rng(0).normal(0, 1, 400)
    assert confidence_interval(many).half_width == pytest.approx(1.96 * many.std() / 20, rel=0.01)
    with pytest.raises(InvalidInputError):
        confidence_interval([])


def test_r_precision_keeps_samples_of_one_source_apart():
    # Each motion appears under 3 captions; batches must never hold it twice, or it would tie with itself.
    rng = np.random.default_rng(8)
    motions = rng.normal(size=(40, 8))
    groups = np.repeat(np.arange(40), 3)
    points = np.repeat(motions, 3, axis=0)
    result = r_precision(points, points, np.random.default_rng(0), groups=groups)
    np.testing.assert_array_equal(result.top_k, [1.0, 1.0, 1.0])
    assert (result.ranks >= 0).sum() >= 96
    # Without the groups, a motion meets its own copy in some batch and loses the tie.
    mixed = r_precision(points, points, np.random.default_rng(0))
    assert mixed.top_k[0] < 1.0
    with pytest.raises(InvalidInputError, match="distinct sources"):
        r_precision(points[:93], points[:93], np.random.default_rng(0), groups=groups[:93] % 31)
