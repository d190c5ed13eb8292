"""Planted feet stay planted: the root's travel is corrected so a contact foot does not slide.

The model predicts, per frame, its root's travel and which feet touch the floor (the four
contact channels), and it often gets the two out of step: the legs stride at one pace while
the root glides at another, so a foot the model itself calls planted skates over the floor
(55-60% of its contact frames faster than 0.25 m/s, against 13.5% in captured motion).

On the finished segment (after its seam and low-pass) this shifts each frame's root step by
the slip of the stance foot, so the body travels as far as its planted foot pushes it; frames
with no foot down keep their own travel (a jump, a run's flight). Only the root's planar
channels change: the pose, the heading and the contact labels are the model's own. Where the
legs stride slower than the root travels (a run drawn with a walk's steps), taking all the
slip out would turn the prompt into another one: the segment keeps at least `KEEP_PACE` of its
own travel and slides for the rest (all of it by default: the slip comes out only where that
does not shorten the segment's path, and the stance lock holds the feet). Applied at every
denoising step instead, the correction compounds (the next estimate starts from the slowed root)
and a run ends as a walk.
"""

from __future__ import annotations

import numpy as np
from scipy.ndimage import gaussian_filter1d

from amd_core.features import LAYOUT, features_to_joints, root_trajectory
from amd_core.rotations import qrot
from amd_core.skeleton import FOOT_JOINTS

CONTACT_FROM, CONTACT_FULL = 0.3, 0.7  # contact channel value where the correction starts / is full
SLIP_SMOOTHING = 1.5   # frames (Gaussian sigma): contacts switching on and off must not kink the root
STANCE_SPEED = 0.005   # metres per frame (0.1 m/s): how much faster a foot may move and still count as the stance
# The share of its own travel a segment keeps, whatever its feet say. At 0.9 the model's 1.6-1.7
# m/s jogs fell under a run's pace (own tuning timelines: runs 10/18 read as runs, 15/18 at 1.0;
# the adherence benchmark alone 8/12 -> 12/12), for planted and held frames sliding 6.4% -> 7.7% (bench_seams).
KEEP_PACE = 1.0
TRAVEL_SMOOTHING = 10.0  # frames (Gaussian sigma, half a second): a step's sway is not travel
FADE_IN_FRAMES = 10    # the first steps join the previous segment's travel (its seam blend): eased in


def plant_feet(features: np.ndarray, strength: float = 1.0, keep_pace: float = KEEP_PACE) -> np.ndarray:
    """Finished features (F, 263), denormalised, with the planted feet's slip taken out of the root's travel."""
    out = np.array(features, dtype=np.float32, copy=True)
    if strength > 0:
        out[:, :4] = planted_root(out.astype(np.float64), strength, keep_pace)
    return out


def contact_weights(rows: np.ndarray) -> np.ndarray:
    """(F, 4) how surely each foot joint is planted, 0..1, from the contact channels."""
    contacts = rows[:, LAYOUT.foot_contact]
    return np.clip((contacts - CONTACT_FROM) / (CONTACT_FULL - CONTACT_FROM), 0.0, 1.0)


def planted_root(rows: np.ndarray, strength: float = 1.0, keep_pace: float = KEEP_PACE) -> np.ndarray:
    """Root channels (F, 4) of denormalised features (F, 263) with the planted feet's slip removed."""
    frames = len(rows)
    root = rows[:, :4].copy()
    if frames < 3:
        return root
    quat, position = root_trajectory(rows)
    feet = features_to_joints(rows)[:, list(FOOT_JOINTS)]  # (F, 4, 3) on the floor
    slip = np.diff(feet[..., [0, 2]], axis=0)          # (F-1, 4, 2) each foot joint's step into the next frame
    contact = contact_weights(rows)[:-1]                # planted at the step's start, as it is measured
    # Per side (ankle and toe together): a slow walk's swinging foot is often labelled planted
    # too (HumanML3D's labels allow 0.9 m/s), so the side that moves least is taken as the stance.
    side_slip = np.stack([slip[:, :2].mean(axis=1), slip[:, 2:].mean(axis=1)], axis=1)     # (F-1, 2, 2)
    side_contact = np.stack([contact[:, :2].max(axis=1), contact[:, 2:].max(axis=1)], axis=1)  # (F-1, 2)
    speed = np.linalg.norm(side_slip, axis=-1)
    stance = side_contact * np.exp(-(speed - speed.min(axis=1, keepdims=True)) / STANCE_SPEED)
    mean_slip = (stance[..., None] * side_slip).sum(axis=1) / np.maximum(stance.sum(axis=1), 1e-6)[:, None]
    share = side_contact.max(axis=1) * strength         # a half-planted foot corrects half
    share[:FADE_IN_FRAMES] *= np.linspace(0.0, 1.0, FADE_IN_FRAMES + 1)[1:]
    shift = gaussian_filter1d(-share[:, None] * mean_slip, SLIP_SMOOTHING, axis=0, mode="nearest")
    own = np.diff(position[:, [0, 2]], axis=0)
    scale = _pace_keeping_scale(own, shift, keep_pace)
    # Row k's planar velocity, turned by frame k+1's root rotation, is the step into frame k+1.
    step = np.zeros((frames - 1, 3))
    step[:, [0, 2]] = own + scale * shift
    turned = qrot(quat[1:], step)
    root[:-1, 1], root[:-1, 2] = turned[:, 0], turned[:, 2]
    return root


def _travel(steps: np.ndarray) -> float:
    """Metres a root path of planar steps (N, 2) covers, its sway (a step's side-to-side) smoothed out."""
    path = np.concatenate([np.zeros((1, 2)), np.cumsum(steps, axis=0)])
    path = gaussian_filter1d(path, TRAVEL_SMOOTHING, axis=0, mode="nearest")
    return float(np.linalg.norm(np.diff(path, axis=0), axis=-1).sum())


def _pace_keeping_scale(own: np.ndarray, shift: np.ndarray, keep_pace: float) -> float:
    """The share of `shift` (0..1) that keeps at least `keep_pace` of the segment's own travel.

    Where the legs stride slower than the root travels (a run drawn with a walk's steps), taking
    all the slip out would turn the run into that walk: the prompt's pace wins, up to a point.
    """
    wanted = keep_pace * _travel(own)
    if _travel(own + shift) >= wanted:
        return 1.0
    low, high = 0.0, 1.0
    for _ in range(12):
        middle = (low + high) / 2
        low, high = (middle, high) if _travel(own + middle * shift) >= wanted else (low, middle)
    return low
