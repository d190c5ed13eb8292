"""Data-parallel training: two processes on the CPU (gloo), launched by torchrun."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from test_training import TINY_MODEL, make_reference_dataset

SCRIPT = """
import json, sys
from amd_core.training.config import TrainingConfig
from amd_core.training.trainer import train
from amd_core.training.distributed import launched_by_torchrun
import os
assert launched_by_torchrun()
config = TrainingConfig.from_json(sys.argv[3])
summary = train(sys.argv[1], sys.argv[2], config, show_progress=False)
with open(f"{sys.argv[2]}/digest_rank{os.environ['RANK']}.json", "w") as handle:
    json.dump({"digest": summary.weights_digest, "world": os.environ["WORLD_SIZE"],
               "steps": summary.steps}, handle)
"""


@pytest.fixture()
def dataset(tmp_path, shared_data) -> Path:
    return make_reference_dataset(tmp_path / "hml", shared_data / "humanml3d_reference")


def torchrun(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = os.environ | {"OMP_NUM_THREADS": "1"}
    command = [sys.executable, "-m", "torch.distributed.run", "--nproc_per_node", "2",
               "--standalone", *args]
    return subprocess.run(command, cwd=cwd, env=env, capture_output=True, text=True, timeout=240)


def test_two_processes_keep_identical_weights_and_write_a_checkpoint(dataset, tmp_path):
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"model": TINY_MODEL, "steps": 3, "batch_size": 4, "warmup_steps": 1,
                                  "log_every": 1, "val_every": 3, "val_batches": 1, "checkpoint_every": 2}))
    script = tmp_path / "train_ddp.py"
    script.write_text(SCRIPT)
    out = tmp_path / "run"
    done = torchrun(str(script), str(dataset), str(out), str(config), cwd=Path(__file__).resolve().parents[2])
    assert done.returncode == 0, done.stderr[-3000:]
    ranks = [json.loads((out / f"digest_rank{r}.json").read_text()) for r in range(2)]
    assert [r["world"] for r in ranks] == ["2", "2"] and [r["steps"] for r in ranks] == [3, 3]
    assert ranks[0]["digest"] == ranks[1]["digest"]
    assert (out / "model.safetensors").is_file() and (out / "config.json").is_file()
    # Each rank keeps its own batch and dropout generators, so both can resume exactly.
    assert (out / "training_state" / "rng_rank0.safetensors").is_file()
    assert (out / "training_state" / "rng_rank1.safetensors").is_file()


def test_the_amd_command_runs_unchanged_under_torchrun(dataset, tmp_path):
    config = tmp_path / "config.json"
    config.write_text(json.dumps({"model": TINY_MODEL, "steps": 2, "batch_size": 2, "warmup_steps": 1,
                                  "log_every": 1, "val_every": 2, "val_batches": 1, "checkpoint_every": 2}))
    out = tmp_path / "cli"
    done = torchrun("-m", "amd_core.cli", "train", "--data", str(dataset), "--out", str(out),
                    "--config", str(config), "--no-progress", cwd=Path(__file__).resolve().parents[2])
    assert done.returncode == 0, done.stderr[-3000:]
    state = json.loads((out / "training_state" / "state.json").read_text())
    assert state["step"] == 2 and state["settings"]["world_size"] == 2
    assert json.loads(done.stdout[done.stdout.index("{"):])["steps"] == 2
