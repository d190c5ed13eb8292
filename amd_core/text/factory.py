"""`make_text_encoder(spec)`: a text encoder from its spec (a name or a dict).

Specs (JSON-able, stored in checkpoints):
  "minilm" or {"id": "minilm"}                                 the embedded default
  {"id": "clip", "model": "ViT-B-32", "pretrained": "openai",
   "weights_path": "/path/open_clip_model.safetensors"}         the paper's encoder
Common optional keys: "device" (default "cpu"), "cache_size" (in-memory LRU entries,
default 1024; 0 turns the cache off), "cache_folder" (on-disk cache for training).
"""

from __future__ import annotations

from amd_core.errors import InvalidInputError
from amd_core.text.cache import CachedTextEncoder
from amd_core.text.encoder import TextEncoder

ENCODER_IDS = ("minilm", "clip")
DEFAULT_CACHE_SIZE = 1024


def _spec_dict(spec: dict | str) -> dict:
    if isinstance(spec, str):
        spec = {"id": spec}
    if not isinstance(spec, dict) or "id" not in spec:
        raise InvalidInputError(
            f"a text encoder spec is a name or a dict with an 'id' ({', '.join(ENCODER_IDS)}), "
            f"got {spec!r}"
        )
    if spec["id"] not in ENCODER_IDS:
        raise InvalidInputError(
            f"unknown text encoder {spec['id']!r}: use one of {', '.join(ENCODER_IDS)}"
        )
    return dict(spec)


def text_encoder_dim(spec: dict | str) -> int:
    """The embedding size an encoder spec gives, known without loading any weights."""
    spec = _spec_dict(spec)
    if spec["id"] == "minilm":
        from amd_core.text.minilm import MiniLMTextEncoder

        return MiniLMTextEncoder.dim
    import open_clip

    model = spec.get("model", "ViT-B-32")
    config = open_clip.get_model_config(model)
    if config is None:
        raise InvalidInputError(f"open_clip has no model {model!r}: use 'ViT-B-32'")
    return int(config["embed_dim"])


def make_text_encoder(spec: dict | str) -> TextEncoder:
    options = _spec_dict(spec)
    kind = options.pop("id")
    cache_size = int(options.pop("cache_size", DEFAULT_CACHE_SIZE))
    cache_folder = options.pop("cache_folder", None)
    allowed = {"minilm": {"device", "folder"}, "clip": {"device", "model", "pretrained", "weights_path", "cache_dir"}}
    unknown = set(options) - allowed[kind]
    if unknown:
        raise InvalidInputError(
            f"the {kind} text encoder takes no option {', '.join(sorted(unknown))}: "
            f"its options are {', '.join(sorted(allowed[kind] | {'cache_size', 'cache_folder'}))}"
        )
    if kind == "minilm":
        from amd_core.text.minilm import MiniLMTextEncoder

        encoder: TextEncoder = MiniLMTextEncoder(**options)
    else:
        from amd_core.text.clip import ClipTextEncoder

        encoder = ClipTextEncoder(**options)
    if cache_size > 0 or cache_folder is not None:
        encoder = CachedTextEncoder(encoder, max_entries=max(cache_size, 1), folder=cache_folder)
    return encoder
