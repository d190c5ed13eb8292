"""File-level pieces of a checkpoint: hashes, atomic writes, and the tensor check.

The tensor check compares the names and shapes stored in `model.safetensors` (read from its
header, no data loaded) with those the modules built from `config.json` expect, and reports
every difference in one `CheckpointError`.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping
from pathlib import Path

from amd_core.errors import CheckpointError

_CHUNK = 1 << 20


def sha256_of(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        while chunk := handle.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


def verify_hash(folder: Path, name: str, expected: str) -> None:
    path = folder / name
    if not path.is_file():
        raise CheckpointError(f"{path}: missing; config.json lists it, so the checkpoint is incomplete")
    actual = sha256_of(path)
    if actual != expected:
        raise CheckpointError(
            f"{path}: its sha256 is {actual[:16]}..., config.json records {expected[:16]}...; "
            "the file was changed or damaged: copy or download the checkpoint again")


def stored_shapes(path: Path) -> dict[str, tuple[int, ...]]:
    """Tensor names and shapes from a safetensors header."""
    from safetensors import safe_open

    try:
        with safe_open(str(path), framework="pt") as handle:
            return {name: tuple(handle.get_slice(name).get_shape()) for name in handle.keys()}
    except Exception as error:  # noqa: BLE001 - any unreadable header means the same to the user
        raise CheckpointError(f"{path}: not a readable safetensors file ({error})") from error


def check_tensors(path: Path, expected: Mapping[str, tuple[int, ...]], stored: Mapping[str, tuple[int, ...]]) -> None:
    missing = sorted(set(expected) - set(stored))
    unexpected = sorted(set(stored) - set(expected))
    wrong = sorted(n for n in set(expected) & set(stored) if tuple(expected[n]) != tuple(stored[n]))
    if not (missing or unexpected or wrong):
        return
    problems = []
    if wrong:
        shown = ", ".join(f"{n} is {stored[n]}, expected {tuple(expected[n])}" for n in wrong[:4])
        problems.append(f"{len(wrong)} tensors have the wrong shape ({shown})")
    if missing:
        problems.append(f"{len(missing)} tensors are missing ({', '.join(missing[:4])})")
    if unexpected:
        problems.append(f"{len(unexpected)} tensors are unexpected ({', '.join(unexpected[:4])})")
    raise CheckpointError(
        f"{path} does not match the architecture in config.json: " + "; ".join(problems)
        + ". The weights and the config come from different models: use the pair saved together")
