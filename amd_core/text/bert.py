"""A BERT encoder in plain torch, for the MiniLM sentence encoder.

Loading the same network through `transformers` costs seconds of imports (its BERT modelling
code) that hold the interpreter lock while the studio's window is already up; this module
reads the same safetensors weights (Hugging Face's `BertModel` key names) into a few
torch layers. Inference only: no dropout, no pooler (sentence embeddings mean-pool the token
states instead).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import nn
from torch.nn import functional as F


@dataclass(frozen=True)
class BertShape:
    vocab_size: int
    hidden_size: int
    num_layers: int
    num_heads: int
    intermediate_size: int
    max_positions: int
    type_vocab_size: int
    layer_norm_eps: float

    @classmethod
    def from_config(cls, path: Path) -> "BertShape":
        config = json.loads(path.read_text())
        if config.get("hidden_act", "gelu") != "gelu":
            raise ValueError(f"{path}: only BERT with GELU is supported, not {config['hidden_act']}")
        return cls(
            vocab_size=config["vocab_size"],
            hidden_size=config["hidden_size"],
            num_layers=config["num_hidden_layers"],
            num_heads=config["num_attention_heads"],
            intermediate_size=config["intermediate_size"],
            max_positions=config["max_position_embeddings"],
            type_vocab_size=config["type_vocab_size"],
            layer_norm_eps=config["layer_norm_eps"],
        )


class _Layer(nn.Module):
    def __init__(self, shape: BertShape):
        super().__init__()
        width = shape.hidden_size
        self.heads = shape.num_heads
        self.query = nn.Linear(width, width)
        self.key = nn.Linear(width, width)
        self.value = nn.Linear(width, width)
        self.attention_out = nn.Linear(width, width)
        self.attention_norm = nn.LayerNorm(width, eps=shape.layer_norm_eps)
        self.intermediate = nn.Linear(width, shape.intermediate_size)
        self.output = nn.Linear(shape.intermediate_size, width)
        self.output_norm = nn.LayerNorm(width, eps=shape.layer_norm_eps)

    def forward(self, states: torch.Tensor, additive_mask: torch.Tensor) -> torch.Tensor:
        batch, length, width = states.shape

        def split(x: torch.Tensor) -> torch.Tensor:
            return x.view(batch, length, self.heads, width // self.heads).transpose(1, 2)

        attended = F.scaled_dot_product_attention(
            split(self.query(states)), split(self.key(states)), split(self.value(states)),
            attn_mask=additive_mask,
        )
        attended = attended.transpose(1, 2).reshape(batch, length, width)
        states = self.attention_norm(states + self.attention_out(attended))
        # BERT's GELU is the exact (erf) one.
        return self.output_norm(states + self.output(F.gelu(self.intermediate(states))))


class BertEncoder(nn.Module):
    """Token ids (B, T) and attention mask (B, T) -> last hidden states (B, T, hidden)."""

    def __init__(self, shape: BertShape):
        super().__init__()
        self.shape = shape
        self.word_embeddings = nn.Embedding(shape.vocab_size, shape.hidden_size)
        self.position_embeddings = nn.Embedding(shape.max_positions, shape.hidden_size)
        self.token_type_embeddings = nn.Embedding(shape.type_vocab_size, shape.hidden_size)
        self.embedding_norm = nn.LayerNorm(shape.hidden_size, eps=shape.layer_norm_eps)
        self.layers = nn.ModuleList(_Layer(shape) for _ in range(shape.num_layers))

    def forward(self, ids: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        positions = torch.arange(ids.shape[1], device=ids.device)
        states = (
            self.word_embeddings(ids)
            + self.position_embeddings(positions)[None]
            + self.token_type_embeddings.weight[0]  # one sentence: every token is type 0
        )
        states = self.embedding_norm(states)
        # Padding tokens are never attended to.
        additive = torch.zeros(mask.shape, dtype=states.dtype, device=ids.device)
        additive = additive.masked_fill(mask == 0, torch.finfo(states.dtype).min)[:, None, None, :]
        for layer in self.layers:
            states = layer(states, additive)
        return states

    @classmethod
    def from_folder(cls, folder: Path) -> "BertEncoder":
        """The network of a Hugging Face BERT folder (config.json and model.safetensors)."""
        from safetensors.torch import load_file

        model = cls(BertShape.from_config(folder / "config.json"))
        model.load_state_dict(_renamed(load_file(folder / "model.safetensors"), model.shape.num_layers))
        return model.eval()


def _renamed(weights: dict[str, torch.Tensor], num_layers: int) -> dict[str, torch.Tensor]:
    """Hugging Face's BertModel key names -> this module's (the pooler is not used)."""
    # Some exports prefix every key with "bert.".
    weights = {key.removeprefix("bert."): value for key, value in weights.items()}
    names = {
        "embeddings.word_embeddings": "word_embeddings",
        "embeddings.position_embeddings": "position_embeddings",
        "embeddings.token_type_embeddings": "token_type_embeddings",
        "embeddings.LayerNorm": "embedding_norm",
    }
    for index in range(num_layers):
        source, target = f"encoder.layer.{index}.", f"layers.{index}."
        names.update({
            source + "attention.self.query": target + "query",
            source + "attention.self.key": target + "key",
            source + "attention.self.value": target + "value",
            source + "attention.output.dense": target + "attention_out",
            source + "attention.output.LayerNorm": target + "attention_norm",
            source + "intermediate.dense": target + "intermediate",
            source + "output.dense": target + "output",
            source + "output.LayerNorm": target + "output_norm",
        })
    renamed = {}
    for old, new in names.items():
        # Embedding tables have a weight only.
        suffixes = ("weight",) if new.endswith("_embeddings") else ("weight", "bias")
        for suffix in suffixes:
            key = f"{old}.{suffix}"
            if key not in weights:
                raise KeyError(f"the BERT weights lack {key}")
            renamed[f"{new}.{suffix}"] = weights[key]
    return renamed
