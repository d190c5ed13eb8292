"""Reading a HumanML3D-format folder: its layout, split lists, captions with time spans, motions.

The layout (HumanML3D's own, which `amd data build` also writes):

    new_joint_vecs/NAME.npy   (frames, 263) features at 20 fps
    texts/NAME.txt            caption#word/POS ...#start#end, one caption a line; start and end
                              in seconds, both 0.0 (or nan) for the whole motion
    Mean.npy, Std.npy         normalisation statistics (263 each)
    train.txt, val.txt, test.txt   motion names, one a line
    pairs.jsonl               (optional) consecutive segments, see amd_core.data.pairs

`new_joints/` may be there too; training reads only features.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.data.pairs import Pair, read_pairs
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.motion_format import FEATURE_DIM, FPS
from amd_core.normalizer import Normalizer

REQUIRED = ("new_joint_vecs", "texts", "Mean.npy", "Std.npy")
SPLIT_FILES = ("train.txt", "val.txt", "test.txt")


@dataclass(frozen=True)
class Caption:
    """One caption line: its text, its word/POS tokens, and the span it describes (seconds)."""

    text: str
    tokens: tuple[str, ...]
    start: float
    end: float

    @property
    def whole(self) -> bool:
        return self.start == 0.0 and self.end == 0.0

    def rows(self, motion_rows: int) -> tuple[int, int]:
        """The half-open range of feature rows this caption describes, clipped to the motion."""
        if self.whole:
            return 0, motion_rows
        return min(int(round(self.start * FPS)), motion_rows), min(int(round(self.end * FPS)), motion_rows)


def parse_caption_line(line: str, path: Path, number: int) -> Caption:
    parts = line.rstrip("\n").split("#")
    if len(parts) != 4:
        raise FileFormatError(path, f"expected 'caption#tokens#start#end' (4 fields split by '#'), found {len(parts)} fields", line=number)
    text, tokens, start, end = parts
    if not text.strip():
        raise FileFormatError(path, "the caption is empty", line=number)
    try:
        start_s, end_s = float(start or 0.0), float(end or 0.0)
    except ValueError:
        raise FileFormatError(path, f"start and end must be seconds, got {start!r} and {end!r}", line=number) from None
    # HumanML3D writes nan for "the whole motion" in a few files.
    start_s, end_s = (0.0, 0.0) if np.isnan(start_s) or np.isnan(end_s) else (start_s, end_s)
    if start_s < 0 or (end_s < start_s) or (start_s > 0 and end_s == 0):
        raise FileFormatError(path, f"the time span {start_s}..{end_s} s is not a range inside the motion", line=number)
    return Caption(text.strip(), tuple(tokens.split()), start_s, end_s)


class HumanML3DFolder:
    """A validated HumanML3D-format folder; reads lazily, keeps nothing but its paths and statistics."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not self.root.is_dir():
            raise InvalidInputError(f"the dataset folder {self.root} does not exist (build one with `amd data build`)")
        missing = [name + ("/" if "." not in name else "") for name in REQUIRED if not (self.root / name).exists()]
        if not any((self.root / name).is_file() for name in SPLIT_FILES):
            missing.append("train.txt/val.txt/test.txt")
        if missing:
            raise FileFormatError(
                self.root,
                f"not a HumanML3D-format folder: missing {', '.join(missing)}. Such a folder holds "
                "new_joint_vecs/NAME.npy, texts/NAME.txt, Mean.npy, Std.npy and the split lists; "
                "`amd data build` makes one from motion capture",
            )
        self.normalizer = Normalizer.from_folder(self.root)

    def split(self, split: str) -> list[str]:
        """Motion names of a split (train, val, test, or any NAME.txt list beside them)."""
        path = self.root / f"{split}.txt"
        if not path.is_file():
            present = sorted(p.stem for p in self.root.glob("*.txt"))
            raise FileFormatError(path, f"no such split list; this folder has: {', '.join(present) or 'none'}")
        return [line.strip() for line in path.read_text(encoding="utf-8").splitlines() if line.strip()]

    def motion_path(self, name: str) -> Path:
        return self.root / "new_joint_vecs" / f"{name}.npy"

    def text_path(self, name: str) -> Path:
        return self.root / "texts" / f"{name}.txt"

    def motion_rows(self, name: str) -> int:
        """Feature rows of a motion, reading only the file's header."""
        return int(self._open(name).shape[0])

    def _open(self, name: str) -> np.ndarray:
        path = self.motion_path(name)
        if not path.is_file():
            raise FileFormatError(path, "the motion file is missing")
        try:
            array = np.load(path, mmap_mode="r", allow_pickle=False)
        except (ValueError, OSError) as error:
            raise FileFormatError(path, f"not a .npy array file ({error})") from None
        if array.ndim != 2 or array.shape[1] != FEATURE_DIM:
            raise FileFormatError(path, f"expected ({FEATURE_DIM}-wide) features of shape (frames, {FEATURE_DIM}), got {array.shape}")
        return array

    def features(self, name: str, start: int = 0, end: int | None = None) -> np.ndarray:
        """Rows [start, end) of a motion's features, float32, not normalised."""
        return np.array(self._open(name)[start:end], dtype=np.float32)

    def captions(self, name: str) -> list[Caption]:
        path = self.text_path(name)
        if not path.is_file():
            raise FileFormatError(path, "the caption file is missing")
        lines = path.read_text(encoding="utf-8").splitlines()
        return [parse_caption_line(line, path, number) for number, line in enumerate(lines, start=1) if line.strip()]

    def pairs(self) -> list[Pair]:
        path = self.root / "pairs.jsonl"
        if not path.is_file():
            raise FileFormatError(
                path, "this folder has no pairs of consecutive segments (HumanML3D itself has none); "
                "`amd data build` writes them, or train on single segments only"
            )
        return read_pairs(path)
