"""The motion format's numbers are defined once, and the timeline document needs no torch."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

from amd_core import motion_format
from amd_core.errors import InvalidInputError

REPO_ROOT = Path(__file__).resolve().parents[2]
DEFINITIONS = {
    "FPS": r"^\s*[A-Z_]*FPS\s*(:\s*\w+\s*)?=\s*20(\.0)?\s*(#.*)?$",
    "FEATURE_DIM": r"^\s*[A-Z_]*FEATURE_DIM\s*=\s*263\b",
    "MUSIC_DIM": r"^\s*[A-Z_]*MUSIC[A-Z_]*DIM\s*=\s*438\b",
    "frame range": r"^\s*[A-Z_]*(MIN|MAX)_FRAMES\s*=\s*(40|196)\b",
}


@pytest.mark.parametrize("name", DEFINITIONS)
def test_each_number_of_the_format_is_defined_once(name):
    pattern = re.compile(DEFINITIONS[name], re.MULTILINE)
    where = [str(path.relative_to(REPO_ROOT)) for package in ("amd_core", "amd_studio")
             for path in sorted((REPO_ROOT / package).rglob("*.py")) if pattern.search(path.read_text())]
    assert where == ["amd_core/motion_format.py"], f"{name} is defined in {where}"


@pytest.mark.parametrize("name", ["check_frames", "check_prompt"])
def test_the_input_checks_exist_once(name):
    pattern = re.compile(rf"^def {name}\(", re.MULTILINE)
    where = [str(path.relative_to(REPO_ROOT)) for package in ("amd_core", "amd_studio")
             for path in sorted((REPO_ROOT / package).rglob("*.py")) if pattern.search(path.read_text())]
    assert where == ["amd_core/motion_format.py"]


def test_the_checks_say_what_is_wrong():
    assert motion_format.check_frames(None) is None and motion_format.check_frames(40) == 40
    for bad in (39, 197, 2.5, True):
        with pytest.raises(InvalidInputError, match="40..196|whole number"):
            motion_format.check_frames(bad)
    assert motion_format.check_prompt("  a person jumps ") == "a person jumps"
    with pytest.raises(InvalidInputError, match="needs a prompt"):
        motion_format.check_prompt("  ")


def test_a_project_opens_without_torch():
    code = (
        "import sys\n"
        "sys.modules['torch'] = None  # any import of torch now fails\n"
        "from amd_core.project import load_project\n"
        "from amd_core.resources import bundled_asset\n"
        "timeline = load_project(bundled_asset('examples', 'first_steps.amdproj'))\n"
        "timeline.add('a person jumps', frames=60)\n"
        "print(len(timeline), 'torch' in sys.modules and sys.modules['torch'] is not None)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], cwd=REPO_ROOT, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["4", "False"]


def test_one_linear_resampler_serves_every_clip():
    import numpy as np

    from amd_core.audio.aist import resample_joints
    from amd_core.bvh.resample import resample_positions as bvh_positions
    from amd_core.data.clips import resample_at_times, resample_positions
    from amd_core.resampling import resample_uniform

    rng = np.random.default_rng(0)
    clip = rng.standard_normal((61, 22, 3))  # 2 s at 30 fps
    expected = resample_uniform(clip, 30, 20)
    assert expected.shape == (41, 22, 3)
    # frame k at k/20 s: between source frames 1.5k and 1.5k + 1 (or on one)
    np.testing.assert_allclose(expected[1], 0.5 * (clip[1] + clip[2]))
    np.testing.assert_allclose(expected[2], clip[3])
    np.testing.assert_allclose(expected[-1], clip[-1])
    for other in (bvh_positions(clip, 30, 20), resample_positions(clip, 30, 20), resample_joints(clip, 30, 20),
                  resample_at_times(clip, np.arange(61) / 30, 20)):
        np.testing.assert_allclose(other, expected, atol=1e-12)
    resampling_modules = [path for path in sorted((REPO_ROOT / "amd_core").rglob("*.py"))
                          if "np.interp(" in path.read_text() and path.parent.name in ("bvh", "data", "audio")]
    assert resampling_modules == []
