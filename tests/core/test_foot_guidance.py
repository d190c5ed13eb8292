"""Planted feet: the root's travel follows the stance foot, so a foot the model calls planted stays put."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.checkpoint import load_checkpoint
from amd_core.errors import InvalidInputError
from amd_core.features import features_to_joints
from amd_core.generation.foot_guidance import plant_feet
from amd_core.generation.generator import Generator
from amd_core.skeleton import FOOT_JOINTS

FPS = 20


def sliding(features: np.ndarray) -> float:
    """Share of planted frames whose foot moves faster than 0.25 m/s over the floor (as bench_seams counts)."""
    joints = features_to_joints(np.asarray(features, dtype=np.float64))
    feet = joints[:, list(FOOT_JOINTS)][..., [0, 2]]
    speed = np.linalg.norm(np.diff(feet, axis=0), axis=-1) * FPS
    planted = features[:-1, 259:263] > 0.5
    return float((speed[planted] > 0.25).mean())


def path_length(features: np.ndarray) -> float:
    root = features_to_joints(np.asarray(features, dtype=np.float64))[:, 0, [0, 2]]
    return float(np.linalg.norm(np.diff(root, axis=0), axis=-1).sum())


def test_a_gliding_walk_gets_its_feet_back_on_the_floor_and_a_real_one_is_left_as_it_was(reference_clip):
    walk = reference_clip["features"].astype(np.float64)  # a captured walk, 8.5 s
    planted = plant_feet(walk)
    assert sliding(planted) <= sliding(walk) + 0.01
    moved = np.abs(features_to_joints(planted.astype(np.float64)) - features_to_joints(walk)).max()
    assert moved < 0.2  # metres, over the whole walk: the capture's own travel stands
    np.testing.assert_array_equal(planted[:, 4:], walk[:, 4:].astype(np.float32))  # only the root's travel changes

    gliding = walk.copy()
    gliding[:, 2] += 0.01  # the root drifts 0.2 m/s ahead of its legs: every planted foot skates
    assert sliding(gliding) > 1.5 * sliding(walk)
    # A root allowed to give up a tenth of its travel follows its stance foot again; at the default
    # (all of its travel kept) the glide stays in the root and the stance lock holds the feet.
    fixed = plant_feet(gliding, keep_pace=0.9)
    assert sliding(fixed) < 0.5 * sliding(gliding)
    assert sliding(fixed) <= sliding(walk) + 0.02


def test_feet_in_the_air_keep_their_travel_and_a_strength_of_zero_changes_nothing(reference_clip):
    flight = reference_clip["features"].astype(np.float64).copy()
    flight[:, 259:263] = 0.0  # no foot down: a jump's travel is its own
    np.testing.assert_allclose(plant_feet(flight), flight.astype(np.float32), atol=1e-5)
    walk = reference_clip["features"]
    np.testing.assert_array_equal(plant_feet(walk, strength=0.0), walk.astype(np.float32))


def test_a_run_drawn_with_a_walk_s_steps_keeps_most_of_its_pace(reference_clip):
    walk = reference_clip["features"].astype(np.float64).copy()
    rushing = walk.copy()
    rushing[:, 1:3] *= 2.5  # the root travels 2.5 times as far as the legs stride
    fixed = plant_feet(rushing)
    assert path_length(fixed) >= 0.75 * path_length(rushing)  # the prompt's pace wins over the feet
    assert sliding(fixed) <= sliding(rushing)


def test_the_default_plants_its_feet_and_bad_shares_are_refused():
    checkpoint = load_checkpoint("default")
    assert Generator.from_checkpoint(checkpoint).plant_feet == 1.0
    assert Generator.from_checkpoint(checkpoint, plant_feet=0.0).plant_feet == 0.0
    with pytest.raises(InvalidInputError, match="plant_feet must lie in 0..1"):
        Generator.from_checkpoint(checkpoint, plant_feet=2.0)


def test_a_segment_that_keeps_all_its_pace_still_loses_no_travel_to_its_feet(reference_clip):
    rushing = reference_clip["features"].astype(np.float64).copy()
    rushing[:, 1:3] *= 2.5
    at_most_ten_percent = plant_feet(rushing, keep_pace=0.9)
    all_of_it = plant_feet(rushing, keep_pace=1.0)
    assert path_length(all_of_it) >= 0.97 * path_length(rushing)  # the sway may go, the travel stays
    assert path_length(all_of_it) > path_length(at_most_ten_percent)
    assert sliding(all_of_it) <= sliding(rushing)


def test_the_generator_passes_its_plant_pace_and_refuses_a_bad_one():
    checkpoint = load_checkpoint("default")
    assert Generator.from_checkpoint(checkpoint, plant_pace=1.0).plant_pace == 1.0
    with pytest.raises(InvalidInputError, match="plant_pace must lie in 0.5..1"):
        Generator.from_checkpoint(checkpoint, plant_pace=0.2)
