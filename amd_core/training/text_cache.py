"""Text embeddings of every caption of a dataset, computed once and kept on disk.

Training draws captions millions of times; running the text encoder for each would cost more
CPU than the denoiser. All captions are encoded once through `amd_core.text.cache`'s disk
cache (keyed by the encoder's `cache_id`, so other weights never reuse it; a resumed run or a
second run on the same data encodes nothing) into one table that batches index by row.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import torch

from amd_core.text.cache import CachedTextEncoder
from amd_core.text.encoder import TextEncoder

# Captions are sent to the encoder in chunks so the disk cache is written a few times, not once per caption.
_CHUNK = 2048


@dataclass(frozen=True)
class TextEmbeddingTable:
    """Captions and their embeddings (N, dim) float32, in sorted caption order."""

    captions: tuple[str, ...]
    embeddings: torch.Tensor
    encoder_id: str

    def row_index(self) -> dict[str, int]:
        return {caption: row for row, caption in enumerate(self.captions)}

    @property
    def dim(self) -> int:
        return int(self.embeddings.shape[1])


def cached_text_embeddings(
    encoder: TextEncoder, captions: Iterable[str], cache_dir: str | Path
) -> TextEmbeddingTable:
    """Embeddings of `captions` (deduplicated, sorted), read from or added to the disk cache."""
    wanted = sorted(set(captions))
    cached = CachedTextEncoder(encoder, max_entries=max(len(wanted), 1), folder=Path(cache_dir))
    chunks = [
        cached.encode(wanted[start : start + _CHUNK]).embeddings.float().cpu()
        for start in range(0, len(wanted), _CHUNK)
    ]
    embeddings = torch.cat(chunks) if chunks else torch.zeros(0, encoder.dim)
    return TextEmbeddingTable(tuple(wanted), embeddings.contiguous(), encoder.cache_id)
