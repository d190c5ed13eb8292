"""BVH text -> raw hierarchy and channel values, in the file's own units, with exact error lines.

The hierarchy is small and parsed token by token so every problem names its line. The motion
section can hold millions of numbers, so it is parsed in one vectorised pass (`np.fromstring`)
and per-line token counts come from a byte-level scan; the slow line-by-line path runs only
to say *where* a file is broken.
"""

from __future__ import annotations

from types import MappingProxyType

import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import FileFormatError

POSITION_CHANNELS = ("Xposition", "Yposition", "Zposition")
ROTATION_CHANNELS = ("Xrotation", "Yrotation", "Zrotation")
KNOWN_CHANNELS = POSITION_CHANNELS + ROTATION_CHANNELS
_CHANNEL_BY_LOWER = MappingProxyType({name.lower(): name for name in KNOWN_CHANNELS})



@dataclass(frozen=True, eq=False)
class ParsedBvh:
    """What a BVH file says, before units, rotations or kinematics are applied.

    `offsets` and `end_site_offsets` are in file units; `values` holds one row per frame with
    the channels of all joints in hierarchy order (`channel_starts[j]` is joint j's first column).
    """

    path: Path
    names: tuple[str, ...]
    parents: np.ndarray  # (J,) int, -1 for the root
    offsets: np.ndarray  # (J, 3)
    channels: tuple[tuple[str, ...], ...]
    channel_starts: np.ndarray  # (J,) int
    end_site_parents: np.ndarray  # (E,) int
    end_site_offsets: np.ndarray  # (E, 3)
    frame_time: float
    values: np.ndarray  # (F, C) float64

    @property
    def num_channels(self) -> int:
        return int(sum(len(c) for c in self.channels))


class _Lines:
    """Token lines of the hierarchy with their 1-based line numbers, read front to back."""

    def __init__(self, path: Path, lines: list[str]):
        self.path = path
        self._lines = lines
        self._index = 0

    @property
    def line_number(self) -> int:
        return self._index  # after `next()`, the number of the line just returned

    def next(self, expecting: str) -> list[str]:
        while self._index < len(self._lines):
            tokens = self._lines[self._index].split()
            self._index += 1
            if tokens:
                return tokens
        raise FileFormatError(
            self.path,
            f"the file ends early: expected {expecting}; it may be truncated",
            line=max(len(self._lines), 1),
        )

    def error(self, problem: str) -> FileFormatError:
        return FileFormatError(self.path, problem, line=self._index)


def parse_bvh_file(path: str | Path) -> ParsedBvh:
    """Read a BVH file; raise `FileFormatError` naming the file, line and problem when it is malformed."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise FileFormatError(path, "no such file; check the path") from None
    except IsADirectoryError:
        raise FileFormatError(path, "this is a folder, not a BVH file") from None
    return parse_bvh_bytes(raw, path)


def parse_bvh_text(text: str, path: str | Path = "<string>") -> ParsedBvh:
    return parse_bvh_bytes(text.encode("utf-8"), path)


def parse_bvh_bytes(raw: bytes, path: str | Path = "<string>") -> ParsedBvh:
    """Parse BVH content; only the small header is decoded to text, the frames stay bytes."""
    path = Path(path)
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]  # a UTF-8 byte order mark
    if not raw.strip():
        raise FileFormatError(path, "the file is empty", line=1)
    motion_start = _motion_data_start(raw)
    header = raw[:motion_start]
    try:
        text = header.decode("utf-8")
    except UnicodeDecodeError:
        text = header.decode("latin-1")  # joint names from old Windows exporters
    lines = _Lines(path, text.splitlines())
    hierarchy = _parse_hierarchy(lines)
    frames, frame_time, data_first_line = _parse_motion_header(lines, path)
    values = _parse_frames(raw[motion_start:], path, frames, hierarchy["num_channels"], data_first_line)
    return ParsedBvh(
        path=path,
        names=tuple(hierarchy["names"]),
        parents=np.asarray(hierarchy["parents"], dtype=np.int64),
        offsets=np.asarray(hierarchy["offsets"], dtype=np.float64).reshape(-1, 3),
        channels=tuple(hierarchy["channels"]),
        channel_starts=np.asarray(hierarchy["channel_starts"], dtype=np.int64),
        end_site_parents=np.asarray(hierarchy["end_site_parents"], dtype=np.int64),
        end_site_offsets=np.asarray(hierarchy["end_site_offsets"], dtype=np.float64).reshape(-1, 3),
        frame_time=frame_time,
        values=values,
    )


_FRAME_TIME_LINE = re.compile(rb"^[ \t]*Frame[ \t]+Time:?[^\n]*\n?", re.MULTILINE | re.IGNORECASE)


def _motion_data_start(raw: bytes) -> int:
    """Offset just after the 'Frame Time:' line, or the end of the content when there is none
    (the hierarchy parser then reports what is missing, with its line)."""
    match = _FRAME_TIME_LINE.search(raw)
    return len(raw) if match is None else match.end()


def _parse_hierarchy(lines: _Lines) -> dict:
    tokens = lines.next("HIERARCHY")
    if tokens[0].upper() != "HIERARCHY":
        raise lines.error(f"expected 'HIERARCHY' at the start of a BVH file, found {tokens[0]!r}")
    if len(tokens) > 1:
        raise lines.error(f"unexpected text after 'HIERARCHY': {' '.join(tokens[1:])!r}")
    tokens = lines.next("ROOT")
    if tokens[0].upper() != "ROOT":
        raise lines.error(f"expected 'ROOT <name>' after HIERARCHY, found {tokens[0]!r}")
    result = {
        "names": [], "parents": [], "offsets": [], "channels": [], "channel_starts": [],
        "end_site_parents": [], "end_site_offsets": [], "num_channels": 0,
    }
    _parse_joint(lines, _joint_name(lines, tokens), parent=-1, result=result)
    tokens = lines.next("MOTION")
    if tokens[0].upper() == "ROOT":
        raise lines.error("a second ROOT: files with several skeletons are not supported; split them")
    if tokens[0].upper() != "MOTION":
        raise lines.error(
            f"unknown keyword {tokens[0]!r} after the hierarchy; expected 'MOTION' "
            "(or the hierarchy has an extra '}')"
        )
    return result


def _joint_name(lines: _Lines, tokens: list[str]) -> str:
    if len(tokens) < 2:
        raise lines.error(f"'{tokens[0]}' needs a joint name")
    return " ".join(tokens[1:])  # some exporters allow spaces in names


def _parse_joint(lines: _Lines, name: str, parent: int, result: dict) -> None:
    index = len(result["names"])
    if name in result["names"]:
        raise lines.error(f"joint name {name!r} is used twice; joint names must be unique")
    tokens = lines.next("'{'")
    _expect_open_brace(lines, tokens, f"joint {name!r}")
    tokens = lines.next("OFFSET")
    offset = _parse_offset(lines, tokens, f"joint {name!r}")
    tokens = lines.next("CHANNELS")
    channels = _parse_channels(lines, tokens, name)
    result["names"].append(name)
    result["parents"].append(parent)
    result["offsets"].append(offset)
    result["channels"].append(channels)
    result["channel_starts"].append(result["num_channels"])
    result["num_channels"] += len(channels)
    while True:
        tokens = lines.next(f"'}}' closing joint {name!r}")
        keyword = tokens[0].upper()
        if keyword == "JOINT":
            _parse_joint(lines, _joint_name(lines, tokens), parent=index, result=result)
        elif keyword == "END":
            _parse_end_site(lines, tokens, index, result)
        elif keyword == "}":
            if len(tokens) > 1:
                raise lines.error(f"unexpected text after '}}': {' '.join(tokens[1:])!r}")
            return
        elif keyword == "MOTION":
            raise lines.error(f"MOTION begins before joint {name!r} is closed with '}}'")
        else:
            raise lines.error(
                f"unknown keyword {tokens[0]!r} inside joint {name!r}; expected JOINT, End Site or '}}'"
            )


def _parse_end_site(lines: _Lines, tokens: list[str], parent: int, result: dict) -> None:
    if len(tokens) != 2 or tokens[1].upper() != "SITE":
        raise lines.error(f"expected 'End Site', found {' '.join(tokens)!r}")
    _expect_open_brace(lines, lines.next("'{'"), "End Site")
    offset = _parse_offset(lines, lines.next("OFFSET"), "End Site")
    tokens = lines.next("'}'")
    if tokens != ["}"]:
        raise lines.error(f"expected '}}' closing the End Site, found {' '.join(tokens)!r}")
    result["end_site_parents"].append(parent)
    result["end_site_offsets"].append(offset)


def _expect_open_brace(lines: _Lines, tokens: list[str], what: str) -> None:
    if tokens != ["{"]:
        raise lines.error(f"expected '{{' opening {what}, found {' '.join(tokens)!r}")


def _parse_offset(lines: _Lines, tokens: list[str], what: str) -> list[float]:
    if tokens[0].upper() != "OFFSET":
        raise lines.error(f"expected 'OFFSET x y z' for {what}, found {tokens[0]!r}")
    if len(tokens) != 4:
        raise lines.error(f"OFFSET of {what} needs 3 numbers, found {len(tokens) - 1}")
    return [_number(lines, token, f"OFFSET of {what}") for token in tokens[1:]]


def _parse_channels(lines: _Lines, tokens: list[str], name: str) -> tuple[str, ...]:
    if tokens[0].upper() != "CHANNELS":
        raise lines.error(f"expected 'CHANNELS n ...' for joint {name!r}, found {tokens[0]!r}")
    if len(tokens) < 2:
        raise lines.error(f"CHANNELS of joint {name!r} needs a count")
    try:
        count = int(tokens[1])
    except ValueError:
        raise lines.error(f"CHANNELS count of joint {name!r} is not a whole number: {tokens[1]!r}") from None
    declared = tokens[2:]
    if count != len(declared):
        raise lines.error(
            f"joint {name!r} declares {count} channels but lists {len(declared)}: {' '.join(declared)!r}"
        )
    channels = []
    for token in declared:
        channel = _CHANNEL_BY_LOWER.get(token.lower())
        if channel is None:
            raise lines.error(
                f"unknown channel {token!r} of joint {name!r}; channels are "
                + ", ".join(KNOWN_CHANNELS)
            )
        if channel in channels:
            raise lines.error(f"channel {channel} appears twice in joint {name!r}")
        channels.append(channel)
    return tuple(channels)


def _number(lines: _Lines, token: str, what: str) -> float:
    try:
        value = float(token)
    except ValueError:
        raise lines.error(f"{what}: {token!r} is not a number") from None
    if not np.isfinite(value):
        raise lines.error(f"{what}: {token!r} is not a finite number")
    return value


def _parse_motion_header(lines: _Lines, path: Path) -> tuple[int, float, int]:
    tokens = lines.next("'Frames: N'")
    if tokens[0].lower() != "frames:" or len(tokens) != 2:
        raise lines.error(f"expected 'Frames: N' after MOTION, found {' '.join(tokens)!r}")
    try:
        frames = int(tokens[1])
    except ValueError:
        raise lines.error(f"the frame count {tokens[1]!r} is not a whole number") from None
    if frames < 0:
        raise lines.error(f"the frame count {frames} is negative")
    tokens = lines.next("'Frame Time: T'")
    if len(tokens) != 3 or tokens[0].lower() != "frame" or tokens[1].lower() != "time:":
        raise lines.error(f"expected 'Frame Time: T' after the frame count, found {' '.join(tokens)!r}")
    frame_time = _number(lines, tokens[2], "Frame Time")
    if frame_time <= 0:
        raise lines.error(f"Frame Time must be positive seconds per frame, found {tokens[2]}")
    return frames, frame_time, lines.line_number + 1


def _parse_frames(data: bytes, path: Path, frames: int, channels: int, first_line: int) -> np.ndarray:
    """Frame lines -> (frames, channels); errors name the first broken line."""
    counts, line_numbers = _tokens_per_line(data, first_line)
    if len(counts) < frames:
        last = line_numbers[-1] if len(line_numbers) else first_line - 1
        raise FileFormatError(
            path,
            f"the file declares {frames} frames but holds only {len(counts)}; it is truncated",
            line=last + 1 if len(counts) == 0 else last,
        )
    if len(counts) > frames:
        raise FileFormatError(
            path,
            f"the file declares {frames} frames but holds {len(counts)} frame lines; "
            "fix the 'Frames:' count or remove the extra lines",
            line=int(line_numbers[frames]),
        )
    wrong = np.flatnonzero(counts != channels)
    if len(wrong):
        bad = int(wrong[0])
        truncated = bad == frames - 1 and counts[bad] < channels
        raise FileFormatError(
            path,
            f"frame {bad + 1} has {int(counts[bad])} values but the hierarchy declares {channels} channels"
            + ("; the last frame is cut off, the file is truncated" if truncated else ""),
            line=int(line_numbers[bad]),
        )
    if frames == 0:
        return np.zeros((0, channels), dtype=np.float64)
    try:
        values = np.fromstring(data, dtype=np.float64, sep=" ")
    except ValueError:
        raise _bad_number_error(data, path, first_line) from None
    if values.size != frames * channels:  # a token fromstring stopped at without raising
        raise _bad_number_error(data, path, first_line)
    values = values.reshape(frames, channels)
    if not np.isfinite(values).all():
        row = int(np.flatnonzero(~np.isfinite(values).all(axis=1))[0])
        raise FileFormatError(
            path, f"frame {row + 1} holds a value that is not finite (nan or inf)", line=int(line_numbers[row])
        )
    return values


def _tokens_per_line(data: bytes, first_line: int) -> tuple[np.ndarray, np.ndarray]:
    """Token count and file line number of every non-blank line, without a Python loop."""
    if not data:
        return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
    buffer = np.frombuffer(data, dtype=np.uint8)
    # Bytes up to the space are separators: whitespace, and control bytes that the number
    # parser rejects afterwards anyway. A token starts where a printable byte follows one.
    printable = buffer > 32
    starts = np.flatnonzero(printable[1:] > printable[:-1]) + 1
    if printable[0]:
        starts = np.concatenate([[0], starts])
    newlines = np.flatnonzero(buffer == ord("\n"))
    # Tokens before each line's end, by bisection of the (sorted) token starts: one query per line.
    ends = np.searchsorted(starts, np.append(newlines, len(buffer)))
    per_line = np.diff(ends, prepend=0)
    nonblank = np.flatnonzero(per_line)
    return per_line[nonblank], nonblank + first_line


def _bad_number_error(data: bytes, path: Path, first_line: int) -> FileFormatError:
    for offset, line in enumerate(data.decode("ascii", errors="replace").split("\n")):
        for token in line.split():
            try:
                float(token)
            except ValueError:
                return FileFormatError(path, f"{token!r} is not a number", line=first_line + offset)
    return FileFormatError(path, "the frame data could not be read as numbers", line=first_line)
