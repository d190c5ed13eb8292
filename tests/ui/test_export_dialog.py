"""The export dialog: format, rig, frame rate, units, foot lock and range, then a file."""

from __future__ import annotations

import numpy as np
import pygltflib
import pytest
from PySide6.QtWidgets import QDialog

from amd_core.bvh import read_bvh
from amd_core.timeline import Take, Timeline
from amd_studio.ui import file_actions
from amd_studio.ui.file_actions import ExportOptions


@pytest.fixture
def two_segments(shared_data) -> Timeline:
    features = np.load(shared_data / "humanml3d_reference" / "new_joint_vecs" / "012314.npy").astype(np.float32)
    timeline = Timeline()
    timeline.add("a person walks forward", frames=80)
    timeline.add("then bows politely", frames=60)
    timeline.add_take(0, Take(features=features[:80], seed=1, prompt="a person walks forward"))
    timeline.add_take(1, Take(features=features[80:140], seed=2, prompt="then bows politely"))
    return timeline


def choose(monkeypatch, tmp_path, name: str, **choices):
    """Make the dialog accept with `choices` and the file dialog answer tmp_path / name."""
    def exec_(dialog: ExportOptions):
        for box, value in choices.items():
            if box == "foot_lock":
                dialog.foot_lock.setChecked(value)
            else:
                widget = getattr(dialog, box)
                widget.setCurrentIndex(widget.findData(value))
        return QDialog.DialogCode.Accepted

    monkeypatch.setattr(ExportOptions, "exec", exec_)
    monkeypatch.setattr(file_actions.QFileDialog, "getSaveFileName",
                        staticmethod(lambda *args, **kwargs: (str(tmp_path / name), "")))


def test_the_dialog_offers_formats_rigs_and_ranges(qtbot, monkeypatch):
    monkeypatch.setattr(file_actions, "find_blender", lambda: None)
    dialog = ExportOptions(selected=True)
    qtbot.addWidget(dialog)
    formats = [dialog.format.itemData(i) for i in range(dialog.format.count())]
    assert formats == [".bvh", ".glb", ".fbx", ".npy"]
    fbx = dialog.format.model().item(formats.index(".fbx"))
    assert not fbx.isEnabled() and "Blender" in fbx.toolTip()  # no Blender here: FBX is greyed out
    rigs = [dialog.rig.itemText(i) for i in range(dialog.rig.count())]
    assert rigs == ["SMPL-22", "Mixamo", "Unreal mannequin", "Rokoko", "CMU", "Bandai-Namco"]
    assert dialog.range.currentData() is True
    dialog.format.setCurrentIndex(formats.index(".glb"))
    assert dialog.rig.isEnabled() and not dialog.units.isEnabled()  # glTF is always in metres
    dialog.rig.setCurrentIndex(dialog.rig.findData("mixamo"))
    dialog.format.setCurrentIndex(formats.index(".npy"))
    assert not dialog.rig.isEnabled() and dialog.rig.currentData() == "smpl" and dialog.fps.currentData() == 20


def test_export_a_glb_of_the_whole_timeline_onto_mixamo(make_studio, two_segments, monkeypatch, tmp_path):
    window = make_studio(two_segments)
    choose(monkeypatch, tmp_path, "take", format=".glb", rig="mixamo", fps=30)
    window.actions_by_name["export_bvh"].trigger()
    assert not window.errors
    document = pygltflib.GLTF2().load(tmp_path / "take.glb")  # the suffix was added
    assert document.nodes[document.skins[0].joints[0]].name == "mixamorig:Hips"
    times = document.accessors[document.animations[0].samplers[0].input]
    assert times.count == round((window.motion.frames - 1) * 1.5) + 1


def test_export_the_selected_segment_as_a_rokoko_bvh_in_metres(make_studio, two_segments, monkeypatch, tmp_path):
    window = make_studio(two_segments)
    window.selection.select(1)
    choose(monkeypatch, tmp_path, "bow.bvh", rig="rokoko", units="m")
    window.actions_by_name["export_selected_bvh"].trigger()
    assert not window.errors
    motion = read_bvh(tmp_path / "bow.bvh", units="m")
    assert "LeftThigh" in motion.names and "Spine4" in motion.names
    assert motion.num_frames == int((window.motion.segment_index == 1).sum())


def test_export_npy_through_the_dialog(make_studio, two_segments, monkeypatch, tmp_path):
    window = make_studio(two_segments)
    choose(monkeypatch, tmp_path, "take.npy", format=".npy")
    window.actions_by_name["export_bvh"].trigger()
    assert not window.errors
    np.testing.assert_array_equal(np.load(tmp_path / "take.npy"), window.motion.joints.astype(np.float32))
    assert np.load(tmp_path / "take_features.npy").shape == (window.motion.frames, 263)


def test_import_a_cmu_clip_and_refuse_an_unmappable_one(make_studio, shared_data):
    window = make_studio(Timeline())
    assert window.files.import_bvh(shared_data / "bvh_fixtures" / "cmu_12_01_walk.bvh") == 0
    assert not window.errors and window.editor.timeline[0].locked
    assert window.files.import_bvh(shared_data / "bvh_fixtures" / "rotation_first_root.bvh") is None
    assert "no mapping onto SMPL-22" in window.errors[-1] and "l_wrist" in window.errors[-1]
