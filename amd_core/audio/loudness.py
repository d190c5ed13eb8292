"""Loudness normalisation: a quiet home recording and a mastered mix reach the features alike.

The MFCCs' first coefficient and the onset strength follow the signal's level, so a model
trained on tracks at one level reads a song mastered 10 dB louder as something else. Before
analysis every signal is scaled so its loud passages (the 400 ms windows above a gate 30 dB
under the loudest) have the same mean power, a gated RMS in the manner of EBU R128's
integrated loudness (without its K-weighting: the features see the whole band).
"""

from __future__ import annotations

import numpy as np

TARGET_RMS_DB = -18.0   # dBFS of the gated RMS every signal is brought to
WINDOW_SECONDS = 0.4    # the short-term window of R128
GATE_DB = 30.0          # windows this far under the loudest one are silence, not level
MAX_GAIN_DB = 40.0      # a near-silent file is not blown up into noise


def gated_rms_db(samples: np.ndarray, sample_rate: int) -> float:
    """Gated RMS (dBFS) of mono `samples`; -inf for silence."""
    samples = np.asarray(samples, dtype=np.float64)
    window = max(1, int(WINDOW_SECONDS * sample_rate))
    count = len(samples) // window
    if count == 0:
        power = np.array([np.mean(samples ** 2)]) if len(samples) else np.array([0.0])
    else:
        power = np.mean(samples[: count * window].reshape(count, window) ** 2, axis=1)
    loudest = power.max()
    if loudest <= 0:
        return float("-inf")
    loud = power[power >= loudest * 10 ** (-GATE_DB / 10)]
    return float(10 * np.log10(loud.mean()))


def normalise_loudness(samples: np.ndarray, sample_rate: int) -> np.ndarray:
    """`samples` scaled to TARGET_RMS_DB gated RMS (float32); silence is returned as it is."""
    level = gated_rms_db(samples, sample_rate)
    if not np.isfinite(level):
        return np.asarray(samples, dtype=np.float32)
    gain_db = min(TARGET_RMS_DB - level, MAX_GAIN_DB)
    return (np.asarray(samples, dtype=np.float64) * 10 ** (gain_db / 20)).astype(np.float32)
