"""The song beside the exported dance (WAV, in sync) and `amd generate --music` without --model."""

from __future__ import annotations

import wave

import numpy as np
import pytest
import soundfile

from amd_core.audio.loading import Audio
from amd_core.audio.synthesis import synthesize_music
from amd_core.errors import InvalidInputError
from amd_core.export.audio import song_excerpt, write_song_excerpt


def test_the_excerpt_is_silent_where_it_reaches_outside_the_song(tmp_path):
    audio = Audio(np.linspace(-0.5, 0.5, 1000, dtype=np.float32), 100)  # 10 s at 100 Hz
    before = song_excerpt(audio, -1.0, 3.0)  # the song starts 1 s into the excerpt
    assert len(before) == 300 and np.all(before[:100] == 0) and before[100] == audio.samples[0]
    after = song_excerpt(audio, 9.0, 2.0)
    np.testing.assert_array_equal(after[:100], audio.samples[900:]) and np.all(after[100:] == 0)
    path = write_song_excerpt(tmp_path / "x.wav", audio, 2.0, 5.0)
    with wave.open(str(path)) as handle:
        assert (handle.getnchannels(), handle.getsampwidth(), handle.getframerate(), handle.getnframes()) == \
            (1, 2, 100, 500)
    with pytest.raises(InvalidInputError, match="positive length"):
        song_excerpt(audio, 0.0, 0.0)


def test_amd_generate_music_takes_the_music_model_and_writes_the_song_beside_the_bvh(tmp_path, capsys):
    from amd_core.cli import main

    audio = synthesize_music(np.arange(0.2, 9.0, 0.5), 9.0, seed=3)
    song = tmp_path / "song.wav"
    soundfile.write(str(song), audio.samples, audio.sample_rate)
    out = tmp_path / "dance.bvh"
    code = main(["generate", "--music", str(song), "--start", "1", "--seconds", "4", "--steps", "2",
                 "--no-beat-guidance", "--out", str(out), "--no-progress"])  # no --model
    printed = capsys.readouterr().out
    assert code == 0, printed
    assert "trained without music" in printed and "'dance'" in printed
    with wave.open(str(out.with_suffix(".wav"))) as handle:
        rate, count = handle.getframerate(), handle.getnframes()
        pcm = np.frombuffer(handle.readframes(count), dtype="<i2") / 32767.0
    assert count == 4 * rate  # as long as the 80 frames of the BVH
    np.testing.assert_allclose(pcm, audio.samples[rate:5 * rate], atol=1e-4)  # from --start on
