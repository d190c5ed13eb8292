"""The interface every text encoder implements.

`TextEncoder.encode(prompts)` validates the prompts, encodes them and returns `EncodedTexts`:
`embeddings` (N, dim) float32 torch tensor and `truncated`, one flag per prompt that was
longer than the encoder reads (`max_tokens`, special tokens included). Truncated prompts
also raise a `PromptTruncatedWarning`, which the studio shows next to the segment.

Subclasses implement `_encode(prompts) -> (embeddings, truncated)` and `spec()`, the dict
that `make_text_encoder` turns back into an equal encoder (stored in checkpoints).
"""

from __future__ import annotations

import warnings
from abc import ABC, abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass

import torch

from amd_core.errors import InvalidInputError


class PromptTruncatedWarning(UserWarning):
    """A prompt was longer than the text encoder reads; only its beginning was used."""


@dataclass(frozen=True)
class EncodedTexts:
    """Embeddings of N prompts (N, dim) float32, and which prompts were truncated."""

    embeddings: torch.Tensor
    truncated: list[bool]

    def __len__(self) -> int:
        return len(self.truncated)


def validate_prompts(prompts: Sequence[str]) -> list[str]:
    """The prompts as a list; a bare string, a non-string or an empty prompt is refused."""
    if isinstance(prompts, str):
        raise InvalidInputError(
            "encode() takes a list of prompts, not a single string: pass [prompt]"
        )
    prompts = list(prompts)
    for index, prompt in enumerate(prompts):
        if not isinstance(prompt, str):
            raise InvalidInputError(
                f"prompt {index} is a {type(prompt).__name__}, not text: pass strings"
            )
        if not prompt.strip():
            raise InvalidInputError(
                f"prompt {index} is empty: describe the motion, e.g. 'a person walks forward'"
            )
    return prompts


class TextEncoder(ABC):
    """Turns prompts into fixed-size embeddings. Attributes: `id`, `dim`, `max_tokens`."""

    id: str
    dim: int
    max_tokens: int
    device: torch.device = torch.device("cpu")

    @property
    def cache_id(self) -> str:
        """Identifies the weights as well as the kind, so cached embeddings never mix."""
        return self.id

    @abstractmethod
    def spec(self) -> dict:
        """The JSON-able dict that `make_text_encoder` turns back into this encoder."""

    @abstractmethod
    def _encode(self, prompts: list[str]) -> tuple[torch.Tensor, list[bool]]:
        """Encode validated prompts: (N, dim) float32 embeddings and the truncation flags."""

    def encode(self, prompts: Sequence[str]) -> EncodedTexts:
        prompts = validate_prompts(prompts)
        if not prompts:
            return EncodedTexts(torch.zeros(0, self.dim, dtype=torch.float32), [])
        embeddings, truncated = self._encode(prompts)
        warn_truncated(prompts, truncated, self)
        return EncodedTexts(embeddings, list(truncated))


def warn_truncated(prompts: Sequence[str], truncated: Sequence[bool], encoder: TextEncoder) -> None:
    """One `PromptTruncatedWarning` per truncated prompt, naming it and the encoder's limit."""
    for prompt, cut in zip(prompts, truncated):
        if cut:
            shown = prompt if len(prompt) <= 60 else prompt[:57] + "..."
            warnings.warn(
                f"the prompt {shown!r} is longer than the {encoder.id} text encoder reads "
                f"({encoder.max_tokens} tokens): only its beginning is used; shorten it",
                PromptTruncatedWarning,
                stacklevel=3,
            )
