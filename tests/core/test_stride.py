"""The stride measure: captured motion's legs carry its travel; a root sped past its legs is caught."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_core.evaluation.stride import stride_consistency


def test_captured_motion_strides_with_its_travel(reference_clip):
    report = stride_consistency(reference_clip["features"])
    assert report.planted_frames > 50
    assert report.stride_ratio == pytest.approx(1.0, abs=1e-4)
    # positions and velocity channels of captured rows tell the same foot speed
    assert report.planted_speed_positions == pytest.approx(report.planted_speed_velocities, abs=1e-4)
    assert report.sliding_positions == pytest.approx(report.sliding_velocities, abs=1e-6)


def test_a_root_travelling_past_its_legs_reads_as_under_striding(reference_clip):
    features = reference_clip["features"].copy()
    travel = np.linalg.norm(features[:, 1:3], axis=-1).sum()
    assert travel > 0.5, "the reference clip must travel for this test to mean anything"
    features[:, 1:3] *= 2.0  # the root goes twice as far as the legs step
    report = stride_consistency(features)
    assert report.stride_ratio == pytest.approx(0.5, abs=0.02)
    # the velocity channels still hold the planted feet; the decoded feet now slide
    assert report.sliding_positions > report.sliding_velocities + 0.2


def test_wrong_shapes_are_refused_with_the_shape_named():
    with pytest.raises(InvalidInputError, match="263"):
        stride_consistency(np.zeros((10, 200)))
