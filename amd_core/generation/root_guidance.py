"""Guiding a segment's root toward its mark or along its path (`amd_core.stage`) while denoising.

At every sampling step the root path of the current estimate x0 is integrated from its 263-d
root channels, after everything that came before it in the timeline, and re-planned:

* **mark**: the offset between where the estimate ends and the mark is spread over the
  segment along a smoothstep, so the model's own path shape and speed profile are kept and
  bent toward the mark; the body turns with its direction of travel (as much as it is
  travelling), and a facing asked for at the end is eased in over the segment's second half;
* **path**: the root follows the smooth floor curve at the model's own pace (the share of its
  own travelled distance gives the share of the path), and faces along it.

The re-planned root is written back into the root channels (angular velocity, planar velocity
in the root's frame), so the network's next step re-draws the body around it and the last
estimate ends on the mark. Nothing changes over the first `FADE_IN_FRAMES`, so the seam with
the previous segment is left alone.

How far a segment may be pulled follows the prompt's own pace: the first `pace_steps`
estimates are left unguided, and the last of them says how fast the prompt travels by itself,
and the guidance may ask at most `PACE_MARGIN` times that (at most `MAX_SPEED`), or, for a
prompt that stands (under `STANDING_PACE`), `STANDING_SPEED`. A wave pulled 4 m would slide its planted feet across the floor; a walk may
stride out. A mark farther than that is replaced by the reachable point on the way to it,
and the result says so.

The legs in an estimate were drawn for the model's own travel; each estimate's planted feet are
therefore held where they landed on the re-planned root (`stance_lock`), so the strides follow
the new pace instead of sliding by the difference.
"""

from __future__ import annotations

import math

import numpy as np
import torch
from scipy.ndimage import gaussian_filter1d

from amd_core.easing import smoothstep
from amd_core.errors import InvalidInputError
from amd_core.features import LAYOUT, root_trajectory
from amd_core.generation.stance_lock import lock_segment_feet
from amd_core.normalizer import Normalizer
from amd_core.rotations import qrot, yaw_quaternion
from amd_core.stage import Mark

from amd_core.motion_format import FPS
MAX_SPEED = 3.0          # m/s, a brisk run: farther marks are clipped to what this reaches
PACE_MARGIN = 2.0        # times the prompt's own pace the guidance may ask for
PACE_SMOOTHING = 6.0     # frames (Gaussian sigma) the first estimate's path is smoothed over
STANDING_PACE = 0.35     # m/s below which a prompt's own motion is standing, not travelling
STANDING_SPEED = 0.12    # m/s a standing prompt may drift (a step or two over a segment)
FADE_IN_FRAMES = 10      # frames at the start of a segment the guidance never moves
TRAVELLING = 0.02        # metres per frame (0.4 m/s) from which the body fully turns with its path
TURN_SMOOTHING = 3.0     # frames (Gaussian sigma) over which heading changes are smoothed
# The root eases from its own way onto a drawn path over PATH_BLEND_FRAMES from PATH_BLEND_START:
# a path leaving in another direction turns the body, and a turn inside the seam's half second
# reads as a jolt (20 frames from frame 5 put the seams' peak jerk at 1.4x the unguided ones).
PATH_BLEND_FRAMES = 30
PATH_BLEND_START = FADE_IN_FRAMES
# Every estimate's planted feet are held still on the guided root (`stance_lock`): the legs drawn
# for the model's own travel would otherwise slide by the difference (walks toward marks: 65% of
# contact frames sliding against 43% unguided; held in every estimate 28%, and once more on the
# finished segment 18%: own tuning prompts and marks, not the benchmark's).
STANCE_LOCK = 1.0
# A guided root turns and stretches more than the model's own, so its feet may be held farther
# off the drawn ones than an unguided segment's (`stance_lock.MAX_HOLD`): own tuning paths' first
# 20 frames 19% of planted frames sliding at 0.2 m, 9% at 0.35 m (unguided 10%).
GUIDED_MAX_HOLD = 0.35


def _padded(root_rows: np.ndarray) -> np.ndarray:
    """Root channels (..., 4) widened to 263-d rows, for root_trajectory."""
    return np.concatenate([root_rows, np.zeros(root_rows.shape[:-1] + (259,))], axis=-1)


def _wrap(angle):
    return np.arctan2(np.sin(angle), np.cos(angle))


def _direction(step: np.ndarray) -> np.ndarray:
    """Heading angle of planar steps (..., 2) = (dx, dz): 0 along +Z, growing toward +X."""
    return np.arctan2(step[..., 0], step[..., 1])


class RootGuidance:
    """Re-plans the root channels of x0 estimates (normalised, (1, F, 263)) toward a mark or along a path."""

    def __init__(self, before: np.ndarray, normalizer: Normalizer, frames: int,
                 mark: Mark | None = None, path: np.ndarray | None = None, pace_steps: int = 1):
        if mark is None and path is None:
            raise InvalidInputError("root guidance needs a mark or a path")
        if frames <= FADE_IN_FRAMES + 2:
            raise InvalidInputError(f"a guided segment needs more than {FADE_IN_FRAMES + 2} frames, got {frames}")
        self.before = np.asarray(before, dtype=np.float64).reshape(-1, 4)
        self.mean = np.asarray(normalizer.mean[:4], dtype=np.float64)
        self.std = np.asarray(normalizer.std[:4], dtype=np.float64)
        self.normalizer = normalizer
        self.frames = frames
        self.mark = mark
        self.start = self._start()
        self.path = None if path is None else self._path_from_start(np.asarray(path, dtype=np.float64))
        self.end = self.path[-1] if self.path is not None else np.array([mark.x, mark.z], dtype=np.float64)
        self.full_path = self.path
        self.own_speed: float | None = None
        # The estimates from the noisiest steps blur the root into jitter and overstate the
        # speed 2-4x; by a tenth of the steps it is within ~1.5x of the finished motion's.
        self.pace_steps = max(int(pace_steps), 1)
        self.calls = 0
        self.speed_limit = MAX_SPEED
        self.goal, self.reachable = self._reachable(self.end)

    # -- the segment's place on the floor ----------------------------------------------------

    def _start(self) -> np.ndarray:
        """Where the segment's first frame stands (x, z)."""
        if len(self.before) == 0:
            return np.zeros(2)
        _, position = root_trajectory(_padded(np.concatenate([self.before, np.zeros((1, 4))])))
        return position[-1, [0, 2]]

    def _path_from_start(self, path: np.ndarray) -> np.ndarray:
        # A path drawn from somewhere else is joined from where the dancer stands.
        if np.linalg.norm(path[0] - self.start) > 0.05:
            path = np.concatenate([self.start[None], path])
        lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=-1))])
        return np.stack([np.interp(np.linspace(0, lengths[-1], 200), lengths, path[:, i]) for i in range(2)], -1)

    def _reachable(self, end: np.ndarray) -> tuple[np.ndarray, bool]:
        reach = self.speed_limit * (self.frames - FADE_IN_FRAMES) / FPS
        if self.path is not None:
            length = float(np.linalg.norm(np.diff(self.path, axis=0), axis=-1).sum())
            if length > reach:  # only the part of the path the segment can cover
                keep = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.path, axis=0), axis=-1))]) <= reach
                self.path = self.path[keep]
                return self.path[-1], False
            return end, True
        offset = end - self.start
        distance = float(np.linalg.norm(offset))
        if distance <= reach:
            return end, True
        return self.start + offset * (reach / distance), False

    def trajectory(self, root: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Planar positions (F, 2) and headings (F,) of root channels (F, 4) (denormalised) after `before`."""
        rows = np.concatenate([self.before, root])
        _, position = root_trajectory(_padded(rows))
        angle = np.cumsum(np.concatenate([[0.0], rows[:-1, 0]]))
        return position[-len(root):][:, [0, 2]], -2.0 * angle[-len(root):]

    # -- re-planning ------------------------------------------------------------------------------

    def replan(self, root: np.ndarray) -> np.ndarray:
        """Root channels (F, 4), denormalised, re-planned toward the target."""
        frames = len(root)
        position, heading = self.trajectory(root)
        k = np.arange(frames)
        fade = np.clip((k - FADE_IN_FRAMES) / max(frames - 1 - FADE_IN_FRAMES, 1), 0.0, 1.0)
        if self.path is not None:
            planned = self._along_path(position)
        else:
            planned = position + smoothstep(fade)[:, None] * (self.goal - position[-1])
        # Turn the body with its change of travel direction, as far as it is travelling.
        steps, new_steps = np.diff(position, axis=0), np.diff(planned, axis=0)
        turn = np.zeros(frames)
        moving = np.clip(np.linalg.norm(new_steps, axis=-1) / TRAVELLING, 0.0, 1.0)
        still = np.linalg.norm(steps, axis=-1) < 1e-4  # the model stood still: turn toward the new way
        own = np.where(still, heading[1:], _direction(steps))
        turn[1:] = moving * _wrap(_direction(new_steps) - own)
        turn = gaussian_filter1d(np.unwrap(turn), TURN_SMOOTHING, mode="nearest")
        turn *= smoothstep((k - FADE_IN_FRAMES // 2) / FADE_IN_FRAMES)
        new_heading = heading + turn
        if self.mark is not None and self.mark.facing is not None:
            late = smoothstep((k - frames / 2) / (frames / 2 - 1))
            new_heading = new_heading + late * _wrap(self.mark.facing - new_heading[-1])
        return self._channels(root, planned, new_heading)

    def _along_path(self, position: np.ndarray) -> np.ndarray:
        travelled = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(position, axis=0), axis=-1))])
        share = travelled / travelled[-1] if travelled[-1] > 0.05 else np.linspace(0.0, 1.0, len(position))
        lengths = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(self.path, axis=0), axis=-1))])
        wanted = share * lengths[-1]
        on_path = np.stack([np.interp(wanted, lengths, self.path[:, i]) for i in range(2)], -1)
        # Eased onto the path (zero slope at both ends of the blend): a linear ramp would kink
        # the root's velocity where it starts and ends, a jerk at the seam.
        k = np.arange(len(position))
        blend = smoothstep((k - PATH_BLEND_START) / PATH_BLEND_FRAMES)[:, None]
        return position * (1 - blend) + on_path * blend

    @staticmethod
    def _channels(root: np.ndarray, planned: np.ndarray, heading: np.ndarray) -> np.ndarray:
        """Root channels whose integration gives `planned` positions and `heading` (frames 1.. of the segment)."""
        out = root.copy()
        out[:-1, 0] = -(heading[1:] - heading[:-1]) / 2.0
        step = np.zeros((len(planned) - 1, 3))
        step[:, [0, 2]] = np.diff(planned, axis=0)
        # Row k's planar velocity, turned by frame k+1's root rotation, is the step into frame k+1.
        local = qrot(yaw_quaternion(-heading[1:]), step)
        out[:-1, 1], out[:-1, 2] = local[:, 0], local[:, 2]
        return out

    # -- the sampler's hooks ----------------------------------------------------------------------

    def learn_pace(self, root: np.ndarray) -> None:
        """Sets the speed limit from the unguided estimate's root channels (F, 4), denormalised."""
        position, _ = self.trajectory(root)
        # An estimate from pure noise jitters frame to frame: its raw path length would count
        # the jitter as travel, so the path is smoothed over a step's time first.
        position = gaussian_filter1d(position, PACE_SMOOTHING, axis=0, mode="nearest")
        travelled = float(np.linalg.norm(np.diff(position, axis=0), axis=-1).sum())
        self.own_speed = travelled * FPS / max(len(root) - 1, 1)
        if self.own_speed < STANDING_PACE:  # a gesture, a bow: it may shift a step, not travel
            self.speed_limit = STANDING_SPEED
        else:
            self.speed_limit = float(np.clip(PACE_MARGIN * self.own_speed, STANDING_SPEED, MAX_SPEED))
        self.path = self.full_path
        self.goal, self.reachable = self._reachable(self.end)

    def correct(self, x0: torch.Tensor) -> torch.Tensor:
        """x0 (1, F, 263) normalised, with its root channels re-planned."""
        root = x0[0, :, :4].double().cpu().numpy() * self.std + self.mean
        self.calls += 1
        if self.calls <= self.pace_steps:  # the model's own estimates, unguided, say its pace
            self.learn_pace(root)
            if self.calls < self.pace_steps:
                return x0
        corrected = x0.clone()
        planned = self.replan(root)
        corrected[0, :, :4] = torch.from_numpy((planned - self.mean) / self.std).to(x0)
        if STANCE_LOCK > 0:
            corrected[0] = self._feet_held(corrected[0], planned)
        return corrected

    def _feet_held(self, estimate: torch.Tensor, planned: np.ndarray) -> torch.Tensor:
        """One normalised estimate (F, 263) with its planted feet held still on the planned root."""
        rows = self.normalizer.denormalize(estimate.double().cpu().numpy())
        rows[:, :4] = planned
        locked = self.normalizer.normalize(lock_segment_feet(rows, STANCE_LOCK, GUIDED_MAX_HOLD))
        held = estimate.clone()
        held[:, LAYOUT.ric] = torch.from_numpy(locked[:, LAYOUT.ric]).to(estimate)
        return held

    def finish(self, features: np.ndarray) -> np.ndarray:
        """The final features (F, 263), denormalised, re-planned once more (after the seam blend)
        and with their planted feet held on the re-planned root."""
        out = np.array(features, dtype=np.float64, copy=True)
        out[:, :4] = self.replan(out[:, :4])
        if STANCE_LOCK > 0:
            return lock_segment_feet(out, STANCE_LOCK, GUIDED_MAX_HOLD)
        return out.astype(np.float32)

    def report(self, features: np.ndarray) -> dict:
        """How close the motion came: end-point error (m), facing error (degrees), path deviation (m)."""
        position, heading = self.trajectory(np.asarray(features[:, :4], dtype=np.float64))
        result: dict = {"reachable": self.reachable}
        target = self.path[-1] if self.path is not None else np.array([self.mark.x, self.mark.z])
        result["end_error"] = float(np.linalg.norm(position[-1] - target))
        if self.mark is not None and self.mark.facing is not None:
            result["facing_error_degrees"] = float(abs(math.degrees(_wrap(heading[-1] - self.mark.facing))))
        if self.path is not None:
            distance = np.linalg.norm(position[:, None, :] - self.path[None, :, :], axis=-1).min(axis=1)
            result["path_deviation"] = float(distance.mean())
        if self.own_speed is not None:
            result["own_speed"] = self.own_speed
        if not self.reachable:
            if self.path is not None:
                away = f"the path is {self._length(self.full_path):.1f} m long"
            else:
                away = f"the mark is {np.linalg.norm(target - self.start):.1f} m away"
            if self.speed_limit < MAX_SPEED:
                pace = (f"this prompt travels about {self.own_speed:.1f} m/s by itself, and pulled faster than "
                        f"{self.speed_limit:.1f} m/s its feet would slide; ")
                advice = "write a travelling prompt (a walk, a run), lengthen the segment or move the mark"
            else:
                pace = ""
                advice = "lengthen the segment or move the mark"
            result["message"] = (f"{away}, farther than {self.speed_limit:.1f} m/s reaches in {self.frames / FPS:.1f} s: "
                                 f"{pace}the segment goes as far as it can toward it; {advice}")
        return result

    @staticmethod
    def _length(path: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(path, axis=0), axis=-1).sum())
