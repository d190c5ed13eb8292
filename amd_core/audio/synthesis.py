"""Music made to fit a motion: its beats fall on the motion's kinematic beats.

There is no paired music-dance data among the project's sources, so training pairs are built
the other way round: take real rhythmic motion (dances, walks, runs, waves), find its
kinematic beats (local minima of joint speed), and synthesise a track whose beats land on
them. Tempo follows the motion, while timbre (drum kit, bass and chord voices), meter (3/4,
4/4, 6/8 accents), key and chord progression vary with a seed, so a model learns to follow
beats rather than one sound.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.audio.beats import motion_beats
from amd_core.audio.loading import Audio
from amd_core.errors import InvalidInputError

WAVEFORMS = ("sine", "triangle", "saw", "square")
METERS = (3, 4, 6)
MAJOR_PROGRESSIONS = ((0, 5, 7, 0), (0, 9, 5, 7), (0, 7, 9, 5), (0, 4, 5, 7))


@dataclass(frozen=True)
class SynthesisStyle:
    """The seeded choices that make one synthesised track sound unlike another."""

    meter: int
    waveform: str
    key_hz: float
    progression: tuple[int, ...]
    kick_pitch_hz: float
    hat_level: float
    chord_level: float

    @classmethod
    def random(cls, rng: np.random.Generator) -> "SynthesisStyle":
        return cls(
            meter=int(rng.choice(METERS)),
            waveform=str(rng.choice(WAVEFORMS)),
            key_hz=float(110.0 * 2 ** (rng.integers(0, 12) / 12)),
            progression=tuple(MAJOR_PROGRESSIONS[rng.integers(len(MAJOR_PROGRESSIONS))]),
            kick_pitch_hz=float(rng.uniform(45, 75)),
            hat_level=float(rng.uniform(0.05, 0.25)),
            chord_level=float(rng.uniform(0.05, 0.2)),
        )


def beat_times_for_motion(joints: np.ndarray, fps: float = 20.0, min_gap_seconds: float = 0.25) -> np.ndarray:
    """Beat times (seconds) at the motion's kinematic beats, gaps filled to a steady pulse.

    Speed minima that crowd closer than `min_gap_seconds` are merged; a gap longer than 1.6
    times the median interval gets beats inserted so the music keeps its pulse through a
    held pose.
    """
    frames = motion_beats(joints)
    if len(frames) < 2:
        raise InvalidInputError("the motion has fewer than two kinematic beats; choose a rhythmic clip")
    times = frames / fps
    merged = [times[0]]
    for time in times[1:]:
        if time - merged[-1] >= min_gap_seconds:
            merged.append(time)
    times = np.asarray(merged)
    if len(times) < 2:
        raise InvalidInputError("the motion's beats are too close together to carry a pulse")
    interval = float(np.median(np.diff(times)))
    filled = [times[0]]
    for time in times[1:]:
        gap = time - filled[-1]
        extra = int(round(gap / interval)) - 1
        if gap > 1.6 * interval and extra > 0:
            filled.extend(filled[-1] + gap * (k + 1) / (extra + 1) for k in range(extra))
        filled.append(time)
    return np.asarray(filled)


def synthesize_music(
    beat_times: np.ndarray,
    seconds: float,
    seed: int,
    sample_rate: int = 22050,
    style: SynthesisStyle | None = None,
) -> Audio:
    """A track of `seconds` with drum hits on `beat_times`, bass and chords following them."""
    rng = np.random.default_rng(seed)
    style = style or SynthesisStyle.random(rng)
    length = int(round(seconds * sample_rate))
    track = np.zeros(length)
    beats = np.asarray(beat_times, dtype=np.float64)
    beats = beats[(beats >= 0) & (beats < seconds)]
    for index, time in enumerate(beats):
        accent = 1.0 if index % style.meter == 0 else 0.6
        _add(track, _kick(style.kick_pitch_hz, sample_rate) * accent, time, sample_rate)
        if index + 1 < len(beats):  # off-beat hat halfway to the next beat
            _add(track, _hat(rng, sample_rate) * style.hat_level, (time + beats[index + 1]) / 2, sample_rate)
        if index % style.meter == 0:
            bar = index // style.meter
            root = style.progression[bar % len(style.progression)]
            until = beats[min(index + style.meter, len(beats) - 1)] if index + 1 < len(beats) else seconds
            duration = max(0.1, min(until, seconds) - time)
            _add(track, _chord(style, root, duration, sample_rate) * style.chord_level, time, sample_rate)
            _add(track, _bass(style, root, duration, sample_rate) * 0.25, time, sample_rate)
    peak = np.abs(track).max()
    if peak > 0:
        track = 0.8 * track / peak
    return Audio(track.astype(np.float32), sample_rate, f"synthesised (seed {seed})")


def _add(track: np.ndarray, sound: np.ndarray, time: float, rate: int) -> None:
    start = int(round(time * rate))
    if start >= len(track):
        return
    end = min(len(track), start + len(sound))
    track[start:end] += sound[: end - start]


def _kick(pitch: float, rate: int) -> np.ndarray:
    t = np.arange(int(0.18 * rate)) / rate
    sweep = pitch * (1 + 3 * np.exp(-t * 40))
    phase = 2 * np.pi * np.cumsum(sweep) / rate
    return np.sin(phase) * np.exp(-t * 18)


def _hat(rng: np.random.Generator, rate: int) -> np.ndarray:
    t = np.arange(int(0.05 * rate)) / rate
    noise = rng.normal(0, 1, len(t))
    noise = np.diff(noise, prepend=0.0)  # crude high-pass: hats are bright
    return noise * np.exp(-t * 90)


def _wave(kind: str, frequency: float, t: np.ndarray) -> np.ndarray:
    phase = (frequency * t) % 1.0
    if kind == "sine":
        return np.sin(2 * np.pi * phase)
    if kind == "triangle":
        return 4 * np.abs(phase - 0.5) - 1
    if kind == "saw":
        return 2 * phase - 1
    return np.where(phase < 0.5, 1.0, -1.0)


def _chord(style: SynthesisStyle, root: int, duration: float, rate: int) -> np.ndarray:
    t = np.arange(int(duration * rate)) / rate
    envelope = np.minimum(1.0, t / 0.02) * np.exp(-t * 1.5)
    tones = [style.key_hz * 2 * 2 ** ((root + step) / 12) for step in (0, 4, 7)]
    return sum(_wave(style.waveform, f, t) for f in tones) / 3 * envelope


def _bass(style: SynthesisStyle, root: int, duration: float, rate: int) -> np.ndarray:
    t = np.arange(int(duration * rate)) / rate
    envelope = np.minimum(1.0, t / 0.01) * np.exp(-t * 3)
    return np.sin(2 * np.pi * style.key_hz / 2 * 2 ** (root / 12) * t) * envelope
