"""Timelines of prompts -> motion, segment by segment, as plain Python generators.

    generator = Generator.from_checkpoint(load_checkpoint("default"), steps=50)
    for item in generator.generate_timeline([SegmentRequest("a person walks"), ...]):
        if isinstance(item, Progress): show(item.preview_features)
        else: keep(item)                      # a SegmentResult
    # closing the loop (break, .close()) cancels between two sampling steps

Each segment is conditioned on its prompt and, from the second on, on the previous segment's
prompt and its last P frames (P = the model's `max_past_frames`). All randomness of a segment
comes from a torch.Generator seeded with the request's seed, so the same seed, prompt, length
and previous segment give the same motion bit for bit, and regenerating segment i from a held
segment i-1 reproduces the conditions it saw.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from typing import Any

import numpy as np
import torch

from amd_core.diffusion.guidance import DEFAULT_GUIDANCE, DEFAULT_GUIDANCE_MODE, GUIDANCE_MODES
from amd_core.diffusion.sampler import DEFAULT_STEPS, SAMPLERS, Inpaint, annealed_steps, sample_progressive
from amd_core.diffusion.take_spread import MAX_REFERENCES, TakeSpread
from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.generation.foot_guidance import KEEP_PACE, plant_feet
from amd_core.generation.stance_hold import StanceHold
from amd_core.generation.stance_lock import lock_segment_feet
from amd_core.model.condition import DenoiserCondition
from amd_core.model.denoiser import AmdDenoiser
from amd_core.normalizer import Normalizer
from amd_core.duration import DurationEstimate
from amd_core.generation.seams import DEFAULT_SEAM, SEAM_FRAMES, check_seam, inertialize, prefix_split, smooth_rows
from amd_core.data.mirror import mirror_caption
from amd_core.generation.sampling_choice import (SamplingChoice, check_guidance, check_side_guidance, guidance_weight,
                                                 stored_for)
from amd_core.generation.requests import (
    MAX_FRAMES,
    MIN_FRAMES,
    Progress,
    SegmentRequest,
    SegmentResult,
    check_prompt,
)
from amd_core.text.encoder import TextEncoder
from amd_core.text.prompt_snap import SnappedPrompt, snap_prompt

GenerationItem = Progress | SegmentResult
# Settings a checkpoint may carry in its config's "diffusion" entry as its sampling defaults.
SAMPLING_SETTINGS = ("steps", "guidance", "past_guidance", "guidance_mode", "sampler", "eta", "seam", "seam_frames", "smoothing",
                     "condition_noise", "plant_feet", "take_spread", "stance_hold", "plant_pace", "prompt_snap",
                     "side_guidance")


class Generator:
    """A loaded model with its sampling settings; see the module docstring."""

    def __init__(
        self,
        model: AmdDenoiser,
        normalizer: Normalizer,
        text_encoder: TextEncoder,
        duration_predictor: Any | None = None,
        *,
        steps: int = DEFAULT_STEPS,
        guidance: float = DEFAULT_GUIDANCE,
        past_guidance: float | None = None,
        sampler: str = "amd",
        dtype: torch.dtype | None = None,
        device: torch.device | str = "cpu",
        guidance_mode: str = DEFAULT_GUIDANCE_MODE,
        eta: float = 0.0,
        seam: str = DEFAULT_SEAM,
        seam_frames: int = SEAM_FRAMES,
        smoothing: float = 0.0,
        condition_noise: float = 0.0,
        plant_feet: float = 0.0,
        plant_pace: float = KEEP_PACE,
        take_spread: float = 0.0,
        stance_hold: float = 0.0,
        prompt_snap: float = 0.0,
        side_guidance: float = 0.0,
        beat_guidance: bool = True,
        beat_strength: float | None = None,
    ):
        if sampler not in SAMPLERS:
            raise InvalidInputError(f"unknown sampler {sampler!r}; choose one of {', '.join(SAMPLERS)}")
        if guidance_mode not in GUIDANCE_MODES:
            raise InvalidInputError(f"unknown guidance mode {guidance_mode!r}; choose one of {', '.join(GUIDANCE_MODES)}")
        if not (isinstance(eta, (int, float)) and eta >= 0):
            raise InvalidInputError(f"the DDIM eta must be a number >= 0, got {eta!r}")
        if not (isinstance(smoothing, (int, float)) and 0.0 <= smoothing <= 5.0):
            raise InvalidInputError(f"the smoothing is a Gaussian's sigma in frames, 0..5, got {smoothing!r}")
        if not isinstance(seam_frames, int) or seam_frames < 1:
            raise InvalidInputError(f"the seam needs a whole number of frames >= 1, got {seam_frames!r}")
        if not isinstance(steps, int) or steps < 1:
            raise InvalidInputError(f"the number of sampling steps must be a whole number >= 1, got {steps!r}")
        if text_encoder.dim != model.config.text_dim:
            raise CheckpointError(
                f"the text encoder {text_encoder.id!r} makes {text_encoder.dim}-d embeddings but the "
                f"model expects {model.config.text_dim}-d: load the encoder named in the checkpoint"
            )
        self.device = torch.device(device)
        self.model = model.to(self.device).eval()
        self.normalizer = normalizer
        self.text_encoder = text_encoder
        self.duration_predictor = duration_predictor
        self.steps = steps
        self.guidance = float(guidance)
        if past_guidance is not None:
            try:
                past_guidance = check_guidance(past_guidance)
            except InvalidInputError as error:
                raise InvalidInputError(f"the guidance after a past (or leave it unset): {error}") from None
        self.past_guidance = past_guidance  # the weight of a segment that follows another (None: `guidance`)
        self.sampler = sampler
        self.dtype = dtype
        self.guidance_mode = guidance_mode
        self.eta = float(eta)
        self.seam = check_seam(seam)
        self.seam_frames = seam_frames
        self.smoothing = float(smoothing)
        # CADS noise on the prompt's embedding over the noisiest steps (amd_core.diffusion.sampler):
        # what makes two seeds of one prompt two different takes.
        if not (isinstance(condition_noise, (int, float)) and 0.0 <= condition_noise <= 4.0):
            raise InvalidInputError(f"the condition noise (CADS) must lie in 0..4, got {condition_noise!r}")
        self.condition_noise = float(condition_noise)
        if not (isinstance(plant_feet, (int, float)) and 0.0 <= plant_feet <= 1.0):
            raise InvalidInputError(f"plant_feet must lie in 0..1 (0 = off, 1 = no slip left), got {plant_feet!r}")
        # How much of a planted foot's slip comes out of the root's travel (amd_core.generation.foot_guidance).
        self.plant_feet = float(plant_feet)
        if not (isinstance(plant_pace, (int, float)) and 0.5 <= plant_pace <= 1.0):
            raise InvalidInputError(f"plant_pace must lie in 0.5..1 (the share of its own travel a segment keeps), "
                                    f"got {plant_pace!r}")
        # The share of its own travel a segment keeps while its root follows its stance foot.
        self.plant_pace = float(plant_pace)
        if not (isinstance(take_spread, (int, float)) and 0.0 <= take_spread <= 4.0):
            raise InvalidInputError(f"take_spread must lie in 0..4 (0 = off), got {take_spread!r}")
        # How far (rms, normalised features) a regenerated take is kept from the segment's
        # earlier takes while its motion is laid out (amd_core.diffusion.take_spread).
        self.take_spread = float(take_spread)
        if not (isinstance(stance_hold, (int, float)) and 0.0 <= stance_hold <= 1.0):
            raise InvalidInputError(f"stance_hold must lie in 0..1 (0 = off), got {stance_hold!r}")
        # How firmly the planted feet of the sampler's estimates are held (amd_core.generation.stance_hold).
        self.stance_hold = float(stance_hold)
        if not (isinstance(prompt_snap, (int, float)) and 0.0 <= prompt_snap <= 1.0):
            raise InvalidInputError(f"prompt_snap must lie in 0..1 (0 = the prompt as written), got {prompt_snap!r}")
        # How far a prompt is pulled toward its nearest training captions (amd_core.text.prompt_snap);
        # it needs the checkpoint's caption index and does nothing without one.
        self.prompt_snap = float(prompt_snap)
        # How hard a prompt naming a side is guided away from its mirror (amd_core.diffusion.guidance).
        self.side_guidance = check_side_guidance(side_guidance)
        self.beat_guidance = bool(beat_guidance)  # music segments with beats: steer onto them
        self.beat_strength = beat_strength
        self.caption_index = None  # the training captions, when the checkpoint has them

    def familiarity(self, prompt: str):
        """The prompt's nearest training captions (`amd_core.text.familiarity.Familiarity`),
        or None when the checkpoint carries no caption index."""
        if self.caption_index is None:
            return None
        return self.caption_index.nearest(self._encode([prompt])[0].float().cpu().numpy(), check_prompt(prompt))

    def snapped(self, prompt: str, snap: float | None = None) -> SnappedPrompt | None:
        """What the prompt is conditioned on at `snap` (None: this generator's `prompt_snap`): the
        captions it is pulled toward and the embedding; None when that is 0 or the checkpoint has
        no captions."""
        snap = self.prompt_snap if snap is None else snap
        if snap <= 0 or self.caption_index is None:
            return None
        prompt = check_prompt(prompt)
        return snap_prompt(self._encode([prompt])[0].float().cpu().numpy(), prompt, self.caption_index, snap)

    @classmethod
    def from_checkpoint(cls, checkpoint: Any, **settings: Any) -> "Generator":
        """From `amd_core.checkpoint.load_checkpoint`'s result.

        Sampling settings not given (or given as None) come from the checkpoint's own
        `diffusion` settings, where its model card says they were measured best, then from
        the defaults of this class. A `guidance` given without a `past_guidance` is used for
        every segment.
        """
        stored = stored_for(settings, getattr(getattr(checkpoint, "config", None), "diffusion", None) or {})
        chosen = {key: stored[key] for key in SAMPLING_SETTINGS if key in stored}
        chosen.update({key: value for key, value in settings.items() if value is not None})
        generator = cls(
            checkpoint.model,
            checkpoint.normalizer,
            checkpoint.text_encoder,
            getattr(checkpoint, "duration_predictor", None),
            **chosen,
        )
        generator.caption_index = getattr(checkpoint, "caption_index", None)
        return generator

    def sampling_defaults(self) -> dict:
        """This generator's steps, guidance, sampler, prompt snap and side guidance: what a request that chooses none gets."""
        return {"steps": self.steps, "guidance": self.guidance, "past_guidance": self.past_guidance,
                "sampler": self.sampler, "prompt_snap": self.prompt_snap, "side_guidance": self.side_guidance}

    @property
    def past_frames(self) -> int:
        return self.model.config.max_past_frames

    @property
    def max_frames(self) -> int:
        return min(self.model.config.max_frames, MAX_FRAMES)

    # -- inputs -------------------------------------------------------------------------------

    def _encode(self, prompts: Sequence[str]) -> torch.Tensor:
        """The text encoder's own embeddings of the prompts (N, D)."""
        return self.text_encoder.encode([check_prompt(p) for p in prompts]).embeddings.to(self.device)

    def embed(self, prompts: Sequence[str], snap: float | None = None) -> torch.Tensor:
        """The embeddings the model is conditioned on: the encoder's, snapped by `snap` (None: this
        generator's `prompt_snap`) toward the training captions."""
        embeddings = self._encode(prompts)
        snap = self.prompt_snap if snap is None else snap
        if snap <= 0 or self.caption_index is None:
            return embeddings
        rows = [snap_prompt(row.float().cpu().numpy(), prompt, self.caption_index, snap).embedding
                for row, prompt in zip(embeddings, prompts)]
        return torch.from_numpy(np.stack(rows)).to(device=self.device, dtype=embeddings.dtype)

    @property
    def takes_music(self) -> bool:
        return getattr(self.model.config, "music_dim", 0) > 0

    def _embed_or_none(self, prompt: str, snap: float | None = None) -> tuple[torch.Tensor, bool]:
        """The prompt's embedding, or zeros and False for an empty prompt (a music-only segment)."""
        if prompt:
            return self.embed([prompt], snap), True
        return torch.zeros(1, self.model.config.text_dim, device=self.device), False

    def predict_duration(self, prompt: str) -> DurationEstimate:
        """The duration predictor's frames for `prompt`, with its distribution."""
        if self.duration_predictor is None:
            raise CheckpointError(
                "this checkpoint has no duration predictor: give the segment a length in frames "
                f"({MIN_FRAMES}..{MAX_FRAMES})"
            )
        return self.duration_predictor.predict(self.embed([prompt])[0], max_frames=self.max_frames)

    def _normalised(self, rows: np.ndarray) -> torch.Tensor:
        """Denormalised feature rows (F, 263) as the model's normalised tensor on its device."""
        return self.normalizer.normalize(torch.from_numpy(np.asarray(rows, dtype=np.float32))).to(self.device)

    def _past(self, previous: SegmentResult, rows: np.ndarray | None = None) -> torch.Tensor:
        """The previous segment's last P frames (or the given rows), normalised, (1, P', 263) with P' <= P."""
        return self._normalised(previous.features[-self.past_frames :] if rows is None else rows)[None]

    def condition(self, prompt: str, frames: int, previous: SegmentResult | None,
                  music: np.ndarray | None = None, past_rows: np.ndarray | None = None,
                  snap: float | None = None) -> DenoiserCondition:
        """`snap` (None: `prompt_snap`) pulls this prompt toward the training captions; the
        previous segment's prompt is taken at this generator's own setting."""
        text, has_text = self._embed_or_none(prompt, snap)
        extra: dict[str, Any] = {}
        if music is not None:
            if not self.takes_music:
                raise CheckpointError(
                    "this model was trained without music: load a music model (e.g. --model dance) "
                    "to generate from music")
            extra["music"] = torch.from_numpy(np.asarray(music, dtype=np.float32)).to(self.device)[None]
        elif not has_text:
            raise InvalidInputError("the segment has neither a prompt nor music: give it one of them")
        if not has_text:
            extra["has_text"] = torch.zeros(1, dtype=torch.bool, device=self.device)
        if previous is None or self.past_frames == 0:
            return DenoiserCondition.create(text, frames, **extra)
        # A music-only previous segment has no prompt: its text is zeros, as in training.
        prev_text, _ = self._embed_or_none(previous.prompt)
        return DenoiserCondition.create(
            text, frames, prev_text=prev_text, prev_motion=self._past(previous, past_rows), **extra
        )

    def mirror_condition(self, prompt: str, cond: DenoiserCondition,
                         sampling: SamplingChoice = SamplingChoice()) -> DenoiserCondition | None:
        """The condition the side guidance steers away from: `cond` (the prompt's own) with the
        prompt's left and right swapped, its past and music as they are; None where the prompt
        names no side or the side guidance is off."""
        if self._side_weight(sampling) <= 0 or not prompt:
            return None
        mirrored = mirror_caption(prompt)
        if mirrored == prompt:
            return None
        return dataclasses.replace(cond, text=self.embed([mirrored], sampling.prompt_snap))

    def _side_weight(self, sampling: SamplingChoice) -> float:
        return self.side_guidance if sampling.side_guidance is None else sampling.side_guidance

    def _check_frames(self, frames: int) -> None:
        if frames > self.max_frames:
            raise InvalidInputError(
                f"{frames} frames is longer than this model generates ({self.max_frames}); "
                "split the motion into several segments"
            )

    def _denormalised(self, x0: torch.Tensor) -> np.ndarray:
        return self.normalizer.denormalize(x0.float()).cpu().numpy().astype(np.float32)

    # -- sampling -----------------------------------------------------------------------------

    def sample_features(
        self,
        cond: DenoiserCondition,
        seed: int,
        segment_index: int,
        inpaint: Inpaint | None = None,
        correction=None,
        sampling: SamplingChoice = SamplingChoice(),
        away_from: Sequence[np.ndarray] = (),
        hold_feet: bool = True,
        mirror: DenoiserCondition | None = None,
    ) -> Iterator[Progress | np.ndarray]:
        """Progress per step, then the final features (F, 263) denormalised; `sampling` overrides
        this generator's steps, guidance, sampler and side guidance where it chooses them;
        `away_from` holds earlier takes (denormalised features) the layout is kept apart from;
        `hold_feet` False leaves the estimates' feet to a `correction` that holds them itself
        (root guidance); `mirror` is the prompt's mirrored condition (`mirror_condition`)."""
        generator = torch.Generator(device=self.device).manual_seed(int(seed))
        spread = self._spread(away_from, cond.frames)
        steps = self.steps if sampling.steps is None else sampling.steps
        guidance = (guidance_weight(self.guidance, self.past_guidance, bool(cond.has_past.any()))
                    if sampling.guidance is None else sampling.guidance)
        sampler = self.sampler if sampling.sampler is None else sampling.sampler
        last = None
        for last in sample_progressive(
            self.model, cond, cond.frames, steps, guidance, sampler, generator,
            inpaint, dtype=self.dtype, eta=self.eta, guidance_mode=self.guidance_mode, correction=correction,
            condition_noise=self.condition_noise, spread=spread,
            hold=StanceHold(self.normalizer, self.stance_hold) if hold_feet and self.stance_hold > 0 else None,
            away=mirror, away_weight=self._side_weight(sampling),
        ):
            if not bool(torch.isfinite(last.x0).all()):
                raise CheckpointError(
                    f"the model produced NaN or infinite motion at step {last.step} of segment "
                    f"{segment_index}: the checkpoint is broken; retrain it or load another"
                )
            yield Progress(segment_index, last.step, last.total, last.t,
                           lambda x0=last.x0: self._denormalised(x0[0]))
        yield self._denormalised(last.x0[0])

    def _spread(self, takes: Sequence[np.ndarray], frames: int) -> TakeSpread | None:
        if not takes or self.take_spread <= 0:
            return None
        recent = [self._normalised(take) for take in takes[-MAX_REFERENCES:]]
        return TakeSpread.from_takes(recent, frames, self.take_spread)

    def generate_segment(
        self, request: SegmentRequest, previous: SegmentResult | None = None, index: int = 0,
        before: np.ndarray | None = None,
    ) -> Iterator[GenerationItem]:
        """Progress for every sampling step, then the SegmentResult.

        `before` (N, 4) holds the root channels of every earlier frame of the timeline, which
        places the segment on the floor for its mark or path (default: `previous` alone, or
        the origin for a first segment).
        """
        duration = None
        frames = request.frames
        if frames is None:
            duration = self.predict_duration(request.prompt)
            frames = duration.frames
        self._check_frames(frames)
        joined = previous is not None and self.past_frames > 0
        guidance = self._root_guidance(request, frames, previous, before)
        correction = guidance.correct if guidance is not None else None
        correction = self._with_beat_guidance(request, frames, correction)
        hold_feet = guidance is None  # root guidance holds its estimates' feet on its own root
        if joined and self.seam == "prefix":
            stream = self._sample_with_prefix(request, frames, previous, index, correction, hold_feet)
        else:
            cond = self.condition(request.prompt, frames, previous, request.music, snap=request.sampling.prompt_snap)
            mirror = self.mirror_condition(request.prompt, cond, request.sampling)
            stream = self.sample_features(cond, request.seed, index, correction=correction,
                                          sampling=request.sampling, away_from=request.away_from,
                                          hold_feet=hold_feet, mirror=mirror)
        for item in stream:
            if isinstance(item, Progress):
                # The preview shows the seam and the smoothing as the result will have them.
                yield item.then(lambda rows: self._finished_rows(previous, rows, guidance))
            else:
                item = self._finished_rows(previous, item, guidance)
                extra = {"seam": self.seam if joined else "none"}
                if guidance is not None:
                    extra["stage"] = guidance.report(item)
                yield SegmentResult(index, request.prompt, request.seed, frames, item, duration, extra=extra)

    def _finished_rows(self, previous: SegmentResult | None, rows: np.ndarray, guidance=None) -> np.ndarray:
        """The sampled rows joined to the previous segment (the seam method), with their planted
        feet's slip taken out of the root's travel, low-passed, re-planned onto their mark or path
        (`guidance`) and their planted feet held on the floor."""
        joined = previous is not None and self.past_frames > 0
        if joined and self.seam == "inertialize":
            rows = inertialize(previous.features, rows, self.seam_frames)
        if self.plant_feet > 0:
            rows = plant_feet(rows, self.plant_feet, self.plant_pace)
        # Low-passed after the root's planting (whose corrections would otherwise kink the seam:
        # own tuning timelines' peak seam jerk 186 -> 164 m/s^3) and before the feet are held
        # (filtered, a hold's first and last frames move again: sliding 11.7% -> 13.9%).
        if self.smoothing > 0:
            rows = smooth_rows(previous.features if joined else None, rows, self.smoothing)
        if guidance is not None:
            rows = guidance.finish(rows)  # holds the feet on the re-planned root itself
        elif self.plant_feet > 0:
            rows = lock_segment_feet(rows, self.plant_feet)
        return rows

    def _with_beat_guidance(self, request: SegmentRequest, frames: int, correction):
        """`correction` followed by the beat guidance where the request's music has beats to follow."""
        wanted = self.beat_guidance if request.beat_guidance is None else request.beat_guidance
        if not wanted or request.music is None or not request.beats:
            return correction
        from amd_core.generation.beat_guidance import DEFAULT_STRENGTH, BeatGuidance

        strength = DEFAULT_STRENGTH if self.beat_strength is None else self.beat_strength
        beats = BeatGuidance(np.asarray(request.beats), self.normalizer, frames, strength)
        if not beats.active:
            return correction
        if correction is None:
            return beats.correct
        return lambda x0: beats.correct(correction(x0))  # noqa: E731

    def _root_guidance(self, request: SegmentRequest, frames: int, previous: SegmentResult | None,
                       before: np.ndarray | None):
        if request.mark is None and request.path is None:
            return None
        from amd_core.generation.root_guidance import RootGuidance
        from amd_core.stage import smooth_path

        if before is None:
            before = previous.features[:, :4] if previous is not None else np.zeros((0, 4))
        path = smooth_path(request.path) if request.path is not None else None
        steps = self.steps if request.sampling.steps is None else request.sampling.steps
        # The pace is read off the model's own estimates before the guidance starts: a tenth of
        # the steps, and never while the prompt is still annealed (noise says nothing of its pace).
        pace_steps = max(2, round(0.1 * steps), annealed_steps(steps, self.condition_noise) + 1)
        return RootGuidance(before, self.normalizer, frames, mark=request.mark, path=path, pace_steps=pace_steps)

    def _sample_with_prefix(self, request: SegmentRequest, frames: int, previous: SegmentResult,
                            index: int, correction=None, hold_feet: bool = True) -> Iterator[Progress | np.ndarray]:
        """The "prefix" seam: sample prefix + segment with the prefix held, then cut the prefix off."""
        past, prefix = prefix_split(previous.features, self.past_frames, self.seam_frames)
        rows = len(prefix)
        if rows + frames > self.model.config.max_frames:
            rows = max(0, self.model.config.max_frames - frames)
            past, prefix = prefix_split(previous.features, self.past_frames, rows)
        music = request.music
        if music is not None and rows:
            music = np.concatenate([np.repeat(music[:1], rows, axis=0), music], axis=0)
        cond = self.condition(request.prompt, frames + rows, previous, music, past_rows=past,
                              snap=request.sampling.prompt_snap)
        mirror = self.mirror_condition(request.prompt, cond, request.sampling)
        values = torch.zeros(1, frames + rows, self.model.config.feature_dim, device=self.device)
        values[0, :rows] = self._normalised(prefix)
        mask = torch.zeros(1, frames + rows, dtype=torch.bool, device=self.device)
        mask[0, :rows] = True
        if correction is not None:  # the guidance plans the segment, not its prefix
            plan = correction
            correction = lambda x0: torch.cat([x0[:, :rows], plan(x0[:, rows:])], dim=1)  # noqa: E731
        # Earlier takes are compared behind the same prefix (its rows are held, so they add nothing).
        away = [np.concatenate([prefix, take], axis=0) for take in request.away_from]
        for item in self.sample_features(cond, request.seed, index, Inpaint(mask, values), correction,
                                         sampling=request.sampling, away_from=away, hold_feet=hold_feet,
                                         mirror=mirror):
            if isinstance(item, Progress):
                yield item.then(lambda features: features[rows:])
            else:
                yield item[rows:]

    def generate_timeline(
        self,
        requests: Sequence[SegmentRequest],
        start: int = 0,
        held: Sequence[SegmentResult] = (),
    ) -> Iterator[GenerationItem]:
        """Generates segments `start`.. in order; `held` are the kept results of 0..start-1."""
        if not 0 <= start < len(requests):
            raise InvalidInputError(
                f"start={start} is not a segment of this timeline of {len(requests)} segment(s)"
            )
        if start > 0 and len(held) < start:
            raise InvalidInputError(
                f"regenerating from segment {start} needs the results of segments 0..{start - 1} "
                f"as `held`, got {len(held)}"
            )
        previous = held[start - 1] if start > 0 else None
        # Root channels of every frame so far: where each segment starts on the floor.
        before = [np.asarray(r.features[:, :4], dtype=np.float64) for r in held[:start]]
        for index in range(start, len(requests)):
            rows = np.concatenate(before) if before else np.zeros((0, 4))
            for item in self.generate_segment(requests[index], previous, index, before=rows):
                if isinstance(item, SegmentResult):
                    previous = item
                    before.append(np.asarray(item.features[:, :4], dtype=np.float64))
                yield item

    def generate_dance(self, song: Any, start: float = 0.0, seconds: float | None = None,
                       prompts: Sequence[str] | None = None, seed: int = 0) -> Iterator[GenerationItem]:
        """A dance to `song` (a path or `Audio`) from `start` for `seconds`, in ~6 s segments
        generated autoregressively; see `amd_core.generation.dance`."""
        from amd_core.generation.dance import dance_requests

        requests, _ = dance_requests(song, start, seconds, prompts, seed)
        return self.generate_timeline(requests)
