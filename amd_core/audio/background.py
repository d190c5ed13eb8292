"""A song's analysis in a child process, while this one does other work (loads the model).

    pending = music_features_in_background(excerpt, fps, frames)
    ...                                   # import torch, load the checkpoint
    analysis = pending()                  # the MusicAnalysis, waited for here

librosa's imports and the analysis take seconds of one core, as do torch's import and the
checkpoint's loading: side by side they take the time of the longer one on a machine with a
core to spare (and about the sum of both on one that has none). The child is forked only
from a process that has not imported torch (forking after torch's thread pools have started
is not safe), so it shares nothing heavy. Where processes are not forked (macOS, Windows),
after torch, or when the child cannot start, the analysis runs in this process when waited for.
"""

from __future__ import annotations

import sys
from collections.abc import Callable

from amd_core.audio.features import MusicAnalysis, music_features
from amd_core.audio.loading import Audio
from amd_core.errors import FileFormatError


def music_features_in_background(audio: Audio, fps: float, frames: int) -> Callable[[], MusicAnalysis]:
    """Start `music_features(audio, fps, frames)` in a child process; the call returned waits for it.

    The child is a daemon: a run that fails before waiting for it does not wait for it either."""
    if not sys.platform.startswith("linux") or "torch" in sys.modules:
        return lambda: music_features(audio, fps, frames)
    import multiprocessing

    context = multiprocessing.get_context("fork")
    receiver, sender = context.Pipe(duplex=False)
    child = context.Process(target=_analyse_into, args=(sender, audio, fps, frames), daemon=True,
                            name="music analysis")
    for stream in (sys.stdout, sys.stderr):  # or the child would print what is buffered again
        if stream is not None:
            stream.flush()
    try:
        child.start()
    except OSError:  # no process to spare: the analysis runs here instead
        receiver.close()
        return lambda: music_features(audio, fps, frames)
    finally:
        sender.close()  # the child's copy stays open: the parent reads an end once it exits

    def wait() -> MusicAnalysis:
        try:
            analysis, problem = receiver.recv()
        except EOFError:  # the child died without an answer (killed, out of memory): analyse here
            return music_features(audio, fps, frames)
        finally:
            receiver.close()
            child.join()
        if problem:
            raise FileFormatError(audio.source or "audio", f"cannot analyse the music ({problem})")
        return analysis

    return wait


def _analyse_into(sender, audio: Audio, fps: float, frames: int) -> None:
    """In the child: the analysis, or what went wrong as text (an exception may not pickle)."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl+C is the parent's to report; it ends this child
    try:
        sender.send((music_features(audio, fps, frames), ""))
    except Exception as error:  # noqa: BLE001 - reported by the parent as a file format problem
        sender.send((None, f"{type(error).__name__}: {error}"))
    finally:
        sender.close()
