"""How close a prompt is to what the model was trained on.

A small model performs prompts near its training captions and little else: "does a
cartwheel" to a model that never saw one gives some other motion, silently. A checkpoint
carries the embeddings of its training captions (`CaptionIndex`, in the text encoder's space,
stored as float16), so a prompt can be answered with its nearest captions and their cosine
similarity, and flagged when even the nearest is far.

The threshold was set on the default MiniLM encoder against the Bandai training captions:
ten paraphrases of the trained actions in words of their own ("lifts the left arm and swings
it from side to side", "moves backwards a few paces") reached 0.66-0.77 to their nearest
caption, eight prompts of actions the data does not hold ("does a cartwheel", "swims the
crawl", "plays the violin", "a person lies down and sleeps") 0.32-0.51.
"""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from amd_core.errors import CheckpointError, InvalidInputError

CAPTIONS_FILE = "captions.safetensors"
FAMILIAR_SIMILARITY = 0.55
_WORDS = re.compile(r"[a-z]+")


def sides_named(text: str) -> tuple[bool, bool]:
    """Whether the text names the left side and the right side (whole words, any case)."""
    words = set(_WORDS.findall(text.lower()))
    return "left" in words, "right" in words


@dataclass(frozen=True)
class Familiarity:
    """The nearest training captions of a prompt, best first, and whether it is near enough."""

    prompt: str
    nearest: tuple[tuple[str, float], ...]
    threshold: float = FAMILIAR_SIMILARITY

    @property
    def similarity(self) -> float:
        return self.nearest[0][1] if self.nearest else 0.0

    @property
    def familiar(self) -> bool:
        return self.similarity >= self.threshold

    def warning(self) -> str | None:
        """A sentence for the user when the prompt is far from the training captions, else None."""
        if self.familiar:
            return None
        best = self.nearest[0][0] if self.nearest else "nothing"
        return (f"'{self.prompt}' is far from anything the model was trained on (nearest: '{best}', "
                f"similarity {self.similarity:.2f}); it may perform something else")


@dataclass(frozen=True, eq=False)
class CaptionIndex:
    """Training captions and their unit-length embeddings (N, D)."""

    captions: tuple[str, ...]
    embeddings: np.ndarray

    def __post_init__(self) -> None:
        if self.embeddings.ndim != 2 or len(self.captions) != len(self.embeddings) or not self.captions:
            raise InvalidInputError(
                f"a caption index needs one embedding row per caption; got {len(self.captions)} captions "
                f"and embeddings of shape {self.embeddings.shape}")

    @cached_property
    def vectors(self) -> np.ndarray:
        """The embeddings as float32 (N, D), converted once for every lookup."""
        return self.embeddings.astype(np.float32)

    @cached_property
    def sides(self) -> tuple[tuple[bool, bool], ...]:
        """`sides_named` of each caption, worked out once."""
        return tuple(sides_named(caption) for caption in self.captions)

    @classmethod
    def build(cls, captions: Sequence[str], embeddings) -> "CaptionIndex":
        vectors = np.asarray(embeddings, dtype=np.float32)
        vectors = vectors / np.maximum(np.linalg.norm(vectors, axis=-1, keepdims=True), 1e-12)
        return cls(tuple(captions), vectors.astype(np.float16))

    def similarities(self, embedding) -> np.ndarray:
        """Cosine similarity (N,) of a prompt's embedding (D,) to every caption."""
        vector = np.asarray(embedding, dtype=np.float32).reshape(-1)
        if vector.shape[0] != self.embeddings.shape[1]:
            raise InvalidInputError(
                f"the prompt's embedding has {vector.shape[0]} numbers, the caption index {self.embeddings.shape[1]}: "
                "embed it with the checkpoint's own text encoder")
        return self.vectors @ (vector / max(float(np.linalg.norm(vector)), 1e-12))

    def nearest(self, embedding, prompt: str = "", count: int = 3) -> Familiarity:
        similarity = self.similarities(embedding)
        order = np.argsort(-similarity)[:count]
        return Familiarity(prompt, tuple((self.captions[i], float(similarity[i])) for i in order))

    def save(self, path: str | Path) -> None:
        from safetensors.numpy import save_file

        from amd_core.atomic_files import replace_atomically

        metadata = {"captions": json.dumps(list(self.captions), ensure_ascii=False)}
        replace_atomically(Path(path), lambda target: save_file({"embeddings": self.embeddings}, target, metadata=metadata))

    @classmethod
    def load(cls, path: str | Path) -> "CaptionIndex":
        from safetensors import safe_open

        try:
            with safe_open(str(path), framework="numpy") as handle:
                captions = json.loads((handle.metadata() or {}).get("captions", "[]"))
                embeddings = handle.get_tensor("embeddings")
        except (OSError, ValueError, KeyError) as error:
            raise CheckpointError(f"{path}: the training-caption index cannot be read ({error})") from None
        try:
            return cls(tuple(str(c) for c in captions), embeddings)
        except InvalidInputError as error:
            raise CheckpointError(f"{path}: {error}") from None
