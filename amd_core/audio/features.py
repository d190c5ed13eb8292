"""The paper's 438-d music features, computed at exactly the motion frame rate.

Per frame: MFCC (20), MFCC delta (20), constant-Q chroma (12), tempogram (384), onset
strength (1), onset beats (1): the composition of AIST++/Bailando's features. The audio is
resampled to fps * hop_length Hz so that one hop of the analysis is one motion frame, which
makes frame k of the features describe the same instant as frame k of the motion. The
signal's loudness is normalised first (`amd_core.audio.loudness`), so a mastered mix and a
quiet recording read alike.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from amd_core.audio.beat_tracking import track_beats
from amd_core.audio.loading import Audio
from amd_core.audio.loudness import normalise_loudness

from amd_core.motion_format import MUSIC_DIM as MUSIC_FEATURE_DIM
HOP_LENGTH = 512
TEMPOGRAM_BINS = 384


class MusicFeatureLayout:
    """Where each part of a 438-d music row lives (read-only class attributes)."""

    mfcc = slice(0, 20)
    mfcc_delta = slice(20, 40)
    chroma = slice(40, 52)
    tempogram = slice(52, 436)
    onset_strength = slice(436, 437)
    onset_beats = slice(437, 438)


@dataclass(frozen=True)
class MusicAnalysis:
    features: np.ndarray  # (frames, 438) float32
    beat_frames: np.ndarray  # motion-frame indices of the musical beats
    tempo_bpm: float
    fps: float


def analysis_sample_rate(fps: float) -> int:
    return int(round(fps * HOP_LENGTH))


def music_features(audio: Audio, fps: float = 20.0, frames: int | None = None) -> MusicAnalysis:
    """Features (frames, 438), beats and tempo of `audio` at `fps` frames per second.

    `frames` fixes the length (padding the end by repetition of the last frame or cutting);
    by default it is the audio's duration times fps.
    """
    import librosa

    rate = analysis_sample_rate(fps)
    samples = audio.samples
    if audio.sample_rate != rate:
        samples = librosa.resample(samples, orig_sr=audio.sample_rate, target_sr=rate)
    count = frames if frames is not None else max(1, int(len(samples) / rate * fps))
    samples = normalise_loudness(samples, rate)

    envelope = librosa.onset.onset_strength(y=samples, sr=rate, hop_length=HOP_LENGTH)
    mfcc = librosa.feature.mfcc(y=samples, sr=rate, n_mfcc=20, hop_length=HOP_LENGTH)
    mfcc_delta = librosa.feature.delta(mfcc, width=_delta_width(mfcc.shape[1]))
    chroma = librosa.feature.chroma_cqt(y=samples, sr=rate, hop_length=HOP_LENGTH, n_chroma=12)
    tempogram = librosa.feature.tempogram(
        onset_envelope=envelope, sr=rate, hop_length=HOP_LENGTH, win_length=TEMPOGRAM_BINS
    )
    onsets = librosa.onset.onset_detect(onset_envelope=envelope, sr=rate, hop_length=HOP_LENGTH)
    # librosa's beat tracker, without the seconds librosa.beat spends compiling it
    tempo, beats = track_beats(envelope, rate, HOP_LENGTH, tightness=100)
    onset_track = np.zeros_like(envelope)
    onset_track[onsets[onsets < len(onset_track)]] = 1.0

    columns = [mfcc.T, mfcc_delta.T, chroma.T, tempogram.T, envelope[:, None], onset_track[:, None]]
    length = min(len(c) for c in columns)
    features = np.concatenate([c[:length] for c in columns], axis=1).astype(np.float32)
    features = _fit_length(features, count)
    beats = np.asarray(beats, dtype=np.int64)
    return MusicAnalysis(features, beats[beats < count], float(np.atleast_1d(tempo)[0]), fps)


def _delta_width(frames: int) -> int:
    # librosa's delta needs an odd width no larger than the signal; 9 is its default.
    width = min(9, frames if frames % 2 else frames - 1)
    return max(3, width)


def _fit_length(features: np.ndarray, frames: int) -> np.ndarray:
    if len(features) >= frames:
        return features[:frames]
    pad = np.repeat(features[-1:], frames - len(features), axis=0)
    return np.concatenate([features, pad], axis=0)
