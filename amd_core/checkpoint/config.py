"""`CheckpointConfig`: the contents of a checkpoint's `config.json`, validated both ways.

config.json (format_version 1):
  format            "amd-studio-checkpoint"
  format_version    1 (a newer version is refused with a message to update AMD Studio)
  denoiser          DenoiserConfig.to_dict()
  duration_predictor DurationPredictorConfig.to_dict(), or null when the checkpoint has none
  text_encoder      the encoder's spec ({"id": "minilm"}, {"id": "clip", ...})
  normalizer        {"mean": [263 floats], "std": [263 floats]} of the training set
  fps, max_frames   20, 196
  data              {"id": what it was trained on, "licence": that data's licence}
  diffusion         {"num_timesteps": 1000, "beta_start": 1e-4, "beta_end": 0.02, ...}
  step, metrics     training step and the scores measured at it
  files             {"model.safetensors": {"sha256": hex, "bytes": n}}
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from amd_core.errors import CheckpointError

FORMAT = "amd-studio-checkpoint"
FORMAT_VERSION = 1
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.safetensors"
DEFAULT_DIFFUSION = {"num_timesteps": 1000, "beta_start": 1e-4, "beta_end": 0.02, "guidance": 2.5}


@dataclass(frozen=True)
class CheckpointConfig:
    denoiser: dict[str, Any]
    text_encoder: dict[str, Any]
    mean: np.ndarray
    std: np.ndarray
    duration_predictor: dict[str, Any] | None = None
    fps: int = 20
    max_frames: int = 196
    data_id: str = ""
    licence: str = ""
    diffusion: dict[str, Any] = field(default_factory=lambda: dict(DEFAULT_DIFFUSION))
    step: int = 0
    metrics: dict[str, Any] = field(default_factory=dict)
    files: dict[str, dict[str, Any]] = field(default_factory=dict)
    format_version: int = FORMAT_VERSION

    def to_dict(self) -> dict[str, Any]:
        return {
            "format": FORMAT,
            "format_version": self.format_version,
            "denoiser": dict(self.denoiser),
            "duration_predictor": None if self.duration_predictor is None else dict(self.duration_predictor),
            "text_encoder": dict(self.text_encoder),
            # float32 -> float64 -> JSON -> float32 is exact, so the statistics survive unchanged.
            "normalizer": {"mean": [float(v) for v in self.mean], "std": [float(v) for v in self.std]},
            "fps": self.fps,
            "max_frames": self.max_frames,
            "data": {"id": self.data_id, "licence": self.licence},
            "diffusion": dict(self.diffusion),
            "step": self.step,
            "metrics": dict(self.metrics),
            "files": {name: dict(entry) for name, entry in self.files.items()},
        }

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), indent=2, sort_keys=True) + "\n"

    @classmethod
    def from_dict(cls, data: Any, source: str | Path) -> "CheckpointConfig":
        read = _Reader(source)
        if not isinstance(data, dict):
            raise read.error("the top level is not a JSON object")
        if data.get("format") != FORMAT:
            raise read.error(f"'format' is {data.get('format')!r}, not {FORMAT!r}: this is not an AMD Studio checkpoint")
        version = read.get(data, "format_version", int)
        if version > FORMAT_VERSION:
            raise read.error(
                f"format_version {version} is newer than this AMD Studio reads ({FORMAT_VERSION}): update AMD Studio")
        if version < 1:
            raise read.error(f"format_version {version} is not a valid version")
        normalizer = read.get(data, "normalizer", dict)
        mean = read.vector(normalizer, "mean")
        std = read.vector(normalizer, "std")
        duration = data.get("duration_predictor")
        if duration is not None and not isinstance(duration, dict):
            raise read.error("'duration_predictor' must be an object or null")
        text_encoder = data.get("text_encoder")
        if isinstance(text_encoder, str):
            text_encoder = {"id": text_encoder}
        if not isinstance(text_encoder, dict) or "id" not in text_encoder:
            raise read.error("'text_encoder' must be an object with an 'id', e.g. {\"id\": \"minilm\"}")
        data_block = read.get(data, "data", dict)
        files = read.get(data, "files", dict)
        for name, entry in files.items():
            if not isinstance(entry, dict) or not isinstance(entry.get("sha256"), str):
                raise read.error(f"files[{name!r}] must be an object with a 'sha256' string")
            if Path(name).name != name:
                raise read.error(f"files[{name!r}] must name a file inside the checkpoint folder")
        return cls(
            denoiser=read.get(data, "denoiser", dict),
            text_encoder=text_encoder,
            mean=mean,
            std=std,
            duration_predictor=duration,
            fps=read.get(data, "fps", int),
            max_frames=read.get(data, "max_frames", int),
            data_id=str(data_block.get("id", "")),
            licence=str(data_block.get("licence", "")),
            diffusion=dict(data.get("diffusion") or DEFAULT_DIFFUSION),
            step=read.get(data, "step", int),
            metrics=dict(data.get("metrics") or {}),
            files=files,
            format_version=version,
        )

    @classmethod
    def read(cls, path: str | Path) -> "CheckpointConfig":
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            raise CheckpointError(f"{path}: missing; a checkpoint folder holds {CONFIG_FILE} and {WEIGHTS_FILE}") from None
        except (OSError, UnicodeDecodeError) as error:
            raise CheckpointError(f"{path}: cannot be read ({error})") from error
        try:
            data = json.loads(text)
        except json.JSONDecodeError as error:
            raise CheckpointError(f"{path}, line {error.lineno}: not valid JSON ({error.msg})") from error
        return cls.from_dict(data, path)


class _Reader:
    """Typed access to the JSON with errors that name the file and the key."""

    def __init__(self, source: str | Path):
        self.source = str(source)

    def error(self, problem: str) -> CheckpointError:
        return CheckpointError(f"{self.source}: {problem}")

    def get(self, data: dict, key: str, kind: type) -> Any:
        if key not in data:
            raise self.error(f"the key {key!r} is missing")
        value = data[key]
        if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
            raise self.error(f"{key!r} must be a {kind.__name__}, got {type(value).__name__}")
        return value

    def vector(self, data: dict, key: str) -> np.ndarray:
        values = self.get(data, key, list)
        try:
            array = np.asarray(values, dtype=np.float32)
        except (TypeError, ValueError):
            raise self.error(f"normalizer {key!r} must be a list of numbers") from None
        if array.ndim != 1 or not np.isfinite(array).all():
            raise self.error(f"normalizer {key!r} must be a flat list of finite numbers")
        return array
