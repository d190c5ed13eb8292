"""`AmdDenoiser`: the network of Autoregressive Motion Diffusion (Eq. 3 of the paper).

    model = AmdDenoiser(DenoiserConfig.preset("default_small"))
    x0 = model(x_t (B,F,263), t (B,) int64, cond: DenoiserCondition)       # -> (B,F,263)

    # sampling: the condition is encoded once and reused at every diffusion step
    context = model.encode_context(cond)
    x0 = model.denoise(x_t, t, context)

Tokens. The condition z of Eq. 3 becomes two groups of tokens:

  context   [current text RM(z_c^i), previous text z_c^{i-1}, length PE(F^i),
             past motion z_m^{i-1} (P tokens)]; the current text is also added to the
             previous-text and past-motion tokens, as in C(z_m^{i-1}, z_c^{i-1}) + RM(z_c^i)
  denoised  [timestep z_t, noisy current motion z_m^i (F tokens)]

Past and current motion go through the same motion linear layer; each token gets a learned
type embedding, and motion frames a sinusoidal position on one time axis (past frames at
-P..-1, the segment at 0..F-1), so the network sees that the past leads into frame 0.
The context attends only to itself while the denoised group attends to both: the context
then does not depend on the timestep or the noisy motion, so a sampler encodes it once per
segment instead of at every step, and training runs the very same computation.

Music (a model with `config.music_dim` > 0): the per-frame music features under the segment
go through a zero-initialised linear layer and are added to the current-motion tokens, frame
by frame, so music at frame k speaks to motion frame k. They are projected once per segment
with the context. A fresh music layer changes nothing, so a text model fine-tuned with music
starts exactly where it was. Rows without music (`has_music` False), unconditional rows and,
in training, a share `config.music_mask_prob` of rows get no music term. A "music only" row
(`has_text` False) uses the learned null text, as the random text mask does.

Padding: `frame_mask` and `prev_mask` are key-padding masks; padded frames neither influence
valid frames nor get an output (their x0 is zero). A row with `has_past` False uses learned
"no past" tokens; a row with `drop` True (unconditional, for classifier-free guidance) drops
all text and past. The random mask RM (probability `config.text_mask_prob`) replaces the
current text by the learned null text, in training only.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from amd_core.errors import InvalidInputError
from amd_core.model.condition import DenoiserCondition
from amd_core.model.config import DenoiserConfig
from amd_core.model.embeddings import LengthEmbedding, TimestepEmbedding, sinusoidal

# Token types, one learned embedding each.
_CUR_TEXT, _PREV_TEXT, _LENGTH, _PAST_MOTION, _TIME, _CUR_MOTION = range(6)
_CONTEXT_FIXED_TOKENS = 3  # current text, previous text, length


@dataclass(frozen=True)
class DenoiserContext:
    """The encoded condition: per layer the context's attention keys and values."""

    keys_values: tuple[tuple[torch.Tensor, torch.Tensor], ...]
    frame_mask: torch.Tensor                # (B, F) bool
    frame_encoding: torch.Tensor            # (F, latent) position code of the current frames, or
                                            # (B, F, latent) with the projected music added
    denoised_key_mask: torch.Tensor | None  # (B, Lc + 1 + F) bool keys of the denoised group,
                                            # None when all are valid (the fast attention path)
    all_frames_valid: bool

    @property
    def batch_size(self) -> int:
        return self.frame_mask.shape[0]


def _activation(name: str) -> nn.Module:
    return {"gelu": nn.GELU(), "relu": nn.ReLU(), "silu": nn.SiLU()}[name]


class _Attention(nn.Module):
    def __init__(self, dim: int, heads: int, dropout: float):
        super().__init__()
        self.heads = heads
        self.dropout = dropout
        self.qkv = nn.Linear(dim, 3 * dim)
        self.out = nn.Linear(dim, dim)

    def project(self, h: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        b, n, d = h.shape
        qkv = self.qkv(h).view(b, n, 3, self.heads, d // self.heads).permute(2, 0, 3, 1, 4)
        return qkv[0], qkv[1], qkv[2]

    def attend(self, q: torch.Tensor, k: torch.Tensor, v: torch.Tensor,
               key_mask: torch.Tensor | None) -> torch.Tensor:
        mask = None if key_mask is None else key_mask[:, None, None, :]
        out = F.scaled_dot_product_attention(
            q, k, v, attn_mask=mask, dropout_p=self.dropout if self.training else 0.0)
        b, _, n, _ = out.shape
        return self.out(out.transpose(1, 2).reshape(b, n, -1))


class _Layer(nn.Module):
    """Pre-norm transformer layer that can attend to cached context keys and values."""

    def __init__(self, cfg: DenoiserConfig):
        super().__init__()
        self.norm1 = nn.LayerNorm(cfg.latent_dim)
        self.attn = _Attention(cfg.latent_dim, cfg.num_heads, cfg.dropout)
        self.norm2 = nn.LayerNorm(cfg.latent_dim)
        self.ff = nn.Sequential(
            nn.Linear(cfg.latent_dim, cfg.ff_dim), _activation(cfg.activation), nn.Dropout(cfg.dropout),
            nn.Linear(cfg.ff_dim, cfg.latent_dim))
        self.drop = nn.Dropout(cfg.dropout)

    def forward_context(self, h: torch.Tensor, key_mask: torch.Tensor | None
                        ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        q, k, v = self.attn.project(self.norm1(h))
        h = h + self.drop(self.attn.attend(q, k, v, key_mask))
        h = h + self.drop(self.ff(self.norm2(h)))
        return h, (k, v)

    def forward_denoised(self, h: torch.Tensor, context_kv: tuple[torch.Tensor, torch.Tensor],
                         key_mask: torch.Tensor | None) -> torch.Tensor:
        q, k, v = self.attn.project(self.norm1(h))
        k = torch.cat([context_kv[0].to(k.dtype), k], dim=2)
        v = torch.cat([context_kv[1].to(v.dtype), v], dim=2)
        h = h + self.drop(self.attn.attend(q, k, v, key_mask))
        h = h + self.drop(self.ff(self.norm2(h)))
        return h


class AmdDenoiser(nn.Module):
    """Predicts the clean current motion x0 from its noisy version, the timestep and the condition."""

    def __init__(self, config: DenoiserConfig):
        super().__init__()
        self.config = config
        d = config.latent_dim
        self.motion_in = nn.Linear(config.feature_dim, d)  # shared by past and current motion
        self.text_in = nn.Linear(config.text_dim, d)
        self.null_text = nn.Parameter(torch.randn(d) * 0.02)     # masked or dropped current text
        self.no_past_text = nn.Parameter(torch.randn(d) * 0.02)  # first segment / dropped past
        self.time_embed = TimestepEmbedding(d)
        self.length_embed = LengthEmbedding(d)
        self.token_type = nn.Embedding(6, d)
        nn.init.normal_(self.token_type.weight, std=0.02)
        self.layers = nn.ModuleList(_Layer(config) for _ in range(config.num_layers))
        self.out_norm = nn.LayerNorm(d)
        self.motion_out = nn.Linear(d, config.feature_dim)
        if config.music_dim > 0:
            # The raw librosa features span very different scales (MFCC in the hundreds,
            # tempogram in 0..1): the model keeps its training set's statistics to whiten them.
            self.register_buffer("music_mean", torch.zeros(config.music_dim))
            self.register_buffer("music_std", torch.ones(config.music_dim))
            self.music_in = nn.Linear(config.music_dim, d)
            nn.init.zeros_(self.music_in.weight)
            nn.init.zeros_(self.music_in.bias)

    def forward(self, x_t: torch.Tensor, t: torch.Tensor, cond: DenoiserCondition,
                generator: torch.Generator | None = None) -> torch.Tensor:
        """x0 estimate (B,F,263); `generator` drives the random text mask in training."""
        return self.denoise(x_t, t, self.encode_context(cond, generator))

    def _type(self, index: int) -> torch.Tensor:
        return self.token_type.weight[index]

    def encode_context(self, cond: DenoiserCondition,
                       generator: torch.Generator | None = None) -> DenoiserContext:
        """Run the context tokens through every layer; valid for all timesteps of one sample."""
        cond.validate(self.config)
        b, p = cond.batch_size, cond.past_frames
        keep_text = ~cond.drop & cond.has_text
        if self.training and self.config.text_mask_prob > 0:
            draw = torch.rand(b, generator=generator, device=cond.text.device)
            keep_text = keep_text & (draw >= self.config.text_mask_prob)
        use_past = cond.has_past & ~cond.drop

        cur_text = torch.where(keep_text[:, None], self.text_in(cond.text), self.null_text)
        prev_text = torch.where(use_past[:, None], self.text_in(cond.prev_text), self.no_past_text)
        length = self.length_embed(cond.lengths)
        fixed = torch.stack([
            cur_text + self._type(_CUR_TEXT),
            prev_text + cur_text + self._type(_PREV_TEXT),
            length + self._type(_LENGTH),
        ], dim=1)
        tokens = [fixed]
        key_mask = None
        if p > 0:
            positions = torch.arange(-p, 0, device=cond.text.device)
            past = (self.motion_in(cond.prev_motion) + sinusoidal(positions, self.config.latent_dim)
                    + self._type(_PAST_MOTION) + cur_text[:, None, :])
            tokens.append(past)
            past_valid = cond.prev_mask & use_past[:, None]
            if not bool(past_valid.all()):
                key_mask = torch.cat([past_valid.new_ones(b, _CONTEXT_FIXED_TOKENS), past_valid], dim=1)
        h = torch.cat(tokens, dim=1)
        keys_values = []
        for layer in self.layers:
            h, kv = layer.forward_context(h, key_mask)
            keys_values.append(kv)
        frame_encoding = sinusoidal(torch.arange(cond.frames, device=cond.text.device), self.config.latent_dim)
        music = self._music_encoding(cond, generator)
        if music is not None:
            frame_encoding = frame_encoding + music
        # The masks are fixed for the whole sampling loop: built here once, not at every step.
        all_frames_valid = bool(cond.frame_mask.all())
        denoised_key_mask = None
        if key_mask is not None or not all_frames_valid:
            if key_mask is None:
                key_mask = cond.frame_mask.new_ones(b, h.shape[1])
            denoised_key_mask = torch.cat([key_mask, cond.frame_mask.new_ones(b, 1), cond.frame_mask], dim=1)
        return DenoiserContext(tuple(keys_values), cond.frame_mask, frame_encoding, denoised_key_mask,
                               all_frames_valid)

    def _music_encoding(self, cond: DenoiserCondition, generator: torch.Generator | None) -> torch.Tensor | None:
        """(B, F, latent) projected music, zero on rows without it; None when no row has any."""
        if self.config.music_dim == 0 or cond.music.shape[-1] == 0:
            return None
        use_music = cond.has_music & ~cond.drop
        if self.training and self.config.music_mask_prob > 0:
            draw = torch.rand(cond.batch_size, generator=generator, device=cond.text.device)
            use_music = use_music & (draw >= self.config.music_mask_prob)
        if not bool(use_music.any()):
            return None
        projected = self.music_in((cond.music - self.music_mean) / self.music_std)
        return projected * use_music[:, None, None].to(projected.dtype)

    def set_music_statistics(self, mean: torch.Tensor, std: torch.Tensor) -> None:
        """Per-feature mean and std of the training music, used to whiten the music input."""
        if self.config.music_dim == 0:
            raise InvalidInputError("this model takes no music (music_dim=0)")
        mean = torch.as_tensor(mean, dtype=torch.float32).reshape(-1)
        std = torch.as_tensor(std, dtype=torch.float32).reshape(-1)
        if mean.shape != (self.config.music_dim,) or std.shape != (self.config.music_dim,):
            raise InvalidInputError(
                f"music statistics must have {self.config.music_dim} values each, got {tuple(mean.shape)}, {tuple(std.shape)}")
        self.music_mean.copy_(mean)
        self.music_std.copy_(torch.clamp(std, min=1e-3))

    def denoise(self, x_t: torch.Tensor, t: torch.Tensor, context: DenoiserContext) -> torch.Tensor:
        """x0 estimate (B,F,263) for noisy motion x_t at integer timesteps t (B,)."""
        b, f = context.frame_mask.shape
        if x_t.shape != (b, f, self.config.feature_dim):
            raise InvalidInputError(
                f"noisy motion has shape {tuple(x_t.shape)}, expected {(b, f, self.config.feature_dim)} "
                "(batch, frames, features) matching the condition")
        if t.shape != (b,):
            raise InvalidInputError(f"timesteps must have shape ({b},), got {tuple(t.shape)}")
        time = self.time_embed(t) + self._type(_TIME)
        motion = self.motion_in(x_t) + context.frame_encoding + self._type(_CUR_MOTION)
        h = torch.cat([time[:, None, :], motion], dim=1)

        for layer, kv in zip(self.layers, context.keys_values):
            h = layer.forward_denoised(h, kv, context.denoised_key_mask)
        x0 = self.motion_out(self.out_norm(h[:, 1:]))
        if not context.all_frames_valid:
            x0 = x0 * context.frame_mask[..., None].to(x0.dtype)
        return x0
