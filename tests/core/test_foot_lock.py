"""Foot lock: contacts confirmed by height and speed, feet pinned by two-bone IK, no pops."""

from __future__ import annotations

import numpy as np
import pytest
from pose_data import REAL_CLIPS, generated_timeline, real_clip

from amd_core.errors import InvalidInputError
from amd_core.features import foot_contacts
from amd_core.pose.foot_lock import DEFAULT_SETTINGS, _runs, detect_contacts, lock_feet
from amd_core.pose.metrics import jerk, peak_jerk, toe_sliding
from amd_core.pose.pipeline import posed_motion
from amd_core.pose.solve import solve_rigid_motion
from amd_core.skeleton import bone_lengths

WALK = REAL_CLIPS[0]
FEET = [7, 10, 8, 11]  # the contact columns' joints
LEG_JOINTS = {4, 5, 7, 8, 10, 11}  # what foot lock may move: knees, ankles, toes


def boundary_jerk(joints: np.ndarray, contacts: np.ndarray) -> float:
    """The largest foot jerk (m/s^3) within the blend of any contact's start or end."""
    values = jerk(joints)[:, FEET]
    reach = DEFAULT_SETTINGS.ease_frames + 3
    peaks = [values[max(edge - reach, 0): edge + reach, column].max()
             for column in range(len(FEET)) for start, stop in _runs(contacts[:, column]) for edge in (start, stop)
             if len(values[max(edge - reach, 0): edge + reach])]
    return max(peaks, default=0.0)


@pytest.fixture(scope="module")
def real_level(shared_data):
    """Toe sliding of real motion on its contact frames: the clips pooled."""
    speeds = []
    for name in REAL_CLIPS:
        joints = real_clip(shared_data, name)
        contacts = detect_contacts(joints)
        step = np.linalg.norm(np.diff(joints[:, [10, 11]], axis=0), axis=-1) * 20
        speeds.append(np.concatenate([step, step[-1:]])[contacts[:, [1, 3]]])
    speeds = np.concatenate(speeds)
    # Measured: 14.6% of 973 contact frames over 0.25 m/s, median 0.045 m/s (the 13.5%
    # and 0.007 m/s were on another set of clips; pooled over all 874 Bandai clips, long stands
    # included, this measure gives 5.8% and 0.006 m/s).
    return float((speeds > 0.25).mean()), float(np.median(speeds))


def with_slide(joints: np.ndarray, contacts: np.ndarray, speed: float = 0.4) -> np.ndarray:
    """The clip with each planted foot drifting forward at `speed` (m/s), caught up in the swing."""
    slid = joints.copy()
    frames = len(joints)
    for knee, ankle, toe, column in ((4, 7, 10, 1), (5, 8, 11, 3)):
        drift = np.zeros(frames)
        for start, stop in _runs(contacts[:, column]):
            drift[start:stop] = np.arange(stop - start) * speed / 20.0
            back = np.arange(1, min(8, frames - stop) + 1)
            drift[stop: stop + len(back)] = drift[stop - 1] * (1.0 - back / len(back))
        shift = drift[:, None] * np.array([0.0, 0.0, 1.0])
        slid[:, [ankle, toe]] += shift[:, None]
        slid[:, knee] += 0.5 * shift
    return slid


def test_contacts_are_confirmed_by_height_and_speed():
    frames = 40
    joints = np.zeros((frames, 22, 3))
    joints[:, :, 1] = np.linspace(1.0, 0.0, 22)[None] * 0.9 + 0.05
    joints[:, [7, 8], 1], joints[:, [10, 11], 1] = 0.1, 0.02
    channels = np.ones((frames, 4))
    joints[20:, 7, 1] = joints[20:, 10, 1] = 0.4  # the left foot lifted, still "in contact"
    joints[:, 11, 2] = np.arange(frames) * 0.1  # the right toe moving at 2 m/s
    channels[5, 2] = 0.0  # a one-frame gap in the right ankle's contact
    contacts = detect_contacts(joints, channels)
    assert contacts[:18, 0].all() and not contacts[21:, 0].any()  # height
    assert not contacts[:, 3].any()  # speed
    assert contacts[:, 2].all()  # the gap is closed
    # without channels HumanML3D's rule stands in
    still = detect_contacts(joints)
    assert still[:18, 1].all() and not still[:, 3].any()


def test_a_real_walk_with_synthetic_slide_is_pinned_back(shared_data, real_level):
    joints = real_clip(shared_data, WALK)
    channels = np.concatenate([foot_contacts(joints), foot_contacts(joints)[-1:]])  # what a model would say
    real = toe_sliding(joints, detect_contacts(joints, channels))
    slid = solve_rigid_motion(with_slide(joints, channels > 0.5))
    contacts = detect_contacts(slid.joints(), channels)
    before = toe_sliding(slid.joints(), contacts)
    locked = lock_feet(slid, contacts)
    after = toe_sliding(locked.joints(), contacts)
    # Measured: the real walk 14.8% over 0.25 m/s (median 0.039 m/s); slid 100% (0.39 m/s);
    # locked 1.4% (0.000 m/s), the blends' peak jerk 981 m/s^3 against the slid clip's 974.
    assert before.share > 0.5 and before.median_speed > 0.3  # the slide is there ...
    assert after.share <= real.share and after.share <= real_level[0]  # ... and gone, to the real level
    assert after.median_speed <= real.median_speed
    assert boundary_jerk(locked.joints(), contacts) <= 1.1 * boundary_jerk(slid.joints(), contacts)


def test_generated_feet_slide_less_than_real_ones_once_locked(real_level):
    # The model's own feet, unplanted by the sampler: what the export's lock has to pin at worst.
    timeline = generated_timeline(plant_feet=0.0)
    rigid = posed_motion(timeline.joints, timeline.features, timeline.seam_frames, foot_lock=False)
    locked = posed_motion(timeline.joints, timeline.features, timeline.seam_frames)
    contacts = locked.contacts
    raw = toe_sliding(timeline.joints, contacts)
    after = toe_sliding(locked.joints(), contacts)
    # Measured: raw 52% of 701 contact frames over 0.25 m/s (median 0.27 m/s); locked 8.6%
    # (median 0.000 m/s); real 14.6% (median 0.045 m/s). Peak jerk 2540 -> 1941 m/s^3.
    assert raw.share > 0.3
    assert after.share <= real_level[0] and after.median_speed <= real_level[1]
    # Little new jerk where locks begin and end, none anywhere else. With the default model of
    # step 6,000 (low-passed motion) the boundaries read 1,554 -> 1,880 m/s^3 (1.21x): a
    # lock's blend is now the sharpest thing in an otherwise smooth walk.
    assert boundary_jerk(locked.joints(), contacts) <= 1.25 * boundary_jerk(rigid.joints(), contacts)
    assert peak_jerk(locked.joints()) <= 1.1 * peak_jerk(rigid.joints())


def test_the_lock_moves_only_the_legs_and_keeps_every_bone(shared_data):
    timeline = generated_timeline()
    rigid = posed_motion(timeline.joints, timeline.features, timeline.seam_frames, foot_lock=False).motion
    locked = posed_motion(timeline.joints, timeline.features, timeline.seam_frames).motion
    np.testing.assert_array_equal(locked.root_positions, rigid.root_positions)
    np.testing.assert_array_equal(locked.offsets, rigid.offsets)
    moved = np.abs(locked.joints() - rigid.joints()).max(axis=(0, 2)) > 1e-9
    assert set(np.flatnonzero(moved)) <= LEG_JOINTS and moved[[10, 11]].all()
    assert np.ptp(bone_lengths(locked.joints()), axis=0).max() < 1e-4


def test_lock_without_contacts_changes_nothing(shared_data):
    motion = solve_rigid_motion(real_clip(shared_data, WALK))
    assert lock_feet(motion, np.zeros((motion.frames, 4), dtype=bool)) is motion
    with pytest.raises(InvalidInputError, match="contacts must be"):
        lock_feet(motion, np.zeros((motion.frames, 3), dtype=bool))
