"""CLIP ViT-B/32 text tower (open_clip), the paper's text encoder (512-d, 77 tokens).

Only the text tower is built and loaded; the image tower's weights in the file are skipped.
Weights come from `weights_path` (an open_clip state dict: `.safetensors`, or `.bin`/`.pt`
read with `torch.load(weights_only=True)`), else from the Hugging Face cache where open_clip
itself keeps them (`cache_dir`, default the hub's). Nothing is downloaded: when neither has
them, `CheckpointError` names the file to download and where to put it. Embeddings are
L2-normalised, as CLIP compares them.
"""

from __future__ import annotations

from pathlib import Path

import torch

from amd_core.errors import CheckpointError
from amd_core.text.encoder import TextEncoder

# The files open_clip publishes per pretrained tag, safest first.
_WEIGHT_FILES = ("open_clip_model.safetensors", "open_clip_pytorch_model.bin")
_BATCH = 64


def _hub_repo(model: str, pretrained: str) -> str:
    import open_clip

    cfg = open_clip.get_pretrained_cfg(model, pretrained)
    if not cfg or not cfg.get("hf_hub"):
        known = ", ".join(open_clip.list_pretrained_tags_by_model(model)) or "none"
        raise CheckpointError(
            f"open_clip knows no pretrained weights {pretrained!r} for {model}: "
            f"use one of {known}, or give weights_path"
        )
    return cfg["hf_hub"].rstrip("/")


def find_clip_weights(
    model: str, pretrained: str, weights_path: str | Path | None, cache_dir: str | Path | None = None
) -> Path:
    """The weights file to load: `weights_path` when given, else the Hugging Face cache
    (`cache_dir`, default the hub's own, where open_clip downloads to)."""
    if weights_path is not None:
        path = Path(weights_path).expanduser()
        if not path.is_file():
            raise CheckpointError(
                f"the CLIP weights file {path} does not exist: point weights_path at an "
                f"open_clip {model} state dict ({' or '.join(_WEIGHT_FILES)})"
            )
        return path
    from huggingface_hub import try_to_load_from_cache

    repo = _hub_repo(model, pretrained)
    for filename in _WEIGHT_FILES:
        cached = try_to_load_from_cache(repo, filename, cache_dir=cache_dir)
        if isinstance(cached, str):
            return Path(cached)
    where = f" (looked in the Hugging Face cache {cache_dir})" if cache_dir is not None else ""
    raise CheckpointError(
        f"the CLIP text encoder needs the {model} weights {pretrained!r}, which are not on "
        f"this machine{where}. Download {_WEIGHT_FILES[0]} from https://huggingface.co/{repo} "
        f"(`huggingface-cli download {repo} {_WEIGHT_FILES[0]}` puts it in the cache "
        f"where it is found), or save it anywhere and give its path as the encoder's "
        f"weights_path, e.g. {{\"id\": \"clip\", \"weights_path\": \"/path/{_WEIGHT_FILES[0]}\"}}"
    )


def _is_text_entry(name: str) -> bool:
    name = name.removeprefix("module.")
    return not (name.startswith("visual.") or name in ("logit_scale", "logit_bias"))


def read_state_dict(path: Path) -> dict[str, torch.Tensor]:
    """The text tower's entries of a state dict file, read without running any code.

    The image tower (more than half of the file) is never read: from safetensors the text
    tensors are picked by name, a torch file is memory-mapped.
    """
    if path.suffix == ".safetensors":
        from safetensors import safe_open

        try:
            with safe_open(str(path), framework="pt") as handle:
                return {name: handle.get_tensor(name) for name in handle.keys() if _is_text_entry(name)}
        except Exception as error:  # noqa: BLE001 - any unreadable file gets the same advice
            raise CheckpointError(f"{path} is not a readable safetensors file ({error})") from error
    try:
        state = torch.load(str(path), map_location="cpu", weights_only=True, mmap=True)
    except Exception as error:  # noqa: BLE001 - any unreadable file gets the same advice
        raise CheckpointError(
            f"{path} is not a plain tensor state dict ({error.__class__.__name__}); "
            f"download {_WEIGHT_FILES[0]} instead (TorchScript archives cannot be read safely)"
        ) from error
    if isinstance(state, dict) and isinstance(state.get("state_dict"), dict):
        state = state["state_dict"]
    if not isinstance(state, dict):
        raise CheckpointError(f"{path} holds a {type(state).__name__}, not a state dict")
    return {name: tensor for name, tensor in state.items() if _is_text_entry(name)}


def text_tower_state(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """The text tower's entries of a whole-CLIP state dict, named as the tower names them."""
    text = {}
    for name, tensor in state.items():
        if _is_text_entry(name):
            # CustomTextCLIP files keep the tower under "text."
            text[name.removeprefix("module.").removeprefix("text.")] = tensor
    return text


class ClipTextEncoder(TextEncoder):
    id = "clip"

    def __init__(
        self,
        model: str = "ViT-B-32",
        pretrained: str = "openai",
        weights_path: str | Path | None = None,
        device: str | torch.device = "cpu",
        cache_dir: str | Path | None = None,
    ):
        import open_clip
        from open_clip.model import _build_text_tower

        self.model_name = model
        self.pretrained = pretrained
        self.weights_path = Path(weights_path) if weights_path is not None else None
        self.device = torch.device(device)
        config = open_clip.get_model_config(model)
        if config is None:
            raise CheckpointError(f"open_clip has no model {model!r}: use 'ViT-B-32'")
        # OpenAI's weights were trained with QuickGELU; the tower must match the weights.
        quick_gelu = bool((open_clip.get_pretrained_cfg(model, pretrained) or {}).get("quick_gelu"))
        quick_gelu = quick_gelu or bool(config.get("quick_gelu"))
        self.cache_dir = cache_dir
        self._path = find_clip_weights(model, pretrained, self.weights_path, cache_dir)
        self._tower = _build_text_tower(config["embed_dim"], config["text_cfg"], quick_gelu)
        state = text_tower_state(read_state_dict(self._path))
        missing, unexpected = self._tower.load_state_dict(state, strict=False)
        if missing or unexpected:
            raise CheckpointError(
                f"{self._path} is not an open_clip {model} state dict: "
                f"missing {sorted(missing)[:5]}, unexpected {sorted(unexpected)[:5]}"
            )
        self._tower.to(self.device).eval()
        self._tokenizer = open_clip.get_tokenizer(model)
        self.dim = int(config["embed_dim"])
        self.max_tokens = int(self._tower.context_length)

    @property
    def cache_id(self) -> str:
        stat = self._path.stat()
        return f"clip:{self.model_name}:{self.pretrained}:{self._path.name}:{stat.st_size}:{stat.st_mtime_ns}"

    def spec(self) -> dict:
        spec: dict = {"id": self.id, "model": self.model_name, "pretrained": self.pretrained}
        if self.weights_path is not None:
            spec["weights_path"] = str(self.weights_path)
        if self.cache_dir is not None:
            spec["cache_dir"] = str(self.cache_dir)
        return spec

    def _encode(self, prompts: list[str]) -> tuple[torch.Tensor, list[bool]]:
        # Start- and end-of-text tokens take two of the context's places.
        truncated = [len(self._tokenizer.encode(p)) + 2 > self.max_tokens for p in prompts]
        chunks = []
        with torch.no_grad():
            for start in range(0, len(prompts), _BATCH):
                tokens = self._tokenizer(prompts[start : start + _BATCH]).to(self.device)
                chunks.append(torch.nn.functional.normalize(self._tower(tokens), dim=-1))
        return torch.cat(chunks).float(), truncated
