"""Conditioning on a prompt pulled toward the training captions nearest to it.

A model trained on a few thousand captions performs those captions, and a prompt in words of
its own lands between them in the text encoder's space, where the model has learnt little:
"the girl flutters her left hand in greeting" lies 0.70 from "a woman waves the left hand in
greeting" and came out as a hand held up. Snapping replaces (at strength 1) or blends the
prompt's embedding with a softmax-weighted mean of its nearest training captions' embeddings,
the very vectors the model was trained on, so the motion is the one those captions taught.

The text encoder hears "left" and "right" faintly (a prompt naming the left hand is about as
near captions of the right hand), so a prompt is pulled only toward captions that name the
same sides: left, right, both words or neither. Where no caption does, all are candidates.

Measured on the tuning prompts (`benchmarks/tuning_prompts.json`, 29 paraphrases x 2 seeds,
default checkpoint): performed alone 29/58 without snapping, 34/58 at strength 0.6, 37-39/58
at strength 1; one 40-segment timeline 18/40 -> 23/40. On the benchmark's prompts, worded
nearer the captions, strength 1 cost more than it gave (alone 151 -> 126/168, timelines
102 -> 84/120: "walks forward drifting left" was pulled toward turning captions), so it is
off unless asked for (`amd generate --snap`, a checkpoint's `prompt_snap`): a tool for the
prompt that is not performed as written.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.errors import InvalidInputError
from amd_core.text.familiarity import CaptionIndex, sides_named

SNAP_NEIGHBOURS = 10
# Cosine similarities of near captions differ by hundredths: a small temperature weights
# the nearest few, not all ten alike.
SNAP_TEMPERATURE = 0.02
__all__ = ["SNAP_NEIGHBOURS", "SNAP_TEMPERATURE", "SnappedPrompt", "sides_named", "snap_prompt"]


@dataclass(frozen=True)
class SnappedPrompt:
    """A prompt's conditioning embedding and the training captions it was pulled toward."""

    embedding: np.ndarray  # (D,) float32, the length of the prompt's own embedding
    toward: tuple[tuple[str, float], ...]  # (caption, weight), weights summing to 1, largest first

    def describe(self, count: int = 3) -> str:
        """"'a person waves the left hand' 62%, ...": the heaviest `count` captions, for a person."""
        return ", ".join(f"'{caption}' {weight:.0%}" for caption, weight in self.toward[:count])


def snap_prompt(embedding, prompt: str, index: CaptionIndex, strength: float,
                neighbours: int = SNAP_NEIGHBOURS, temperature: float = SNAP_TEMPERATURE) -> SnappedPrompt:
    """`embedding` (D,) of `prompt`, moved `strength` (0..1) of the way to its nearest captions' mean."""
    if not (isinstance(strength, (int, float)) and 0.0 <= strength <= 1.0):
        raise InvalidInputError(f"the prompt snap strength must lie in 0..1 (0 = the prompt as written), got {strength!r}")
    if neighbours < 1 or temperature <= 0:
        raise InvalidInputError(f"snapping needs at least one neighbour and a temperature > 0, got {neighbours}, {temperature}")
    similarity = index.similarities(embedding)
    vector = np.asarray(embedding, dtype=np.float32).reshape(-1)
    length = float(np.linalg.norm(vector))
    unit = vector / max(length, 1e-12)
    captions = index.vectors
    wanted = sides_named(prompt)
    same_sides = np.array([sides == wanted for sides in index.sides])
    if same_sides.any():
        similarity = np.where(same_sides, similarity, -np.inf)
    order = np.argsort(-similarity)[:min(neighbours, int(np.isfinite(similarity).sum()))]
    logits = similarity[order] / temperature
    weights = np.exp(logits - logits.max())
    weights /= weights.sum()
    mean = (weights[:, None] * captions[order]).sum(axis=0)
    mean /= max(float(np.linalg.norm(mean)), 1e-12)
    mixed = (1.0 - strength) * unit + strength * mean
    mixed = mixed / max(float(np.linalg.norm(mixed)), 1e-12) * length
    toward = tuple((index.captions[i], float(w)) for i, w in zip(order, weights))
    return SnappedPrompt(mixed.astype(np.float32), toward)
