"""Training objective of AMD: x0 prediction with the paper's motion terms (Eq. 8-13).

    terms = training_losses(model, schedule, x0, cond, LossWeights(), generator=g)
    terms["total"].backward()      # also "height", "positions", "rotations", "velocities", "foot"

Each term is the squared error of one part of the 263-d feature row, averaged over its
numbers and over the valid frames of the batch (frame_mask): height = root_y (Eq. 8),
positions = ric (Eq. 9), rotations = rot6d (Eq. 10), velocities = root angular velocity +
root linear velocity + local joint velocities, three averages summed (Eq. 11), foot = foot
contacts (Eq. 12); total = the weighted sum (Eq. 13). Averaging over each part's numbers
keeps the terms comparable whatever their width, so the weights mean what they say.

One term beyond the paper, off unless its weight is set: foot_skate, the predicted velocity
of each foot joint on the frames where the real motion has that foot in contact, squared in
units of the velocity channels' standard deviation (so it needs the normaliser's Mean/Std).
The paper's terms score velocities and contacts apart, so a prediction can hold both nearly
right and still let a planted foot drift: feet slide. This term ties the two together.
A second, also off by default: foot_slide, the error of each foot joint's horizontal velocity
on the real motion's contact frames in the motion the prediction *decodes to* (root
integrated, ric placed around it), in units of 0.25 m/s. foot_skate scores the velocity channels, which
the decoder never reads; the feet a user sees come from the root and ric channels, and
those can drift while the velocity channels read zero. At weight 0.5 (3,200 steps from the
default) it cut the model's own sliding from 22% to 15% of planted frames but slowed travel:
runs were judged walks, adherence 88% -> 69%; the default model does not use it. Gated to
t < 200 at weight 1.0 (900 steps from the default) it stopped travel altogether: walks of
every direction stood in place. It matches the predicted feet to the *real* contact frames,
so a stride a few frames out of phase is punished as sliding, and a motion that barely moves
is the cheapest answer; a term on the model's own contact labels is the likelier fix.
That is foot_stance, also off by default: the decoded horizontal speed of each foot joint
beyond a creep of 0.125 m/s, squared in units of 0.25 m/s, weighted by the contact the
*prediction itself* gives that foot (its label, denormalised, clamped to 0..1, and detached:
the contact channel learns only from the paper's foot term, so the model cannot dodge this
term by calling every foot airborne). A stride in its own phase is never punished; only a
foot the model says is planted and still moves. At weight 0.1 below t = 500 (700 steps from
the default) it smoothed the seams (peak seam jerk 0.96x the real transitions' with the
model's own feet) and cut its own sliding from 22.4% to 17.5%, but travel slowed once more:
runs 1/12, walks bearing right 0/12, backward walks 4/12. Every term on the decoded feet so
far can be met by slowing the root, since the root's travel moves all four feet at once;
`foot_stance_moves_root` False keeps its gradient off the root channels, so only the legs
can answer. Held off the root (200-400 steps from the default) the term fell on the training
predictions (0.69 against 1.14 at t = 50-200) while sampled walks slid more (min foot speed
0.11 -> 0.22 m/s): legs taught to counter a root they cannot change.
That is what pace is for, also off by default: the clip's mean root velocity (its facing-frame
planar travel, averaged over the valid frames) against the real motion's, squared in units of
0.25 m/s. The paper's velocity term scores each frame, and trades a slower root for quieter
feet; pace holds the clip's travel and leaves the root free to surge and settle within the
stride, so a foot term beside it can be met only by legs that stride with the root.
Held to the clip's mean, diagonal and backward walks still slowed or stood under the foot
terms (walks bearing right 11/12 -> 4/12 on the benchmark); `pace_window` (frames) scores the
mean of each run of that many frames instead, so travel is held second by second.
A last one, also off by default: preserve, the paper's five terms scored against what a frozen
*teacher* (the model a stage starts from) predicts from the same noisy motion, timestep and
condition, instead of against the real motion. Every fine-tuning from the default so far lost
its timeline bows first, whichever term was added (34 -> 24-27 of 39); this term holds a
stage near what the teacher already does while the foot terms change what they target.
`training_losses` takes the teacher as `teacher`; the teacher sees the same random text mask as
the student (its generator is replayed) and no dropout.

`training_losses` draws the timestep, the noise and the unconditional rows (a share
`model.config.cond_drop_prob` of the batch, for classifier-free guidance) from `generator`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any, Mapping

import torch

from amd_core.diffusion.schedule import GaussianSchedule
from amd_core.errors import InvalidInputError
from amd_core.features import FeatureLayout, root_trajectory
from amd_core.model.condition import DenoiserCondition
from amd_core.model.denoiser import AmdDenoiser
from amd_core.motion_format import FEATURE_DIM, FPS
from amd_core.rotations import qinv, qrot
from amd_core.skeleton import FOOT_JOINTS

LOSS_TERMS = ("height", "positions", "rotations", "velocities", "foot", "foot_skate", "foot_slide", "foot_stance",
              "pace", "preserve")
_GATES = ("foot_slide_below_t", "foot_stance_below_t")


@dataclass(frozen=True)
class LossWeights:
    """The lambdas of Eq. 13."""

    height: float = 1.0
    positions: float = 1.0
    rotations: float = 1.0
    velocities: float = 1.0
    foot: float = 1.0
    foot_skate: float = 0.0
    foot_slide: float = 0.0
    foot_stance: float = 0.0
    pace: float = 0.0
    preserve: float = 0.0
    # pace over runs of this many frames (0: the whole clip), so travel is held per second.
    pace_window: int = 0
    # foot_slide / foot_stance only on samples noised to a timestep below these: from a noisier
    # one the contact timing is a guess, and matching guessed foot velocities teaches slower travel.
    foot_slide_below_t: int = 1000
    foot_stance_below_t: int = 1000
    # False: foot_stance reaches only the joint channels, never the root's travel, so a planted
    # foot can be kept still only by the legs striding with the root, not by slowing the root.
    foot_stance_moves_root: bool = True

    def __post_init__(self) -> None:
        for name in LOSS_TERMS:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or value < 0:
                raise InvalidInputError(f"LossWeights.{name} must be a number >= 0, got {value!r}")
        if not isinstance(self.foot_stance_moves_root, bool):
            raise InvalidInputError(
                f"LossWeights.foot_stance_moves_root must be true or false, got {self.foot_stance_moves_root!r}")
        if not isinstance(self.pace_window, int) or self.pace_window < 0:
            raise InvalidInputError(f"LossWeights.pace_window must be a whole number of frames >= 0, got {self.pace_window!r}")
        for gate in _GATES:
            value = getattr(self, gate)
            if not isinstance(value, int) or not 1 <= value <= 1000:
                raise InvalidInputError(f"LossWeights.{gate} must be a whole timestep in 1..1000, got {value!r}")

    def to_dict(self) -> dict[str, float | bool]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "LossWeights":
        unknown = sorted(set(data) - {f.name for f in dataclasses.fields(cls)})
        if unknown:
            raise InvalidInputError(
                f"LossWeights: unknown terms {unknown}; the terms are {list(LOSS_TERMS)} (and the gates {list(_GATES)}, foot_stance_moves_root, pace_window)")
        return cls(**dict(data))


def _masked_mse(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor, part: slice) -> torch.Tensor:
    diff = (pred[..., part] - target[..., part]).float()
    per_frame = diff.pow(2).mean(dim=-1)
    return (per_frame * weight).sum() / weight.sum().clamp_min(1.0)


@dataclass(frozen=True)
class FeatureStatistics:
    """Mean and Std (263,) of the normalised space, for terms measured in real units."""

    mean: torch.Tensor
    std: torch.Tensor

    def to(self, device: torch.device | str) -> "FeatureStatistics":
        return FeatureStatistics(self.mean.to(device), self.std.to(device))


_FOOT_VELOCITY_CHANNELS = [FeatureLayout.local_vel.start + 3 * j + k for j in FOOT_JOINTS for k in range(3)]


def _planted(target: torch.Tensor, stats: FeatureStatistics) -> torch.Tensor:
    """(B, F, 4) 1.0 where the real motion has that foot joint in contact (its label, denormalised, over 0.5)."""
    part = FeatureLayout.foot_contact
    return (target[..., part].float() * stats.std[part] + stats.mean[part] > 0.5).float()


def foot_skate(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor, stats: FeatureStatistics) -> torch.Tensor:
    """Mean squared foot velocity (in Std units) where the real motion's foot is in contact."""
    channels = torch.tensor(_FOOT_VELOCITY_CHANNELS, device=pred.device)
    velocity = pred[..., channels].float() * stats.std[channels] + stats.mean[channels]
    velocity = (velocity / stats.std[channels]).reshape(*pred.shape[:2], len(FOOT_JOINTS), 3)
    contact = _planted(target, stats) * weight[..., None]
    return (velocity.pow(2).sum(-1) * contact).sum() / contact.sum().clamp_min(1.0)


# The benchmarks' sliding threshold: a planted foot moving faster than this is seen to slide.
_SLIDE_SPEED_UNIT = 0.25  # m/s
_FOOT_RIC = [joint - 1 for joint in FOOT_JOINTS]  # ric holds joints 1..21


def _decoded_foot_steps(features: torch.Tensor, stats: FeatureStatistics) -> torch.Tensor:
    """Horizontal step of each foot joint from row t to t+1 (B, F-1, 4, 2), in units of 0.25 m/s.

    Each pair of rows is decoded on its own (as `features_to_joints` would, for the foot
    joints only), so a step is measured in row t's facing frame: heading drift accumulated
    over earlier rows neither turns it nor sends it gradients.
    """
    rows = features.float() * stats.std + stats.mean
    root = torch.stack([rows[:, :-1, :4], rows[:, 1:, :4]], dim=2)  # (B, F-1, 2, 4): what the root reads
    quat, position = root_trajectory(root)
    ric = rows[..., FeatureLayout.ric].reshape(*rows.shape[:2], -1, 3)[:, :, _FOOT_RIC]
    ric = torch.stack([ric[:, :-1], ric[:, 1:]], dim=2)  # (B, F-1, 2, 4, 3)
    feet = qrot(qinv(quat)[..., None, :].expand(*ric.shape[:-1], 4), ric)[..., [0, 2]] + position[..., None, [0, 2]]
    return (feet[:, :, 1] - feet[:, :, 0]) * (FPS / _SLIDE_SPEED_UNIT)


def foot_slide(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor, stats: FeatureStatistics,
               samples: torch.Tensor | None = None) -> torch.Tensor:
    """Squared error of the decoded horizontal foot velocity against the real one's, on contact frames.

    Matched to the real velocity, not pulled to zero: captured contacts are thresholded, and
    a planted foot still creeps a little (about 0.17 m/s rms in the data); zero would bias.
    `samples` (B,) weighs each motion of the batch (default: all 1).
    """
    error = _decoded_foot_steps(pred, stats) - _decoded_foot_steps(target, stats)
    contact = _planted(target[:, :-1], stats) * (weight[:, :-1] * weight[:, 1:])[..., None]  # row t's contact is its step t -> t+1
    if samples is not None:
        contact = contact * samples.float()[:, None, None]
    return (error.pow(2).sum(-1) * contact).sum() / contact.sum().clamp_min(1.0)


# A planted foot of real capture still creeps (thresholded contacts); below this it is not sliding.
_STANCE_CREEP = 0.5  # in units of 0.25 m/s: 0.125 m/s


def foot_stance(pred: torch.Tensor, weight: torch.Tensor, stats: FeatureStatistics,
                samples: torch.Tensor | None = None, moves_root: bool = True) -> torch.Tensor:
    """Squared decoded foot speed beyond a creep, where the prediction's own contact says planted.

    `samples` (B,) weighs each motion of the batch (default: all 1). With `moves_root` False
    the root channels are held as predicted (no gradient): only the joints can answer.
    """
    decoded = pred if moves_root else torch.cat([pred[..., :4].detach(), pred[..., 4:]], dim=-1)
    speed = torch.linalg.vector_norm(_decoded_foot_steps(decoded, stats), dim=-1)  # (B, F-1, 4)
    part = FeatureLayout.foot_contact
    contact = (pred[:, :-1, part].detach().float() * stats.std[part] + stats.mean[part]).clamp(0.0, 1.0)
    contact = contact * (weight[:, :-1] * weight[:, 1:])[..., None]
    if samples is not None:
        contact = contact * samples.float()[:, None, None]
    excess = torch.relu(speed - _STANCE_CREEP)
    return (excess.pow(2) * contact).sum() / contact.sum().clamp_min(1.0)


def pace(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor, stats: FeatureStatistics,
         window: int = 0) -> torch.Tensor:
    """Squared error of the mean planar root velocity (facing frame), in units of 0.25 m/s.

    `window` 0: one mean for the whole clip. Otherwise the mean of each run of `window` frames
    (the last one shorter), weighed by its valid frames: a walk that keeps its average speed
    but stands for half the clip, or turns a diagonal into a straight line for a second, pays.
    """
    part = FeatureLayout.root_lin_vel
    b, f = weight.shape
    size = f if window <= 0 else window
    count = -(-f // size)
    pad = count * size - f
    frames = torch.nn.functional.pad(weight, (0, pad)).reshape(b, count, size).sum(dim=2)  # (B, W)

    def travel(rows: torch.Tensor) -> torch.Tensor:
        velocity = (rows[..., part].float() * stats.std[part] + stats.mean[part]) * weight[..., None]  # metres per frame
        velocity = torch.nn.functional.pad(velocity, (0, 0, 0, pad)).reshape(b, count, size, -1).sum(dim=2)
        return velocity / frames.clamp_min(1.0)[..., None] * (FPS / _SLIDE_SPEED_UNIT)

    error = (travel(pred) - travel(target)).pow(2).sum(-1)  # (B, W)
    if window <= 0:
        clips = (frames > 0).float()
        return (error * clips).sum() / clips.sum().clamp_min(1.0)
    return (error * frames).sum() / frames.sum().clamp_min(1.0)


def _paper_terms(pred: torch.Tensor, target: torch.Tensor, weight: torch.Tensor) -> dict[str, torch.Tensor]:
    """Eq. 8-12: the squared error of each part of the feature row, over the valid frames."""
    layout = FeatureLayout
    return {
        "height": _masked_mse(pred, target, weight, layout.root_y),
        "positions": _masked_mse(pred, target, weight, layout.ric),
        "rotations": _masked_mse(pred, target, weight, layout.rot6d),
        "velocities": (_masked_mse(pred, target, weight, layout.root_rot_vel)
                       + _masked_mse(pred, target, weight, layout.root_lin_vel)
                       + _masked_mse(pred, target, weight, layout.local_vel)),
        "foot": _masked_mse(pred, target, weight, layout.foot_contact),
    }


def preserve(pred: torch.Tensor, teacher_pred: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """The paper's five terms, summed, against the teacher's prediction (held fixed) instead of the data."""
    return sum(_paper_terms(pred, teacher_pred.detach(), weight).values())


def motion_loss_terms(pred: torch.Tensor, target: torch.Tensor, frame_mask: torch.Tensor,
                      weights: LossWeights = LossWeights(),
                      stats: FeatureStatistics | None = None,
                      t: torch.Tensor | None = None,
                      teacher_pred: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
    """The named terms of Eq. 8-12 (and foot_skate / foot_slide / foot_stance / pace, with `stats`) and their weighted total, over valid frames only.

    `t` (B,), the timesteps the predictions were made from, gates foot_slide and foot_stance
    (`foot_slide_below_t`, `foot_stance_below_t`); `teacher_pred`, a frozen model's prediction
    of the same rows, gives the preserve term.
    """
    if pred.shape != target.shape or pred.shape[-1] != FEATURE_DIM:
        raise InvalidInputError(
            f"prediction {tuple(pred.shape)} and target {tuple(target.shape)} must both be (B, F, {FEATURE_DIM})")
    if frame_mask.shape != pred.shape[:2]:
        raise InvalidInputError(f"frame_mask {tuple(frame_mask.shape)} must be {tuple(pred.shape[:2])}")
    weight = frame_mask.to(torch.float32)
    terms = _paper_terms(pred, target, weight)
    if weights.preserve > 0 and teacher_pred is None:
        raise InvalidInputError("the preserve term needs the teacher's prediction: pass teacher_pred "
                                "(in training: a stage with init_from, whose model is the teacher)")
    if teacher_pred is not None:
        if teacher_pred.shape != pred.shape:
            raise InvalidInputError(f"teacher prediction {tuple(teacher_pred.shape)} must match {tuple(pred.shape)}")
        terms["preserve"] = preserve(pred, teacher_pred, weight)
    if (weights.foot_skate > 0 or weights.foot_slide > 0 or weights.foot_stance > 0 or weights.pace > 0) and stats is None:
        raise InvalidInputError("the foot_skate, foot_slide, foot_stance and pace terms need the feature statistics (Mean/Std): pass stats")
    if stats is not None:
        terms["foot_skate"] = foot_skate(pred, target, weight, stats)
        # Decoding costs a little: only when it counts.
        if weights.foot_slide > 0:
            samples = None if t is None else t < weights.foot_slide_below_t
            terms["foot_slide"] = foot_slide(pred, target, weight, stats, samples)
        if weights.foot_stance > 0:
            samples = None if t is None else t < weights.foot_stance_below_t
            terms["foot_stance"] = foot_stance(pred, weight, stats, samples, weights.foot_stance_moves_root)
        if weights.pace > 0:
            terms["pace"] = pace(pred, target, weight, stats, weights.pace_window)
    terms["total"] = sum(getattr(weights, name) * terms[name] for name in LOSS_TERMS if name in terms)
    return terms


def training_losses(
    model: AmdDenoiser,
    schedule: GaussianSchedule,
    x0: torch.Tensor,
    cond: DenoiserCondition,
    weights: LossWeights = LossWeights(),
    generator: torch.Generator | None = None,
    *,
    t: torch.Tensor | None = None,
    noise: torch.Tensor | None = None,
    stats: FeatureStatistics | None = None,
    teacher: AmdDenoiser | None = None,
) -> dict[str, torch.Tensor]:
    """Noise x0 (B,F,263, normalised) to a random timestep, predict it back, score the prediction.

    With `teacher` (a frozen model of the same kind, in eval mode) the preserve term scores the
    prediction against the teacher's from the same noisy motion, condition and text mask.
    """
    b, device = x0.shape[0], x0.device
    if x0.shape[:2] != cond.frame_mask.shape:
        raise InvalidInputError(
            f"motion {tuple(x0.shape)} does not match the condition's frame_mask {tuple(cond.frame_mask.shape)}")
    if t is None:
        t = schedule.sample_timesteps(b, generator, device)
    if noise is None:
        noise = torch.randn(x0.shape, generator=generator, device=device, dtype=x0.dtype)
    drop = torch.rand(b, generator=generator, device=device) < model.config.cond_drop_prob
    cond = cond.with_drop(cond.drop | drop)
    x_t = schedule.q_sample(x0, t, noise)
    # The teacher replays the student's text-mask draws; the state is copied only when there is one.
    mask_state = generator.get_state() if generator is not None and teacher is not None else None
    pred = model(x_t, t, cond, generator=generator)
    teacher_pred = None
    if teacher is not None:
        teacher_pred = _teacher_prediction(teacher, x_t, t, cond, mask_state, training=model.training)
    return motion_loss_terms(pred, x0, cond.frame_mask, weights, stats, t, teacher_pred)


def _teacher_prediction(teacher: AmdDenoiser, x_t: torch.Tensor, t: torch.Tensor, cond: DenoiserCondition,
                        mask_state: torch.Tensor | None, training: bool) -> torch.Tensor:
    """The teacher's x0 estimate of the rows the student saw: the same text mask, no dropout."""
    replay = None
    if mask_state is not None:
        replay = torch.Generator(device=x_t.device)
        replay.set_state(mask_state)
    # Only the top module in train mode: it draws the random text mask from `replay` as the
    # student did, while every layer below (dropout, attention dropout) stays in eval mode.
    teacher.eval()
    teacher.training = training
    try:
        with torch.no_grad():
            return teacher(x_t, t, cond, generator=replay)
    finally:
        teacher.eval()
