"""The music analysis without librosa's slow paths: the same beats as librosa's tracker, the same
samples as librosa's loader, and the analysis in a child process giving the same features.
Behaviour only: the seconds saved are measured by timing `amd generate --music` (README)."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import soundfile

from amd_core.audio.background import music_features_in_background
from amd_core.audio.beat_tracking import track_beats
from amd_core.audio.features import HOP_LENGTH, analysis_sample_rate, music_features
from amd_core.audio.loading import Audio, load_audio
from amd_core.audio.synthesis import synthesize_music
from amd_core.errors import FileFormatError

RATE = analysis_sample_rate(20.0)


def onset_envelope(samples: np.ndarray, rate: int) -> np.ndarray:
    import librosa

    samples = librosa.resample(samples.astype(np.float32), orig_sr=rate, target_sr=RATE)
    return librosa.onset.onset_strength(y=samples, sr=RATE, hop_length=HOP_LENGTH)


# tempi whose beats span an odd (7, 11, 9 frames) and an even (10) number of 20 fps frames
@pytest.mark.parametrize("bpm", [87, 109, 120, 133, 171])
def test_the_beats_are_librosas_to_the_frame(bpm):
    import librosa

    music = synthesize_music(list(np.arange(0.4, 20.0, 60.0 / bpm)), 20.0, seed=bpm)
    envelope = onset_envelope(music.samples, music.sample_rate)
    tempo, beats = librosa.beat.beat_track(onset_envelope=envelope, sr=RATE, hop_length=HOP_LENGTH, tightness=100)
    found_tempo, found = track_beats(envelope, RATE, HOP_LENGTH, tightness=100)
    assert found_tempo == float(tempo[0]) and len(found) > 10
    assert np.array_equal(found, beats)


def test_beats_of_an_irregular_envelope_and_of_silence_are_librosas():
    import librosa

    envelope = np.random.default_rng(3).random(700).astype(np.float32)
    tempo, beats = librosa.beat.beat_track(onset_envelope=envelope, sr=RATE, hop_length=HOP_LENGTH, tightness=100)
    found_tempo, found = track_beats(envelope, RATE, HOP_LENGTH)
    assert found_tempo == float(tempo[0]) and np.array_equal(found, beats)
    assert track_beats(np.zeros(200, np.float32), RATE, HOP_LENGTH)[1].size == 0


def test_the_music_analysis_never_imports_librosas_beat_tracker(tmp_path):
    # librosa.beat compiles its kernel at import: seconds of a dance from the command line
    path = tmp_path / "song.wav"
    music = synthesize_music([0.5, 1.0, 1.5, 2.0, 2.5, 3.0], 4.0, seed=1)
    soundfile.write(str(path), music.samples, music.sample_rate)
    code = ("import sys; from amd_core.audio.features import music_features; "
            "from amd_core.audio.loading import load_audio; "
            f"analysis = music_features(load_audio({str(path)!r})); "
            "print(len(analysis.beat_frames) > 0, 'librosa.beat' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["True", "False"]


def test_a_stereo_excerpt_reads_as_librosa_reads_it(tmp_path):
    import librosa

    rng = np.random.default_rng(0)
    stereo = (0.3 * rng.standard_normal((3 * 22050, 2))).astype(np.float32)
    for suffix in (".wav", ".ogg", ".flac"):
        path = tmp_path / f"stereo{suffix}"
        soundfile.write(str(path), stereo, 22050)
        excerpt = load_audio(path, start=0.75, seconds=1.5)
        samples, rate = librosa.load(str(path), sr=None, mono=True, offset=0.75, duration=1.5)
        assert excerpt.sample_rate == rate and np.array_equal(excerpt.samples, samples), suffix


# run from a fresh interpreter: the analysis forks only from a process without torch
IN_A_CHILD = """
import sys
import numpy as np
from amd_core.audio.background import music_features_in_background
from amd_core.audio.features import music_features
from amd_core.audio.loading import Audio
from amd_core.audio.synthesis import synthesize_music
from amd_core.errors import FileFormatError

music = synthesize_music([0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5], 5.0, seed=2)
pending = music_features_in_background(music, 20.0, 100)
forked = "librosa" not in sys.modules  # the analysis is not being run here
there, here = pending(), music_features(music, 20.0, 100)
same = (np.array_equal(here.features, there.features) and np.array_equal(here.beat_frames, there.beat_frames)
        and here.tempo_bpm == there.tempo_bpm)
try:
    music_features_in_background(Audio(np.zeros(0, np.float32), 22050, "empty.wav"), 20.0, 100)()
    said = "nothing"
except FileFormatError as error:
    said = str(error)
print(forked, same, said.startswith("empty.wav: cannot analyse the music"))
"""


def test_the_analysis_in_a_child_process_is_the_same_and_reports_a_failure():
    done = subprocess.run([sys.executable, "-c", IN_A_CHILD], capture_output=True, text=True, timeout=240)
    assert done.returncode == 0, done.stderr[-2000:]
    assert done.stdout.split() == ["True", "True", "True"]


def test_after_torch_the_analysis_runs_in_this_process():
    import multiprocessing

    import torch  # noqa: F401 - a process with torch's thread pools must not fork

    music = synthesize_music([0.5, 1.0, 1.5, 2.0], 3.0, seed=4)
    pending = music_features_in_background(music, 20.0, 60)
    assert multiprocessing.active_children() == []
    assert np.array_equal(pending().features, music_features(music, 20.0, 60).features)
