"""The `amd-studio` entry: which project and which model it starts with."""

from __future__ import annotations

from pathlib import Path

import pytest

from amd_core.checkpoint import MODELS_ENV, read_verified_config
from amd_core.errors import CheckpointError, FileFormatError
from amd_core.project import save_project
from amd_core.timeline import Timeline
from amd_studio.ui.app import EXAMPLE_PROJECT, initial_timeline, parse_args, resolve_model


def test_first_start_opens_the_example_as_an_untitled_project():
    timeline, path = initial_timeline(None)
    assert path is None  # saving asks for a name: the example itself is never overwritten
    assert EXAMPLE_PROJECT.exists()
    assert [s.prompt for s in timeline.segments] == [
        "a person walks forward", "a person waves the right hand", "a person walks backward"]
    # blocked on the stage: it walks up to a mark, waves, and backs away to face the audience
    assert (timeline[0].mark.x, timeline[0].mark.z) == (0.0, 2.5) and timeline[2].mark.facing == 0.0


def test_a_project_on_the_command_line_is_opened(tmp_path: Path):
    timeline = Timeline()
    timeline.add("a person jumps")
    path = save_project(tmp_path / "jump.amdproj", timeline)
    opened, opened_path = initial_timeline(parse_args([str(path)]).project)
    assert opened_path == path and opened[0].prompt == "a person jumps"
    (tmp_path / "bad.amdproj").write_text("{")
    with pytest.raises(FileFormatError, match="bad.amdproj"):
        initial_timeline(tmp_path / "bad.amdproj")


def test_without_a_trained_default_an_untrained_real_model_stands_in(tmp_path: Path, monkeypatch):
    # a machine where neither the package nor the user has a default model
    monkeypatch.setenv(MODELS_ENV, str(tmp_path / "models"))
    monkeypatch.setattr("amd_core.checkpoint.search.bundled_models_dir", lambda: tmp_path / "bundled")
    model, note = resolve_model("default")
    assert "untrained" in note
    assert read_verified_config(model).data_id == "untrained"
    again, _ = resolve_model("default")  # made once, then reused
    assert again == model
    with pytest.raises(CheckpointError):
        resolve_model("no-such-model")


def test_the_installed_default_is_used_as_it_is():
    from amd_core.checkpoint import find_checkpoint

    find_checkpoint("default")  # shipped in amd_core/assets/models: its absence is a failure
    assert resolve_model("default") == ("default", None)


def test_the_untrained_stand_in_is_never_silent(make_studio, tmp_path: Path, monkeypatch, capsys):
    from amd_studio.ui.app import start

    make_studio()  # message boxes are recorded, not shown
    monkeypatch.setenv(MODELS_ENV, str(tmp_path / "models"))
    monkeypatch.setattr("amd_core.checkpoint.search.bundled_models_dir", lambda: tmp_path / "bundled")
    window = start(parse_args(["--autosave-dir", str(tmp_path / "autosave")]))
    try:
        assert "No trained default model" in capsys.readouterr().err
        # said in the status bar for as long as the studio runs on it, not for a few seconds
        assert "No trained default model" in window.model_label.text()
        assert "untrained" in window.statusBar().currentMessage()
    finally:
        window.generation.shutdown()
        window.close()
        window.deleteLater()
