"""A dance in the studio with the shipped music model: a song on the lane, segments that follow it."""

from __future__ import annotations

import numpy as np
import pytest
import soundfile

from amd_core.audio.synthesis import synthesize_music
from amd_core.timeline import SegmentState, Timeline

GENERATION_TIMEOUT_MS = 120_000


@pytest.fixture(scope="module")
def loaded_model():
    """The shipped `dance` model (overrides the suite's untrained one for these tests)."""
    import torch

    from amd_core.checkpoint import find_checkpoint
    from amd_studio.ui.worker import checkpoint_loader

    find_checkpoint("dance")  # shipped in amd_core/assets/models: its absence is a failure
    torch.set_num_threads(1)
    return checkpoint_loader("dance", 4)()


def test_segments_follow_the_song_and_show_their_beat_align_score(make_studio, qtbot, tmp_path):
    song = tmp_path / "song.wav"
    audio = synthesize_music(np.arange(0.2, 12.0, 0.55), 12.0, seed=2)
    soundfile.write(str(song), audio.samples, audio.sample_rate)
    timeline = Timeline()
    timeline.add("a person waves both hands", frames=80)
    timeline.add("a person walks forward", frames=100)
    window = make_studio(timeline)
    window.music.set_song_path(str(song))
    qtbot.waitUntil(lambda: window.music.song is not None, timeout=30_000)
    for index in range(2):
        window.editor.set_follow_music(index, True)
    window.actions_by_name["generate_all"].trigger()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=GENERATION_TIMEOUT_MS)
    assert not window.errors, window.errors
    segments = window.editor.timeline.segments
    assert [s.status.state for s in segments] == [SegmentState.DONE, SegmentState.DONE]
    assert [s.take.feature_rows for s in segments] == [80, 100]
    window.selection.select(1)
    assert "Beat Align Score: " in window.music.panel.score.text()
