"""The shipped training configs read on any machine; fine-tuning starts from the command line."""

from __future__ import annotations

from pathlib import Path

import pytest

from amd_core.cli import main
from amd_core.training.config import TrainingConfig

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs").glob("*.json"))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.name)
def test_a_config_names_no_path_of_one_machine(path: Path):
    config = TrainingConfig.from_json(path)
    if config.init_from is not None:
        assert not Path(config.init_from).is_absolute(), f"{path.name}: init_from={config.init_from!r}"


def test_init_from_is_given_on_the_command_line(tmp_path: Path, monkeypatch):
    seen = {}

    def train(data, out, config, resume=False, show_progress=True):
        seen["config"] = config

        class Summary:
            exported = None

        return Summary()

    monkeypatch.setattr("amd_core.training.trainer.train", train)
    config = Path(__file__).resolve().parents[2] / "configs" / "dance_finetune.json"
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "run"), "--config", str(config),
                 "--init-from", str(tmp_path / "first-run")]) == 0
    assert seen["config"].init_from == str(tmp_path / "first-run")
    assert seen["config"].music_lr_scale == TrainingConfig.from_json(config).music_lr_scale
