"""The resumable training state on disk: safetensors for tensors, JSON for the rest, no pickle.

    CHECKPOINT_DIR/training_state/
        weights.safetensors      model.* and ema.* tensors
        optimizer.safetensors    AdamW moments and step counts, one entry per parameter
        rng_rank{R}.safetensors  each rank's global torch RNG and its batch generator
        state.json               step, settings, loss history, param groups, world size

Every tensor file records the step in its metadata, so a state half-written by an
interrupted save is recognised instead of silently resuming from mixed steps.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from safetensors import safe_open
from safetensors.torch import save_file

from amd_core.atomic_files import replace_atomically, write_text_atomically
from amd_core.errors import CheckpointError

STATE_FOLDER = "training_state"


@dataclass
class ResumeState:
    step: int
    model: dict[str, torch.Tensor]
    ema: dict[str, torch.Tensor] | None
    optimizer: dict[str, Any]
    torch_rng: torch.Tensor
    batch_rng: torch.Tensor
    history: dict[str, list] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)
    cuda_rng: torch.Tensor | None = None


def state_folder(out_dir: str | Path) -> Path:
    return Path(out_dir) / STATE_FOLDER


def has_state(out_dir: str | Path) -> bool:
    return (state_folder(out_dir) / "state.json").is_file()


def _atomic_save(tensors: dict[str, torch.Tensor], path: Path, step: int) -> None:
    tensors = {k: v.detach().cpu().contiguous() for k, v in tensors.items()}
    replace_atomically(path, lambda temporary: save_file(tensors, temporary, metadata={"step": str(step)}))


def _optimizer_tensors(state: dict[str, Any]) -> tuple[dict[str, torch.Tensor], list[dict]]:
    tensors = {}
    for index, slots in state["state"].items():
        for name, value in slots.items():
            tensor = value if torch.is_tensor(value) else torch.tensor(value)
            tensors[f"{index}.{name}"] = tensor
    return tensors, state["param_groups"]


def _optimizer_state(tensors: dict[str, torch.Tensor], groups: list[dict]) -> dict[str, Any]:
    state: dict[int, dict[str, torch.Tensor]] = {}
    for key, tensor in tensors.items():
        index, name = key.split(".", 1)
        state.setdefault(int(index), {})[name] = tensor
    return {"state": state, "param_groups": groups}


def save_state(
    out_dir: str | Path,
    *,
    step: int,
    rank: int,
    model: dict[str, torch.Tensor],
    ema: dict[str, torch.Tensor] | None,
    optimizer: dict[str, Any],
    batch_rng: torch.Tensor,
    history: dict[str, list],
    settings: dict[str, Any],
    write_shared: bool,
) -> None:
    """Rank `rank` writes its RNG; the rank with `write_shared` writes weights and optimizer."""
    folder = state_folder(out_dir)
    folder.mkdir(parents=True, exist_ok=True)
    rng = {"torch": torch.get_rng_state(), "batch": batch_rng}
    if torch.cuda.is_available() and torch.cuda.is_initialized():
        rng["cuda"] = torch.cuda.get_rng_state()
    _atomic_save(rng, folder / f"rng_rank{rank}.safetensors", step)
    if not write_shared:
        return
    weights = {f"model.{k}": v for k, v in model.items()}
    if ema is not None:
        weights.update({f"ema.{k}": v for k, v in ema.items()})
    _atomic_save(weights, folder / "weights.safetensors", step)
    tensors, groups = _optimizer_tensors(optimizer)
    _atomic_save(tensors, folder / "optimizer.safetensors", step)
    document = {"step": step, "param_groups": groups, "history": history, "settings": settings}
    write_text_atomically(folder / "state.json", json.dumps(document, indent=1))


def _read_tensors(path: Path, step: int) -> dict[str, torch.Tensor]:
    if not path.is_file():
        raise CheckpointError(f"{path} is missing: the training state is incomplete; start without --resume")
    with safe_open(str(path), framework="pt") as handle:
        stored = (handle.metadata() or {}).get("step")
        if stored != str(step):
            raise CheckpointError(
                f"{path} is from step {stored} but state.json says step {step}: the last save was "
                "interrupted; delete the training_state folder and start again, or restore a backup"
            )
        return {key: handle.get_tensor(key) for key in handle.keys()}


def load_state(out_dir: str | Path, rank: int) -> ResumeState:
    folder = state_folder(out_dir)
    path = folder / "state.json"
    if not path.is_file():
        raise CheckpointError(f"{path} is missing: nothing to resume in {out_dir}; train without --resume")
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
        step = int(document["step"])
    except (ValueError, KeyError) as error:
        raise CheckpointError(f"{path} is damaged ({error}); delete the training_state folder") from error
    weights = _read_tensors(folder / "weights.safetensors", step)
    rng_path = folder / f"rng_rank{rank}.safetensors"
    if not rng_path.is_file():
        raise CheckpointError(
            f"{rng_path} is missing: the state was saved by fewer processes than resume now uses; "
            f"resume with the same --nproc_per_node ({document.get('settings', {}).get('world_size', 1)})"
        )
    rng = _read_tensors(rng_path, step)
    model = {k[len("model."):]: v for k, v in weights.items() if k.startswith("model.")}
    ema = {k[len("ema."):]: v for k, v in weights.items() if k.startswith("ema.")} or None
    optimizer = _optimizer_state(_read_tensors(folder / "optimizer.safetensors", step),
                                 document["param_groups"])
    return ResumeState(step, model, ema, optimizer, rng["torch"], rng["batch"],
                       document.get("history", {}), document.get("settings", {}), rng.get("cuda"))
