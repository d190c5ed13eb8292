"""What the timeline draws over its blocks for others: seam scores and sampling badges.

The seam controls set `view.seam_scores` (amd_core.evaluation.seam_score.SeamScore) and the
sampling controls `view.block_badges` (segment id -> short text); the view calls these to draw
them and to find the seam under the mouse.
"""

from __future__ import annotations

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QFont, QPainter, QPainterPath, QPen

SEAM_MARK = 5  # half the size of a seam's diamond, pixels
SEAM_GRAB = 6  # pixels either side of a seam's mark that hover or click it
SEAM_OK = QColor(120, 200, 140)
SEAM_WARNING = QColor(240, 90, 50)
BADGE_COLOUR = QColor(30, 30, 34, 210)


def seam_centre(view, score) -> QPointF:
    from amd_studio.ui.timeline_view import BLOCK_TOP

    return QPointF(view.x_of(score.frame), BLOCK_TOP + SEAM_MARK + 1)


def seam_at(view, point: QPointF):
    """The seam score whose mark is under `point`, or None."""
    for score in getattr(view, "seam_scores", ()):
        centre = seam_centre(view, score)
        if abs(point.x() - centre.x()) <= SEAM_GRAB and abs(point.y() - centre.y()) <= SEAM_GRAB + 2:
            return score
    return None


def paint_seams(view, painter: QPainter) -> None:
    """A small diamond at the top of every scored seam: green within the real range, warning colour above."""
    for score in getattr(view, "seam_scores", ()):
        centre = seam_centre(view, score)
        diamond = QPainterPath(centre + QPointF(0, -SEAM_MARK))
        for offset in (QPointF(SEAM_MARK, 0), QPointF(0, SEAM_MARK), QPointF(-SEAM_MARK, 0)):
            diamond.lineTo(centre + offset)
        diamond.closeSubpath()
        painter.setPen(QPen(QColor(20, 20, 22), 1.2))
        painter.setBrush(SEAM_WARNING if score.above_real else SEAM_OK)
        painter.drawPath(diamond)
    painter.setBrush(Qt.BrushStyle.NoBrush)


def paint_badge(painter: QPainter, rect: QRectF, text: str) -> None:
    """A small dark label in the block's lower right corner: the segment's own sampling."""
    font = QFont(painter.font())
    font.setPointSize(7)
    painter.save()
    painter.setFont(font)
    width = painter.fontMetrics().horizontalAdvance(text) + 8
    if width > rect.width() - 24:
        text, width = "S", painter.fontMetrics().horizontalAdvance("S") + 8  # a narrow block: just the sign
    badge = QRectF(rect.right() - width - 20, rect.bottom() - 21, width, 13)
    painter.setPen(Qt.PenStyle.NoPen)
    painter.setBrush(BADGE_COLOUR)
    painter.drawRoundedRect(badge, 3, 3)
    painter.setPen(QColor(235, 235, 240))
    painter.drawText(badge, Qt.AlignmentFlag.AlignCenter, text)
    painter.restore()
