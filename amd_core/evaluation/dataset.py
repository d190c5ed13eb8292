"""What the evaluation reads from a HumanML3D-format folder: clips with captions, and pairs.

    clips = load_split("/path/dataset", "test")        # list[EvalClip], raw 263-d features
    pairs = load_pairs("/path/dataset", "test")        # list[EvalPair] from pairs.jsonl
    captions, sentences = caption_table(text_encoder, clips)

Folders are read through `amd_core.data.folder.HumanML3DFolder`. A caption whose span is a
part of its motion (HumanML3D's start#end in seconds) makes that part a clip of its own, as
T2M's loader does. Clips shorter than 40 rows are left out (T2M's minimum). Longer than
196 rows, a clip is cut to a random 196-row window each time it is used (`crop_window`), as
T2M's loader does, so the ground truth and the generations have the same lengths.

A clip's label is its content label when the name says it (the Bandai builder's names,
`dataset-N_<content>_<style>_<take>`; a mirror image, `mirror-...`, has the other side's
content, "wave-left-hand" for a mirrored "wave-right-hand"), else None; the report breaks
R-precision down by it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from amd_core.data.folder import HumanML3DFolder
from amd_core.data.mirror import mirror_label
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.text.encoder import TextEncoder

from amd_core.motion_format import MAX_FRAMES, MIN_FRAMES
SPLITS = ("train", "val", "test")
_LABELLED_NAME = re.compile(r"^(mirror-)?dataset-\d+_([^_]+)_[^_]+_\d+$")
_TEXT_CHUNK = 256


@dataclass(frozen=True, eq=False)
class EvalClip:
    """One motion with the captions that describe it: raw features (F, 263) float32."""

    name: str
    features: np.ndarray
    captions: tuple[str, ...]
    label: str | None = None

    @property
    def frames(self) -> int:
        return int(self.features.shape[0])


@dataclass(frozen=True, eq=False)
class EvalPair:
    """Two consecutive segments of one motion, as the pairs file gives them (raw features)."""

    kind: str
    previous: EvalClip
    current: EvalClip

    @property
    def features(self) -> np.ndarray:
        """Both segments end to end: the real motion through the seam."""
        return np.concatenate([self.previous.features, self.current.features])


def clip_label(name: str) -> str | None:
    match = _LABELLED_NAME.match(name)
    if match is None:
        return None
    return mirror_label(match.group(2)) if match.group(1) else match.group(2)


def crop_window(features: np.ndarray, rng: np.random.Generator, max_frames: int = MAX_FRAMES) -> np.ndarray:
    """A random `max_frames`-row window of a longer motion, the motion itself otherwise."""
    if features.shape[0] <= max_frames:
        return features
    start = int(rng.integers(0, features.shape[0] - max_frames + 1))
    return features[start : start + max_frames]


def _finite(folder: HumanML3DFolder, name: str, start: int = 0, end: int | None = None) -> np.ndarray:
    features = folder.features(name, start, end)
    if not np.isfinite(features).all():
        raise FileFormatError(folder.motion_path(name), "holds NaN or infinite values; rebuild the dataset")
    return features


def load_split(root: str | Path, split: str, limit: int | None = None) -> list[EvalClip]:
    """The clips of one split (captioned sub-spans as clips of their own), in the split file's order."""
    if split not in SPLITS:
        raise InvalidInputError(f"unknown split {split!r}; choose one of {', '.join(SPLITS)}")
    folder = HumanML3DFolder(root)
    clips: list[EvalClip] = []
    for name in folder.split(split):
        features = _finite(folder, name)
        spans: dict[tuple[int, int], list[str]] = {}
        for caption in folder.captions(name):
            spans.setdefault(caption.rows(features.shape[0]), []).append(caption.text)
        for (start, end), captions in sorted(spans.items()):
            whole = (start, end) == (0, features.shape[0])
            if end - start >= MIN_FRAMES:
                clips.append(EvalClip(name if whole else f"{name}@{start}-{end}", features[start:end],
                                      tuple(captions), clip_label(name)))
        if limit is not None and len(clips) >= limit:
            return clips[:limit]
    return clips


def load_pairs(root: str | Path, split: str, limit: int | None = None) -> list[EvalPair]:
    """The pairs of consecutive segments of one split, from pairs.jsonl (raw features)."""
    folder = HumanML3DFolder(root)
    pairs: list[EvalPair] = []
    for pair in folder.pairs():
        if pair.split != split:
            continue
        segments = []
        for segment in (pair.previous, pair.current):
            features = _finite(folder, segment.motion, segment.start, segment.end)
            if features.shape[0] != segment.length:
                raise FileFormatError(folder.root / "pairs.jsonl",
                                      f"segment {segment.start}..{segment.end} runs past the end of {segment.motion} "
                                      f"({folder.motion_rows(segment.motion)} rows)")
            # A joined motion is named FIRST__SECOND; each segment takes the label of its own clip.
            parts = segment.motion.split("__")
            source = parts[0] if segment is pair.previous or len(parts) == 1 else parts[-1]
            segments.append(EvalClip(f"{segment.motion}@{segment.start}-{segment.end}", features,
                                     segment.captions, clip_label(source)))
        pairs.append(EvalPair(pair.kind, *segments))
        if limit is not None and len(pairs) >= limit:
            break
    return pairs


def load_statistics(root: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """The dataset's Mean.npy and Std.npy (263,) each."""
    normalizer = HumanML3DFolder(root).normalizer
    return normalizer.mean, normalizer.std


def encode_captions(text_encoder: TextEncoder, captions: Sequence[str]) -> torch.Tensor:
    """Sentence embeddings (N, dim) float32 of `captions`, in chunks the encoder handles well."""
    captions = list(captions)
    if not captions:
        raise InvalidInputError("no captions to encode")
    chunks = [text_encoder.encode(captions[start : start + _TEXT_CHUNK]).embeddings.float().cpu()
              for start in range(0, len(captions), _TEXT_CHUNK)]
    return torch.cat(chunks)


def caption_table(text_encoder: TextEncoder, clips: Sequence[EvalClip]) -> tuple[list[str], torch.Tensor]:
    """Every distinct caption of `clips` (sorted) and its sentence embedding (N, dim) float32."""
    captions = sorted({caption for clip in clips for caption in clip.captions})
    return captions, encode_captions(text_encoder, captions)
