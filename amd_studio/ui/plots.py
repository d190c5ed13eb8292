"""Motion plots synced to the playhead: joint speeds, foot contacts, root height, seams.

Each scored seam (`amd_core.evaluation.seam_score`) gets a marker at its frame on top of the
speed plot, green within the real transitions' range and in the warning colour above it; the
marker's tooltip gives the number.

The panel is laid out at once, but its graphs (pyqtgraph, about half a second to import and a
tenth to build) are made by `build`, which the main window calls once it has painted, a piece
per turn of the event loop (`amd_studio.ui.piecewise`; pyqtgraph is imported on a thread of
its own, `amd_studio.ui.background_imports`), so a click or a key waits for one piece at most.
Until they are shown the panel keeps what it is given (the motion, the playhead, the seam
scores) and draws it then. Should pyqtgraph fail to load, the panel says so in the graphs'
place and the rest of the studio works without them.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import Qt, Signal
from PySide6.QtGui import QFont
from PySide6.QtWidgets import QComboBox, QHBoxLayout, QLabel, QVBoxLayout, QWidget

from amd_core.skeleton import FOOT_JOINTS, JOINT_NAMES
from amd_core.timeline import FPS
from amd_studio.ui.background_imports import import_behind
from amd_studio.ui.motion import TimelineMotion
from amd_studio.ui.piecewise import Piecewise
from amd_studio.ui.timeline_marks import SEAM_OK, SEAM_WARNING

# What a choreographer usually watches: the hands, the feet and the pelvis.
DEFAULT_SPEED_JOINTS = (0, 20, 21, 10, 11)
JOINT_CHOICES = {
    "hands and feet": DEFAULT_SPEED_JOINTS,
    "pelvis": (0,),
    "hands": (20, 21),
    "feet": (10, 11),
    "head": (15,),
}
LINE_COLOURS = ((230, 159, 0), (86, 180, 233), (0, 158, 115), (240, 228, 66), (204, 121, 167))
BACKGROUND = (32, 33, 36)


def joint_speeds(joints: np.ndarray, fps: float = FPS) -> np.ndarray:
    """Speed (N, J) in m/s by central differences (one-sided at the ends)."""
    if len(joints) < 2:
        return np.zeros(joints.shape[:2], dtype=np.float32)
    return (np.linalg.norm(np.gradient(joints, axis=0), axis=-1) * fps).astype(np.float32)


class MotionPlots(QWidget):
    built = Signal()  # the graphs exist now and show what the panel was given
    settled = Signal()  # building is over: the graphs are shown, or `problem` says why not

    def __init__(self, parent: QWidget | None = None):
        super().__init__(parent)
        self._motion: TimelineMotion | None = None
        self._playhead = 0.0
        self.seam_scores: list = []
        self.ready = False
        self.problem: str | None = None  # why there are no graphs, when pyqtgraph failed to load
        self._building: Piecewise | None = None
        self.joints_choice = QComboBox()
        self.joints_choice.addItems(list(JOINT_CHOICES))
        self.joints_choice.currentTextChanged.connect(lambda _: self._redraw())
        header = QHBoxLayout()
        header.addWidget(QLabel("Speed of"))
        header.addWidget(self.joints_choice)
        header.addStretch(1)
        # in the graphs' place until they are built: their background, so nothing flashes
        self.placeholder = QLabel("Drawing the plots…")
        self.placeholder.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.placeholder.setStyleSheet("background: rgb%s; color: rgb(150, 150, 155);" % (BACKGROUND,))
        self.setMinimumHeight(210)
        self._layout = QVBoxLayout(self)
        self._layout.setContentsMargins(0, 0, 0, 0)
        self._layout.addLayout(header)
        self._layout.addWidget(self.placeholder, 1)

    def build(self) -> None:
        """Start making the graphs; they take the placeholder's place once all are made."""
        if self._building is not None:
            return
        self._building = Piecewise(self._make_graphs(), self)
        self._building.finished.connect(self.settled)
        self._building.start()

    def stop_building(self) -> None:
        """The window closes: make nothing more."""
        if self._building is not None:
            self._building.stop()

    def _make_graphs(self):
        """The graphs, a piece at each `next`: pyqtgraph, each plot, the items, then the swap."""
        try:
            [pg] = yield from import_behind(("pyqtgraph",))
        except Exception as error:  # noqa: BLE001 - any failure to load leaves the studio without plots
            self.problem = f"The plots are not available: pyqtgraph could not be loaded ({error})."
            self.placeholder.setText(self.problem)
            self.placeholder.setWordWrap(True)
            return
        pg.setConfigOptions(antialias=True)
        self.graphics = pg.GraphicsLayoutWidget(parent=self)  # hidden until it is swapped in
        self.graphics.setBackground(BACKGROUND)
        yield
        plots = []
        for row, name in enumerate(("m/s", None, "root m")):
            plots.append(self._add_plot(row, name))
            yield
        self.speed, self.contacts, self.height_plot = self.plots = tuple(plots)
        self._share_the_time_axis()
        yield
        self._add_items(pg)
        yield
        self._layout.replaceWidget(self.placeholder, self.graphics)
        self.graphics.show()  # now, not on the next turn of the event loop
        self.placeholder.deleteLater()
        self.placeholder = None
        self.ready = True
        self._redraw()
        self.set_playhead(self._playhead)
        self.built.emit()

    def _add_plot(self, row: int, name: str | None):
        """One plot; short names on the left axes, so that three of them fit beside plots a few
        tens of pixels tall without running into each other."""
        plot = self.graphics.addPlot(row=row, col=0)
        small = QFont()
        small.setPointSize(7)
        plot.showGrid(x=True, y=True, alpha=0.2)
        plot.setMouseEnabled(x=True, y=False)
        axis = plot.getAxis("left")
        axis.enableAutoSIPrefix(False)  # "m/s (x0.1)" neither fits nor helps
        axis.setStyle(tickFont=small)
        if name:  # the contact plot's ticks name its feet; the others' titles say what they show
            plot.setLabel("left", name, **{"font-size": "8pt"})
        axis.setWidth(70)
        # as tall as each other, the time axis under the last
        self.graphics.ci.layout.setRowStretchFactor(row, 1)
        self.graphics.ci.layout.setRowMinimumHeight(row, 48)
        return plot

    def _share_the_time_axis(self) -> None:
        """The three plots one above the other, one time axis at the bottom."""
        for plot in self.plots[1:]:
            plot.setXLink(self.speed)
        for plot in self.plots[:-1]:
            plot.getAxis("bottom").setStyle(showValues=False)
        self.height_plot.setLabel("bottom", "time (s)")
        self.speed.addLegend(offset=(-5, 5))
        self.contacts.getAxis("left").setTicks([[(i + 0.5, JOINT_NAMES[j]) for i, j in enumerate(FOOT_JOINTS)]])
        self.contacts.setYRange(0, len(FOOT_JOINTS), padding=0.05)

    def _add_items(self, pg) -> None:
        """The playheads, curves and seam markers, made once and updated in place."""
        self.playheads = [pg.InfiniteLine(angle=90, pen=pg.mkPen((255, 70, 70), width=2)) for _ in self.plots]
        for plot, line in zip(self.plots, self.playheads):
            plot.addItem(line, ignoreBounds=True)
        self._seam_lines: list[tuple[pg.PlotItem, pg.InfiniteLine]] = []
        longest = max(len(joints) for joints in JOINT_CHOICES.values())
        self._speed_curves = [self.speed.plot(pen=pg.mkPen(LINE_COLOURS[n % len(LINE_COLOURS)], width=1.5))
                              for n in range(longest)]
        self._contact_curves = [self.contacts.plot(pen=pg.mkPen(LINE_COLOURS[n], width=1.5))
                                for n in range(len(FOOT_JOINTS))]
        self._height_curve = self.height_plot.plot(pen=pg.mkPen((200, 200, 210), width=1.5))
        self.seam_markers = pg.ScatterPlotItem(size=11, symbol="d", hoverable=True, tip=self._seam_tip)
        self.speed.addItem(self.seam_markers, ignoreBounds=True)

    def set_seam_scores(self, scores) -> None:
        """Markers at the scored seams, placed at the top of the speed plot's data."""
        self.seam_scores = list(scores)
        self._place_seam_markers()

    def _place_seam_markers(self) -> None:
        if not self.ready:
            return  # placed when the graphs are built
        import pyqtgraph as pg

        top = 1.0
        if self._motion is not None and self._motion.frames and self._motion.has_motion.any():
            speeds = joint_speeds(self._motion.joints)[:, list(self.selected_joints())]
            top = float(np.nanmax(speeds[self._motion.has_motion])) * 1.05 or 1.0
        spots = [{"pos": (score.frame / FPS, top), "data": score,
                  "brush": pg.mkBrush(SEAM_WARNING if score.above_real else SEAM_OK),
                  "pen": pg.mkPen((20, 20, 22))} for score in self.seam_scores]
        self.seam_markers.setData(spots)

    @staticmethod
    def _seam_tip(x, y, data) -> str:
        return data.describe()

    def selected_joints(self) -> tuple[int, ...]:
        return JOINT_CHOICES[self.joints_choice.currentText()]

    def set_motion(self, motion: TimelineMotion) -> None:
        self._motion = motion
        self._redraw()

    def set_playhead(self, frame: float) -> None:
        self._playhead = frame
        if not self.ready:
            return
        for line in self.playheads:
            line.setValue(frame / FPS)

    @property
    def seam_times(self) -> list[float]:
        if not self.ready:
            return []
        return sorted({line.value() for plot, line in self._seam_lines if line.isVisible()})

    def _redraw(self) -> None:
        """Update the curves in place (creating items is what makes pyqtgraph slow)."""
        if not self.ready:
            return  # drawn when the graphs are built
        motion = self._motion
        if motion is None or motion.frames == 0:
            for curve in self._speed_curves + self._contact_curves + [self._height_curve]:
                curve.setData([], [])
            self._show_seams(())
            return
        seconds = np.arange(motion.frames) / FPS
        # frames without a motion (pose held) are left out rather than drawn as flat lines
        mask = motion.has_motion
        speeds = joint_speeds(motion.joints)
        joints = self.selected_joints()
        self.speed.legend.clear()
        for number, curve in enumerate(self._speed_curves):
            if number < len(joints):
                curve.setData(seconds, np.where(mask, speeds[:, joints[number]], np.nan), connect="finite")
                self.speed.legend.addItem(curve, JOINT_NAMES[joints[number]])
                curve.show()
            else:
                curve.hide()
        for number, curve in enumerate(self._contact_curves):
            curve.setData(seconds, np.where(mask, number + 0.1 + 0.8 * motion.contacts[:, number], np.nan),
                          connect="finite")
        self._height_curve.setData(seconds, np.where(mask, motion.joints[:, 0, 1], np.nan), connect="finite")
        self._show_seams(motion.seams)
        self._place_seam_markers()
        self.speed.setXRange(0, max(motion.frames - 1, 1) / FPS, padding=0.01)

    def _show_seams(self, seams) -> None:
        import pyqtgraph as pg

        needed = len(seams) * len(self.plots)
        pen = pg.mkPen((160, 160, 160), style=pg.QtCore.Qt.PenStyle.DashLine)
        while len(self._seam_lines) < needed:
            for plot in self.plots:
                line = pg.InfiniteLine(angle=90, pen=pen)
                plot.addItem(line, ignoreBounds=True)
                self._seam_lines.append((plot, line))
        for number, (plot, line) in enumerate(self._seam_lines):
            if number < needed:
                line.setValue(seams[number // len(self.plots)] / FPS)
                line.show()
            else:
                line.hide()
