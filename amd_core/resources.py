"""Files that ship inside the package: the embedded checkpoints, the evaluator, the examples.

They live in `amd_core/assets/` and are package data, so a wheel (`pip install .`) carries them
and they are found the same way in a source checkout, an editable install or an installed one:

    bundled_asset("models")                    -> .../amd_core/assets/models
    bundled_asset("examples", "first_steps.amdproj")
"""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path

ASSETS = "assets"


def bundled_asset(*parts: str) -> Path:
    """The path of `amd_core/assets/<parts...>` on the file system (it may not exist)."""
    resource = files("amd_core").joinpath(ASSETS, *parts)
    # Installed packages are plain folders (the wheel is unpacked), so the resource is a path.
    return Path(str(resource))
