"""Caching of text embeddings: in memory (LRU, per encoder instance) and, for training, on disk.

`CachedTextEncoder(inner, max_entries=1024, folder=None)` is itself a `TextEncoder`. A prompt
seen before is answered from memory without running the network. With `folder`, embeddings
also persist in `folder/<hash of the encoder's cache_id>.safetensors` (keys: sha256 of the
prompt), so a training run encodes its captions once across sessions. The file records the
encoder's `cache_id`; a file written by other weights is ignored, never mixed in.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from pathlib import Path

import torch

from amd_core.atomic_files import replace_atomically
from amd_core.text.encoder import TextEncoder


def prompt_key(prompt: str) -> str:
    return hashlib.sha256(prompt.encode("utf-8")).hexdigest()


class CachedTextEncoder(TextEncoder):
    def __init__(self, inner: TextEncoder, max_entries: int = 1024, folder: str | Path | None = None):
        if max_entries < 1:
            from amd_core.errors import InvalidInputError

            raise InvalidInputError(f"max_entries must be at least 1, got {max_entries}")
        self.inner = inner
        self.max_entries = max_entries
        self.folder = Path(folder) if folder is not None else None
        self._memory: OrderedDict[str, tuple[torch.Tensor, bool]] = OrderedDict()
        self._disk: dict[str, tuple[torch.Tensor, bool]] | None = None

    id = property(lambda self: self.inner.id)
    dim = property(lambda self: self.inner.dim)
    max_tokens = property(lambda self: self.inner.max_tokens)

    @property
    def cache_id(self) -> str:
        return self.inner.cache_id

    def spec(self) -> dict:
        return self.inner.spec()

    def __len__(self) -> int:
        return len(self._memory)

    def _encode(self, prompts: list[str]) -> tuple[torch.Tensor, list[bool]]:
        found: dict[str, tuple[torch.Tensor, bool]] = {}
        missing: list[str] = []
        for prompt in dict.fromkeys(prompts):
            entry = self._memory.get(prompt) or self._from_disk(prompt)
            if entry is None:
                missing.append(prompt)
            else:
                found[prompt] = entry
        if missing:
            embeddings, truncated = self.inner._encode(missing)
            for prompt, row, cut in zip(missing, embeddings, truncated):
                found[prompt] = (row, bool(cut))
            self._to_disk({p: found[p] for p in missing})
        for prompt, entry in found.items():
            self._remember(prompt, entry)
        device = getattr(self.inner, "device", torch.device("cpu"))
        rows = torch.stack([found[p][0].to(device) for p in prompts])
        return rows, [found[p][1] for p in prompts]

    def _remember(self, prompt: str, entry: tuple[torch.Tensor, bool]) -> None:
        self._memory[prompt] = entry
        self._memory.move_to_end(prompt)
        while len(self._memory) > self.max_entries:
            self._memory.popitem(last=False)

    # -- on disk ---------------------------------------------------------------------------

    @property
    def disk_file(self) -> Path | None:
        if self.folder is None:
            return None
        name = hashlib.sha256(self.cache_id.encode("utf-8")).hexdigest()[:24]
        return self.folder / f"{name}.safetensors"

    def _load_disk(self) -> dict[str, tuple[torch.Tensor, bool]]:
        if self._disk is not None:
            return self._disk
        self._disk = {}
        path = self.disk_file
        if path is not None and path.is_file():
            from safetensors import safe_open

            with safe_open(str(path), framework="pt") as handle:
                meta = handle.metadata() or {}
                if meta.get("cache_id") == self.cache_id:
                    cut = set(json.loads(meta.get("truncated", "[]")))
                    for key in handle.keys():
                        self._disk[key] = (handle.get_tensor(key), key in cut)
        return self._disk

    def _from_disk(self, prompt: str) -> tuple[torch.Tensor, bool] | None:
        if self.folder is None:
            return None
        return self._load_disk().get(prompt_key(prompt))

    def _to_disk(self, entries: dict[str, tuple[torch.Tensor, bool]]) -> None:
        if self.folder is None:
            return
        from safetensors.torch import save_file

        disk = self._load_disk()
        for prompt, (row, cut) in entries.items():
            disk[prompt_key(prompt)] = (row.detach().to("cpu").contiguous(), cut)
        self.folder.mkdir(parents=True, exist_ok=True)
        meta = {
            "cache_id": self.cache_id,
            "truncated": json.dumps(sorted(k for k, (_, cut) in disk.items() if cut)),
        }
        rows = {k: row for k, (row, _) in disk.items()}
        replace_atomically(self.disk_file, lambda temporary: save_file(rows, temporary, metadata=meta))
