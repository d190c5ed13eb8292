"""Text encoders: prompts -> fixed-size embeddings for the duration predictor and the denoiser.

API:
  make_text_encoder(spec: dict | str) -> TextEncoder      "minilm" (default) or {"id": "clip", ...}
  text_encoder_dim(spec) -> int                           without loading weights
  TextEncoder: .id, .dim, .max_tokens, .device, .spec(), .cache_id,
               .encode(list[str]) -> EncodedTexts(embeddings (N, dim) float32, truncated)
  CachedTextEncoder(inner, max_entries, folder)           LRU in memory, optional disk cache
  PromptTruncatedWarning                                   warned for each prompt cut short
  DEFAULT_TEXT_ENCODER = "minilm"

An empty prompt raises `amd_core.errors.InvalidInputError`; missing weights raise
`amd_core.errors.CheckpointError` naming what to download and where to put it.
"""

from amd_core.text.cache import CachedTextEncoder
from amd_core.text.encoder import EncodedTexts, PromptTruncatedWarning, TextEncoder, validate_prompts
from amd_core.text.factory import ENCODER_IDS, make_text_encoder, text_encoder_dim

DEFAULT_TEXT_ENCODER = "minilm"

__all__ = [
    "CachedTextEncoder",
    "DEFAULT_TEXT_ENCODER",
    "ENCODER_IDS",
    "EncodedTexts",
    "PromptTruncatedWarning",
    "TextEncoder",
    "make_text_encoder",
    "text_encoder_dim",
    "validate_prompts",
]
