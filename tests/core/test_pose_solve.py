"""The rigid solve: generated joints -> rotations on the target skeleton's fixed bones."""

from __future__ import annotations

import numpy as np
import pytest
from pose_data import REAL_CLIPS, generated_timeline, real_clip

from amd_core.errors import InvalidInputError
from amd_core.features import features_to_joints
from amd_core.pose import RigidMotion
from amd_core.pose.pipeline import SolveCache, posed_motion
from amd_core.pose.solve import solve_rigid_motion
from amd_core.skeleton import TARGET_BONE_LENGTHS, bone_lengths


@pytest.fixture(scope="module")
def timeline():
    # The model's own joints, as the model stretches them (no planted-feet hold, which moves feet
    # up to 20 cm off the legs the network drew and re-bends the knees to reach them: the solve's
    # 99th-percentile error 22 -> 31 mm; 65 mm before the knees followed).
    return generated_timeline(plant_feet=0.0)


@pytest.fixture(scope="module")
def rigid(timeline) -> RigidMotion:
    return posed_motion(timeline.joints, timeline.features, timeline.seam_frames, foot_lock=False).motion


def _errors_mm(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64), axis=-1) * 1000


def test_generated_bones_stretch_and_the_solved_ones_do_not(timeline, rigid):
    generated = bone_lengths(timeline.joints.astype(np.float64))
    spread = np.ptp(generated, axis=0) / TARGET_BONE_LENGTHS
    assert spread.mean() > 0.05  # the model's bones change length by several percent
    solved = bone_lengths(rigid.joints())
    assert np.ptp(solved, axis=0).max() < 1e-4  # 0.1 mm
    np.testing.assert_allclose(solved.mean(axis=0), TARGET_BONE_LENGTHS, atol=1e-6)


def test_the_solve_follows_the_generated_joints_and_keeps_the_root_path(timeline, rigid):
    np.testing.assert_array_equal(rigid.root_positions, timeline.joints[:, 0].astype(np.float64))
    errors = _errors_mm(rigid.joints(), timeline.joints)
    # Measured on this timeline (10 steps of the shipped model, its own feet): median 2.7 mm,
    # 99th percentile 22 mm, the worst joint 110 mm (an ankle on a segment's last frame). Bones the model stretched cannot be followed on fixed
    # ones; the least-squares solve spreads what is left over the chain.
    assert np.median(errors) < 15.0
    assert np.percentile(errors, 99) < 70.0
    assert errors.max() < 120.0


def test_least_squares_beats_aiming_each_bone(timeline):
    aimed = solve_rigid_motion(timeline.joints, iterations=0).joints()
    refined = solve_rigid_motion(timeline.joints).joints()
    squared = lambda joints: float(((joints - timeline.joints) ** 2).sum())  # noqa: E731
    assert squared(refined) < 0.8 * squared(aimed)
    assert np.percentile(_errors_mm(refined, timeline.joints), 99) < np.percentile(_errors_mm(aimed, timeline.joints), 99)


def test_real_motion_on_the_target_skeleton_is_reproduced(reference_clip):
    # HumanML3D's reference clip already has the target's bone lengths: nothing to give up.
    joints = reference_clip["joints"].astype(np.float64)
    motion = solve_rigid_motion(joints)
    assert _errors_mm(motion.joints(), joints).max() < 1.0


def test_both_seeds_end_at_the_same_positions(timeline):
    features = timeline.features.astype(np.float64)
    from_positions = solve_rigid_motion(timeline.joints, features)
    from_rotations = solve_rigid_motion(timeline.joints, features, seed="rot6d")
    assert np.median(_errors_mm(from_positions.joints(), from_rotations.joints())) < 1.0


def test_segments_solved_alone_match_and_are_cached(timeline):
    cache = SolveCache()
    first = posed_motion(timeline.joints, timeline.features, timeline.seam_frames, cache=cache)
    assert cache.misses == len(timeline.seam_frames) + 1 and cache.hits == 0
    again = posed_motion(timeline.joints, timeline.features, timeline.seam_frames, cache=cache)
    assert cache.hits == len(timeline.seam_frames) + 1
    np.testing.assert_array_equal(first.joints(), again.joints())
    # the last segment regenerated: every one before it is taken from the cache
    segments = len(timeline.seam_frames) + 1
    changed = timeline.joints.copy()
    changed[timeline.seam_frames[-1]:] += np.array([0.0, 0.0, 0.05], dtype=np.float32)
    posed_motion(changed, timeline.features, timeline.seam_frames, cache=cache)
    assert cache.hits == segments + segments - 1
    # a timeline growing segment by segment solves each segment once
    fresh, last = SolveCache(), timeline.seam_frames[-1]
    posed_motion(timeline.joints[:last], timeline.features[:last], timeline.seam_frames[:-1], cache=fresh)
    posed_motion(timeline.joints, timeline.features, timeline.seam_frames, cache=fresh)
    assert fresh.misses == segments and fresh.hits == segments - 1


def test_decoded_real_features_with_contacts(reference_clip):
    features = reference_clip["features"].astype(np.float64)
    joints = features_to_joints(features)
    posed = posed_motion(joints, features, foot_lock=False)
    assert posed.contacts.shape == (len(joints), 4) and posed.contacts.any()
    assert _errors_mm(posed.joints(), joints).max() < 10.0


def test_real_clips_keep_their_shape(shared_data):
    for name in REAL_CLIPS[:2]:
        joints = real_clip(shared_data, name)
        errors = _errors_mm(solve_rigid_motion(joints).joints(), joints)
        assert np.median(errors) < 2.0, name


def test_a_selection_of_frames_is_the_same_motion(rigid):
    part = rigid.select(slice(10, 30))
    np.testing.assert_allclose(part.joints(), rigid.joints()[10:30], atol=1e-12)
    assert part.frames == 20 and part.fps == rigid.fps


def test_bad_input_is_refused_clearly(timeline):
    with pytest.raises(InvalidInputError, match="joints must be"):
        solve_rigid_motion(np.zeros((10, 21, 3)))
    with pytest.raises(InvalidInputError, match="one row per joint frame"):
        solve_rigid_motion(timeline.joints, timeline.features[:-1])
    with pytest.raises(InvalidInputError, match="seed"):
        solve_rigid_motion(timeline.joints, seed="rot6d")
    with pytest.raises(InvalidInputError, match="NaN"):
        broken = timeline.joints.copy()
        broken[3, 4, 1] = np.nan
        solve_rigid_motion(broken)


def test_a_placeholder_motion_with_every_joint_at_the_root_stands_in_the_rest_pose():
    joints = np.zeros((30, 22, 3))
    joints[..., 1] = 0.9
    posed = posed_motion(joints)
    assert np.isfinite(posed.joints()).all()
    assert np.ptp(bone_lengths(posed.joints()), axis=0).max() < 1e-6
