"""The user flows of the studio end to end, with a real (freshly initialised) AMD model.

Each test drives the main window through its actions as a user would and checks what the
user would see: statuses, takes, the motion the viewport plays, files on disk.
"""

from __future__ import annotations


import numpy as np
import pytest

from amd_core.bvh import read_bvh
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.stitching import stitch
from amd_core.pose.pipeline import posed_motion
from amd_core.project import find_recoveries, load_project
from amd_core.skeleton import JOINT_NAMES
from amd_core.timeline import SegmentState, Timeline

GENERATION_TIMEOUT_MS = 120_000


def three_prompts() -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=48)
    timeline.add("then bows politely", frames=40)
    timeline.add("then waves the right hand")  # auto: the duration predictor decides
    return timeline


def states(window) -> list[SegmentState]:
    return [segment.status.state for segment in window.editor.timeline.segments]


def run(window, qtbot, action: str) -> None:
    window.actions_by_name[action].trigger()
    assert not window.errors, window.errors
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert not window.errors, window.errors


def held(window, index: int) -> SegmentResult:
    take = window.editor.timeline[index].take
    return SegmentResult(index, take.prompt, take.seed, take.feature_rows, take.features.copy())


def regenerate_directly(loaded_model, prompt: str, frames: int, seed: int, previous, index: int) -> np.ndarray:
    """What the plain generator makes for these inputs, outside the studio."""
    result = None
    for item in loaded_model.generator.generate_segment(SegmentRequest(prompt, frames, seed), previous, index):
        result = item
    return result.features


@pytest.fixture
def generated(make_studio, qtbot):
    window = make_studio(three_prompts())
    run(window, qtbot, "generate_all")
    return window


def test_generate_all_fills_every_segment_and_the_viewport_plays_them(generated, loaded_model):
    window = generated
    timeline = window.editor.timeline
    assert states(window) == [SegmentState.DONE] * 3
    assert [len(s.takes) for s in timeline.segments] == [1, 1, 1]
    assert timeline[0].take.feature_rows == 48 and timeline[1].take.feature_rows == 40
    # the auto segment got the duration predictor's length, shown in the inspector
    assert timeline[2].predicted_frames == timeline[2].take.feature_rows
    assert len(timeline[2].predicted_distribution) == 41
    # the viewport plays the stitched motion of the three takes, on fixed bones, feet locked
    expected = stitch([held(window, i) for i in range(3)])
    assert window.motion.frames == expected.frames == timeline.total_frames()
    shown = posed_motion(expected.joints, expected.features, expected.seam_frames).joints()
    np.testing.assert_allclose(window.motion.joints, shown, atol=1e-5)
    assert window.motion.seams == (48, 88)
    assert [round(t * 20) for t in window.plots.seam_times] == [48, 88]
    assert window.playback.clock.length == expected.frames
    # the GUI thread kept processing events while the model ran (a model run on the GUI
    # thread would let the heartbeat tick once at most); how long it stalls is measured by
    # benchmarks/bench_studio_stall.py
    assert window.stall_meter.ticks >= 3
    assert "stall" in window.stall_label.text()
    assert "untrained" in window.model_label.text()
    assert timeline.settings.model_hash == loaded_model.content_hash


def test_regenerating_segment_two_holds_segment_one_and_keeps_the_old_take(generated, qtbot, loaded_model):
    window = generated
    timeline = window.editor.timeline
    first = timeline[0].take.features.tobytes()
    old_take = timeline[1].take
    window.selection.select(1)
    run(window, qtbot, "regenerate")

    assert timeline[0].take.features.tobytes() == first  # byte-identical
    segment = timeline[1]
    assert len(segment.takes) == 2 and segment.active_take == 1 and segment.takes[0] is old_take
    assert segment.seed == segment.take.seed != old_take.seed
    # segment 2 was conditioned on segment 1 as it is: the plain generator, given segment 1
    # as the previous segment, makes exactly the new take
    direct = regenerate_directly(loaded_model, segment.prompt, 40, segment.seed, held(window, 0), 1)
    assert direct.tobytes() == segment.take.features.tobytes()
    # and it plays from where segment 1 ends: its root path continues segment 1's
    motion = window.motion
    expected = stitch([held(window, 0), held(window, 1), held(window, 2)])
    np.testing.assert_array_equal(motion.joints[48:88, 0], expected.joints[48:88, 0])  # the root as decoded
    shown = posed_motion(expected.joints, expected.features, expected.seam_frames).joints()
    np.testing.assert_allclose(motion.joints[48:88], shown[48:88], atol=1e-5)
    seam_step = np.linalg.norm(motion.joints[48, 0, [0, 2]] - motion.joints[47, 0, [0, 2]])
    velocity = np.linalg.norm(timeline[0].take.features[-1, 1:3])  # segment 1's last root step
    assert seam_step == pytest.approx(velocity, abs=1e-4)
    # segment 3 was made from the old segment 2: stale, and one action refreshes it
    assert states(window) == [SegmentState.DONE, SegmentState.DONE, SegmentState.STALE]
    third = timeline[2].take
    run(window, qtbot, "refresh_stale")
    assert states(window) == [SegmentState.DONE] * 3
    assert len(timeline[2].takes) == 2 and timeline[2].takes[0] is third
    assert timeline[1].take.features.tobytes() == segment.take.features.tobytes()

    # flipping back to the first take of segment 2 (Segment > Previous take)
    window.actions_by_name["previous_take"].trigger()
    assert timeline[1].take is old_take
    # undo/redo walk through the generation history too
    window.actions_by_name["undo"].trigger()
    assert timeline[1].active_take == 1
    while timeline[2].active_take == 1 or len(timeline[1].takes) == 2:
        window.actions_by_name["undo"].trigger()
    assert timeline[1].take is old_take and timeline[2].take is third
    window.actions_by_name["redo"].trigger()
    assert timeline[1].active_take == 1


def test_cancel_stops_within_a_step_and_leaves_nothing_half_done(make_studio, qtbot, loaded_model, monkeypatch):
    monkeypatch.setattr(loaded_model.generator, "steps", 60)  # long enough to cancel in the middle
    window = make_studio(three_prompts())
    timeline = window.editor.timeline
    previews = []
    window.generation.preview.connect(lambda joints, start: previews.append(joints))
    window.actions_by_name["generate_all"].trigger()
    assert window.actions_by_name["cancel"].isEnabled()
    qtbot.waitUntil(lambda: timeline[0].status.state is SegmentState.GENERATING
                    and timeline[0].status.progress > 0, timeout=GENERATION_TIMEOUT_MS)
    assert states(window)[1:] == [SegmentState.QUEUED] * 2
    # the viewport shows the model's current estimate while it denoises
    assert previews and previews[-1].shape == (48, 22, 3)
    assert window.viewport._preview is not None
    steps_after_cancel = []
    timeline.segment_changed.connect(
        lambda index: steps_after_cancel.append(index)
        if timeline[index].status.state is SegmentState.GENERATING else None)
    window.actions_by_name["cancel"].trigger()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert len(steps_after_cancel) <= 1  # the step under way when Cancel was pressed, at most
    assert states(window) == [SegmentState.EMPTY] * 3
    assert all(not s.takes for s in timeline.segments)
    assert window.viewport._preview is None
    assert not window.actions_by_name["cancel"].isEnabled()
    assert window.undo_stack.count() == 0  # nothing to undo: nothing changed


def test_auto_segments_show_the_predicted_duration_before_generating(make_studio, qtbot, loaded_model):
    window = make_studio(three_prompts())
    timeline = window.editor.timeline
    qtbot.waitUntil(lambda: timeline[2].predicted_frames is not None, timeout=GENERATION_TIMEOUT_MS)
    expected = loaded_model.generator.predict_duration("then waves the right hand").frames
    assert timeline[2].predicted_frames == expected == timeline[2].display_frames
    assert timeline[0].predicted_frames is None  # a fixed length is not predicted
    window.selection.select(2)
    assert window.inspector.predicted.text().startswith(f"{expected} frames")
    assert len(window.inspector.chart.distribution) == 41
    # a new prompt asks again
    window.editor.set_prompt(2, "then jumps high")
    assert timeline[2].predicted_frames is None
    qtbot.waitUntil(lambda: timeline[2].predicted_frames is not None, timeout=GENERATION_TIMEOUT_MS)
    assert timeline[2].predicted_frames == loaded_model.generator.predict_duration("then jumps high").frames


def test_save_and_reopen_gives_the_identical_project(generated, make_studio, tmp_path):
    window = generated
    window.editor.set_locked(0, True)
    path = tmp_path / "dance.amdproj"
    assert window.files.save_to(path)
    assert window.windowTitle().startswith("dance.amdproj —")
    reopened = make_studio(load_project(path), project_path=path)
    assert reopened.editor.timeline.segments == window.editor.timeline.segments
    assert reopened.editor.timeline.settings == window.editor.timeline.settings
    np.testing.assert_array_equal(reopened.motion.joints, window.motion.joints)
    # File > Open of the same file in the first window
    window.editor.set_prompt(0, "edited after saving")
    assert window.files.open_path(path)  # unsaved edit: the fixture answers "discard"
    assert window.editor.timeline[0].prompt == "a person walks forward"
    assert str(path.resolve()) in window.files.recent()


def test_a_damaged_project_is_reported_and_nothing_changes(make_studio, tmp_path):
    window = make_studio(three_prompts())
    before = window.editor.timeline.segments
    path = tmp_path / "broken.amdproj"
    path.write_text('{"format": "amdproj", "version": 1, "segments": [')
    assert not window.files.open_path(path)
    assert window.errors and "broken.amdproj" in window.errors[-1] and "damaged JSON" in window.errors[-1]
    assert window.editor.timeline.segments is before
    assert path.read_text() == '{"format": "amdproj", "version": 1, "segments": ['
    newer = tmp_path / "newer.amdproj"
    newer.write_text('{"format": "amdproj", "version": 7, "segments": []}')
    assert not window.files.open_path(newer)
    assert "newer AMD Studio" in window.errors[-1]


def test_export_bvh_of_the_whole_timeline_reads_back(generated, tmp_path):
    window = generated
    path = window.files.export_bvh(tmp_path / "dance.bvh", fps=20, units="cm")
    motion = read_bvh(path)
    assert motion.names[: len(JOINT_NAMES)] == JOINT_NAMES or set(JOINT_NAMES) <= set(motion.names)
    assert motion.num_frames == window.motion.frames
    assert motion.fps == pytest.approx(20.0)
    order = [motion.names.index(name) for name in JOINT_NAMES]
    # the root path is exact; the untrained model's joints do not keep bone lengths, so
    # the file keeps their bone directions on the target skeleton's lengths
    np.testing.assert_allclose(motion.positions[:, order[0]], window.motion.joints[:, 0], atol=1e-3)
    # resampled for tools that want 30 or 60 fps, in metres if asked
    faster = read_bvh(window.files.export_bvh(tmp_path / "dance60.bvh", fps=60, units="m"), units="m")
    assert faster.fps == pytest.approx(60.0)
    assert abs(faster.num_frames - (window.motion.frames - 1) * 3 - 1) <= 1
    np.testing.assert_allclose(faster.positions[::3, order[0]], window.motion.joints[:, 0], atol=1e-3)
    npy, features = window.files.export_npy(tmp_path / "dance.npy")
    np.testing.assert_array_equal(np.load(npy), window.motion.joints)
    assert np.load(features).shape == (window.motion.frames, 263)


def test_export_without_motion_says_what_to_do(make_studio, tmp_path):
    window = make_studio(three_prompts())
    window.actions_by_name["export_bvh"].trigger()
    assert window.errors and "has no motion yet: generate it first" in window.errors[-1]


def test_import_a_real_clip_export_it_and_continue_from_it(make_studio, qtbot, loaded_model, shared_data, tmp_path):
    clip = shared_data / "bandai" / "Bandai-Namco-Research-Motiondataset-1" / "data" / "dataset-1_bow_active_001.bvh"
    window = make_studio(Timeline())
    index = window.files.import_bvh(clip)
    assert index == 0 and not window.errors
    segment = window.editor.timeline[0]
    assert segment.locked and segment.status.state is SegmentState.DONE and segment.source == str(clip)

    # the imported clip exports back to BVH pose for pose (within 1 mm)
    exported = window.files.export_bvh(tmp_path / "bow.bvh", selected=True)
    assert exported is not None, window.errors
    back = read_bvh(exported)
    order = [back.names.index(name) for name in JOINT_NAMES]
    frames = window.motion.segment_index == 0
    np.testing.assert_allclose(back.positions[:, order], window.motion.joints[frames], atol=1e-3)

    # a prompt after it continues from the clip
    window.editor.add("then waves the right hand", frames=40)
    window.selection.select(1)
    run(window, qtbot, "generate_from")
    new = window.editor.timeline[1]
    direct = regenerate_directly(loaded_model, new.prompt, 40, new.seed, held(window, 0), 1)
    assert direct.tobytes() == new.take.features.tobytes()
    assert window.editor.timeline[0].take is segment.take  # the locked clip was held, not regenerated
    # Generate all skips the locked clip too
    run(window, qtbot, "generate_all")
    assert len(window.editor.timeline[0].takes) == 1 and len(window.editor.timeline[1].takes) == 2


def test_an_unreadable_clip_is_reported(make_studio, tmp_path):
    window = make_studio(Timeline())
    bad = tmp_path / "bad.bvh"
    bad.write_text("HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 zero\n")
    assert window.files.import_bvh(bad) is None
    assert "bad.bvh" in window.errors[-1]
    assert len(window.editor.timeline) == 0


def test_autosave_protects_unsaved_work_until_a_clean_close(make_studio, tmp_path):
    window = make_studio(three_prompts())
    assert window.files.autosave() is None  # nothing changed yet
    window.editor.set_prompt(0, "a person runs in a circle")
    written = window.files.autosave()
    assert written is not None and written.exists()
    recoveries = find_recoveries(window.files.autosave_folder)
    assert [r.autosave for r in recoveries] == [written]
    assert load_project(written)[0].prompt == "a person runs in a circle"
    # recovering it in a new window brings the edit back as unsaved work
    other = make_studio(Timeline())
    assert other.files.open_recovered(written, None)
    assert other.editor.timeline[0].prompt == "a person runs in a circle"
    assert other.files.dirty and other.windowTitle().startswith("Untitled *")
    window.files.close_cleanly()
    assert find_recoveries(window.files.autosave_folder) == []
