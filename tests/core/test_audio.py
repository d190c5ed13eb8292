"""Music features: shape, frame alignment with motion, determinism; beats; bad audio."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import soundfile

from amd_core.audio.beats import beat_align_score, motion_beats
from amd_core.audio.features import MUSIC_FEATURE_DIM, MusicFeatureLayout, music_features
from amd_core.audio.loading import load_audio
from amd_core.errors import FileFormatError, InvalidInputError


def click_track(path, bpm: float, seconds: float, rate: int = 22050, first_beat: float = 0.5):
    """A tone with a percussive click on every beat, starting at `first_beat` seconds."""
    t = np.arange(int(rate * seconds)) / rate
    samples = 0.1 * np.sin(2 * np.pi * 330 * t)
    click = np.random.default_rng(0).normal(0, 0.8, 600) * np.exp(-np.arange(600) / 120)
    beats = np.arange(first_beat, seconds - 0.05, 60.0 / bpm)
    for beat in beats:
        start = int(beat * rate)
        samples[start : start + 600] += click[: len(samples) - start]
    soundfile.write(path, samples.astype(np.float32), rate)
    return beats


@pytest.fixture(scope="module")
def track(tmp_path_factory):
    path = tmp_path_factory.mktemp("audio") / "clicks.wav"
    beats = click_track(path, bpm=120, seconds=6.0)
    return path, beats


def test_features_have_438_columns_at_the_motion_frame_rate(track):
    path, _ = track
    analysis = music_features(load_audio(path), fps=20)
    assert analysis.features.shape == (120, MUSIC_FEATURE_DIM)
    assert analysis.features.dtype == np.float32
    assert np.isfinite(analysis.features).all()
    fixed = music_features(load_audio(path), fps=20, frames=150)
    assert fixed.features.shape == (150, MUSIC_FEATURE_DIM)


def test_onsets_and_beats_land_on_the_clicks_frame_by_frame(track):
    path, beats_seconds = track
    analysis = music_features(load_audio(path), fps=20)
    expected = np.round(beats_seconds * 20).astype(int)
    onset_frames = np.flatnonzero(analysis.features[:, MusicFeatureLayout.onset_beats][:, 0])
    # Every click is detected within one motion frame of where it was placed.
    for frame in expected:
        assert np.abs(onset_frames - frame).min() <= 1
    assert abs(analysis.tempo_bpm - 120) < 3
    for beat in analysis.beat_frames:
        assert np.abs(expected - beat).min() <= 1


def test_features_are_deterministic(track):
    path, _ = track
    first = music_features(load_audio(path)).features
    second = music_features(load_audio(path)).features
    assert np.array_equal(first, second)


def test_silent_missing_and_unsupported_audio_get_clear_errors(tmp_path):
    silent = tmp_path / "silence.wav"
    soundfile.write(silent, np.zeros(22050, dtype=np.float32), 22050)
    with pytest.raises(FileFormatError, match="silent"):
        load_audio(silent)
    with pytest.raises(FileFormatError, match="no such audio file"):
        load_audio(tmp_path / "missing.wav")
    text = tmp_path / "notes.txt"
    text.write_text("not audio")
    with pytest.raises(FileFormatError, match="unsupported audio type"):
        load_audio(text)
    broken = tmp_path / "broken.wav"
    broken.write_bytes(b"RIFF1234WAVEfmt garbage")
    with pytest.raises(FileFormatError, match="cannot decode"):
        load_audio(broken)


def test_an_excerpt_reads_only_its_seconds_and_one_past_the_end_says_how_long_the_song_is(track):
    path, _ = track
    whole = load_audio(path)
    excerpt = load_audio(path, start=2.0, seconds=1.5)
    rate = whole.sample_rate
    assert len(excerpt.samples) == int(1.5 * rate)
    np.testing.assert_allclose(excerpt.samples, whole.samples[2 * rate : 2 * rate + len(excerpt.samples)], atol=1e-4)
    with pytest.raises(FileFormatError, match=r"starts at 9.00 s but the track is only 6.00 s long"):
        load_audio(path, start=9.0)
    with pytest.raises(FileFormatError, match="must start at 0 s or later"):
        load_audio(path, start=-1.0)


def test_motion_beats_are_speed_minima_and_align_score():
    frames = np.arange(200)
    # A joint bouncing with period 20 frames: its speed drops to zero every 10 frames.
    height = np.abs(np.sin(np.pi * frames / 20))
    joints = np.zeros((200, 2, 3))
    joints[:, :, 1] = height[:, None]
    beats = motion_beats(joints)
    assert len(beats) > 5
    assert np.all(np.diff(beats) >= 9)
    assert beat_align_score(beats, beats) == pytest.approx(1.0)
    shifted = beat_align_score(beats + 3, beats)
    assert shifted == pytest.approx(np.exp(-9 / 18))
    assert beat_align_score(np.array([5]), np.array([])) == 0.0
    with pytest.raises(InvalidInputError):
        beat_align_score(np.array([]), beats)


def test_synthesised_music_puts_its_beats_on_the_motions_beats(reference_clip):
    from amd_core.audio.synthesis import beat_times_for_motion, synthesize_music

    joints = reference_clip["joints"]
    beat_times = beat_times_for_motion(joints, fps=20)
    seconds = len(joints) / 20
    audio = synthesize_music(beat_times, seconds, seed=3)
    assert abs(audio.seconds - seconds) < 1e-3
    analysis = music_features(audio, fps=20, frames=len(joints))
    onsets = np.flatnonzero(analysis.features[:, MusicFeatureLayout.onset_beats][:, 0])
    placed = np.round(beat_times * 20).astype(int)
    hits = [np.abs(onsets - frame).min() <= 1 for frame in placed if frame < len(joints) - 2]
    assert np.mean(hits) > 0.9
    # The music's beats align with the motion clearly better than with the motion reversed in time.
    aligned = beat_align_score(analysis.beat_frames, motion_beats(joints))
    reversed_score = beat_align_score(analysis.beat_frames, motion_beats(joints[::-1]))
    assert aligned > reversed_score
    # Another seed sounds different (timbre, key, meter) but keeps the beats.
    other = synthesize_music(beat_times, seconds, seed=4)
    assert not np.allclose(other.samples, audio.samples)


def test_a_song_played_quieter_is_read_as_the_same_music():
    """A home recording 20 dB under a mastered mix must not look like other music to the model."""
    from amd_core.audio.loading import Audio
    from amd_core.audio.synthesis import synthesize_music

    song = synthesize_music(np.arange(0.3, 8.0, 0.5), 8.0, seed=11)
    quiet = Audio(song.samples * 0.1, song.sample_rate, "quiet")
    loud = music_features(song, fps=20).features
    soft = music_features(quiet, fps=20).features
    energy = MusicFeatureLayout.mfcc.start  # the first MFCC follows the level
    assert np.abs(loud[:, energy] - soft[:, energy]).mean() < 1.0
    assert np.allclose(loud, soft, atol=1e-2 * np.abs(loud).max())


def test_synthesised_tracks_vary_like_mixes_dense_and_sparse():
    """Training tracks differ in what plays (snare, melody, voice), their room and compression."""
    from amd_core.audio.loudness import gated_rms_db
    from amd_core.audio.synthesis import SynthesisStyle, synthesize_music

    styles = [SynthesisStyle.random(np.random.default_rng(seed)) for seed in range(40)]
    for layer in ("snare_level", "melody_level", "voice_level", "reverb_seconds"):
        present = [getattr(style, layer) > 0 for style in styles]
        assert 0 < sum(present) < len(styles), layer
    assert len({style.compression for style in styles}) > 2
    beats = np.arange(0.3, 6.0, 0.5)
    for seed in range(4):
        samples = synthesize_music(beats, 6.0, seed=seed).samples
        assert np.isfinite(samples).all() and np.abs(samples).max() <= 0.81

    def crest(style):  # peak over loudness, dB: what a compressor lowers
        samples = synthesize_music(beats, 6.0, seed=1, style=style).samples
        return 20 * np.log10(np.abs(samples).max()) - gated_rms_db(samples, 22050)

    open_mix = dataclasses.replace(styles[0], compression=1.0, reverb_seconds=0.0)
    assert crest(dataclasses.replace(open_mix, compression=8.0)) < crest(open_mix) - 1.0


def test_a_long_held_pose_gets_evenly_spaced_beats_that_keep_the_pulse(monkeypatch):
    """Beats filled into a long gap sit evenly inside it, in time order, before the next real beat."""
    from amd_core.audio import synthesis

    kinematic = np.array([0, 10, 20, 30, 80, 90, 100])  # frames: a 2.5-s hold between 30 and 80
    monkeypatch.setattr(synthesis, "motion_beats", lambda joints: kinematic)
    times = synthesis.beat_times_for_motion(np.zeros((120, 22, 3)), fps=20)
    assert np.all(np.diff(times) > 0)
    np.testing.assert_allclose(times, np.arange(0, 101, 10) / 20)
