"""Fixtures shared by the whole suite."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]
SHARED_DATA = (REPO_ROOT / ".." / "shared" / "data").resolve()


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """The real data folder `../shared/data`; tests that need it skip only when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"the shared data folder {SHARED_DATA} is absent")
    return SHARED_DATA


@pytest.fixture(scope="session")
def reference_clip(shared_data: Path) -> dict:
    """HumanML3D's reference clip 012314: its features, its joints and the dataset statistics."""
    import numpy as np

    folder = shared_data / "humanml3d_reference"
    return {
        "features": np.load(folder / "new_joint_vecs" / "012314.npy"),
        "joints": np.load(folder / "new_joints" / "012314.npy"),
        "mean": np.load(folder / "Mean.npy"),
        "std": np.load(folder / "Std.npy"),
    }


@pytest.fixture(scope="module")
def one_torch_thread():
    """Small models on a shared 2-core machine run far faster on one thread (restored after)."""
    import torch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
