"""FBX through Blender: the motion is written as .glb and Blender's FBX exporter converts it.

Runs `blender -b --factory-startup --python <this package's blender_fbx.py>` in a subprocess.
Without Blender on the PATH (or in $AMD_BLENDER) the export stops with a message saying so
and what to use instead; nothing is written.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from amd_core.errors import AmdError, InvalidInputError
from amd_core.pose import RigidMotion

SCRIPT = Path(__file__).with_name("blender_fbx.py")
TIMEOUT_S = 300


def find_blender() -> str | None:
    """The Blender executable: $AMD_BLENDER, else `blender` on the PATH, else None."""
    configured = os.environ.get("AMD_BLENDER")
    if configured:
        return configured if Path(configured).exists() else shutil.which(configured)
    return shutil.which("blender")


def require_blender() -> str:
    """The Blender executable, or an error saying how to get one and what to export instead."""
    blender = find_blender()
    if blender is None:
        raise InvalidInputError(
            "FBX export runs Blender's FBX exporter, and Blender was not found (install it, e.g. "
            "`apt-get install blender`, or set AMD_BLENDER to its executable); export .glb or .bvh "
            "instead: Unity, Unreal and Blender import both")
    return blender


def write_fbx(path: str | Path, motion: RigidMotion, fps: float | None = None) -> Path:
    from amd_core.atomic_files import replace_atomically
    from amd_core.export.gltf import write_glb

    blender = require_blender()
    path = Path(path)
    with tempfile.TemporaryDirectory(prefix="amd-fbx-") as folder:
        glb = Path(folder) / f"{path.stem}.glb"
        fbx = Path(folder) / f"{path.stem}.fbx"
        write_glb(glb, motion, fps=fps, name=path.stem)
        command = [blender, "-b", "--factory-startup", "--python", str(SCRIPT), "--", str(glb), str(fbx),
                   str(fps or motion.fps)]
        try:
            done = subprocess.run(command, capture_output=True, text=True, timeout=TIMEOUT_S)
        except (OSError, subprocess.TimeoutExpired) as error:
            raise AmdError(f"Blender could not convert the motion to FBX: {error}") from None
        if done.returncode != 0 or not fbx.is_file():
            tail = "\n".join((done.stdout + done.stderr).strip().splitlines()[-5:])
            raise AmdError(f"Blender's FBX export failed (exit {done.returncode}): {tail}")
        data = fbx.read_bytes()
    return replace_atomically(path, lambda temporary: Path(temporary).write_bytes(data))
