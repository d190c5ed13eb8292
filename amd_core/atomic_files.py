"""Writing files so that a reader, or a crash, sees the old file or the new one, never a mix."""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import Callable


def replace_atomically(path: str | Path, write: Callable[[str], None]) -> Path:
    """Call `write(temporary_path)` beside `path`, make it durable, then rename it over `path`.

    The temporary file lives in the same folder (a rename is atomic only within one file
    system) and is removed if anything fails. The folder must exist.
    """
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    os.close(handle)
    try:
        # mkstemp makes the file private (0600); the result gets the mode of the file it
        # replaces, or the one any new file of the user gets (0666 less the umask).
        os.chmod(temporary, _mode_for(path))
        write(temporary)
        with open(temporary, "rb+") as written:
            os.fsync(written.fileno())
        os.replace(temporary, path)
    finally:
        if os.path.exists(temporary):
            os.unlink(temporary)
    _sync_folder(folder)
    return path


def _mode_for(path: Path) -> int:
    try:
        return stat.S_IMODE(os.stat(path).st_mode)
    except OSError:
        return 0o666 & ~_umask()


def _umask() -> int:
    """The process's umask, read without changing it where the system tells it (Linux)."""
    try:
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError):
        pass
    mask = os.umask(0o022)  # elsewhere: set and restore it (briefly process-wide)
    os.umask(mask)
    return mask


def write_text_atomically(path: str | Path, text: str, newline: str | None = None) -> Path:
    """`replace_atomically` for a text file in UTF-8."""

    def write(temporary: str) -> None:
        with open(temporary, "w", encoding="utf-8", newline=newline) as stream:
            stream.write(text)

    return replace_atomically(path, write)


def _sync_folder(folder: Path) -> None:
    # The rename itself must reach the disk too, or a crash can bring the old file back.
    try:
        directory = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(directory)
    except OSError:
        pass
    finally:
        os.close(directory)
