"""Files the user can trust: every change autosaved, broken motion never saved, the model named."""

from __future__ import annotations

import numpy as np

from amd_core.project import load_project
from amd_core.timeline import Timeline


def two_prompts() -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=40)
    timeline.add("then bows politely", frames=40)
    return timeline


def test_merged_edits_are_autosaved(make_studio):
    window = make_studio(two_prompts())
    window.editor.set_seed(0, 11)
    first = window.files.autosave()
    assert first is not None and load_project(first)[0].seed == 11
    window.editor.set_seed(0, 117)  # typing on in the seed box: merged into the same undo step
    assert window.undo_stack.count() == 1
    again = window.files.autosave()
    assert again == first and load_project(again)[0].seed == 117
    assert window.files.autosave() is None  # nothing new since


def test_an_edit_after_an_undo_is_autosaved(make_studio):
    window = make_studio(two_prompts())
    window.editor.set_prompt(0, "a person runs in a circle")
    written = window.files.autosave()
    window.undo_stack.undo()
    window.editor.set_prompt(1, "then jumps")  # the undo index is back where it was autosaved
    assert window.files.autosave() == written
    saved = load_project(written)
    assert [s.prompt for s in saved.segments] == ["a person walks forward", "then jumps"]
