"""Training batches: single segments and (previous, current) pairs mixed, as model inputs.

A batch is padded to its longest segment (frame_mask marks the valid frames); the past
condition is the previous segment's last P frames, right-aligned and padded at the start,
exactly as the generator passes it at inference. Single segments in the same batch carry an
empty past (has_past False), so one batch trains both the first segment of a timeline and
its continuations. Captions become rows of the precomputed embedding table.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch

from amd_core.model.condition import DenoiserCondition


@dataclass(frozen=True)
class TrainingItem:
    """One sample: normalised motion (F, 263) and its caption, with the previous segment's.

    A music sample also has the music features under its frames (F, 438); `has_text` False
    makes it "music only" (its caption is then not shown to the model), and a previous
    segment without a caption (`prev_caption` None) gets a zero previous-text embedding, as
    the generator passes for a music-only previous segment.
    """

    motion: np.ndarray
    caption: str
    prev_motion: np.ndarray | None = None
    prev_caption: str | None = None
    music: np.ndarray | None = None
    has_text: bool = True


@dataclass(frozen=True)
class TrainingBatch:
    x0: torch.Tensor  # (B, F, 263) normalised, zero on padding
    cond: DenoiserCondition

    def to(self, device: torch.device) -> "TrainingBatch":
        return TrainingBatch(self.x0.to(device), self.cond.to(device))


def assemble_batch(
    items: Sequence[TrainingItem],
    caption_rows: dict[str, int],
    embeddings: torch.Tensor,
    past_frames: int,
) -> TrainingBatch:
    """Pads, stacks and looks up the text embeddings of `items`."""
    batch = len(items)
    dim = items[0].motion.shape[-1]
    lengths = [item.motion.shape[0] for item in items]
    frames = max(lengths)
    x0 = np.zeros((batch, frames, dim), dtype=np.float32)
    prev = np.zeros((batch, past_frames, dim), dtype=np.float32)
    prev_mask = np.zeros((batch, past_frames), dtype=bool)
    has_past = np.zeros(batch, dtype=bool)
    text_rows = np.empty(batch, dtype=np.int64)
    prev_rows = np.full(batch, -1, dtype=np.int64)
    for row, item in enumerate(items):
        x0[row, : lengths[row]] = item.motion
        text_rows[row] = caption_rows[item.caption]
        if item.prev_motion is not None and past_frames > 0:
            tail = item.prev_motion[-past_frames:]
            prev[row, past_frames - len(tail) :] = tail
            prev_mask[row, past_frames - len(tail) :] = True
            has_past[row] = True
            if item.prev_caption is not None:
                prev_rows[row] = caption_rows[item.prev_caption]
    text = embeddings[torch.from_numpy(text_rows)]
    prev_text = torch.zeros_like(text)
    with_past = torch.from_numpy(has_past)
    with_prev_text = prev_rows >= 0
    if bool(with_prev_text.any()):
        prev_text[torch.from_numpy(with_prev_text)] = embeddings[torch.from_numpy(prev_rows[with_prev_text])]
    music, has_music = None, None
    music_width = max((item.music.shape[-1] for item in items if item.music is not None), default=0)
    if music_width:
        music_np = np.zeros((batch, frames, music_width), dtype=np.float32)
        for row, item in enumerate(items):
            if item.music is not None:
                music_np[row, : len(item.music)] = item.music
        music = torch.from_numpy(music_np)
        has_music = torch.tensor([item.music is not None for item in items])
    cond = DenoiserCondition(
        text=text,
        prev_text=prev_text,
        prev_motion=torch.from_numpy(prev),
        frame_mask=torch.arange(frames)[None, :] < torch.tensor(lengths)[:, None],
        prev_mask=torch.from_numpy(prev_mask),
        has_past=with_past,
        drop=torch.zeros(batch, dtype=torch.bool),
        music=music,
        has_music=has_music,
        has_text=torch.tensor([item.has_text for item in items]),
    )
    return TrainingBatch(torch.from_numpy(x0), cond)


def crop(motion: np.ndarray, frames: int, generator: torch.Generator) -> np.ndarray:
    """A random window of `frames` rows (the whole motion when it is not longer)."""
    if motion.shape[0] <= frames:
        return motion
    start = int(torch.randint(0, motion.shape[0] - frames + 1, (1,), generator=generator))
    return motion[start : start + frames]


@dataclass(frozen=True)
class Clip:
    """One segment of a split: normalised motion (F, 263) and the captions that describe it."""

    motion: np.ndarray
    captions: tuple[str, ...]
    name: str = ""


@dataclass(frozen=True)
class ClipPair:
    """Two consecutive segments: `previous` leads straight into `current`."""

    previous: Clip
    current: Clip


@dataclass(frozen=True)
class SegmentPool:
    """What one split offers: single clips and consecutive pairs."""

    clips: tuple[Clip, ...]
    pairs: tuple[ClipPair, ...]

    def captions(self) -> set[str]:
        every = {c for clip in self.clips for c in clip.captions}
        for pair in self.pairs:
            every.update(pair.previous.captions)
            every.update(pair.current.captions)
        return every


def _pick(options: Sequence, generator: torch.Generator):
    return options[int(torch.randint(0, len(options), (1,), generator=generator))]


def _action_of(name: str) -> str:
    """The action label in a clip's name ("mirror-dataset-1_walk-left_tired_002@0-80" -> 'walk-right')."""
    from amd_core.evaluation.dataset import clip_label

    return clip_label(name.split("@", 1)[0]) or "unlabelled"


def balance_weights(names: Sequence[str], balance: float) -> torch.Tensor | None:
    """Sampling weights that lift rare actions: each clip weighs count(its action) ** -balance.

    0 keeps uniform sampling (None); 1 gives every action the same share. The data holds 15
    side-step walks for every 70 walking turns, and a model that sees one rarely performs
    "steps to the left" as a turn; a partial balance lifts such actions without repeating the
    one-of-a-kind clips (a single kick) into memorisation.
    """
    if balance <= 0 or not names:
        return None
    actions = [_action_of(name) for name in names]
    counts: dict[str, int] = {}
    for action in actions:
        counts[action] = counts.get(action, 0) + 1
    return torch.tensor([counts[action] ** -balance for action in actions], dtype=torch.float64)


@dataclass(frozen=True)
class BalancedPool:
    """A SegmentPool with the weights its clips and pairs are drawn by (None: uniform)."""

    pool: SegmentPool
    clip_weights: torch.Tensor | None = None
    pair_weights: torch.Tensor | None = None

    @classmethod
    def of(cls, pool: SegmentPool, balance: float) -> "BalancedPool":
        return cls(pool, balance_weights([clip.name for clip in pool.clips], balance),
                   balance_weights([pair.current.name for pair in pool.pairs], balance))


def _pick_weighted(options: Sequence, weights: torch.Tensor | None, generator: torch.Generator):
    if weights is None:
        return _pick(options, generator)
    return options[int(torch.multinomial(weights, 1, generator=generator))]


def sample_items(
    pool: SegmentPool | BalancedPool,
    batch_size: int,
    pair_fraction: float,
    min_frames: int,
    max_frames: int,
    generator: torch.Generator,
) -> list[TrainingItem]:
    """A batch of items, a share `pair_fraction` of them continuations, all drawn from `generator`.

    One crop length per batch (a multiple of 4 in min..max frames) keeps padding small while
    every length the model must generate is trained; a current segment of a pair is cut at its
    end only, so that it still starts where its previous segment stops.
    """
    weighted = pool if isinstance(pool, BalancedPool) else BalancedPool(pool)
    pool = weighted.pool
    units = torch.randint(min_frames // 4, max_frames // 4 + 1, (1,), generator=generator)
    length = int(units) * 4
    draws = torch.rand(batch_size, generator=generator)
    items = []
    for draw in draws.tolist():
        if pool.pairs and (draw < pair_fraction or not pool.clips):
            pair = _pick_weighted(pool.pairs, weighted.pair_weights, generator)
            items.append(TrainingItem(pair.current.motion[:length], _pick(pair.current.captions, generator),
                                      pair.previous.motion, _pick(pair.previous.captions, generator)))
        else:
            clip = _pick_weighted(pool.clips, weighted.clip_weights, generator)
            items.append(TrainingItem(crop(clip.motion, length, generator), _pick(clip.captions, generator)))
    return items
