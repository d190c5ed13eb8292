"""What a timeline block shows of its segment's blocking: a pin when it has an end mark, a path
glyph when it follows a floor path, and the lines its tooltip says about them.

The timeline view calls these for each block; the glyphs sit in the block's top right corner,
left of its warning sign, and a block too narrow for them keeps what fits (the pin first).
"""

from __future__ import annotations

import math

from PySide6.QtCore import QPointF, QRectF
from PySide6.QtGui import QColor, QPainter, QPainterPath, QPen

from amd_core.stage import path_length
from amd_core.timeline import Segment

GLYPH_SIZE = 12  # pixels, each glyph's square
GLYPH_GAP = 2
WARNING_ROOM = 18  # the warning sign's width at the block's top right
TITLE_ROOM = 24  # pixels a block keeps for its number before it gives up a glyph
GLYPH_FILL = QColor(250, 250, 250)
GLYPH_OUTLINE = QColor(25, 25, 30)
MARK, PATH = "mark", "path"


def blocking_kinds(segment: Segment) -> tuple[str, ...]:
    """The glyphs the segment's block shows, in order from the right: its mark, then its path."""
    kinds = []
    if segment.mark is not None:
        kinds.append(MARK)
    if len(segment.path) >= 2:  # one point is not a path yet: the generator ignores it
        kinds.append(PATH)
    return tuple(kinds)


def glyph_rects(rect: QRectF, segment: Segment, warned: bool) -> list[tuple[str, QRectF]]:
    """Where each of the block's glyphs is drawn (block rect `rect`), those that fit."""
    right = rect.right() - (WARNING_ROOM + 6 if warned else 6)
    placed = []
    for kind in blocking_kinds(segment):
        left = right - GLYPH_SIZE
        if left - rect.left() < TITLE_ROOM:
            break
        placed.append((kind, QRectF(left, rect.top() + 5, GLYPH_SIZE, GLYPH_SIZE)))
        right = left - GLYPH_GAP
    return placed


def glyph_room(rect: QRectF, segment: Segment, warned: bool) -> float:
    """Pixels of the block's first line the glyphs take."""
    placed = glyph_rects(rect, segment, warned)
    return len(placed) * (GLYPH_SIZE + GLYPH_GAP)


def paint_blocking(painter: QPainter, rect: QRectF, segment: Segment, warned: bool) -> None:
    """The pin and path glyphs of the segment's block, white with a dark outline on any colour."""
    placed = glyph_rects(rect, segment, warned)
    if not placed:
        return
    painter.save()
    for kind, box in placed:
        if kind == MARK:
            _paint_pin(painter, box)
        else:
            _paint_path(painter, box)
    painter.restore()


def _paint_pin(painter: QPainter, box: QRectF) -> None:
    """A map pin: a round head over a point, a hole in the head."""
    centre = QPointF(box.center().x(), box.top() + 4.5)
    pin = QPainterPath(QPointF(box.center().x(), box.bottom()))
    pin.lineTo(centre + QPointF(-3.6, 2.0))
    pin.arcTo(QRectF(centre.x() - 4.2, centre.y() - 4.2, 8.4, 8.4), 210, -240)
    pin.closeSubpath()
    painter.setPen(QPen(GLYPH_OUTLINE, 1.2))
    painter.setBrush(GLYPH_FILL)
    painter.drawPath(pin)
    painter.setBrush(GLYPH_OUTLINE)
    painter.setPen(QPen(GLYPH_OUTLINE, 0))
    painter.drawEllipse(centre, 1.4, 1.4)


def _paint_path(painter: QPainter, box: QRectF) -> None:
    """A curve between two dots, the way a floor path is drawn on the stage."""
    start = QPointF(box.left() + 2, box.bottom() - 2)
    end = QPointF(box.right() - 2, box.top() + 2)
    curve = QPainterPath(start)
    curve.cubicTo(QPointF(box.right() + 1, box.bottom() - 1), QPointF(box.left() - 1, box.top() + 1), end)
    for pen in (QPen(GLYPH_OUTLINE, 3.6), QPen(GLYPH_FILL, 1.6)):
        painter.setPen(pen)
        painter.setBrush(QColor(0, 0, 0, 0))
        painter.drawPath(curve)
    painter.setPen(QPen(GLYPH_OUTLINE, 1.0))
    painter.setBrush(GLYPH_FILL)
    for dot in (start, end):
        painter.drawEllipse(dot, 2.0, 2.0)


def blocking_lines(segment: Segment) -> list[str]:
    """The block's tooltip lines about where the segment goes: its mark, its path."""
    lines = []
    mark = segment.mark
    if mark is not None:
        text = f"ends at x {mark.x:.1f}, z {mark.z:.1f} m"
        if mark.facing is not None:
            text += f", facing {round(math.degrees(math.remainder(mark.facing, 2 * math.pi)))}°"
        lines.append(text)
    points = len(segment.path)
    if points >= 2:
        lines.append(f"follows a {points}-point path ({path_length(segment.path):.1f} m)")
    elif points == 1:
        lines.append("has one path point: Alt+click another in the view to make a path")
    return lines
