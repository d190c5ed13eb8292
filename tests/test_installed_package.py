"""`pip install .` (not editable) gives a working AMD Studio: the wheel carries its files.

The wheel is built from this checkout and installed without dependencies into a fresh virtual
environment that borrows the test environment's packages (torch and the rest) through a
`.pth` line added after the install, so nothing is downloaded. Everything then runs from a
folder outside the checkout, so only the installed package can answer.
"""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def run(*command, cwd: Path, env: dict | None = None, timeout: int = 600) -> subprocess.CompletedProcess:
    done = subprocess.run([str(c) for c in command], cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=timeout)
    assert done.returncode == 0, f"{command} failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}"
    return done


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict:
    work = tmp_path_factory.mktemp("installed")
    # Built from a copy of the sources: a build in the checkout would leave build/ behind, whose
    # stale files a later wheel could pick up.
    source = work / "source"
    skip = shutil.ignore_patterns("__pycache__", "*.egg-info", "build")
    source.mkdir()
    for name in ("pyproject.toml", "README.md"):
        shutil.copy2(REPO_ROOT / name, source / name)
    for package in ("amd_core", "amd_studio"):
        shutil.copytree(REPO_ROOT / package, source / package, ignore=skip)
    wheels = work / "wheels"
    run(sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "--quiet",
        "--wheel-dir", wheels, source, cwd=work)
    (wheel,) = wheels.glob("amd_studio-*.whl")
    venv = work / "venv"
    run(sys.executable, "-m", "venv", "--without-pip", venv, cwd=work)
    python = venv / "bin" / "python"
    run(sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", "--no-index", "--quiet",
        wheel, cwd=work)
    purelib = Path(run(python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))", cwd=work)
                   .stdout.strip())
    # the test environment's packages (torch, PySide6, ...) after the venv's own
    (purelib / "borrowed.pth").write_text("\n".join(site.getsitepackages()) + "\n")
    env = {key: value for key, value in os.environ.items() if key not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env.update(HF_HUB_OFFLINE="1", AMD_STUDIO_MODELS=str(work / "no-user-models"))
    outside = work / "elsewhere"
    outside.mkdir()
    return {"venv": venv, "python": python, "purelib": purelib, "env": env, "cwd": outside}


def test_the_installed_package_finds_its_models_evaluator_shaders_and_examples(installed):
    script = """
import json
import amd_core, amd_studio
from amd_core.checkpoint import find_checkpoint
from amd_core.evaluation.pipeline import bundled_evaluator_dir
from amd_studio.render.programs import default_shader_dir
from amd_studio.ui.app import EXAMPLE_PROJECT
print(json.dumps({
    "amd_core": amd_core.__file__, "amd_studio": amd_studio.__file__,
    "default": str(find_checkpoint("default")), "dance": str(find_checkpoint("dance")),
    "evaluator": str(bundled_evaluator_dir()), "shaders": str(default_shader_dir()),
    "example": str(EXAMPLE_PROJECT),
}))
"""
    found = json.loads(run(installed["python"], "-c", script, cwd=installed["cwd"], env=installed["env"]).stdout)
    purelib = installed["purelib"].resolve()
    for name, where in found.items():
        path = Path(where).resolve()
        assert path.is_relative_to(purelib), f"{name} comes from {path}, not the installed package"
        assert path.exists(), f"{name}: {path} is missing from the wheel"
    assert (Path(found["default"]) / "model.safetensors").is_file()
    assert (Path(found["evaluator"]) / "model.safetensors").is_file()
    assert (Path(found["shaders"]) / "skeleton.frag").is_file()


def test_amd_generate_runs_from_the_installed_package(installed):
    out = installed["cwd"] / "x.npy"
    done = run(installed["venv"] / "bin" / "amd", "generate", "a person walks forward", "--frames", "40",
               "--steps", "2", "--out", out, "--no-progress", cwd=installed["cwd"], env=installed["env"])
    assert "with default" in done.stdout, done.stdout
    joints = np.load(out)
    assert joints.shape[1:] == (22, 3) and np.isfinite(joints).all()
