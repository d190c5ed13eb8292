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


def poisoned_project(tmp_path, loaded_model):
    """A saved project whose first segment's only take was turned into NaN inside the file."""
    import base64
    import json

    from amd_core.project import save_project
    from amd_core.timeline import Settings, Take

    timeline = Timeline(settings=Settings(model=loaded_model.name, model_hash=loaded_model.content_hash))
    timeline.add("a person walks forward", frames=40)
    timeline.add("then bows politely", frames=40)
    for index in range(2):
        timeline.add_take(index, Take(features=np.zeros((40, 263), np.float32), seed=index, prompt="p"))
    path = save_project(tmp_path / "poisoned.amdproj", timeline)
    document = json.loads(path.read_text())
    features = document["segments"][0]["takes"][0]["features"]
    array = np.frombuffer(base64.b64decode(features["base64"]), "<f4").copy()
    array[:] = np.nan
    features["base64"] = base64.b64encode(array.tobytes()).decode("ascii")
    path.write_text(json.dumps(document))
    return path


def test_a_project_with_a_nan_take_opens_without_it_and_says_so(make_studio, tmp_path, loaded_model):
    path = poisoned_project(tmp_path, loaded_model)
    window = make_studio()
    assert window.files.open_path(path)
    timeline = window.editor.timeline
    assert len(timeline) == 2 and not timeline[0].takes and len(timeline[1].takes) == 1
    assert window.files.path == path
    assert window.errors and "take 1 held NaN" in window.errors[-1] and "poisoned.amdproj" in window.errors[-1]
    assert not np.isnan(window.motion.joints).any()


def test_the_studio_started_on_a_bad_project_says_so_and_opens_an_empty_one(make_studio, tmp_path):
    from amd_studio.ui.app import parse_args, start

    errors = make_studio().errors  # message boxes are recorded instead of shown
    bad = tmp_path / "bad.amdproj"
    bad.write_text("{")
    window = start(parse_args([str(bad), "--autosave-dir", str(tmp_path / "autosave")]))
    try:
        assert window is not None and window.isVisible()
        assert len(window.editor.timeline) == 0 and window.files.path is None
        assert errors and errors[-1].startswith("Open project") and "bad.amdproj" in errors[-1]
    finally:
        window.generation.shutdown()
        window.close()
        window.deleteLater()


def made_with_another_model() -> Timeline:
    from amd_core.timeline import Settings, Take

    timeline = Timeline(settings=Settings(model="another-model", model_hash="ab" * 32))
    timeline.add("a person walks forward", frames=40)
    timeline.add("then bows politely", frames=40)
    timeline.add_take(0, Take(features=np.zeros((40, 263), np.float32), seed=0, prompt="a person walks forward"))
    return timeline


def test_opening_a_project_made_with_another_model_says_so(make_studio, qtbot, tmp_path, loaded_model):
    from amd_core.project import save_project

    path = save_project(tmp_path / "other.amdproj", made_with_another_model())
    window = make_studio()
    assert window.files.open_path(path)
    message = window.statusBar().currentMessage()
    assert "another-model" in message and loaded_model.name in message
    # once the model has loaded, the hashes are compared as well
    window.generation.generate_from(1)
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=120_000)
    mismatch = window.project_model_mismatch()
    assert mismatch and "abababab" in mismatch and loaded_model.content_hash[:8] in mismatch
    # the project still names the model its first motions were made with
    assert window.editor.timeline.settings.model == "another-model"


def test_a_project_made_with_the_running_model_says_nothing(make_studio, tmp_path, loaded_model):
    from amd_core.project import save_project
    from amd_core.timeline import Settings

    timeline = made_with_another_model()
    timeline.set_settings(Settings(model=loaded_model.name, model_hash=loaded_model.content_hash))
    window = make_studio()
    assert window.files.open_path(save_project(tmp_path / "same.amdproj", timeline))
    assert window.project_model_mismatch() is None
