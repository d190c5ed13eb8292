"""The song's excerpt under an exported motion, as a WAV file beside it.

    write_song_excerpt("take.wav", song_audio, start_seconds=12.5, seconds=20.0)

Frame 0 of the exported motion is second 0 of the WAV, and both last as long, so a DCC that
imports the BVH/GLB and the WAV at frame 0 plays them in sync. Where the excerpt reaches before
the song starts (the song placed later on the timeline) or past its end, the WAV holds
silence there. Written as 16-bit PCM at the song's own sample rate with the standard
library's `wave` module.
"""

from __future__ import annotations

import wave
from pathlib import Path

import numpy as np

from amd_core.audio.loading import Audio
from amd_core.errors import InvalidInputError


def song_excerpt(audio: Audio, start_seconds: float, seconds: float) -> np.ndarray:
    """Samples of `audio` from `start_seconds` for `seconds`, silence outside the song."""
    if not seconds > 0:
        raise InvalidInputError(f"an excerpt needs a positive length in seconds, got {seconds}")
    rate = audio.sample_rate
    first = int(round(start_seconds * rate))
    count = int(round(seconds * rate))
    out = np.zeros(count, dtype=np.float32)
    source_first, source_last = max(first, 0), min(first + count, len(audio.samples))
    if source_last > source_first:
        out[source_first - first:source_last - first] = audio.samples[source_first:source_last]
    return out


def write_song_excerpt(path: str | Path, audio: Audio, start_seconds: float, seconds: float) -> Path:
    """Write the excerpt (see `song_excerpt`) to `path` as a mono 16-bit WAV; returns the path."""
    path = Path(path)
    samples = np.clip(song_excerpt(audio, start_seconds, seconds), -1.0, 1.0)
    pcm = np.round(samples * 32767).astype("<i2")
    with wave.open(str(path), "wb") as handle:
        handle.setnchannels(1)
        handle.setsampwidth(2)
        handle.setframerate(int(audio.sample_rate))
        handle.writeframes(pcm.tobytes())
    return path
