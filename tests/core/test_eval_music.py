"""Music metrics: kinetic and geometric features, their FID, the time-shuffled baseline."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_core.evaluation.music import (
    GEOMETRIC_RELATIONS,
    geometric_features,
    kinetic_features,
    scaled_fid,
    shuffled_in_time,
)


@pytest.fixture(scope="module")
def joints(reference_clip) -> np.ndarray:
    return reference_clip["joints"].astype(np.float64)


def _turned(joints: np.ndarray, degrees: float, shift: np.ndarray) -> np.ndarray:
    a = np.radians(degrees)
    rotation = np.array([[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]])
    return joints @ rotation.T + shift


def test_kinetic_features_measure_energy_per_joint(joints):
    features = kinetic_features(joints)
    assert features.shape == (66,)
    assert np.allclose(kinetic_features(np.repeat(joints[:1], 30, axis=0)), 0.0)  # a held pose
    # the same path at twice the speed: four times the kinetic energy
    fast = kinetic_features(joints[::2], fps=20.0)
    slow = kinetic_features(joints[::2], fps=10.0)
    np.testing.assert_allclose(fast.reshape(22, 3)[:, :2], 4 * slow.reshape(22, 3)[:, :2], rtol=1e-9)
    # where the motion happens and which way it faces do not matter
    np.testing.assert_allclose(kinetic_features(_turned(joints, 0.0, np.array([3.0, 0, -2.0]))), features,
                               atol=1e-9)


def test_geometric_features_are_shares_of_frames_and_ignore_placement(joints):
    features = geometric_features(joints)
    assert features.shape == (len(GEOMETRIC_RELATIONS),)
    assert ((features >= 0) & (features <= 1)).all()
    np.testing.assert_allclose(geometric_features(_turned(joints, 73.0, np.array([1.0, 0, 4.0]))), features,
                               atol=1e-9)
    raised = joints.copy()
    raised[:, 20] = raised[:, 15] + np.array([0.1, 0.3, 0.0])  # left wrist above the head
    index = GEOMETRIC_RELATIONS.index("left hand above head")
    assert geometric_features(raised)[index] == 1.0


def test_scaled_fid_is_zero_for_the_same_set_and_grows_with_the_gap():
    rng = np.random.default_rng(0)
    real = rng.normal(size=(80, 6)) * np.array([1, 10, 100, 1, 1, 1])
    assert scaled_fid(real, real) < 1e-6
    near = scaled_fid(real, real + np.array([0, 0, 10.0, 0, 0, 0]))
    far = scaled_fid(real, real + np.array([0, 0, 100.0, 0, 0, 0]))
    assert 0 < near < far


def test_time_shuffle_keeps_the_frames_and_breaks_their_order(joints):
    shuffled = shuffled_in_time(joints, np.random.default_rng(1))
    assert shuffled.shape == joints.shape
    np.testing.assert_allclose(np.sort(shuffled.reshape(len(joints), -1), axis=0),
                               np.sort(joints.reshape(len(joints), -1), axis=0))
    assert not np.allclose(shuffled, joints)


def test_bad_joints_are_refused():
    with pytest.raises(InvalidInputError, match="22, 3"):
        kinetic_features(np.zeros((10, 24, 3)))
