"""Seam quality and in-betweens in the studio, wired to a window.

    window.seams = SeamControls(window)

Scores every seam between two done segments (`amd_core.evaluation.seam_score`) and shows the
scores on the timeline and in the plots; offers *Regenerate across this seam* on a seam's
context menu and *Regenerate in-between* (the selected segment, both neighbours held) in the
Generate menu and the blocks' context menu.
"""

from __future__ import annotations

from PySide6.QtCore import QObject
from PySide6.QtGui import QAction

from amd_core.evaluation.seam_score import SeamScore, seam_scores
from amd_core.timeline import SegmentState, Timeline
from amd_studio.ui.motion import TimelineMotion


def timeline_seam_scores(timeline: Timeline, motion: TimelineMotion) -> list[SeamScore]:
    """The scores of the seams between done segments, on the motion the views show."""
    if len(motion.starts) != len(timeline) or not motion.frames:
        return []  # the motion is being rebuilt for another layout: scored when it is shown
    done = [segment.status.state is SegmentState.DONE and segment.take is not None for segment in timeline.segments]
    return seam_scores(motion.joints, motion.starts, done)


class SeamControls(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        self.scores: list[SeamScore] = []
        self._timeline: Timeline | None = None
        self._menu_seam: SeamScore | None = None
        self.across_action = QAction("Regenerate across this seam", window)
        self.across_action.setObjectName("regenerate_across_seam")
        self.across_action.triggered.connect(self._regenerate_across)
        self.inbetween_action = QAction("Regenerate in-between (both neighbours held)", window)
        self.inbetween_action.setObjectName("regenerate_inbetween")
        self.inbetween_action.setToolTip("A new take of the selected segment that starts where the one before "
                                         "ends and ends where the next begins")
        self.inbetween_action.triggered.connect(self._regenerate_inbetween)
        window.addAction(self.inbetween_action)
        window.actions_by_name["regenerate_inbetween"] = self.inbetween_action
        regenerate = window.actions_by_name["regenerate"]
        self._add_to_generate_menu(regenerate)
        window.timeline_view.context_actions.append(self.inbetween_action)
        window.timeline_view.seam_menu_actions = self.seam_actions
        window.generation.busy_changed.connect(self._on_busy)
        window.motion_changed.connect(self.refresh)
        self.refresh()

    def _add_to_generate_menu(self, regenerate: QAction) -> None:
        for action in self.window.menuBar().actions():
            menu = action.menu()
            if menu is not None and regenerate in menu.actions():
                actions = menu.actions()
                after = actions.index(regenerate) + 1
                menu.insertAction(actions[after] if after < len(actions) else None, self.inbetween_action)
                return

    def _bind(self) -> None:
        timeline = self.window.editor.timeline
        if timeline is self._timeline:
            return
        if self._timeline is not None:
            self._timeline.changed.disconnect(self.refresh)
        self._timeline = timeline
        timeline.changed.connect(self.refresh)

    def refresh(self) -> None:
        self._bind()
        scores = timeline_seam_scores(self.window.editor.timeline, self.window.motion)
        if scores != self.scores:
            self.scores = scores
            self.window.timeline_view.seam_scores = scores
            self.window.timeline_view.update()
            self.window.plots.set_seam_scores(scores)

    def seam_actions(self, score: SeamScore) -> list[QAction]:
        """What a seam's context menu offers."""
        self._menu_seam = score
        return [self.across_action]

    def _on_busy(self, busy: bool) -> None:
        self.across_action.setEnabled(not busy)
        self.inbetween_action.setEnabled(not busy)

    def _regenerate_across(self) -> None:
        score = self._menu_seam
        if score is not None:
            self.window._guard("Regenerate across this seam", self.window.generation.regenerate_across_seam,
                               score.after)

    def _regenerate_inbetween(self) -> None:
        index = self.window.selection.index
        if index is None:
            from amd_studio.ui.main_window import raise_no_selection

            self.window._guard("Regenerate in-between", raise_no_selection)
            return
        self.window._guard("Regenerate in-between", self.window.generation.regenerate_inbetween, index)
