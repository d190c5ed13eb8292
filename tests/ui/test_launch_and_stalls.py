"""The window opens before the model loads, and nothing on the interface thread waits for work
that can run behind it (the model loading, an earlier song's analysis). Behaviour only: the
timings are measured by benchmarks/bench_studio_launch.py and bench_studio_stall.py."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import threading

import numpy as np
import pytest
import soundfile

from amd_core.audio.synthesis import synthesize_music
from amd_core.timeline import FPS, Take, Timeline
from amd_studio.ui.worker import GeneratorHolder

LOAD_TIMEOUT_MS = 60_000


def test_the_studio_opens_without_importing_the_model_or_analysis_libraries():
    # what the window needs for its first paint; torch, the text encoders, librosa and
    # scipy's signal tools come later, on worker threads
    code = ("import sys; import amd_studio.ui.app, amd_studio.ui.main_window; "
            "print(' '.join(m for m in ('torch', 'open_clip', 'transformers', 'librosa', 'scipy.signal', "
            "'pyqtgraph') if m in sys.modules))")
    loaded = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == ""


# The real entry point, watched: what is imported when the window first paints (the bundled
# example has no song), on which thread pyqtgraph is, whether the event loop ran while the plots
# were made, and when they are there. It exits as soon as they are, without waiting for the
# model behind them.
WATCHED_LAUNCH = """
import json, os, sys, threading
from PySide6.QtCore import QTimer
from amd_studio.ui import app

seen = {}

class WatchPyqtgraph:  # a finder that finds nothing: it only notes where pyqtgraph is imported
    def find_spec(self, name, path=None, target=None):
        if name == "pyqtgraph":
            seen["pyqtgraph imported on the interface thread"] = threading.current_thread() is threading.main_thread()
        return None

sys.meta_path.insert(0, WatchPyqtgraph())
turns = []

def start(args):
    window = opened(args)
    beat = QTimer(window)
    beat.timeout.connect(lambda: turns.append(window.plots.ready))

    def painted():
        seen["pyqtgraph at first paint"] = "pyqtgraph" in sys.modules
        seen["sound backend at first paint"] = "PySide6.QtMultimedia" in sys.modules  # none without a song
        seen["plots at first paint"] = window.plots.ready
        beat.start(0)  # a tick at each turn of the event loop

    def built():
        seen["plots after"] = window.plots.ready and window.plots.graphics.isVisible()
        seen["event loop ran while the plots were made"] = len(turns) > 0 and not any(turns)
        print(json.dumps(seen), flush=True)
        os._exit(0)

    window.first_painted.connect(painted)
    window.plots.built.connect(built)
    return window

opened, app.start = app.start, start
app.main(["--autosave-dir", sys.argv[1]])
"""


def test_the_window_paints_before_the_plots_are_built_and_they_follow_by_themselves(tmp_path):
    env = dict(os.environ, QT_QPA_PLATFORM="xcb", XDG_CONFIG_HOME=str(tmp_path), HF_HUB_OFFLINE="1")
    done = subprocess.run([sys.executable, "-c", WATCHED_LAUNCH, str(tmp_path / "autosave")], env=env,
                          capture_output=True, text=True, timeout=120)
    lines = [line for line in done.stdout.splitlines() if line.startswith("{")]
    assert done.returncode == 0 and lines, done.stderr[-2000:]
    assert json.loads(lines[-1]) == {"pyqtgraph at first paint": False, "sound backend at first paint": False,
                                     "plots at first paint": False, "plots after": True,
                                     "pyqtgraph imported on the interface thread": False,
                                     "event loop ran while the plots were made": True}


def test_the_plots_built_after_the_first_paint_show_what_the_window_had_given_them(make_studio, qtbot):
    timeline = Timeline()
    for number, frames in enumerate((60, 40)):
        timeline.add("a person walks forward", frames=frames)
        features = np.zeros((frames, 263), np.float32)
        features[:, 2] = 0.02 * (number + 1)  # forward root speed per frame: a walk, then a faster one
        features[:, 3] = 0.9
        timeline.add_take(number, Take(features=features, seed=number, prompt="a person walks forward"))
    window = make_studio(timeline)  # the motion, playhead and seams were handed over before the graphs existed
    plots = window.plots
    assert plots.ready and plots.placeholder is None
    times, speeds = plots._height_curve.getData()
    assert len(times) == window.motion.frames == 100
    np.testing.assert_allclose(speeds, window.motion.joints[:, 0, 1], atol=1e-6)
    assert plots.seam_times == [60 / FPS]
    assert [round(point.pos().x() * FPS) for point in plots.seam_markers.points()] == [60]
    window.playback.seek(30)  # and they follow the playhead from then on
    assert all(abs(line.value() - 30 / FPS) < 1e-9 for line in plots.playheads)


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


def test_closing_while_the_model_loads_lets_the_load_finish_before_the_window_goes(make_studio, qtbot, loaded_model):
    """A load (an import) cannot be stopped: left running, it would run on into the interpreter's
    shutdown and print a traceback at exit. The window hides, then waits for it."""
    started, finished = threading.Event(), threading.Event()

    def slow_load():
        started.set()
        threading.Event().wait(0.5)
        finished.set()
        return loaded_model

    window = make_studio(holder=GeneratorHolder(slow_load))
    qtbot.waitUntil(started.is_set, timeout=10_000)
    window.close()
    assert not window.isVisible()
    assert finished.is_set()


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
    assert started.wait(60)  # a loaded machine may take a while to start the analysis thread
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


def test_a_generation_job_runs_at_a_lower_priority_than_the_interface(make_studio, qtbot, monkeypatch):
    """On a machine with few cores the model's thread must not take the interface's time slices."""
    from amd_studio.ui import worker

    seen = []
    run = worker.GenerationWorker._run

    def watched(self):
        seen.append(os.getpriority(os.PRIO_PROCESS, threading.get_native_id()))
        return run(self)

    monkeypatch.setattr(worker.GenerationWorker, "_run", watched)
    timeline = Timeline()
    timeline.add("a person walks forward", frames=40)
    window = make_studio(timeline)
    window.generation.generate_all()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=60_000)
    assert seen and seen[0] > os.getpriority(os.PRIO_PROCESS, threading.get_native_id())
