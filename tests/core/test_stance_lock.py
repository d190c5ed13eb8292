"""Planted feet held still inside guided estimates (`amd_core.generation.stance_lock`)."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.features import LAYOUT, features_to_joints
from amd_core.generation import root_guidance
from amd_core.generation.foot_guidance import contact_weights
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.stance_lock import RAMP_FRAMES, lock_stance_feet
from amd_core.generation.stitching import stitch
from amd_core.motion_format import FPS
from amd_core.skeleton import FOOT_JOINTS, LEGS
from amd_core.stage import Mark

SLIDING = 0.25  # m/s: a planted foot faster than this reads as sliding


def sliding_share(features: np.ndarray) -> float:
    """Share of planted foot-joint frames whose foot moves faster than SLIDING over the floor."""
    feet = features_to_joints(features)[:, list(FOOT_JOINTS)][..., [0, 2]]
    speed = np.linalg.norm(np.diff(feet, axis=0), axis=-1) * FPS
    planted = features[:-1, LAYOUT.foot_contact] > 0.5
    return float((speed[planted] > SLIDING).mean())


@pytest.fixture
def hurried_walk(reference_clip):
    """A real clip whose root travels 1.6 times as fast as its legs stride: its planted feet slide."""
    features = reference_clip["features"].astype(np.float64).copy()
    features[:, 1:3] *= 1.6
    return features


def test_a_hurried_walks_planted_feet_stop_sliding(reference_clip, hurried_walk):
    assert sliding_share(reference_clip["features"].astype(np.float64)) < 0.2
    assert sliding_share(hurried_walk) > 0.4
    locked = lock_stance_feet(hurried_walk)
    assert sliding_share(locked) < 0.5 * sliding_share(hurried_walk)


def test_only_the_planted_feet_and_their_knees_move(hurried_walk):
    locked = lock_stance_feet(hurried_walk)
    changed = np.abs(locked - hurried_walk) > 1e-9
    knees = [knee for _, knee, _, _ in LEGS]
    ric_columns = {LAYOUT.ric.start + 3 * (joint - 1) + axis for joint in (*FOOT_JOINTS, *knees) for axis in range(3)}
    assert set(np.flatnonzero(changed.any(axis=0))) <= ric_columns
    # The root, the heading and the contact labels are the model's own.
    np.testing.assert_array_equal(locked[:, :4], hurried_walk[:, :4])
    # A foot in the air (heel and toe), farther from a stance than the easing reaches, stays where
    # it was drawn; a toe whose heel is held goes with the heel.
    weights = contact_weights(hurried_walk)
    reach = 2 * RAMP_FRAMES + 1
    for columns in ((0, 1), (2, 3)):
        lifted = np.ones(len(hurried_walk), dtype=bool)
        for column in columns:
            lifted &= np.convolve(weights[:, column] < 0.5, np.ones(reach), mode="same") == reach
        assert lifted.any()
        for column in columns:
            joint = FOOT_JOINTS[column]
            channels = slice(LAYOUT.ric.start + 3 * (joint - 1), LAYOUT.ric.start + 3 * joint)
            np.testing.assert_allclose(locked[lifted, channels], hurried_walk[lifted, channels], atol=1e-9)


def test_held_feet_keep_the_legs_bone_lengths(hurried_walk):
    # Moving an ankle without its knee would stretch the shin by as far as the foot is held.
    before, after = features_to_joints(hurried_walk), features_to_joints(lock_stance_feet(hurried_walk))
    for hip, knee, ankle, _ in LEGS:
        drawn_shin = np.linalg.norm(before[:, ankle] - before[:, knee], axis=-1)
        knee_left_behind = np.linalg.norm(after[:, ankle] - before[:, knee], axis=-1)
        assert np.abs(knee_left_behind - drawn_shin).max() > 0.05
        for upper, lower in ((hip, knee), (knee, ankle)):
            drawn = np.linalg.norm(before[:, lower] - before[:, upper], axis=-1)
            held = np.linalg.norm(after[:, lower] - after[:, upper], axis=-1)
            np.testing.assert_allclose(held, drawn, atol=5e-4)  # half a millimetre
        # A knee drawn bent (2 cm or more off the hip-ankle line) bends the same way when held
        # (or straightens at full reach), never backwards.
        line = after[:, ankle] - after[:, hip]
        line /= np.linalg.norm(line, axis=-1, keepdims=True)
        def bend(joints):
            offset = joints[:, knee] - joints[:, hip]
            return offset - (offset * line).sum(-1, keepdims=True) * line
        bent = np.linalg.norm(bend(before), axis=-1) > 0.02
        assert bent.mean() > 0.5
        assert ((bend(before) * bend(after)).sum(-1)[bent] > -1e-9).all()


def test_strength_zero_leaves_the_motion_alone(hurried_walk):
    np.testing.assert_array_equal(lock_stance_feet(hurried_walk, 0.0), hurried_walk)


def test_a_walk_guided_to_a_mark_keeps_its_feet_planted(monkeypatch):
    torch.set_num_threads(1)
    checkpoint = load_checkpoint("default")
    lead = SegmentRequest("a person walks forward", 60, 4)
    guided = SegmentRequest("a person walks forward", 120, 5, mark=Mark(1.0, 4.5))
    unguided = SegmentRequest("a person walks forward", 120, 5)

    def second_segment(request: SegmentRequest, **settings) -> tuple[np.ndarray, SegmentResult]:
        generator = Generator.from_checkpoint(checkpoint, steps=10, **settings)
        results = [r for r in generator.generate_timeline([lead, request]) if isinstance(r, SegmentResult)]
        return stitch(results).features[60:], results[1]

    held, result = second_segment(guided)
    alone, _ = second_segment(unguided)
    monkeypatch.setattr(root_guidance, "STANCE_LOCK", 0.0)
    loose, _ = second_segment(guided, plant_feet=0.0)
    assert result.extra["stage"]["end_error"] < 0.25  # still on its mark
    # Pulled to the mark, the model's own legs slide; held, no more than the walk left alone.
    assert sliding_share(held) < 0.5 * sliding_share(loose)
    assert sliding_share(held) <= sliding_share(alone) + 0.05


def test_held_feet_keep_a_walks_seam_smooth():
    from amd_core.evaluation.seams import seam_jerk_curve

    torch.set_num_threads(1)
    checkpoint = load_checkpoint("default")
    requests = [SegmentRequest("a person walks forward", 80, 6), SegmentRequest("someone walks ahead", 100, 7)]

    def seam_peak(**settings) -> float:
        generator = Generator.from_checkpoint(checkpoint, steps=10, **settings)
        motion = stitch([r for r in generator.generate_timeline(requests) if isinstance(r, SegmentResult)])
        return float(seam_jerk_curve(motion.joints, motion.seam_frames[0]).max())

    # The root's planting and the holds come before and after the low-pass: the seam stays as
    # smooth as with the model's own feet (a planting after the low-pass doubled it).
    assert seam_peak() <= 1.25 * seam_peak(plant_feet=0.0)
