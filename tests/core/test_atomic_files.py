"""Atomic writes leave files with the user's normal permissions, not mkstemp's private 0600."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from amd_core.atomic_files import write_text_atomically
from amd_core.project import save_project
from amd_core.timeline import Timeline


@pytest.fixture
def umask():
    previous = os.umask(0o022)
    yield lambda mask: os.umask(mask)
    os.umask(previous)


def mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o002, 0o664), (0o077, 0o600)])
def test_a_new_file_gets_the_mode_the_umask_gives(tmp_path: Path, umask, mask, expected):
    umask(mask)
    timeline = Timeline()
    timeline.add("a person walks forward")
    assert mode(save_project(tmp_path / "p.amdproj", timeline)) == expected
    assert mode(write_text_atomically(tmp_path / "notes.txt", "x")) == expected


def test_a_replaced_file_keeps_its_mode(tmp_path: Path, umask):
    target = tmp_path / "shared.txt"
    target.write_text("old")
    target.chmod(0o640)
    umask(0o022)
    write_text_atomically(target, "new")
    assert target.read_text() == "new" and mode(target) == 0o640
