"""The pairs file: coherent consecutive segments (segment i-1, segment i) for the AMD model.

``pairs.jsonl`` holds one JSON object per line, keys sorted:

    {"current": {"captions": ["someone bows", ...], "end": 231, "motion": "A__B", "start": 140},
     "kind": "transition",
     "previous": {"captions": ["a person walks forward", ...], "end": 140, "motion": "A__B", "start": 0},
     "split": "train"}

- ``motion`` names a file of the folder: ``new_joint_vecs/<motion>.npy`` (and ``new_joints/``).
- ``start``/``end`` are a half-open range of that file's feature rows (20 fps), so the
  current segment starts exactly where the previous one ends (``previous.end ==
  current.start``) and both are 40..196 rows long.
- ``captions`` describe each segment; a model picks one of them per sample.
- ``kind`` is ``"window"`` (two consecutive windows of one long clip) or ``"transition"``
  (two different clips joined by a made transition, saved as a motion of its own).
- ``split`` is the split of the clips the pair comes from: pairs never mix splits.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from amd_core.errors import FileFormatError

PAIR_KINDS = ("window", "transition")


@dataclass(frozen=True)
class MotionSpan:
    """A half-open range [start, end) of one motion file's feature rows, with its captions.

    (The timeline's prompt segment is `amd_core.timeline.Segment`; this is a stretch of data.)
    """

    motion: str
    start: int
    end: int
    captions: tuple[str, ...]

    @property
    def length(self) -> int:
        return self.end - self.start

    def to_json(self) -> dict:
        return {"motion": self.motion, "start": self.start, "end": self.end, "captions": list(self.captions)}


@dataclass(frozen=True)
class Pair:
    """Segment i-1 and segment i of one continuous motion."""

    kind: str
    split: str
    previous: MotionSpan
    current: MotionSpan

    def to_json(self) -> dict:
        return {"kind": self.kind, "split": self.split, "previous": self.previous.to_json(), "current": self.current.to_json()}


def write_pairs(path: Path, pairs: Iterable[Pair]) -> None:
    lines = [json.dumps(pair.to_json(), sort_keys=True, ensure_ascii=False) for pair in pairs]
    Path(path).write_text("".join(line + "\n" for line in lines), encoding="utf-8")


def _span(entry: object, path: Path, line: int, which: str) -> MotionSpan:
    if not isinstance(entry, dict):
        raise FileFormatError(path, f"{which!r} must be an object with motion, start, end and captions", line=line)
    try:
        segment = MotionSpan(str(entry["motion"]), int(entry["start"]), int(entry["end"]), tuple(str(c) for c in entry["captions"]))
    except (KeyError, TypeError, ValueError) as error:
        raise FileFormatError(path, f"{which!r} needs motion, start, end and captions ({error})", line=line) from None
    if not 0 <= segment.start < segment.end:
        raise FileFormatError(path, f"{which!r} has an empty or negative range {segment.start}..{segment.end}", line=line)
    return segment


def read_pairs(path: Path) -> list[Pair]:
    """Every pair of a pairs file; a malformed line raises FileFormatError with its line number."""
    path = Path(path)
    pairs: list[Pair] = []
    for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        if not line.strip():
            continue
        try:
            entry = json.loads(line)
        except json.JSONDecodeError as error:
            raise FileFormatError(path, f"not a JSON object: {error.msg}", line=number) from None
        if not isinstance(entry, dict):
            raise FileFormatError(path, "each line must be one JSON object", line=number)
        kind = entry.get("kind")
        if kind not in PAIR_KINDS:
            raise FileFormatError(path, f"kind must be one of {', '.join(PAIR_KINDS)}, not {kind!r}", line=number)
        pairs.append(
            Pair(kind, str(entry.get("split", "")), _span(entry.get("previous"), path, number, "previous"),
                 _span(entry.get("current"), path, number, "current"))
        )
    return pairs
