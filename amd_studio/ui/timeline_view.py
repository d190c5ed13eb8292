"""The timeline editor: a time ruler with the playhead, and the segments as blocks under it.

Block width is the segment's duration. Click selects, Shift+click selects the range up to
another block, double-click edits the prompt in place, dragging a block (or a selected
range) reorders, dragging its right edge sets its duration, dragging on the ruler scrubs.
Ctrl+wheel zooms around the mouse, the wheel or the scroll bar scrolls a zoomed-in view, and
the view follows the playhead. Every edit goes through the `TimelineEditor`, so it is undoable.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from PySide6.QtCore import QEvent, QPointF, QRect, QRectF, QSize, Qt, Signal
from PySide6.QtGui import (
    QAction,
    QBrush,
    QColor,
    QFont,
    QFontMetrics,
    QMouseEvent,
    QPainter,
    QPainterPath,
    QPen,
    QWheelEvent,
)
from PySide6.QtWidgets import QLineEdit, QMenu, QScrollBar, QSizePolicy, QToolTip, QWidget

from amd_core.errors import AmdError, InvalidInputError
from amd_core.timeline import FPS, MAX_FRAMES, MIN_FRAMES, Segment, SegmentState
from amd_studio.ui import timeline_blocking, timeline_marks
from amd_studio.ui.palette import segment_colour
from amd_studio.ui.selection import Selection
from amd_studio.ui.timeline_zoom import TimelineZoom
from amd_studio.ui.undo import TimelineEditor

RULER_HEIGHT = 24
BLOCK_TOP = RULER_HEIGHT + 6
BLOCK_HEIGHT = 62
MARGIN = 10
EDGE_GRAB = 6  # pixels either side of a block's right edge that grab the edge
DRAG_START = 6  # pixels of motion before a press on a block becomes a drag
SCROLLBAR_HEIGHT = 12
VIEW_HEIGHT = BLOCK_TOP + BLOCK_HEIGHT + 6 + SCROLLBAR_HEIGHT + 2
ZOOM_STEP = 1.25  # scale change per wheel notch
WHEEL_SCROLL = 0.15  # share of the view one wheel notch scrolls
PLAYHEAD_HEAD = 5  # half the width of the playhead's triangle
PLAYHEAD_COLOUR = QColor(255, 70, 70)

STATE_COLOURS = {
    SegmentState.EMPTY: QColor(90, 90, 96),
    SegmentState.QUEUED: QColor(120, 140, 170),
    SegmentState.STALE: QColor(200, 150, 60),
    SegmentState.FAILED: QColor(220, 60, 60),
}


class _Drag(enum.Enum):
    NONE = 0
    SCRUB = 1
    PRESSED = 2  # on a block, not yet moved far enough to be a drag
    REORDER = 3
    RESIZE = 4


@dataclass
class _DragState:
    kind: _Drag = _Drag.NONE
    index: int = -1
    press_x: float = 0.0
    x: float = 0.0
    frames: int = 0  # preview duration while resizing
    pixels_per_frame: float = 1.0  # frozen during a resize so the block does not jump
    first: int = -1  # the blocks a reorder moves: first..last (a selected range, or `index`)
    last: int = -1


class TimelineView(QWidget):
    """Draws `editor.timeline`; reports scrubbing as `seek_requested(frame)`."""

    seek_requested = Signal(float)
    prompt_editor_closed = Signal()
    view_changed = Signal()  # zoomed or scrolled: views sharing the frame axis redraw

    def __init__(self, editor: TimelineEditor, selection: Selection, parent: QWidget | None = None):
        super().__init__(parent)
        self.editor = editor
        self.selection = selection
        self.playhead = 0.0
        self.loop_range: tuple[float, float] | None = None
        self.context_actions: list[QAction] = []
        # What a block warns about, by segment id (its motion leaves the stage, ...): a sign on
        # the block and lines in its tooltip. Set by whoever checks (the stage controls).
        self.block_warnings: dict[str, tuple[str, ...]] = {}
        # Drawn for the seam and sampling controls (timeline_marks): seam scores at the seams,
        # a badge on a block whose segment has its own sampling, and a seam's context menu.
        self.seam_scores: list = []
        self.block_badges: dict[str, str] = {}
        self.seam_menu_actions = None  # callable(SeamScore) -> list[QAction]
        self._drag = _DragState()
        self._prompt_edit: QLineEdit | None = None
        self._prompt_index = -1
        self._connected = None
        self._painted_layout: tuple[int, ...] | None = None
        self.zoom = TimelineZoom()
        self._playing = False
        # A hand scroll while playing holds the view until the playhead is back in it.
        self._follow_held = False
        self._syncing_scrollbar = False
        self.scrollbar = QScrollBar(Qt.Orientation.Horizontal, self)
        self.scrollbar.setObjectName("timelineScrollBar")
        self.scrollbar.valueChanged.connect(self._on_scrollbar)
        self.scrollbar.hide()
        self.setMouseTracking(True)
        self.setFocusPolicy(Qt.FocusPolicy.StrongFocus)
        self.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Fixed)
        self.setMinimumHeight(VIEW_HEIGHT)
        self.setAccessibleName("Timeline")
        selection.changed.connect(self.update)
        self.bind_timeline()

    def sizeHint(self) -> QSize:
        return QSize(900, VIEW_HEIGHT)

    def bind_timeline(self) -> None:
        """Follow `editor.timeline` (call again after the document was replaced)."""
        if self._connected is not None:
            self._connected.segment_changed.disconnect(self._on_segment_changed)
            self._connected.structure_changed.disconnect(self._on_structure_changed)
            self._connected.settings_changed.disconnect(self._on_structure_changed)
        self._connected = self.editor.timeline
        self._connected.segment_changed.connect(self._on_segment_changed)
        self._connected.structure_changed.connect(self._on_structure_changed)
        self._connected.settings_changed.connect(self._on_structure_changed)
        self._painted_layout = None
        self.zoom.fit()
        self._refresh_view()

    def _layout(self) -> tuple[int, ...]:
        return tuple(self.editor.timeline.start_frames()) + (self.editor.timeline.total_frames(),)

    def _on_segment_changed(self, index: int) -> None:
        # Progress updates arrive every sampling step: repaint only that block when no block
        # moved, the whole row when a length changed.
        if self._layout() == self._painted_layout and 0 <= index < len(self.editor.timeline):
            self.update(self.block_rect(index).adjusted(-3, -6, 3, 3).toAlignedRect())
        else:
            self._refresh_view()

    def _on_structure_changed(self) -> None:
        if self._prompt_edit is not None and self._prompt_index >= len(self.editor.timeline):
            self.close_prompt_editor(commit=False)
        self._refresh_view()

    # ----- geometry (frames to pixels through the zoom and scroll)
    def _zoom(self) -> TimelineZoom:
        self.zoom.set_extent(self.width() - 2 * MARGIN, self.editor.timeline.total_frames())
        return self.zoom

    def pixels_per_frame(self) -> float:
        return self._zoom().scale

    def x_of(self, frame: float) -> float:
        return MARGIN + self._zoom().x_of(frame)

    def frame_at(self, x: float) -> float:
        return self._zoom().frame_at(x - MARGIN)

    def block_rect(self, index: int) -> QRectF:
        timeline = self.editor.timeline
        start = timeline.start_frames()[index]
        frames = timeline[index].display_frames
        return QRectF(self.x_of(start), BLOCK_TOP, frames * self.pixels_per_frame(), BLOCK_HEIGHT)

    def block_at(self, point: QPointF) -> int | None:
        for index in range(len(self.editor.timeline)):
            if self.block_rect(index).adjusted(0, 0, EDGE_GRAB, 0).contains(point):
                return index
        return None

    def _on_right_edge(self, index: int, x: float) -> bool:
        return abs(x - self.block_rect(index).right()) <= EDGE_GRAB

    def _drop_position(self, x: float) -> int:
        """Gap index 0..len where a dragged block would land."""
        for index in range(len(self.editor.timeline)):
            if x < self.block_rect(index).center().x():
                return index
        return len(self.editor.timeline)

    # ----- mouse
    def mousePressEvent(self, event: QMouseEvent) -> None:
        position = event.position()
        if event.button() != Qt.MouseButton.LeftButton:
            return super().mousePressEvent(event)
        self.setFocus()
        if position.y() < BLOCK_TOP:
            self._drag = _DragState(_Drag.SCRUB)
            self._scrub(position.x())
            return
        index = self.block_at(position)
        if index is None:
            self.selection.select(None)
            return
        if event.modifiers() & Qt.KeyboardModifier.ShiftModifier:
            self.selection.extend_to(index)
            return
        selected = self.selection.indices
        if self._on_right_edge(index, position.x()):
            self.selection.select(index)
            segment = self.editor.timeline[index]
            self._drag = _DragState(_Drag.RESIZE, index, position.x(), position.x(),
                                    segment.display_frames, self.pixels_per_frame())
        elif index in selected and len(selected) > 1:
            # a press inside a range drags the whole range; a click without dragging selects one
            self._drag = _DragState(_Drag.PRESSED, index, position.x(), position.x(),
                                    first=selected[0], last=selected[-1])
        else:
            self.selection.select(index)
            self._drag = _DragState(_Drag.PRESSED, index, position.x(), position.x(), first=index, last=index)

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        x = event.position().x()
        drag = self._drag
        if drag.kind is _Drag.NONE:
            index = self.block_at(event.position())
            edge = index is not None and self._on_right_edge(index, x)
            self.setCursor(Qt.CursorShape.SizeHorCursor if edge else Qt.CursorShape.ArrowCursor)
            return
        drag.x = x
        if drag.kind is _Drag.SCRUB:
            self._scrub(x)
        elif drag.kind is _Drag.PRESSED and abs(x - drag.press_x) >= DRAG_START:
            drag.kind = _Drag.REORDER
            self.setCursor(Qt.CursorShape.ClosedHandCursor)
        elif drag.kind is _Drag.RESIZE:
            rect = self.block_rect(drag.index)
            frames = round((x - rect.left()) / drag.pixels_per_frame)
            drag.frames = int(min(max(frames, MIN_FRAMES), MAX_FRAMES))
        self.update()

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        drag, self._drag = self._drag, _DragState()
        self.setCursor(Qt.CursorShape.ArrowCursor)
        try:
            if drag.kind is _Drag.REORDER:
                self._drop(drag, self._drop_position(event.position().x()))
            elif drag.kind is _Drag.PRESSED and drag.first != drag.last:
                self.selection.select(drag.index)
            elif drag.kind is _Drag.RESIZE:
                if drag.frames != self.editor.timeline[drag.index].display_frames:
                    self.editor.set_frames(drag.index, drag.frames)
        except AmdError as error:
            self.window().statusBar().showMessage(str(error), 6000)
        self.update()

    def _drop(self, drag: _DragState, gap: int) -> None:
        """Move the dragged block (or range) to gap `gap`: one undo step."""
        count = drag.last - drag.first + 1
        if drag.first <= gap <= drag.last + 1:
            return  # dropped onto itself
        destination = gap if gap < drag.first else gap - count
        if count == 1:
            self.editor.move(drag.first, destination)
        else:
            self.editor.move_range(drag.first, drag.last, destination)

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:
        index = self.block_at(event.position())
        if index is not None and event.position().y() >= BLOCK_TOP:
            self.open_prompt_editor(index)

    def contextMenuEvent(self, event) -> None:
        seam = timeline_marks.seam_at(self, QPointF(event.pos()))
        if seam is not None and self.seam_menu_actions is not None:
            menu = QMenu(self)
            menu.addActions(self.seam_menu_actions(seam))
            menu.exec(event.globalPos())
            return
        index = self.block_at(QPointF(event.pos()))
        if index is not None and index not in self.selection.indices:
            self.selection.select(index)  # inside a range the menu acts on the range
        if self.context_actions:
            menu = QMenu(self)
            menu.addActions(self.context_actions)
            menu.exec(event.globalPos())

    def _scrub(self, x: float) -> None:
        x = min(max(x, MARGIN), self.width() - MARGIN)  # a drag past the edge does not run the view away
        total = self.editor.timeline.total_frames()
        frame = min(max(self.frame_at(x), 0.0), max(total - 1, 0))
        self.seek_requested.emit(frame)

    # ----- zoom and scroll
    def wheelEvent(self, event: QWheelEvent) -> None:
        delta = event.angleDelta()
        if event.modifiers() & Qt.KeyboardModifier.ControlModifier:
            if delta.y():
                self.zoom_at(event.position().x(), ZOOM_STEP ** (delta.y() / 120))
            event.accept()
            return
        notches = (delta.x() or delta.y()) / 120
        if notches and not self._zoom().fitted:
            self.scroll_by_hand(-notches * WHEEL_SCROLL * self.zoom.view_width)
            event.accept()
        else:
            event.ignore()

    def zoom_at(self, x: float, factor: float) -> None:
        """Scale the time axis by `factor`, keeping the frame under `x` (view pixels) in place."""
        if self._zoom().zoom_at(x - MARGIN, factor):
            self._refresh_view()

    def fit_all(self) -> None:
        """Show the whole timeline."""
        self._zoom().fit()
        self._refresh_view()

    def zoom_to_selection(self) -> None:
        """Fill the view with the selected segments."""
        indices = self.selection.indices
        if not indices:
            raise InvalidInputError("select a segment to zoom to: click its block (Shift+click another for a range)")
        starts = self.editor.timeline.start_frames()
        last = indices[-1]
        self._zoom().show_frames(starts[indices[0]], starts[last] + self.editor.timeline[last].display_frames)
        self._refresh_view()

    def scroll_by_hand(self, pixels: float) -> None:
        """A scroll the user made: while playing, the view stays where they put it until the
        playhead comes back into it; while paused nothing moves it but the playhead moving."""
        if self._zoom().scroll_by(pixels):
            self._follow_held = self._playing and not self._playhead_in_view()
            self._refresh_view()

    def set_playing(self, playing: bool) -> None:
        """Playback started or stopped: a new start follows the playhead again."""
        self._playing = bool(playing)
        self._follow_held = False
        if self._playing and self._zoom().follow(self.playhead):
            self._refresh_view()

    def visible_frames(self) -> tuple[float, float]:
        return self._zoom().visible_frames()

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self.scrollbar.setGeometry(MARGIN, self.height() - SCROLLBAR_HEIGHT - 2, max(self.width() - 2 * MARGIN, 1),
                                   SCROLLBAR_HEIGHT)
        self._refresh_view()

    def _refresh_view(self) -> None:
        """After the scale, the scroll or the timeline's length changed: scroll bar, repaint,
        and the lanes that share the frame axis."""
        zoom = self._zoom()
        self._syncing_scrollbar = True
        try:
            self.scrollbar.setRange(0, math.ceil(zoom.max_scroll))
            self.scrollbar.setPageStep(max(int(zoom.view_width), 1))
            self.scrollbar.setSingleStep(max(int(zoom.view_width * WHEEL_SCROLL), 1))
            self.scrollbar.setValue(round(zoom.scroll))
        finally:
            self._syncing_scrollbar = False
        self.scrollbar.setVisible(not zoom.fitted)
        self.update()
        self.view_changed.emit()

    def _on_scrollbar(self, value: int) -> None:
        if not self._syncing_scrollbar:
            self.scroll_by_hand(value - self.zoom.scroll)

    # ----- prompt editing in place
    def open_prompt_editor(self, index: int) -> None:
        self.close_prompt_editor(commit=True)
        rect = self.block_rect(index).adjusted(3, 3, -3, 0).toRect()
        rect.setHeight(24)
        editor = QLineEdit(self.editor.timeline[index].prompt, self)
        editor.setObjectName("promptEditor")
        editor.setGeometry(rect)
        editor.selectAll()
        editor.returnPressed.connect(lambda: self.close_prompt_editor(commit=True))
        editor.editingFinished.connect(lambda: self.close_prompt_editor(commit=True))
        editor.installEventFilter(self)
        self._prompt_edit, self._prompt_index = editor, index
        editor.show()
        editor.setFocus()

    def close_prompt_editor(self, commit: bool) -> None:
        editor, index = self._prompt_edit, self._prompt_index
        if editor is None:
            return
        self._prompt_edit, self._prompt_index = None, -1
        text = editor.text()
        editor.removeEventFilter(self)
        editor.hide()
        editor.deleteLater()
        if commit and 0 <= index < len(self.editor.timeline):
            try:
                self.editor.set_prompt(index, text)
            except AmdError as error:
                self.window().statusBar().showMessage(str(error), 6000)
        self.prompt_editor_closed.emit()
        self.setFocus()

    def eventFilter(self, watched, event) -> bool:
        keys = (event.Type.KeyPress, event.Type.ShortcutOverride)
        if watched is self._prompt_edit and event.type() in keys and event.key() == Qt.Key.Key_Escape:
            if event.type() == event.Type.ShortcutOverride:
                event.accept()  # Escape belongs to the editor, not to "Cancel generation"
                return True
            self.close_prompt_editor(commit=False)
            return True
        return super().eventFilter(watched, event)

    # ----- painting
    def set_playhead(self, frame: float) -> None:
        if frame == self.playhead:
            return
        old = self.x_of(self.playhead)
        self.playhead = frame
        if self._follow_held and self._playhead_in_view():
            self._follow_held = False
        if not self._follow_held and self._zoom().follow(frame):
            self._refresh_view()  # the playhead ran out of view: turn the page
            return
        # repaint only the strips the playhead left and entered
        self.update(self.playhead_strip(old))
        self.update(self.playhead_strip(self.x_of(frame)))

    def playhead_strip(self, x: float) -> QRect:
        """The pixels a playhead drawn at `x` covers: its triangle and antialiased edges."""
        reach = PLAYHEAD_HEAD + 3
        return QRect(math.floor(x) - reach, 0, 2 * reach + 1, self.height())

    def _playhead_in_view(self) -> bool:
        low, high = self._zoom().visible_frames()
        return low <= self.playhead <= high

    def paintEvent(self, event) -> None:
        self._painted_layout = self._layout()
        painter = QPainter(self)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.fillRect(self.rect(), QColor(32, 33, 36))
        self._paint_ruler(painter)
        timeline = self.editor.timeline
        selected = set(self.selection.indices)
        self._paint_selection_span(painter)
        for index, segment in enumerate(timeline.segments):
            rect = self.block_rect(index)
            if self._drag.kind is _Drag.RESIZE and index == self._drag.index:
                rect.setWidth(self._drag.frames * self._drag.pixels_per_frame)
            if self._drag.kind is _Drag.REORDER and self._drag.first <= index <= self._drag.last:
                rect.translate(self._drag.x - self._drag.press_x, -4)
                painter.setOpacity(0.75)
            self._paint_block(painter, rect, index, segment, index in selected)
            painter.setOpacity(1.0)
        if not timeline.segments:
            painter.setPen(QColor(170, 170, 170))
            painter.drawText(self.rect().adjusted(0, BLOCK_TOP, 0, 0), Qt.AlignmentFlag.AlignCenter,
                             "No segments yet: Segment > Add segment (Ctrl+N)")
        if self._drag.kind is _Drag.REORDER:
            gap = self._drop_position(self._drag.x)
            x = self.x_of(0) if gap == 0 else self.block_rect(gap - 1).right()
            painter.setPen(QPen(QColor(255, 255, 255), 3))
            painter.drawLine(QPointF(x, BLOCK_TOP - 2), QPointF(x, BLOCK_TOP + BLOCK_HEIGHT + 2))
        timeline_marks.paint_seams(self, painter)
        self._paint_playhead(painter)
        painter.end()

    def _paint_ruler(self, painter: QPainter) -> None:
        painter.fillRect(QRectF(0, 0, self.width(), RULER_HEIGHT), QColor(44, 45, 50))
        total = self.editor.timeline.total_frames()
        ppf = self.pixels_per_frame()
        if self.loop_range is not None:
            low, high = self.loop_range
            painter.fillRect(QRectF(self.x_of(low), 0, (high - low) * ppf, RULER_HEIGHT),
                             QColor(80, 120, 200, 110))
        seconds_per_label = next(s for s in (1, 2, 5, 10, 30, 60, 1e9) if s * FPS * ppf >= 48)
        painter.setFont(QFont(self.font().family(), 8))
        second = 0
        while second * FPS <= max(total, 1):
            x = self.x_of(second * FPS)
            major = second % seconds_per_label == 0
            painter.setPen(QColor(170, 170, 175) if major else QColor(95, 95, 100))
            painter.drawLine(QPointF(x, RULER_HEIGHT - (10 if major else 5)), QPointF(x, RULER_HEIGHT))
            if major:
                painter.drawText(QPointF(x + 3, 11), f"{second}s")
            second += 1

    def _paint_block(self, painter: QPainter, rect: QRectF, index: int, segment: Segment,
                     selected: bool) -> None:
        state = segment.status.state
        base = QColor(*segment_colour(index))
        fill = base if state in (SegmentState.DONE, SegmentState.GENERATING) else base.darker(230)
        path = QPainterPath()
        path.addRoundedRect(rect.adjusted(1, 0, -1, 0), 5, 5)
        painter.fillPath(path, fill)
        if state is SegmentState.STALE:
            painter.fillPath(path, QBrush(QColor(255, 200, 80, 90), Qt.BrushStyle.BDiagPattern))
        if state is SegmentState.GENERATING:
            done = QRectF(rect.left() + 1, rect.bottom() - 6, (rect.width() - 2) * segment.status.progress, 5)
            painter.fillRect(done, QColor(255, 255, 255))
        border = QColor(255, 255, 255) if selected else STATE_COLOURS.get(state, base.darker(150))
        painter.setPen(QPen(border, 2.5 if selected else 1.2))
        painter.drawPath(path)
        if segment.frames is not None and segment.take is not None and segment.frames != segment.take.feature_rows \
                and not (self._drag.kind is _Drag.RESIZE and index == self._drag.index):
            # the length asked for, until a regeneration makes the take that long
            asked = QRectF(rect.left() + 1, rect.top() + 2, segment.frames * self.pixels_per_frame() - 2,
                           rect.height() - 4)
            painter.setPen(QPen(QColor(255, 220, 120), 1.5, Qt.PenStyle.DashLine))
            painter.setBrush(Qt.BrushStyle.NoBrush)
            painter.drawRoundedRect(asked, 5, 5)

        dark_text = state in (SegmentState.DONE, SegmentState.GENERATING) and base.lightness() > 140
        painter.setPen(QColor(20, 20, 20) if dark_text else QColor(235, 235, 235))
        painter.setFont(self.label_font())
        inner = self.label_rect(rect)
        metrics = painter.fontMetrics()
        warned = bool(self.block_warnings.get(segment.id))
        glyphs = timeline_blocking.glyph_room(rect, segment, warned)
        title = self.fitted_title(index, metrics, inner.width() - (18 if warned else 0) - glyphs)
        if warned:
            self._paint_warning(painter, QPointF(rect.right() - 15, rect.top() + 5))
        timeline_blocking.paint_blocking(painter, rect, segment, warned)
        painter.drawText(inner, Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignTop, title)
        details = metrics.elidedText(self.block_details(index), Qt.TextElideMode.ElideRight,
                                     int(inner.width() - 14))
        painter.drawText(inner, Qt.AlignmentFlag.AlignLeft | Qt.AlignmentFlag.AlignBottom, details)
        if segment.locked:
            self._paint_lock(painter, QPointF(rect.right() - 14, rect.bottom() - 20))
        if self.block_badges.get(segment.id):
            timeline_marks.paint_badge(painter, rect, self.block_badges[segment.id])

    # ----- block labels that stay readable however narrow the block
    def label_font(self) -> QFont:
        return QFont(self.font().family(), 8)

    @staticmethod
    def label_rect(rect: QRectF) -> QRectF:
        """Where a block's two lines of text go: less padding on a narrow block."""
        pad = 6 if rect.width() > 60 else 2
        return rect.adjusted(pad, 4, -pad, -8)

    def fitted_title(self, index: int, metrics: QFontMetrics, width: float) -> str:
        """The block's first line in `width` pixels: its number, then as much of its prompt as
        fits (elided); just the number when no letter of the prompt fits."""
        number = f"{index + 1}"
        prompt = self.editor.timeline[index].prompt
        full = f"{number}  {prompt}"
        if metrics.horizontalAdvance(full) <= width:
            return full
        room = int(width - metrics.horizontalAdvance(number + "  "))
        rest = metrics.elidedText(prompt, Qt.TextElideMode.ElideRight, room) if room > 0 else ""
        if not rest.rstrip("…").strip():
            return number
        return f"{number}  {rest}"

    def block_title(self, index: int) -> str:
        """The first line block `index` shows now."""
        segment = self.editor.timeline[index]
        warned = bool(self.block_warnings.get(segment.id))
        rect = self.block_rect(index)
        glyphs = timeline_blocking.glyph_room(rect, segment, warned)
        width = self.label_rect(rect).width() - (18 if warned else 0) - glyphs
        return self.fitted_title(index, QFontMetrics(self.label_font()), width)

    def _paint_selection_span(self, painter: QPainter) -> None:
        """A band under the ruler across a selected range, so a range reads as one."""
        indices = self.selection.indices
        if len(indices) < 2 or self._drag.kind is _Drag.REORDER:
            return
        left = self.block_rect(indices[0]).left()
        right = self.block_rect(indices[-1]).right()
        painter.fillRect(QRectF(left, RULER_HEIGHT + 1, right - left, BLOCK_TOP - RULER_HEIGHT - 2),
                         QColor(255, 255, 255, 150))

    def block_details(self, index: int) -> str:
        """The block's second line: its length (the one asked for, when the take is not that long
        yet), its state and which take it shows."""
        segment = self.editor.timeline[index]
        if self._drag.kind is _Drag.RESIZE and index == self._drag.index:
            frames = self._drag.frames
        else:
            frames = segment.display_frames
        length = f"{frames / FPS:.1f} s"
        if segment.frames is not None and segment.take is not None and segment.frames != frames:
            length = f"{frames / FPS:.1f} → {segment.frames / FPS:.1f} s"
        auto = " auto" if segment.frames is None and segment.take is None else ""
        details = f"{length}{auto} · {segment.status.label()}"
        if len(segment.takes) > 1:
            details += f" · take {segment.active_take + 1}/{len(segment.takes)}"
        return details

    @staticmethod
    def _paint_warning(painter: QPainter, at: QPointF) -> None:
        """A small amber warning triangle with its top at `at` (the painter's pen and brush kept
        for the block's title drawn after it)."""
        painter.save()
        triangle = QPainterPath(at)
        triangle.lineTo(at + QPointF(7, 12))
        triangle.lineTo(at + QPointF(-7, 12))
        triangle.closeSubpath()
        painter.setPen(QPen(QColor(40, 30, 10), 1.0))
        painter.setBrush(QColor(240, 175, 40))
        painter.drawPath(triangle)
        painter.setPen(QPen(QColor(40, 30, 10), 1.6))
        painter.drawLine(at + QPointF(0, 4), at + QPointF(0, 7.5))
        painter.drawPoint(at + QPointF(0, 10))
        painter.restore()

    def block_tooltip(self, index: int) -> str:
        """The block's tooltip: its prompt, where it goes on the stage, and its warnings."""
        segment = self.editor.timeline[index]
        lines = [f"{index + 1}. {segment.prompt}", self.block_details(index)]
        lines += timeline_blocking.blocking_lines(segment)
        lines += [f"⚠ {warning}" for warning in self.block_warnings.get(segment.id, ())]
        if self.block_badges.get(segment.id):
            lines.append(f"Own sampling: {self.block_badges[segment.id]}")
        return "\n".join(lines)

    def event(self, event) -> bool:
        if event.type() == QEvent.Type.ToolTip:
            seam = timeline_marks.seam_at(self, QPointF(event.pos()))
            if seam is not None:
                QToolTip.showText(event.globalPos(), seam.describe(), self)
                return True
            index = self.block_at(QPointF(event.pos()))
            if index is None:
                QToolTip.hideText()
                event.ignore()
            else:
                QToolTip.showText(event.globalPos(), self.block_tooltip(index), self)
            return True
        return super().event(event)

    @staticmethod
    def _paint_lock(painter: QPainter, at: QPointF) -> None:
        painter.setPen(QPen(QColor(250, 250, 250), 1.6))
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.drawArc(QRectF(at.x() + 1.5, at.y(), 7, 8), 0, 180 * 16)
        painter.setBrush(QColor(250, 250, 250))
        painter.drawRect(QRectF(at.x(), at.y() + 4, 10, 7))
        painter.setBrush(Qt.BrushStyle.NoBrush)

    def _paint_playhead(self, painter: QPainter) -> None:
        x = self.x_of(self.playhead)
        painter.setPen(QPen(PLAYHEAD_COLOUR, 2))
        painter.drawLine(QPointF(x, 0), QPointF(x, self.height()))
        painter.setBrush(PLAYHEAD_COLOUR)
        painter.drawPolygon([QPointF(x - PLAYHEAD_HEAD, 0), QPointF(x + PLAYHEAD_HEAD, 0), QPointF(x, 7)])
