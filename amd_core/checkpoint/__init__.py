"""Model checkpoints: a folder with `model.safetensors` and `config.json`. Never a pickle.

API:
  save_checkpoint(folder, denoiser=, normalizer=, text_encoder=, duration_predictor=,
                  data_id=, licence=, step=, metrics=, diffusion=) -> CheckpointConfig
  load_checkpoint(name_or_path, device="cpu", text_encoder=None, load_text_encoder=True)
      -> LoadedCheckpoint(config, denoiser (.model), duration_predictor, text_encoder,
                          normalizer, name, content_hash, path)
  find_checkpoint(name_or_path) -> Path     amd_core/assets/models/<name>/, then $AMD_STUDIO_MODELS
                                            or platformdirs.user_data_dir("amd-studio")/models
  list_checkpoints() -> list[CheckpointInfo(name, path, source)]
  create_untrained_checkpoint(folder, preset="default_small", text_encoder="minilm", seed=0)
  read_verified_config(folder) -> CheckpointConfig   (hashes checked, nothing built)
  content_hash(config) -> str                        what a project records to spot a changed model

Every problem (missing or damaged file, hash mismatch, tensor names or shapes that differ
from the config, NaN weights, a newer format) raises `amd_core.errors.CheckpointError`.
The format is described in `amd_core.checkpoint.config`.
"""

from amd_core.checkpoint.config import (
    CONFIG_FILE,
    FORMAT_VERSION,
    WEIGHTS_FILE,
    CheckpointConfig,
)
from amd_core.checkpoint.search import (
    MODELS_ENV,
    CheckpointInfo,
    bundled_models_dir,
    find_checkpoint,
    list_checkpoints,
    search_dirs,
    user_models_dir,
)

# Loading and saving need torch, which takes seconds to import: those names are imported on
# first use, so finding a checkpoint (the studio does, before its window opens) stays quick.
_LAZY = {
    **dict.fromkeys(("DENOISER_PREFIX", "DURATION_PREFIX", "LoadedCheckpoint", "content_hash",
                     "load_checkpoint", "read_verified_config", "save_checkpoint"), "store"),
    "create_untrained_checkpoint": "untrained",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    import importlib

    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


__all__ = [
    "CONFIG_FILE",
    "CheckpointConfig",
    "CheckpointInfo",
    "DENOISER_PREFIX",
    "DURATION_PREFIX",
    "FORMAT_VERSION",
    "LoadedCheckpoint",
    "MODELS_ENV",
    "WEIGHTS_FILE",
    "bundled_models_dir",
    "content_hash",
    "create_untrained_checkpoint",
    "find_checkpoint",
    "list_checkpoints",
    "load_checkpoint",
    "read_verified_config",
    "save_checkpoint",
    "search_dirs",
    "user_models_dir",
]
