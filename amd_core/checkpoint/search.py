"""Where checkpoints are found by name.

Search order: the package's `amd_core/assets/models/<name>/` (the embedded default ships there,
as package data: it travels in the wheel),
then the user's model folder: `$AMD_STUDIO_MODELS` when set, else
`platformdirs.user_data_dir("amd-studio")/models`. A path to a checkpoint folder (a `Path`,
or text with a separator such as `./mine`) is used as it is.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from amd_core.checkpoint.config import CONFIG_FILE
from amd_core.errors import CheckpointError

MODELS_ENV = "AMD_STUDIO_MODELS"


def bundled_models_dir() -> Path:
    from amd_core.resources import bundled_asset

    return bundled_asset("models")


def user_models_dir() -> Path:
    override = os.environ.get(MODELS_ENV)
    if override:
        return Path(override).expanduser()
    import platformdirs

    return Path(platformdirs.user_data_dir("amd-studio")) / "models"


def search_dirs() -> list[Path]:
    return [bundled_models_dir(), user_models_dir()]


@dataclass(frozen=True)
class CheckpointInfo:
    name: str
    path: Path
    source: str  # "bundled" or "user"


def list_checkpoints() -> list[CheckpointInfo]:
    """Every checkpoint folder (one holding config.json) in the search order; a user
    checkpoint named like a bundled one is listed too, though find_checkpoint picks the first."""
    found = []
    for source, root in zip(("bundled", "user"), search_dirs()):
        if root.is_dir():
            for folder in sorted(root.iterdir()):
                if (folder / CONFIG_FILE).is_file():
                    found.append(CheckpointInfo(folder.name, folder, source))
    return found


def find_checkpoint(name_or_path: str | Path) -> Path:
    """The folder of the checkpoint called `name_or_path`, or that path itself."""
    text = str(name_or_path)
    as_path = Path(text).expanduser()
    # A path (a Path, or text with a separator: "./mine") is taken as it is; a bare name is
    # only looked up in the search folders, so a folder in the working directory never shadows one.
    if isinstance(name_or_path, Path) or os.sep in text or "/" in text:
        if (as_path / CONFIG_FILE).is_file():
            return as_path
        raise CheckpointError(
            f"{as_path} is not a checkpoint folder: it must hold {CONFIG_FILE} and model.safetensors")
    if not text or text.startswith("."):
        raise CheckpointError(f"{text!r} is not a checkpoint name: use a folder name such as 'default'")
    searched = []
    for root in search_dirs():
        candidate = root / text
        searched.append(str(candidate))
        if (candidate / CONFIG_FILE).is_file():
            return candidate
    available = sorted({info.name for info in list_checkpoints()})
    raise CheckpointError(
        f"no checkpoint named {text!r}. Searched: {'; '.join(searched)}. "
        f"Available: {', '.join(available) if available else 'none'}. Put a checkpoint folder "
        f"(config.json + model.safetensors) in one of those places, set {MODELS_ENV} to the "
        "folder that holds it, or give its path (e.g. ./my-model)")
