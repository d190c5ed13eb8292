"""The real-song validation set: its manifest, the copy script, and the scores on a folder of songs."""

from __future__ import annotations

import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import soundfile

from amd_core.audio.synthesis import synthesize_music
from amd_core.audio.validation import (
    ValidationSong,
    copy_validation_songs,
    songs_in_folder,
    validation_set_name,
    validation_songs,
)
from amd_core.errors import InvalidInputError
from amd_core.evaluation.real_songs import (
    SongScore,
    dance_fids,
    motion_windows,
    real_dance_floor,
    real_songs_table,
    shuffled_score,
)

REPO = Path(__file__).resolve().parents[2]


def test_the_manifest_lists_at_least_five_freely_licensed_songs_of_several_genres_and_tempi():
    songs = validation_songs()
    assert validation_set_name() == "real-songs-v1"
    assert len(songs) >= 5
    assert len({s.genre for s in songs}) >= 4
    assert min(s.tempo_bpm for s in songs) < 90 and max(s.tempo_bpm for s in songs) > 130
    for song in songs:
        assert song.licence.startswith(("CC0", "CC-BY-", "public domain")), song.licence
        assert len(song.commit) == 40 and len(song.sha256) == 64
        assert song.seconds >= 10 and song.start_seconds >= 0


def _fake_songs(folder: Path) -> list[ValidationSong]:
    """Two songs written as the manifest would name them (a synthesised track stands in)."""
    songs = []
    for number, bpm in enumerate((90, 140)):
        audio = synthesize_music(np.arange(0.1, 12, 60 / bpm), 12.0, seed=number)
        path = folder / "assets" / f"song{number}.wav"
        path.parent.mkdir(parents=True, exist_ok=True)
        soundfile.write(path, audio.samples, audio.sample_rate)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        songs.append(ValidationSong(f"song-{number}", "t", "a", "synth", "o/r", "0" * 40, f"assets/song{number}.wav",
                                    digest, "CC0-1.0", float(bpm), 1.0, 10.0))
    return songs


def test_songs_are_copied_from_a_folder_checked_by_their_hash(tmp_path):
    songs = _fake_songs(tmp_path / "source")
    copied, problems = copy_validation_songs(tmp_path / "source", tmp_path / "songs", songs)
    assert [p.name for p in copied] == ["song-0.wav", "song-1.wav"] and problems == []
    assert [s.id for s, _ in songs_in_folder(tmp_path / "songs", songs)] == ["song-0", "song-1"]
    (tmp_path / "source" / "assets" / "song1.wav").write_bytes(b"RIFF not the same song")
    copied, problems = copy_validation_songs(tmp_path / "source", tmp_path / "other", songs)
    assert len(copied) == 1 and "differs from the manifest" in problems[0]


def test_songs_are_copied_from_a_git_directory(tmp_path):
    songs = _fake_songs(tmp_path / "work")
    run = lambda *a: subprocess.run(["git", *a], cwd=tmp_path / "work", check=True, capture_output=True)  # noqa: E731
    run("init", "-q")
    run("add", ".")
    run("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-q", "-m", "songs")
    copied, problems = copy_validation_songs(tmp_path / "work" / ".git", tmp_path / "songs", songs)
    assert len(copied) == 2 and problems == []
    assert copied[0].read_bytes() == (tmp_path / "work" / "assets" / "song0.wav").read_bytes()


def test_the_script_copies_into_the_folder_named_by_the_environment(tmp_path):
    source = tmp_path / "source"
    source.mkdir()
    result = subprocess.run([sys.executable, str(REPO / "scripts" / "fetch_validation_songs.py"), "--source", str(source)],
                            capture_output=True, text=True, env={"AMD_VALIDATION_SONGS": str(tmp_path / "dest"),
                                                                 "PATH": "/usr/bin:/bin"})
    assert result.returncode == 1  # an empty source: every song is reported missing, nothing crashes
    assert "missing vibe-ace" in result.stderr and "0 of" in result.stdout
    assert (tmp_path / "dest").is_dir()


def test_a_source_that_is_not_a_folder_is_refused_clearly(tmp_path):
    with pytest.raises(InvalidInputError, match="is not a folder"):
        copy_validation_songs(tmp_path / "nowhere", tmp_path / "dest")


def test_the_shuffled_baseline_and_the_floor_of_a_steady_dance():
    frames = 200
    t = np.arange(frames)
    beats = np.arange(10, frames, 20)
    # joints whose speed dips exactly on the beats: a dance that follows them
    swing = np.cumsum(1.0 - np.cos(2 * np.pi * (t - 10) / 20)) * 0.01
    joints = np.zeros((frames, 22, 3))
    joints[:, :, 0] = swing[:, None]
    rng = np.random.default_rng(0)
    assert real_dance_floor(beats, frames, [joints]) > 0.9
    assert shuffled_score(beats, joints, rng) < 0.9
    row = SongScore("s", "g", 120.0, len(beats), True, 0.5, 0.25, 0.3, 1.0)
    assert row.ratio == 2.0
    assert "1 of 1 songs at BAS >= 0.25 and >= 1.3x shuffled" in real_songs_table([row])


def _swaying(frames: int, speed: float, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    t = np.arange(frames)[:, None] / 20.0
    joints = np.tile(rng.normal(0, 0.3, (1, 22, 3)), (frames, 1, 1))
    joints[..., 1] += 1.0
    joints[..., 0] += 0.1 * np.sin(2 * np.pi * speed * t + rng.uniform(0, 6, (1, 22)))
    return joints


def test_dances_far_from_the_real_clips_get_a_larger_fid_than_dances_like_them():
    real = [_swaying(300, 1.0, seed) for seed in range(6)]
    assert len(motion_windows(real)) == 18  # 300 frames: three 5-s windows each
    like = [SongScore(f"s{k}", "g", 120.0, 10, True, 0.3, 0.2, None, 1.0, _swaying(400, 1.0, 10 + k)) for k in range(3)]
    wild = [SongScore(f"s{k}", "g", 120.0, 10, False, 0.3, 0.2, None, 1.0, _swaying(400, 4.0, 20 + k)) for k in range(3)]
    fids = dance_fids(like + wild, real)
    assert fids[False][0] > 3 * fids[True][0]  # kinetic: the fast sway is far from the real one
    table = real_songs_table(like + wild, fids)
    assert "FID_k" in table and "FID_g" in table
    assert "joints" not in like[0].to_dict()


def test_amd_eval_on_a_folder_without_the_songs_says_how_to_get_them(tmp_path):
    result = subprocess.run([sys.executable, "-m", "amd_core.cli", "eval", "--model", "dance", "--only", "music",
                             "--songs", str(tmp_path)], capture_output=True, text=True, cwd=REPO)
    assert result.returncode != 0
    assert "fetch_validation_songs.py" in result.stderr and "Traceback" not in result.stderr


def test_prompts_on_songs_are_probed_with_and_without_the_music(tmp_path):
    """Each held-out prompt on each song: what the probe read with the music and from the text alone."""
    import torch

    from amd_core.checkpoint import load_checkpoint
    from amd_core.evaluation.music_text import PROMPT_CLASSES, prompts_on_songs, prompts_on_songs_table
    from amd_core.evaluation.probe import CLASSES, OTHER
    from amd_core.generation.generator import Generator

    torch.set_num_threads(1)
    songs = _fake_songs(tmp_path / "source")
    copy_validation_songs(tmp_path / "source", tmp_path / "songs", songs)
    generator = Generator.from_checkpoint(load_checkpoint("dance"), steps=2)
    rows = prompts_on_songs(generator, tmp_path / "songs", songs=songs)
    assert [(r.song, r.expected) for r in rows] == [(s.id, c) for s in songs for c in PROMPT_CLASSES]
    assert all({r.with_music, r.text_only} <= {*CLASSES, OTHER} and 0 <= r.bas <= 1 for r in rows)
    assert rows[0].prompt != rows[len(PROMPT_CLASSES)].prompt  # another paraphrase on the next song
    table = prompts_on_songs_table(rows)
    assert all(c in table for c in PROMPT_CLASSES) and "from the text alone" in table
