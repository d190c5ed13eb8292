"""`DenoiserCondition`: everything the AMD denoiser is conditioned on, for a batch of B segments.

    cond = DenoiserCondition.create(text, frames=120)                      # first segment
    cond = DenoiserCondition.create(text, frames=120, prev_text=prev_text,
                                    prev_motion=last_40_frames)            # continues a segment
    uncond = cond.unconditional()              # classifier-free guidance: no text, no past
    both = DenoiserCondition.cat([cond, uncond])                           # one batch of 2B

Fields (tensors on one device):
    text        (B, D) float   embedding of the current prompt (D = config.text_dim)
    prev_text   (B, D) float   embedding of the previous segment's prompt
    prev_motion (B, P, 263)    normalised features of the previous segment's last P frames,
                               right-aligned: row P-1 is the frame just before this segment;
                               a shorter past is padded at the start (prev_mask False there)
    frame_mask  (B, F) bool    True on the current segment's valid frames (padding after them)
    prev_mask   (B, P) bool    True on valid past frames
    has_past    (B,) bool      False for the first segment of a timeline (learned "no past")
    drop        (B,) bool      True for an unconditional row: text, past and music are ignored
    music       (B, F, M)      per-frame music features under the segment, frame-aligned with
                               it (M = config.music_dim; M = 0 when no row has music)
    has_music   (B,) bool      False where a row has no music (the model then ignores `music`)
    has_text    (B,) bool      False for a "music only" row: the current text is the null text

The last three default to "no music, text given", so text-only callers never name them.

Motion is in the normalised feature space the model was trained in; the denoiser never sees
raw text, only embeddings (the text encoder lives outside the network).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Sequence

import torch

from amd_core.errors import InvalidInputError
from amd_core.model.config import DenoiserConfig
from amd_core.motion_format import FEATURE_DIM


@dataclass(frozen=True)
class DenoiserCondition:
    text: torch.Tensor
    prev_text: torch.Tensor
    prev_motion: torch.Tensor
    frame_mask: torch.Tensor
    prev_mask: torch.Tensor
    has_past: torch.Tensor
    drop: torch.Tensor
    music: torch.Tensor | None = None
    has_music: torch.Tensor | None = None
    has_text: torch.Tensor | None = None

    def __post_init__(self) -> None:
        batch, frames = self.frame_mask.shape
        device = self.frame_mask.device
        if self.music is None:
            object.__setattr__(self, "music", self.text.new_zeros(batch, frames, 0))
        if self.has_music is None:
            has = self.music.shape[-1] > 0
            object.__setattr__(self, "has_music", torch.full((batch,), has, dtype=torch.bool, device=device))
        if self.has_text is None:
            object.__setattr__(self, "has_text", torch.ones(batch, dtype=torch.bool, device=device))

    @classmethod
    def create(
        cls,
        text: torch.Tensor,
        frames: int | None = None,
        *,
        lengths: torch.Tensor | Sequence[int] | None = None,
        frame_mask: torch.Tensor | None = None,
        prev_text: torch.Tensor | None = None,
        prev_motion: torch.Tensor | None = None,
        prev_mask: torch.Tensor | None = None,
        has_past: torch.Tensor | None = None,
        feature_dim: int = FEATURE_DIM,
        music: torch.Tensor | None = None,
        has_music: torch.Tensor | None = None,
        has_text: torch.Tensor | None = None,
    ) -> "DenoiserCondition":
        """Fill in the defaults: all frames valid, no past unless `prev_motion` is given.

        Give `frames` (all rows that long), or `frames` and `lengths` (B,) for a padded batch
        of mixed lengths, or an explicit `frame_mask` (B, F). `music` (B, F, M) conditions
        every row on its music (unless `has_music` says otherwise); `has_text` False makes a
        row "music only" (its `text` is then ignored).
        """
        if text.ndim != 2:
            raise InvalidInputError(f"text embeddings must have shape (B, D), got {tuple(text.shape)}")
        batch, device = text.shape[0], text.device
        if frame_mask is None:
            if frames is None:
                raise InvalidInputError("DenoiserCondition.create needs `frames` or `frame_mask`")
            if lengths is None:
                frame_mask = torch.ones(batch, frames, dtype=torch.bool, device=device)
            else:
                lengths = torch.as_tensor(lengths, device=device).reshape(-1)
                frame_mask = torch.arange(frames, device=device)[None, :] < lengths[:, None]
        if prev_motion is None:
            if prev_text is not None:
                raise InvalidInputError("prev_text was given without prev_motion; give both or neither")
            prev_motion = text.new_zeros(batch, 0, feature_dim)
            prev_text = torch.zeros_like(text)
            has_past = torch.zeros(batch, dtype=torch.bool, device=device)
        else:
            if prev_text is None:
                raise InvalidInputError("prev_motion was given without prev_text; give both or neither")
            if has_past is None:
                has_past = torch.ones(batch, dtype=torch.bool, device=device)
        if prev_mask is None:
            prev_mask = torch.ones(prev_motion.shape[:2], dtype=torch.bool, device=device)
        drop = torch.zeros(batch, dtype=torch.bool, device=device)
        if music is not None and music.ndim != 3:
            raise InvalidInputError(f"music features must have shape (B, F, M), got {tuple(music.shape)}")
        return cls(text, prev_text, prev_motion, frame_mask, prev_mask, has_past, drop,
                   music, has_music, has_text)

    @property
    def batch_size(self) -> int:
        return self.text.shape[0]

    @property
    def frames(self) -> int:
        return self.frame_mask.shape[1]

    @property
    def past_frames(self) -> int:
        return self.prev_motion.shape[1]

    @property
    def lengths(self) -> torch.Tensor:
        """Valid frames per row, (B,) int64."""
        return self.frame_mask.sum(dim=1)

    def unconditional(self) -> "DenoiserCondition":
        """The same rows with text and past dropped: the unconditional branch of guidance."""
        return dataclasses.replace(self, drop=torch.ones_like(self.drop))

    def without_text(self) -> "DenoiserCondition":
        """The same rows with only the current text dropped (past, previous text and music kept)."""
        return dataclasses.replace(self, has_text=torch.zeros_like(self.has_text))

    def with_drop(self, drop: torch.Tensor) -> "DenoiserCondition":
        return dataclasses.replace(self, drop=drop.to(torch.bool))

    def to(self, device: torch.device | str) -> "DenoiserCondition":
        return DenoiserCondition(*(getattr(self, f.name).to(device) for f in dataclasses.fields(self)))

    @staticmethod
    def cat(conditions: Sequence["DenoiserCondition"]) -> "DenoiserCondition":
        """Concatenate along the batch; all must have the same F and P.

        Rows without music (width 0) are widened with zeros to batch with rows that have it.
        """
        shapes = {(c.frames, c.past_frames) for c in conditions}
        if len(shapes) != 1:
            raise InvalidInputError(
                f"cannot batch conditions of different (frames, past frames): {sorted(shapes)}; "
                "pad them to the same lengths first")
        width = max(c.music.shape[-1] for c in conditions)
        widened = [c if c.music.shape[-1] == width else c._music_widened(width) for c in conditions]
        return DenoiserCondition(*(
            torch.cat([getattr(c, f.name) for c in widened], dim=0)
            for f in dataclasses.fields(DenoiserCondition)))

    def _music_widened(self, width: int) -> "DenoiserCondition":
        if self.music.shape[-1] != 0:
            raise InvalidInputError(
                f"cannot batch music features of width {self.music.shape[-1]} with width {width}")
        zeros = self.music.new_zeros(self.batch_size, self.frames, width)
        return dataclasses.replace(self, music=zeros, has_music=torch.zeros_like(self.has_music))

    def validate(self, config: DenoiserConfig) -> None:
        """Raise InvalidInputError naming the first field that does not fit `config`."""
        b = self.batch_size
        expect = {
            "text": (b, config.text_dim),
            "prev_text": (b, config.text_dim),
            "prev_motion": (b, self.past_frames, config.feature_dim),
            "frame_mask": (b, self.frames),
            "prev_mask": (b, self.past_frames),
            "has_past": (b,),
            "drop": (b,),
            "has_music": (b,),
            "has_text": (b,),
        }
        for name, shape in expect.items():
            got = tuple(getattr(self, name).shape)
            if got != shape:
                raise InvalidInputError(
                    f"DenoiserCondition.{name} has shape {got}, expected {shape} "
                    f"(text_dim={config.text_dim}, feature_dim={config.feature_dim})")
        if bool(self.has_music.any()) and config.music_dim == 0:
            raise InvalidInputError(
                "this model was trained without music (music_dim=0): load a music model such as "
                "'dance', or generate the segment from text alone")
        if self.music.shape[-1] != 0 and tuple(self.music.shape) != (b, self.frames, config.music_dim):
            raise InvalidInputError(
                f"DenoiserCondition.music has shape {tuple(self.music.shape)}, expected "
                f"{(b, self.frames, config.music_dim)}: one {config.music_dim}-d music row per frame "
                "(amd_core.audio.features.music_features at the motion's 20 fps)")
        if bool(self.has_music.any()) and self.music.shape[-1] == 0:
            raise InvalidInputError("DenoiserCondition.has_music is set but no music features were given")
        for name in ("frame_mask", "prev_mask", "has_past", "drop", "has_music", "has_text"):
            if getattr(self, name).dtype != torch.bool:
                raise InvalidInputError(f"DenoiserCondition.{name} must be a bool tensor")
        if self.frames > config.max_frames:
            raise InvalidInputError(
                f"segments of {self.frames} frames exceed the model's max_frames={config.max_frames}; "
                "split the segment or use a model trained on longer clips")
        if self.past_frames > config.max_past_frames:
            raise InvalidInputError(
                f"the past condition has {self.past_frames} frames, the model takes at most "
                f"{config.max_past_frames}: pass only the previous segment's last frames")
        if not bool(self.frame_mask.any(dim=1).all()):
            raise InvalidInputError("every segment needs at least one valid frame (frame_mask is all False in a row)")
        for name in ("text", "prev_text", "prev_motion", "music"):
            if not bool(torch.isfinite(getattr(self, name)).all()):
                raise InvalidInputError(f"DenoiserCondition.{name} contains NaN or infinite values")
