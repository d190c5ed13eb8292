"""Text embeddings of every caption of a dataset, computed once and kept on disk.

Training draws captions millions of times; running the text encoder for each would cost more
CPU than the denoiser. The table is keyed by the encoder's `cache_id` (a different encoder or
weights never reuses it) and holds the caption list beside the tensor, so a changed dataset is
noticed and the missing captions are encoded.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import torch
from safetensors.torch import load_file, save_file

from amd_core.text.encoder import TextEncoder


@dataclass(frozen=True)
class TextEmbeddingTable:
    """Captions and their embeddings (N, dim) float32; `index` maps a caption to its row."""

    captions: tuple[str, ...]
    embeddings: torch.Tensor
    encoder_id: str

    @property
    def index(self) -> dict[str, int]:
        return {caption: row for row, caption in enumerate(self.captions)}

    @property
    def dim(self) -> int:
        return int(self.embeddings.shape[1])

    def lookup(self, captions: Iterable[str]) -> torch.Tensor:
        index = self.index
        return self.embeddings[[index[caption] for caption in captions]]


def _safe_name(cache_id: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "-_." else "_" for ch in cache_id)


def cached_text_embeddings(
    encoder: TextEncoder, captions: Iterable[str], cache_dir: str | Path
) -> TextEmbeddingTable:
    """Embeddings of `captions` (deduplicated, sorted), reading and extending the disk cache."""
    wanted = sorted(set(captions))
    cache_dir = Path(cache_dir)
    cache_dir.mkdir(parents=True, exist_ok=True)
    stem = cache_dir / f"text_embeddings_{_safe_name(encoder.cache_id)}"
    tensor_path, list_path = stem.with_suffix(".safetensors"), stem.with_suffix(".json")

    known: dict[str, torch.Tensor] = {}
    if tensor_path.is_file() and list_path.is_file():
        try:
            stored = json.loads(list_path.read_text(encoding="utf-8"))
            table = load_file(str(tensor_path))["embeddings"]
            if stored.get("encoder") == encoder.cache_id and len(stored["captions"]) == len(table):
                known = dict(zip(stored["captions"], table))
        except (OSError, ValueError, KeyError):
            known = {}  # a damaged cache is rebuilt, never trusted

    missing = [caption for caption in wanted if caption not in known]
    if missing:
        fresh = encoder.encode(missing).embeddings.float()
        known.update(zip(missing, fresh))
        every = sorted(known)
        save_file({"embeddings": torch.stack([known[c] for c in every]).contiguous()}, str(tensor_path))
        list_path.write_text(json.dumps({"encoder": encoder.cache_id, "captions": every}), encoding="utf-8")

    embeddings = torch.stack([known[c] for c in wanted]) if wanted else torch.zeros(0, encoder.dim)
    return TextEmbeddingTable(tuple(wanted), embeddings.contiguous(), encoder.cache_id)
