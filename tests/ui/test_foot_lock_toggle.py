"""View > Lock feet on contact: one project setting that the viewport, the plots and exports follow."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.bvh import read_bvh
from amd_core.features import features_to_joints
from amd_core.pose.pipeline import posed_motion
from amd_core.project import load_project, save_project
from amd_core.skeleton import JOINT_NAMES
from amd_core.timeline import Take, Timeline


@pytest.fixture
def clip_timeline(shared_data) -> Timeline:
    """HumanML3D's real reference clip as the one take of a segment (its features carry contacts)."""
    features = np.load(shared_data / "humanml3d_reference" / "new_joint_vecs" / "012314.npy").astype(np.float32)
    timeline = Timeline()
    timeline.add("a person walks forward", frames=len(features))
    timeline.add_take(0, Take(features=features, seed=0, prompt="a person walks forward"))
    return timeline


def test_the_toggle_switches_what_the_viewport_and_the_plots_show(make_studio, clip_timeline, tmp_path):
    window = make_studio(clip_timeline)
    action = window.actions_by_name["foot_lock"]
    assert action.isCheckable() and action.isChecked()  # on by default
    features = clip_timeline[0].take.features
    joints = features_to_joints(features.astype(np.float64))
    locked = posed_motion(joints, features).joints()
    rigid = posed_motion(joints, features, foot_lock=False).joints()
    assert np.abs(locked - rigid).max() > 0.005  # the reference clip's feet slide a little
    np.testing.assert_allclose(window.motion.joints, locked, atol=1e-5)
    assert window.motion.contacts.any()  # the plots' and the rings' contacts are the held ones

    action.trigger()
    window.refresh_motion()
    assert not window.editor.timeline.settings.foot_lock and not window.motion.foot_lock
    np.testing.assert_allclose(window.motion.joints, rigid, atol=1e-5)
    # the NPY export writes what is shown
    npy, _ = window.files.export_npy(tmp_path / "shown.npy")
    np.testing.assert_allclose(np.load(npy), rigid, atol=1e-5)

    # an undoable edit of the project, kept when it is saved
    assert window.undo_stack.canUndo() and window.files.dirty
    save_project(tmp_path / "off.amdproj", window.editor.timeline)
    assert not load_project(tmp_path / "off.amdproj").settings.foot_lock
    window.undo_stack.undo()
    window.refresh_motion()
    assert action.isChecked() and window.editor.timeline.settings.foot_lock
    np.testing.assert_allclose(window.motion.joints, locked, atol=1e-5)


def test_exports_write_what_the_viewport_shows(make_studio, clip_timeline, tmp_path):
    window = make_studio(clip_timeline)
    path = window.files.export_bvh(tmp_path / "shown.bvh")  # metres, the project's foot lock
    motion = read_bvh(path)
    assert motion.units == "m"
    positions = motion.positions[:, [motion.names.index(name) for name in JOINT_NAMES]]
    assert np.abs(positions - window.motion.joints).max() < 1e-3
    # asked for the other way, the same takes without the lock
    features = clip_timeline[0].take.features
    rigid = posed_motion(features_to_joints(features.astype(np.float64)), features, foot_lock=False).joints()
    motion = read_bvh(window.files.export_bvh(tmp_path / "rigid.bvh", foot_lock=False))
    positions = motion.positions[:, [motion.names.index(name) for name in JOINT_NAMES]]
    assert np.abs(positions - rigid).max() < 1e-3
