"""Loading audio files (WAV, FLAC, OGG and MP3 through soundfile; what it cannot open through librosa)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.errors import FileFormatError

SUPPORTED_SUFFIXES = (".wav", ".flac", ".ogg", ".mp3")
SILENCE_RMS = 1e-4  # below this the whole track is treated as silent


@dataclass(frozen=True)
class Audio:
    """Mono samples in [-1, 1] at `sample_rate` Hz."""

    samples: np.ndarray
    sample_rate: int
    source: str = ""

    @property
    def seconds(self) -> float:
        return len(self.samples) / self.sample_rate

    def excerpt(self, start_seconds: float = 0.0, seconds: float | None = None) -> "Audio":
        first = max(0, int(round(start_seconds * self.sample_rate)))
        last = len(self.samples) if seconds is None else first + int(round(seconds * self.sample_rate))
        if first >= len(self.samples):
            raise FileFormatError(
                self.source or "audio",
                f"the excerpt starts at {start_seconds:.2f} s but the track is only {self.seconds:.2f} s long",
            )
        return Audio(self.samples[first:last], self.sample_rate, self.source)


def load_audio(path: str | Path, sample_rate: int | None = None, start: float = 0.0,
               seconds: float | None = None) -> Audio:
    """Read an audio file as mono, resampled to `sample_rate` when given.

    `start` and `seconds` read only that excerpt (decoding a whole song to keep 20 s of it
    costs more than the dance's music analysis).

    Raises FileFormatError when the file is missing, unreadable, empty or silent.
    """
    path = Path(path)
    if not path.is_file():
        raise FileFormatError(path, "no such audio file")
    if path.suffix.lower() not in SUPPORTED_SUFFIXES:
        raise FileFormatError(
            path, f"unsupported audio type {path.suffix!r}; use one of {', '.join(SUPPORTED_SUFFIXES)}"
        )
    if start < 0:
        raise FileFormatError(path, f"the excerpt must start at 0 s or later, got {start:g} s")
    if seconds is not None and seconds <= 0:
        raise FileFormatError(path, f"the excerpt must last more than 0 s, got {seconds:g} s")
    try:
        samples, rate = _read(path, float(start), seconds)
    except FileFormatError:
        raise
    except Exception as error:  # soundfile and audioread raise many unrelated types
        raise FileFormatError(path, f"cannot decode the audio ({type(error).__name__}: {error})") from None
    if sample_rate is not None and rate != sample_rate:
        import librosa

        samples, rate = librosa.resample(samples, orig_sr=rate, target_sr=sample_rate, res_type="soxr_hq"), sample_rate
    if samples.size == 0:
        raise FileFormatError(path, "the file holds no audio samples")
    if not np.isfinite(samples).all():
        raise FileFormatError(path, "the audio holds NaN or infinite samples")
    if float(np.sqrt(np.mean(samples.astype(np.float64) ** 2))) < SILENCE_RMS:
        raise FileFormatError(path, "the track is silent: there is no music to follow")
    return Audio(samples.astype(np.float32), int(rate), str(path))


def _read(path: Path, start: float, seconds: float | None) -> tuple[np.ndarray, int]:
    """The excerpt's mono float32 samples and their rate, as librosa.load(sr=None) reads them.

    soundfile (libsndfile) decodes WAV, FLAC, OGG and, from libsndfile 1.1 on, MP3 by itself:
    librosa, seconds of imports, is only the way for what it cannot open.
    """
    import soundfile

    try:
        file = soundfile.SoundFile(str(path))
    except soundfile.SoundFileError:
        import librosa

        samples, rate = librosa.load(str(path), sr=None, mono=True, offset=start, duration=seconds)
        if samples.size == 0 and start > 0:
            _refuse_start(path, start, librosa.get_duration(path=str(path)))
        return samples, int(rate)
    with file:
        rate = file.samplerate
        first = int(start * rate)
        if start > 0 and first >= file.frames:
            _refuse_start(path, start, file.frames / rate)
        if first:
            file.seek(first)
        samples = file.read(frames=int(seconds * rate) if seconds is not None else -1, dtype="float32",
                            always_2d=False).T
    if samples.ndim > 1:  # channels first, averaged as librosa's to_mono does
        samples = np.mean(samples, axis=tuple(range(samples.ndim - 1)))
    return samples, int(rate)


def _refuse_start(path: Path, start: float, length: float) -> None:
    raise FileFormatError(path, f"the excerpt starts at {start:.2f} s but the track is only {length:.2f} s long")
