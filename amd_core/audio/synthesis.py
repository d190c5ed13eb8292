"""Music made to fit a motion: its beats fall on the motion's kinematic beats.

There is no paired music-dance data among the project's sources, so training pairs are built
the other way round: take real rhythmic motion (dances, walks, runs, waves), find its
kinematic beats (local minima of joint speed), and synthesise a track whose beats land on
them. Tempo follows the motion (its drift included), while timbre, meter (3/4, 4/4, 6/8
accents), key and chord progression vary with a seed, so a model learns to follow beats rather
than one sound. A track is built like a small mix, so what is learnt carries over to recorded
songs: kick on the beats, snare or clap on the backbeats, off-beat hats, bass and chords on the
bars, a melody on the beats and half-beats, a voice-like band of formant noise, hits a few
milliseconds off the grid, then a room's reverb and a compressor that squashes the peaks as a
mastered mix does. Any layer may be left out or quiet, so some tracks are sparse and some dense.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import maximum_filter1d
from scipy.signal import fftconvolve, lfilter

from amd_core.audio.beats import motion_beats
from amd_core.audio.loading import Audio
from amd_core.errors import InvalidInputError

WAVEFORMS = ("sine", "triangle", "saw", "square")
METERS = (3, 4, 6)
MAJOR_PROGRESSIONS = ((0, 5, 7, 0), (0, 9, 5, 7), (0, 7, 9, 5), (0, 4, 5, 7))
PENTATONIC = (0, 2, 4, 7, 9, 12, 14, 16)
VOWEL_FORMANTS = ((730, 1090), (270, 2290), (300, 870), (530, 1840), (570, 840))  # a, i, u, e, o (Hz)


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
    snare_level: float = 0.0
    melody_level: float = 0.0
    melody_waveform: str = "sine"
    voice_level: float = 0.0
    timing_jitter: float = 0.0   # seconds (standard deviation) a hit lands off the grid
    reverb_seconds: float = 0.0  # the room's decay time (RT60); 0: dry
    reverb_mix: float = 0.0
    compression: float = 1.0     # ratio of the compressor; 1: none

    @classmethod
    def random(cls, rng: np.random.Generator) -> "SynthesisStyle":
        def sometimes(probability: float, low: float, high: float) -> float:
            return float(rng.uniform(low, high)) if rng.random() < probability else 0.0

        return cls(
            meter=int(rng.choice(METERS)),
            waveform=str(rng.choice(WAVEFORMS)),
            key_hz=float(110.0 * 2 ** (rng.integers(0, 12) / 12)),
            progression=tuple(MAJOR_PROGRESSIONS[rng.integers(len(MAJOR_PROGRESSIONS))]),
            kick_pitch_hz=float(rng.uniform(45, 75)),
            hat_level=float(rng.uniform(0.05, 0.25)),
            chord_level=float(rng.uniform(0.05, 0.2)),
            snare_level=sometimes(0.7, 0.1, 0.4),
            melody_level=sometimes(0.6, 0.05, 0.2),
            melody_waveform=str(rng.choice(WAVEFORMS)),
            voice_level=sometimes(0.4, 0.03, 0.15),
            timing_jitter=float(rng.uniform(0.0, 0.012)),
            reverb_seconds=sometimes(0.7, 0.3, 1.6),
            reverb_mix=float(rng.uniform(0.1, 0.35)),
            compression=float(rng.choice([1.0, 2.0, 4.0, 8.0])),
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
            last = filled[-1]  # (read once: the list grows while the gap is filled)
            filled.extend(last + gap * (k + 1) / (extra + 1) for k in range(extra))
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
        hit = time + rng.normal(0.0, style.timing_jitter) if style.timing_jitter > 0 else time
        accent = 1.0 if index % style.meter == 0 else 0.6
        _add(track, _kick(style.kick_pitch_hz, sample_rate) * accent, max(hit, 0.0), sample_rate)
        following = beats[index + 1] if index + 1 < len(beats) else None
        if following is not None:  # off-beat hat halfway to the next beat
            _add(track, _hat(rng, sample_rate) * style.hat_level, (time + following) / 2, sample_rate)
        if style.snare_level > 0 and index % style.meter == style.meter // 2:  # the backbeat
            _add(track, _snare(rng, sample_rate) * style.snare_level, max(hit, 0.0), sample_rate)
        if style.melody_level > 0:
            _melody_notes(track, style, rng, time, following, sample_rate)
        if index % style.meter == 0:
            bar = index // style.meter
            root = style.progression[bar % len(style.progression)]
            until = beats[min(index + style.meter, len(beats) - 1)] if index + 1 < len(beats) else seconds
            duration = max(0.1, min(until, seconds) - time)
            _add(track, _chord(style, root, duration, sample_rate) * style.chord_level, time, sample_rate)
            _add(track, _bass(style, root, duration, sample_rate) * 0.25, time, sample_rate)
            if style.voice_level > 0:
                _add(track, _voice(rng, duration, sample_rate) * style.voice_level, time, sample_rate)
    track = _mastered(track, style, rng, sample_rate)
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


def _snare(rng: np.random.Generator, rate: int) -> np.ndarray:
    t = np.arange(int(0.2 * rate)) / rate
    body = np.sin(2 * np.pi * 190 * t) * np.exp(-t * 30)
    rattle = lfilter([1.0, -0.8], [1.0], rng.normal(0, 1, len(t))) * np.exp(-t * 22)
    return 0.5 * body + 0.5 * rattle


def _melody_notes(track: np.ndarray, style: SynthesisStyle, rng: np.random.Generator,
                  time: float, following: float | None, rate: int) -> None:
    """A note on the beat and, now and then, one on the half-beat, from the key's pentatonic scale."""
    gap = (following - time) if following is not None else 0.5
    onsets = [time] + ([time + gap / 2] if rng.random() < 0.4 else [])
    for onset in onsets:
        if rng.random() < 0.25:  # a rest
            continue
        pitch = style.key_hz * 4 * 2 ** (int(rng.choice(PENTATONIC)) / 12)
        length = max(0.08, gap / len(onsets)) * float(rng.uniform(0.6, 1.0))
        t = np.arange(int(length * rate)) / rate
        vibrato = 1 + 0.004 * np.sin(2 * np.pi * 5.5 * t)
        phase_time = np.cumsum(vibrato) / rate
        envelope = np.minimum(1.0, t / 0.015) * np.minimum(1.0, (length - t) / 0.03).clip(0) * np.exp(-t * 2)
        _add(track, _wave(style.melody_waveform, pitch, phase_time) * envelope * style.melody_level, onset, rate)


def _voice(rng: np.random.Generator, duration: float, rate: int) -> np.ndarray:
    """A sung-vowel-like band: a buzzing source through two formant resonances, a new vowel per bar."""
    t = np.arange(int(duration * rate)) / rate
    pitch = float(rng.uniform(140, 320))
    source = np.sign(np.sin(2 * np.pi * pitch * t * (1 + 0.01 * np.sin(2 * np.pi * 5 * t))))
    source = 0.7 * source + 0.3 * rng.normal(0, 1, len(t))  # breath
    out = np.zeros_like(t)
    for formant in VOWEL_FORMANTS[int(rng.integers(len(VOWEL_FORMANTS)))]:
        radius = np.exp(-np.pi * 90.0 / rate)
        angle = 2 * np.pi * formant / rate
        out += lfilter([1 - radius], [1.0, -2 * radius * np.cos(angle), radius ** 2], source)
    envelope = np.minimum(1.0, t / 0.08) * np.minimum(1.0, (duration - t) / 0.1).clip(0)
    return out / max(np.abs(out).max(), 1e-9) * envelope


def _mastered(track: np.ndarray, style: SynthesisStyle, rng: np.random.Generator, rate: int) -> np.ndarray:
    """The mix through a room (noise reverb), a compressor and a limiter to a steady level."""
    if style.reverb_seconds > 0:
        t = np.arange(int(style.reverb_seconds * rate)) / rate
        impulse = rng.normal(0, 1, len(t)) * np.exp(-6.9 * t / style.reverb_seconds)  # -60 dB at RT60
        wet = fftconvolve(track, impulse)[: len(track)]
        wet *= np.sqrt(np.mean(track ** 2) / max(np.mean(wet ** 2), 1e-12))
        track = (1 - style.reverb_mix) * track + style.reverb_mix * wet
    peak = np.abs(track).max()
    if peak <= 0:
        return track
    track = track / peak
    if style.compression > 1:
        # A look-ahead compressor: the envelope holds each peak over 10 ms (so a kick's attack
        # is caught, not passed) and releases over 80 ms; above the threshold the level grows
        # 1/ratio as fast.
        held = maximum_filter1d(np.abs(track), size=max(1, int(0.01 * rate)))
        release = np.exp(-1.0 / (0.08 * rate))
        envelope = np.maximum(held, lfilter([1 - release], [1.0, -release], held))
        threshold = 2.0 * np.sqrt(np.mean(track ** 2))
        over = np.maximum(envelope / threshold, 1.0)
        track = track * over ** (1.0 / style.compression - 1.0)
        track = track / max(np.abs(track).max(), 1e-9)
    return (0.8 * np.tanh(1.2 * track) / np.tanh(1.2)).astype(np.float64)
