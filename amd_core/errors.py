"""Errors a user can act on. Every message says what was wrong and how to fix it."""

from __future__ import annotations


class AmdError(Exception):
    """Base of every error meant for the user's eyes (shown without a traceback)."""


class InvalidInputError(AmdError, ValueError):
    """An argument or a value is out of range or of the wrong shape."""


class FileFormatError(AmdError, ValueError):
    """A file could not be read: names the file, the line when known, and the problem."""

    def __init__(self, path, problem: str, line: int | None = None):
        self.path = str(path)
        self.line = line
        self.problem = problem
        where = f"{self.path}, line {line}" if line is not None else self.path
        super().__init__(f"{where}: {problem}")

    def __reduce__(self):
        # Rebuild from the constructor's own arguments so the error survives a process pool.
        return (type(self), (self.path, self.problem, self.line))


class CheckpointError(AmdError):
    """A model checkpoint is missing, damaged or does not match its configuration."""
