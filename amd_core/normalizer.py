"""Mean/std normalisation of 263-d features, kept apart from the data and the model."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.features import FEATURE_DIM


@dataclass(frozen=True)
class Normalizer:
    """x_norm = (x - mean) / std, for numpy arrays and torch tensors of shape (..., 263)."""

    mean: np.ndarray
    std: np.ndarray

    def __post_init__(self) -> None:
        mean = np.asarray(self.mean, dtype=np.float32).reshape(-1)
        std = np.asarray(self.std, dtype=np.float32).reshape(-1)
        if mean.shape != (FEATURE_DIM,) or std.shape != (FEATURE_DIM,):
            raise InvalidInputError(
                f"mean and std must each hold {FEATURE_DIM} values, got {mean.shape} and {std.shape}"
            )
        if not (np.isfinite(mean).all() and np.isfinite(std).all()) or (std <= 0).any():
            raise InvalidInputError("std must be finite and positive, and mean finite")
        object.__setattr__(self, "mean", mean)
        object.__setattr__(self, "std", std)

    @classmethod
    def from_folder(cls, folder: str | Path) -> "Normalizer":
        """Read `Mean.npy` and `Std.npy` from a HumanML3D-format folder."""
        folder = Path(folder)
        try:
            return cls(np.load(folder / "Mean.npy"), np.load(folder / "Std.npy"))
        except FileNotFoundError as error:
            raise FileFormatError(folder, f"missing {Path(error.filename).name}; a HumanML3D-format "
                                  "folder keeps Mean.npy and Std.npy beside new_joint_vecs/") from None
        except (ValueError, InvalidInputError) as error:
            raise FileFormatError(folder, f"Mean.npy/Std.npy are unusable: {error}") from None

    @classmethod
    def identity(cls) -> "Normalizer":
        return cls(np.zeros(FEATURE_DIM), np.ones(FEATURE_DIM))

    def _stats(self, like):
        if isinstance(like, np.ndarray):
            return self.mean, self.std
        return like.new_tensor(self.mean), like.new_tensor(self.std)

    def normalize(self, features):
        mean, std = self._stats(features)
        return (features - mean) / std

    def denormalize(self, features):
        mean, std = self._stats(features)
        return features * std + mean

    def to_dict(self) -> dict:
        return {"mean": self.mean.tolist(), "std": self.std.tolist()}

    @classmethod
    def from_dict(cls, data: dict) -> "Normalizer":
        return cls(np.asarray(data["mean"]), np.asarray(data["std"]))
