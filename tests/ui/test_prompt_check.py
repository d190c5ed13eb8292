"""The inspector tells how near a prompt is to the training captions, worked out off the GUI thread."""

from __future__ import annotations

import threading

import pytest

from amd_core.text.familiarity import CaptionIndex
from amd_core.timeline import Timeline

CAPTIONS = ["a person walks forward", "a person bows politely", "a person waves the right hand"]


@pytest.fixture
def with_captions(loaded_model, monkeypatch):
    """The session's model, given a caption index of three training captions."""
    generator = loaded_model.generator
    index = CaptionIndex.build(CAPTIONS, generator.embed(CAPTIONS).float().cpu().numpy())
    monkeypatch.setattr(generator, "caption_index", index)
    threads = []
    original = generator.familiarity

    def familiarity(prompt):
        threads.append(threading.current_thread() is threading.main_thread())
        return original(prompt)

    monkeypatch.setattr(generator, "familiarity", familiarity)
    return threads


def timeline_of(*prompts: str) -> Timeline:
    timeline = Timeline()
    for prompt in prompts:
        timeline.add(prompt, frames=60)
    return timeline


def familiarity_text(window, qtbot, index: int) -> str:
    window.selection.select(index)
    prompt = window.editor.timeline[index].prompt
    qtbot.waitUntil(lambda: prompt in window.generation.prompt_checks, timeout=30_000)
    return window.inspector.familiarity.text()


def test_a_prompt_near_the_training_captions_shows_them(make_studio, qtbot, with_captions):
    window = make_studio(timeline_of("a person walks forward", "someone plays the violin on a stage"))
    text = familiarity_text(window, qtbot, 0)
    assert "Nearest training captions: 'a person walks forward' 1.00" in text
    assert "⚠" not in text
    far = familiarity_text(window, qtbot, 1)
    assert far.startswith("⚠") and "far from anything the model was trained on" in far
    assert "Snap to captions (Sampling) performs its nearest captions instead" in far  # what to do about it
    # worked out on the worker thread, never on the GUI thread
    assert with_captions and not any(with_captions)


def test_an_edited_prompt_is_checked_again(make_studio, qtbot, with_captions):
    window = make_studio(timeline_of("a person walks forward"))
    familiarity_text(window, qtbot, 0)
    window.editor.set_prompt(0, "a person bows politely")
    text = familiarity_text(window, qtbot, 0)
    assert "'a person bows politely' 1.00" in text.split("\n")[-1]


def test_a_prompt_longer_than_the_text_encoder_reads_says_so(make_studio, qtbot, loaded_model):
    long_prompt = "a person walks forward and then " * 70  # about 2,000 characters
    window = make_studio(timeline_of(long_prompt))
    text = familiarity_text(window, qtbot, 0)
    assert "reads only the first" in text and "the rest is ignored" in text
    assert window.inspector.prompt.toPlainText() == long_prompt.strip()  # shown whole, not cut


def test_a_model_without_captions_shows_no_comparison(make_studio, qtbot, loaded_model):
    assert loaded_model.generator.caption_index is None
    window = make_studio(timeline_of("a person walks forward"))
    assert familiarity_text(window, qtbot, 0) == ""


def test_a_snapping_model_shows_the_captions_a_prompt_is_performed_toward(make_studio, qtbot, with_captions,
                                                                           loaded_model, monkeypatch):
    monkeypatch.setattr(loaded_model.generator, "prompt_snap", 1.0)
    window = make_studio(timeline_of("someone flutters the right palm"))
    text = familiarity_text(window, qtbot, 0)
    performed = [line for line in text.split("\n") if line.startswith("Performed toward (100% snap):")]
    assert performed and performed[0].split(": ", 1)[1].startswith("'a person waves the right hand'")


def test_a_segment_snapped_in_the_sampling_panel_shows_its_captions_and_samples_snapped(make_studio, qtbot,
                                                                                      with_captions):
    from amd_core.generation.sampling_choice import SamplingChoice
    from amd_studio.ui.generation_plan import plan_generation

    window = make_studio(timeline_of("someone flutters the right palm", "a person walks forward"))
    assert not any(line.startswith("Performed toward") for line in familiarity_text(window, qtbot, 0).split("\n"))
    panel = window.sampling.panel
    assert panel.segment.snap.text() == "project's (0%)"  # the model's own: off
    panel.segment.snap.setValue(50)
    timeline = window.editor.timeline
    assert timeline[0].sampling == SamplingChoice(prompt_snap=0.5)
    assert window.timeline_view.block_badges == {timeline[0].id: "snap 50%"}
    assert "Performed toward (50% snap): 'a person waves the right hand'" in window.inspector.familiarity.text()
    assert plan_generation(timeline, [0, 1]).steps[0].request.sampling.prompt_snap == 0.5
    window.undo_stack.undo()
    assert timeline[0].sampling.empty
    assert "Performed toward" not in window.inspector.familiarity.text()
