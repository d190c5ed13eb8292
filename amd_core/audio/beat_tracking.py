"""The music's beats: librosa's beat tracker (Ellis 2007, as `librosa.beat.beat_track` runs it
in librosa 0.11) step for step in numpy.

`librosa.beat` compiles its local-score kernel with numba each time it is imported (librosa
turns numba's cache off for it): about three seconds of a dance's command-line run, for a few
milliseconds of work on a 20 fps onset envelope. The same steps here, in the same floating
point types and order, give the same beats; tests/core/test_beat_tracking.py checks them
against librosa's own on clicks and music.

    tempo, beats = track_beats(onset_envelope, sr, hop_length, tightness=100)
"""

from __future__ import annotations

import math

import numpy as np


def track_beats(envelope: np.ndarray, sr: float, hop_length: int, tightness: float = 100.0,
                start_bpm: float = 120.0, trim: bool = True) -> tuple[float, np.ndarray]:
    """(tempo in bpm, beat frames) of a 1-d onset strength envelope, as librosa's beat_track."""
    import librosa

    envelope = np.asarray(envelope)
    if not envelope.any():
        return 0.0, np.array([], dtype=int)
    bpm = np.atleast_1d(librosa.feature.tempo(onset_envelope=envelope, sr=sr, hop_length=hop_length,
                                              start_bpm=start_bpm))
    frames_per_beat = float(np.round(float(sr) / hop_length * 60.0 / bpm)[0])
    if not frames_per_beat > 0 or not tightness > 0:
        raise ValueError(f"beat tracking needs a positive tempo and tightness, got {bpm[0]} bpm, {tightness}")
    localscore = _local_score(_normalized(envelope), frames_per_beat)
    backlink, cumscore = _dynamic_program(localscore, frames_per_beat, tightness)
    beats = np.zeros(len(envelope), dtype=bool)
    node = _last_beat(cumscore)
    while node >= 0:
        beats[node] = True
        node = backlink[node]
    return float(bpm[0]), np.flatnonzero(_trimmed(localscore, beats, trim))


def _normalized(envelope: np.ndarray) -> np.ndarray:
    """The envelope over its standard deviation, in its own dtype."""
    norm = envelope.std(ddof=1, axis=-1, keepdims=True)
    return envelope / (norm + np.finfo(envelope.dtype).tiny)


def _local_score(onsets: np.ndarray, frames_per_beat: float) -> np.ndarray:
    """librosa's same-size convolution with a Gaussian a beat wide, in float64 as it runs it
    (its kernel's float64 loop is the one a float64 tempo picks), summed in its order."""
    onsets = onsets.astype(np.float64)
    # the C library's exp, as librosa's compiled kernel calls it (numpy's vector exp may round
    # the last bit otherwise)
    window = np.array([math.exp(-0.5 * (offset * 32.0 / frames_per_beat) ** 2)
                       for offset in np.arange(-frames_per_beat, frames_per_beat + 1)])
    count, size = len(onsets), len(window)
    half = size // 2
    frame = np.arange(count)
    low, high = np.maximum(0, frame + half - count + 1), np.minimum(frame + half, size)
    score = np.zeros(count)
    for k in range(size):  # k ascending for every frame, as librosa's inner loop adds them
        rows = frame[(low <= k) & (k < high)]
        score[rows] += window[k] * onsets[rows + half - k]
    return score


def _dynamic_program(localscore: np.ndarray, frames_per_beat: float, tightness: float
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Back-links and cumulative scores: each frame's best previous beat 0.5..2 beats back."""
    nearest, farthest = int(np.round(frames_per_beat / 2)), int(2 * frames_per_beat)
    gaps = np.arange(max(nearest, 1), farthest + 1)  # nearest first: the first best one wins
    tight = float(np.float32(tightness))  # librosa hands it to its kernel as float32
    penalty = np.array([tight * (math.log(gap) - math.log(frames_per_beat)) ** 2 for gap in gaps])
    threshold = 0.01 * localscore.max()
    count = len(localscore)
    backlink = np.full(count, -1, dtype=np.int64)
    cumscore = np.zeros(count)
    first_beat = True
    for i in range(count):
        reach = np.searchsorted(gaps, i, side="right")  # gaps up to i keep the beat at frame >= 0
        best = -1
        cumscore[i] = localscore[i]
        if reach:
            scores = cumscore[i - gaps[:reach]] - penalty[:reach]
            pick = int(np.argmax(scores))
            best = i - int(gaps[pick])
            cumscore[i] = localscore[i] + scores[pick]
        if first_beat and localscore[i] < threshold:
            backlink[i] = -1
        else:
            backlink[i] = best
            first_beat = False
    return backlink, cumscore


def _last_beat(cumscore: np.ndarray) -> int:
    """The last local maximum of the cumulative score above half their median."""
    import librosa

    peaks = librosa.util.localmax(cumscore, axis=-1)
    threshold = 0.5 * np.ma.getdata(np.ma.median(np.ma.masked_array(data=cumscore, mask=~peaks), axis=-1))
    candidates = np.flatnonzero(peaks & (cumscore >= threshold))
    return int(candidates[-1]) if len(candidates) else len(cumscore) - 1


def _trimmed(localscore: np.ndarray, beats: np.ndarray, trim: bool) -> np.ndarray:
    """The beats less the weak frames at both ends (below half the beats' smoothed RMS)."""
    window = np.hanning(5)
    smooth = np.convolve(localscore[beats], window)[len(window) // 2:len(localscore) + len(window) // 2]
    threshold = 0.5 * float(np.mean(smooth**2)) ** 0.5 if trim else 0.0
    weak = localscore <= threshold
    kept = beats.copy()
    lead = int(np.argmin(weak)) if not weak.all() else len(weak)
    kept[:lead] = False
    tail = int(np.argmin(weak[::-1])) if not weak.all() else len(weak)
    kept[len(kept) - tail:] = False
    return kept
