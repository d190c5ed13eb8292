"""Generation controls in the studio: sampling per project and segment, seam scores, in-betweens."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.evaluation.seam_score import REAL_PEAK_JERK_HIGH
from amd_core.generation.sampling_choice import SamplingChoice
from amd_core.timeline import SegmentState, Take, Timeline
from amd_studio.ui import timeline_marks
from amd_studio.ui.generation_plan import plan_generation

GENERATION_TIMEOUT_MS = 120_000


def generate(window, qtbot, start) -> None:
    start()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert not window.errors, window.errors


def three_segments() -> Timeline:
    timeline = Timeline()
    for prompt in ("a person walks forward", "a person waves", "a person bows"):
        timeline.add(prompt, frames=40)
    return timeline


def still_take(seed: int, offset: float = 0.0) -> Take:
    """A motion standing still; `offset` moves every joint by that many metres (a jump at its seam)."""
    features = np.zeros((40, 263), np.float32)
    features[:, 3] = 0.9
    features[:, 4:67] = offset
    return Take(features=features, seed=seed, prompt="a person stands")


def test_the_project_sampling_names_the_models_own_and_changing_it_stales_undoably(make_studio, qtbot):
    window = make_studio(three_segments())
    timeline = window.editor.timeline
    generate(window, qtbot, window.generation.generate_all)
    panel = window.sampling.panel
    assert panel.project.steps.specialValueText() == "model's (4)"  # the loaded checkpoint's steps
    assert panel.project.steps.text() == "model's (4)"
    assert panel.project.side.text() == "model's (0)"  # this model's side guidance: off

    panel.project.steps.setValue(2)
    assert timeline.settings.sampling == SamplingChoice(steps=2)
    assert [s.status.state for s in timeline.segments] == [SegmentState.STALE] * 3
    assert panel.segment.steps.specialValueText() == "project's (2)"
    assert window.undo_stack.undoText() == "Set project sampling"
    window.undo_stack.undo()
    assert timeline.settings.sampling.empty
    assert [s.status.state for s in timeline.segments] == [SegmentState.DONE] * 3
    assert panel.project.steps.text() == "model's (4)"


def test_a_segment_override_shows_a_badge_and_reaches_the_sampler(make_studio, qtbot):
    window = make_studio(three_segments())
    timeline = window.editor.timeline
    window.selection.select(1)
    panel = window.sampling.panel
    panel.segment.steps.setValue(2)
    panel.segment.sampler.setCurrentIndex(panel.segment.sampler.findData("amd"))
    assert timeline[1].sampling == SamplingChoice(steps=2, sampler="amd")
    assert window.timeline_view.block_badges == {timeline[1].id: "2 steps · AMD"}
    assert "Own sampling: 2 steps · AMD" in window.timeline_view.block_tooltip(1)
    assert panel.segment_box.title() == "Sampling: segment 2" and panel.use_project.isEnabled()

    panel.project.guidance.setValue(3.0)  # the segment keeps its own steps and takes this guidance
    request = plan_generation(timeline, [0, 1, 2]).steps[1].request
    assert request.sampling == SamplingChoice(steps=2, guidance=3.0, sampler="amd")

    totals: dict[str, set[int]] = {}
    controller = window.generation
    on_progress = controller._on_progress

    def record(segment_id, step, total, joints):
        totals.setdefault(segment_id, set()).add(total)
        on_progress(segment_id, step, total, joints)

    controller._on_progress = record
    generate(window, qtbot, controller.generate_all)
    assert totals[timeline[1].id] == {2} and totals[timeline[0].id] == {4}  # its own steps, the model's

    panel.use_project.click()
    assert timeline[1].sampling.empty and window.timeline_view.block_badges == {}

    panel.segment.side.setValue(0.0)  # a segment may turn the side guidance off for itself
    assert timeline[1].sampling == SamplingChoice(side_guidance=0.0)
    assert plan_generation(timeline, [0, 1, 2]).steps[1].request.sampling.side_guidance == 0.0
    panel.segment.side.setValue(panel.segment.side.minimum())  # back to the project's
    assert timeline[1].sampling.empty


def test_bad_sampling_input_never_reaches_the_document(make_studio):
    window = make_studio(three_segments())
    panel = window.sampling.panel
    panel.project.guidance.setValue(-0.2)  # below every real weight: the model's own
    assert window.editor.timeline.settings.sampling.empty
    assert panel.project.guidance.maximum() == 20.0 and panel.project.steps.maximum() == 1000


def test_seams_are_scored_on_the_timeline_and_in_the_plots_with_a_warning_above_the_real_range(make_studio):
    timeline = Timeline()
    for seed in range(3):
        timeline.add("a person stands", frames=40)
    timeline.add_take(0, still_take(0))
    timeline.add_take(1, still_take(1))           # smooth seam 1|2
    timeline.add_take(2, still_take(2, 0.3))      # every joint jumps 30 cm at seam 2|3
    window = make_studio(timeline)
    view = window.timeline_view
    scores = view.seam_scores
    assert [(s.after, s.frame) for s in scores] == [(1, 40), (2, 80)]
    assert not scores[0].above_real and scores[1].above_real and scores[1].peak_jerk > REAL_PEAK_JERK_HIGH
    hover = timeline_marks.seam_centre(view, scores[1])
    assert timeline_marks.seam_at(view, hover) == scores[1]
    assert f"{scores[1].peak_jerk:.0f} m/s³" in scores[1].describe() and "above the real range" in scores[1].describe()
    image = view.grab().toImage()
    colour = image.pixelColor(int(hover.x()), int(hover.y()))
    assert colour.red() > 200 and colour.green() < 140  # the warning colour at the rough seam

    markers = window.plots.seam_markers.points()
    assert [round(p.pos().x() * 20) for p in markers] == [40, 80]
    assert markers[1].brush().color() == timeline_marks.SEAM_WARNING
    assert markers[0].brush().color() == timeline_marks.SEAM_OK

    timeline.set_prompt(2, "a person jumps")  # stale now: its seam is not scored
    assert [s.after for s in view.seam_scores] == [1]


def test_regenerate_in_between_holds_both_neighbours_and_undoes(make_studio, qtbot):
    window = make_studio(three_segments())
    timeline = window.editor.timeline
    generate(window, qtbot, window.generation.generate_all)
    first, last = timeline[0].take, timeline[2].take
    window.selection.select(1)
    generate(window, qtbot, window.actions_by_name["regenerate_inbetween"].trigger)
    assert len(timeline[1].takes) == 2
    assert timeline[0].take is first and timeline[2].take.features.tobytes() == last.features.tobytes()
    assert [s.status.state for s in timeline.segments] == [SegmentState.DONE] * 3  # the next one stays done
    assert window.undo_stack.undoText() == "Regenerate in-between segment 2"
    window.undo_stack.undo()
    assert timeline[1].active_take == 0 and timeline[2].take is last
    assert timeline[2].status.state is SegmentState.DONE  # back on the take it was made on


def test_regenerate_across_a_seam_makes_a_new_take_after_it_and_keeps_the_one_before(make_studio, qtbot):
    window = make_studio(three_segments())
    timeline = window.editor.timeline
    generate(window, qtbot, window.generation.generate_all)
    scores = window.timeline_view.seam_scores
    assert [s.after for s in scores] == [1, 2]
    first = timeline[0].take
    actions = window.seams.seam_actions(scores[0])
    assert [a.text() for a in actions] == ["Regenerate across this seam"]
    generate(window, qtbot, actions[0].trigger)
    assert len(timeline[1].takes) == 2 and len(timeline[0].takes) == 1 and timeline[0].take is first
    assert timeline[2].status.state is SegmentState.DONE  # in between: the seam after it stays

    window.editor.set_locked(1, True)  # the segment after the seam is locked: the one before ends on it
    generate(window, qtbot, window.seams.seam_actions(window.timeline_view.seam_scores[0])[0].trigger)
    assert len(timeline[0].takes) == 2 and len(timeline[1].takes) == 2


def test_an_in_between_without_a_next_motion_says_what_to_do(make_studio, qtbot):
    window = make_studio(three_segments())
    window.selection.select(2)
    window.actions_by_name["regenerate_inbetween"].trigger()
    assert window.errors and "no next segment" in window.errors[-1] and "use Regenerate" in window.errors[-1]
    assert not window.generation.busy


@pytest.mark.parametrize("index", [0])
def test_the_in_between_is_in_the_generate_menu_and_the_block_menu(make_studio, index):
    window = make_studio(three_segments())
    action = window.actions_by_name["regenerate_inbetween"]
    assert action in window.timeline_view.context_actions
    menus = [a.menu() for a in window.menuBar().actions() if a.menu() is not None]
    assert any(action in menu.actions() for menu in menus)


def test_a_new_seed_asks_for_a_take_kept_apart_from_the_segments_takes_of_that_prompt_and_its_own_seed_does_not():
    timeline = Timeline()
    timeline.add("a person stands", frames=40, seed=3)
    timeline.add_take(0, still_take(3))
    timeline.add_take(0, still_take(4, offset=0.1))
    other_prompt = still_take(5, offset=0.2)
    timeline.add_take(0, Take(features=other_prompt.features, seed=5, prompt="a person bows"))
    again = plan_generation(timeline, [0], {0: 99}).steps[0].request
    assert again.seed == 99 and len(again.away_from) == 2      # both takes of "a person stands"
    np.testing.assert_array_equal(again.away_from[1], timeline[0].takes[1].features)
    refresh = plan_generation(timeline, [0]).steps[0].request  # the same seed: reproduce, do not spread
    assert refresh.away_from == ()


def test_a_model_with_a_harder_weight_after_a_past_names_both(qtbot):
    from amd_studio.ui.sampling_panel import SamplingFields

    fields = SamplingFields("project")
    qtbot.addWidget(fields)
    model = {"steps": 50, "guidance": 2.5, "past_guidance": 3.5, "sampler": "ddim"}
    fields.show_choice(SamplingChoice(), model, "model's")
    assert fields.guidance.text() == "model's (2.5, 3.5 after a segment)"
    fields.show_choice(SamplingChoice(), {**model, "past_guidance": None}, "model's")
    assert fields.guidance.text() == "model's (2.5)"


def test_each_segment_names_the_weight_it_samples_with(make_studio):
    window = make_studio(three_segments())
    panel = window.sampling.panel
    panel.model_defaults = {"steps": 50, "guidance": 2.5, "past_guidance": 3.5, "sampler": "ddim"}
    panel.show_segment(0)
    assert panel.project.guidance.text() == "model's (2.5, 3.5 after a segment)"
    assert panel.segment.guidance.text() == "project's (2.5)"  # the first segment has no past
    panel.show_segment(1)
    assert panel.segment.guidance.text() == "project's (3.5)"
    window.editor.set_sampling(SamplingChoice(guidance=2.0))  # the project's own weight is every segment's
    panel.show_segment(1)
    assert panel.segment.guidance.text() == "project's (2)"


def test_the_inspector_says_what_each_take_reads_as(make_studio, qtbot):
    window = make_studio(three_segments())
    window.selection.select(0)
    assert window.inspector.reading.text() == "not generated yet"
    generate(window, qtbot, window.generation.generate_all)
    window.selection.select(0)
    from amd_core.evaluation.reading import read_take

    # the probe's words for the very take the block plays
    assert window.inspector.reading.text() == read_take(window.editor.timeline[0].take.features)
    # another take put in its place is read anew: the words follow the take the block plays
    first = window.inspector.reading.text()
    other = window.editor.timeline[0].take.features.copy()
    other[:, :3] = [0.0, 0.0, 1.2 / 20]  # its root carried 1.2 m/s ahead, not spun
    window.editor.timeline.add_take(0, Take(features=other, seed=9, prompt="a person walks"))
    window.selection.select(1)
    window.selection.select(0)
    assert window.inspector.reading.text() == read_take(other) != first
