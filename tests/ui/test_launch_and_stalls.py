"""The window opens before the model loads, and nothing on the interface thread waits for work
that can run behind it (the model loading, an earlier song's analysis). Behaviour only: the
timings are measured by benchmarks/bench_studio_launch.py and bench_studio_stall.py."""

from __future__ import annotations

import subprocess
import sys
import threading

import pytest
import soundfile

from amd_core.audio.synthesis import synthesize_music
from amd_core.timeline import Timeline
from amd_studio.ui.worker import GeneratorHolder

LOAD_TIMEOUT_MS = 60_000


def test_the_studio_opens_without_importing_the_model_or_analysis_libraries():
    # what the window needs for its first paint; torch, the text encoders, librosa and
    # scipy's signal tools come later, on worker threads
    code = ("import sys; import amd_studio.ui.app, amd_studio.ui.main_window; "
            "print(' '.join(m for m in ('torch', 'open_clip', 'transformers', 'librosa', 'scipy.signal') "
            "if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == ""


def test_the_window_is_shown_before_the_model_has_loaded_and_says_it_is_loading(make_studio, qtbot, loaded_model):
    release = threading.Event()
    calls = []

    def slow_load():
        calls.append(threading.current_thread() is threading.main_thread())
        release.wait(LOAD_TIMEOUT_MS / 1000)
        return loaded_model

    window = make_studio(holder=GeneratorHolder(slow_load))
    assert window.isVisible() and window.loaded_model is None
    # loading starts by itself, once the window has painted, behind it
    qtbot.waitUntil(lambda: bool(calls), timeout=10_000)
    assert calls == [False]  # on a worker thread, never the interface's
    assert "loading" in window.model_label.text()
    assert window.statusBar().currentMessage() == "Loading the model…"
    window.timeline_view.setFocus()  # the window answers while it loads
    window.actions_by_name["add_segment"].trigger()
    assert len(window.editor.timeline) == 1
    release.set()
    qtbot.waitUntil(lambda: window.loaded_model is loaded_model, timeout=LOAD_TIMEOUT_MS)
    assert loaded_model.description in window.model_label.text()
    assert window.statusBar().currentMessage() == "Model ready"


def test_a_model_that_fails_to_load_behind_the_window_is_reported(make_studio, qtbot):
    def broken():
        raise RuntimeError("weights are damaged")

    window = make_studio(holder=GeneratorHolder(broken))
    qtbot.waitUntil(lambda: "could not be loaded" in window.statusBar().currentMessage(), timeout=10_000)
    assert "weights are damaged" in window.statusBar().currentMessage()
    assert window.isVisible()


@pytest.fixture
def two_songs(tmp_path):
    paths = []
    for name, seed in (("first.wav", 1), ("second.wav", 2)):
        audio = synthesize_music([0.5, 1.0, 1.5, 2.0, 2.5], 3.0, seed=seed)
        path = tmp_path / name
        soundfile.write(str(path), audio.samples, audio.sample_rate)
        paths.append(str(path))
    return paths


@pytest.fixture
def slow_first_song(two_songs, monkeypatch):
    """The first song's analysis blocks until released, as a long song's does."""
    from amd_studio.ui import music_controls

    real_load = music_controls.SongAnalysis.load
    started, release = threading.Event(), threading.Event()

    def load(path, *args, **kwargs):
        if path == two_songs[0]:
            started.set()
            release.wait(30)
        return real_load(path, *args, **kwargs)

    monkeypatch.setattr(music_controls.SongAnalysis, "load", staticmethod(load))
    yield started, release
    release.set()


@pytest.mark.parametrize("then", ["replace the song", "undo the song", "open another project"])
def test_a_new_song_never_waits_for_the_analysis_of_the_one_before(make_studio, qtbot, two_songs,
                                                                    slow_first_song, then):
    started, release = slow_first_song
    window = make_studio()
    music = window.music
    music.set_song_path(two_songs[0])
    assert started.wait(10)
    if then == "replace the song":
        music.set_song_path(two_songs[1])
    elif then == "undo the song":
        window.undo_stack.undo()
    else:
        opened = Timeline()
        opened.add("a person jumps")
        window.set_timeline(opened)
    # returned while the first analysis is still running: nothing waited for it
    assert not release.is_set()
    if then == "replace the song":
        qtbot.waitUntil(lambda: music.song is not None, timeout=30_000)
        assert music.song.path == two_songs[1]
    release.set()  # the first analysis ends now; its late result must not come back
    qtbot.wait(300)
    qtbot.waitUntil(lambda: not music.loading, timeout=30_000)
    expected = two_songs[1] if then == "replace the song" else None
    assert (music.song.path if music.song is not None else None) == expected
    assert not window.errors, window.errors
