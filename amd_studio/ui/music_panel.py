"""The music part of the inspector: "follow music" for the selected segment and its Beat Align Score.

The score is Bailando's (`amd_core.audio.beats`): how close the segment's motion beats (local
minima of joint speed) come to the song's beats under the segment, 0 to 1. It is shown for a
segment that has motion and a song under it; its motion is decoded from the active take.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtWidgets import QCheckBox, QLabel, QVBoxLayout, QWidget

from amd_core.audio.beats import beat_align_score, motion_beats
from amd_core.audio.track import SongAnalysis
from amd_core.features import features_to_joints
from amd_core.timeline import Timeline
from amd_studio.ui.generation_plan import song_start_frame
from amd_studio.ui.undo import TimelineEditor

NO_SONG = "No song on the audio lane"


def segment_beat_align_score(timeline: Timeline, index: int, song: SongAnalysis) -> tuple[float, int] | None:
    """(score, music beats under the segment) of segment `index`'s active take, None without one."""
    segment = timeline[index]
    if segment.take is None:
        return None
    start = timeline.start_frames()[index] - song_start_frame(timeline)
    rows = segment.take.feature_rows
    beats = song.beats_between(start, start + rows)
    if len(beats) == 0 or rows < 3:
        return None
    joints = features_to_joints(np.asarray(segment.take.features, dtype=np.float32))
    return beat_align_score(beats, motion_beats(joints)), len(beats)


class MusicPanel(QWidget):
    def __init__(self, editor: TimelineEditor, parent: QWidget | None = None):
        super().__init__(parent)
        self.editor = editor
        self._index: int | None = None
        self._song: SongAnalysis | None = None
        self._model_note = ""  # why the loaded model cannot follow music (empty: it can)
        self.follow = QCheckBox("Follow music")
        self.no_music_model = QLabel()
        self.no_music_model.setWordWrap(True)
        self.no_music_model.hide()
        self.follow.setToolTip("Generate this segment to the song under it (needs a music model such as 'dance')")
        self.score = QLabel(NO_SONG)
        self.score.setToolTip("Beat Align Score: how well the motion's beats meet the music's (0..1)")
        layout = QVBoxLayout(self)
        layout.setContentsMargins(0, 0, 0, 0)
        layout.addWidget(self.follow)
        layout.addWidget(self.no_music_model)
        layout.addWidget(self.score)
        self.follow.toggled.connect(self._on_toggled)
        self.refresh()

    def set_model(self, name: str) -> None:
        """Offer Follow music only when the model `name` was trained with music; say so otherwise."""
        from amd_core.errors import CheckpointError
        from amd_core.generation.music_model import SHIPPED_MUSIC_MODEL, takes_music

        try:
            can = takes_music(name)
        except CheckpointError:
            can = True  # a model that cannot be read is reported when it loads, not here
        self._model_note = "" if can else (
            f"Follow music needs a music model: the model '{name}' was trained without music. "
            f"Start the studio with --model {SHIPPED_MUSIC_MODEL} to dance to the song.")
        self.no_music_model.setText(self._model_note)
        self.refresh()

    def set_song(self, song: SongAnalysis | None) -> None:
        self._song = song
        self.refresh()

    def show_segment(self, index: int | None) -> None:
        self._index = index
        self.refresh()

    def refresh(self) -> None:
        timeline = self.editor.timeline
        index = self._index if self._index is not None and 0 <= self._index < len(timeline) else None
        self.follow.blockSignals(True)
        self.follow.setChecked(index is not None and timeline[index].follow_music)
        self.follow.blockSignals(False)
        following = index is not None and timeline[index].follow_music
        # with a model that cannot follow music, only turning it off is offered
        self.follow.setEnabled(index is not None and self._song is not None and (not self._model_note or following))
        self.follow.setVisible(not self._model_note or following)
        self.no_music_model.setVisible(bool(self._model_note) and self._song is not None)
        if self._song is None:
            self.score.setText(NO_SONG)
        elif index is None:
            self.score.setText("Select a segment")
        else:
            result = segment_beat_align_score(timeline, index, self._song)
            if result is None:
                self.score.setText("Beat Align Score: no motion or no beats under this segment yet")
            else:
                value, beats = result
                self.score.setText(f"Beat Align Score: {value:.3f} ({beats} beats)")

    def _on_toggled(self, checked: bool) -> None:
        if self._index is not None:
            self.editor.set_follow_music(self._index, checked)
        self.refresh()
