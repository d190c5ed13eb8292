"""A stand-in for a text encoder that was not loaded: a music-only dance needs no prompt.

Loading the real encoder takes seconds; a dance from music alone never embeds a prompt (its
segments use the learned null text), so `amd generate --music` without prompts skips it. Asked
for an embedding all the same, the stand-in says what to do instead of failing obscurely.
"""

from __future__ import annotations

import torch

from amd_core.errors import InvalidInputError
from amd_core.text.encoder import TextEncoder


class UnloadedTextEncoder(TextEncoder):
    """Has the checkpoint's encoder id and size, embeds nothing."""

    def __init__(self, spec: dict, dim: int):
        self._spec = dict(spec)
        self.id = str(spec.get("id", "unloaded"))
        self.dim = int(dim)
        self.max_tokens = 0

    def spec(self) -> dict:
        return dict(self._spec)

    def _encode(self, prompts: list[str]) -> tuple[torch.Tensor, list[bool]]:
        raise InvalidInputError(
            f"the text encoder {self.id!r} was not loaded (a dance from music alone needs none): "
            "load the checkpoint with its text encoder to generate from prompts")
