"""Seam jerk, foot skating and ground penetration on motions whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.errors import InvalidInputError
from amd_core.evaluation.seams import (
    SeamSummary,
    TwoSegmentMotion,
    foot_skating,
    ground_penetration,
    jerk_magnitude,
    seam_jerk_curve,
)
from amd_core.skeleton import FOOT_JOINTS

FPS = 20


def standing(frames: int, height: float = 0.05) -> np.ndarray:
    """Every joint at its own fixed place, the lowest `height` above the floor."""
    rest = np.random.default_rng(0).uniform(0.0, 1.0, size=(22, 3))
    rest[:, 1] += height - rest[:, 1].min()
    return np.repeat(rest[None], frames, axis=0)


def test_constant_velocity_has_no_jerk_and_a_cubic_has_jerk_six():
    time = np.arange(40) / FPS
    moving = standing(40) + (time * 1.3)[:, None, None] * np.array([1.0, 0.0, 0.5])
    np.testing.assert_allclose(jerk_magnitude(moving, FPS), 0.0, atol=1e-9)
    cubic = standing(40).copy()
    cubic[..., 0] += time[:, None] ** 3
    # d^3/dt^3 t^3 = 6 for every joint, exactly for third differences of a cubic.
    np.testing.assert_allclose(jerk_magnitude(cubic, FPS), 6.0, rtol=1e-9)


def test_a_jump_at_the_seam_peaks_at_offset_zero_of_the_curve():
    motion = standing(60)
    seam = 30
    motion[seam:, :, 0] += 0.1  # every joint jumps 10 cm between frames 29 and 30
    curve = seam_jerk_curve(motion, seam, window=10, fps=FPS)
    assert curve.shape == (21,)
    # Third differences of a step are 1, -2, 1 (times the jump), the largest at offset 0.
    expected = np.zeros(21)
    expected[[9, 10, 11]] = np.array([1.0, 2.0, 1.0]) * 0.1 * FPS**3
    np.testing.assert_allclose(curve, expected, atol=1e-6)
    with pytest.raises(InvalidInputError, match="smaller window"):
        seam_jerk_curve(motion, 5, window=10)


def test_feet_in_contact_that_stay_put_do_not_skate():
    contacts = np.ones((30, 4))
    result = foot_skating(standing(30), contacts, FPS)
    assert result.ratio == 0.0 and result.mean_speed == 0.0
    assert result.contact_frames == 29 * 4


def test_sliding_feet_skate_only_while_labelled_in_contact():
    motion = standing(30)
    # All feet slide at 1 m/s (5 cm per frame, above the 2.5 cm threshold).
    motion[:, list(FOOT_JOINTS), 2] += (np.arange(30) / FPS)[:, None]
    contacts = np.zeros((30, 4))
    contacts[:10, 0] = 1.0        # left ankle labelled for 10 frames
    result = foot_skating(motion, contacts, FPS)
    assert result.ratio == 1.0
    assert result.mean_speed == pytest.approx(1.0)
    assert result.contact_frames == 10
    assert foot_skating(motion, np.zeros((30, 4)), FPS).contact_frames == 0
    with pytest.raises(InvalidInputError, match="contacts must be"):
        foot_skating(motion, np.zeros((29, 4)))


def test_ground_penetration_measures_the_lowest_joint():
    above = ground_penetration(standing(10, height=0.05))
    assert above.mean_depth == 0.0 and above.ratio == 0.0
    sunk = standing(10, height=-0.05)
    sunk[5:] += np.array([0.0, 0.04, 0.0])   # half the frames only 1 cm under
    result = ground_penetration(sunk)
    assert result.mean_depth == pytest.approx((5 * 0.05 + 5 * 0.01) / 10)
    assert result.max_depth == pytest.approx(0.05)
    assert result.ratio == pytest.approx(0.5)


def test_summary_tells_a_smooth_seam_from_a_broken_one():
    smooth = TwoSegmentMotion(standing(60), np.ones((60, 4)), seam=30)
    broken_joints = standing(60)
    broken_joints[30:, :, 2] += 0.2
    broken = TwoSegmentMotion(broken_joints, np.ones((60, 4)), seam=30)
    calm, jumpy = SeamSummary.of([smooth, smooth]), SeamSummary.of([broken, smooth])
    assert calm.peak_jerk == pytest.approx(0.0, abs=1e-9)
    assert jumpy.peak_jerk == pytest.approx(0.5 * 2 * 0.2 * FPS**3)
    assert jumpy.jerk_curve.argmax() == 10
    # The feet of the broken motion jump 20 cm while in contact at the seam: one skating frame in 4 x 59.
    assert jumpy.skating_ratio == pytest.approx(4 / (2 * 4 * 59))
    assert jumpy.to_dict()["motions"] == 2
    with pytest.raises(InvalidInputError):
        SeamSummary.of([])


def test_bad_joint_arrays_are_refused():
    with pytest.raises(InvalidInputError, match=r"\(F, 22, 3\)"):
        jerk_magnitude(np.zeros((10, 21, 3)))
    bad = standing(10)
    bad[3, 4, 1] = np.nan
    with pytest.raises(InvalidInputError, match="NaN"):
        ground_penetration(bad)


def test_summary_interval_of_the_peak_jerk():
    calm = TwoSegmentMotion(standing(60), np.ones((60, 4)), seam=30)
    jumps = []
    for size in (0.1, 0.3):
        joints = standing(60)
        joints[30:, :, 0] += size
        jumps.append(TwoSegmentMotion(joints, np.ones((60, 4)), seam=30))
    summary = SeamSummary.of([calm, *jumps])
    peaks = np.array([0.0, 2 * 0.1 * FPS**3, 2 * 0.3 * FPS**3])
    assert summary.peak_jerk == pytest.approx(peaks.mean())
    assert summary.peak_jerk_ci95 == pytest.approx(1.96 * peaks.std() / np.sqrt(3), abs=1e-6)
