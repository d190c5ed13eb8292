"""Text drawn over the 3D view: the frame counter and the second view's name.

Painted here into small images (a dark, translucent rounded box with light monospace text),
which the viewport lays over its scene in GL: the scene is a native window of its own, and
sibling widgets would be hidden under it. Nothing here takes the mouse, so dragging over the
text still orbits the camera.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QRectF, Qt
from PySide6.QtGui import QColor, QFont, QFontInfo, QFontMetrics, QGuiApplication, QImage, QPainter

from amd_core.motion_format import FPS

BOX_COLOUR = QColor(10, 12, 14, 150)
TEXT_COLOUR = QColor("#f2f2f2")
PADDING = (7, 3)  # logical pixels left and right, above and below the text
CORNER_RADIUS = 3.0


def frame_counter_text(frame: float, motion) -> str:
    """'frame 42 / 120   2.10 s   segment 2 / 3' for a TimelineMotion at a fractional frame."""
    total = motion.frames if motion is not None else 0
    if total == 0:
        return "no motion yet: generate a segment"
    current = int(min(max(frame, 0.0), total - 1))
    segments = max(len(motion.starts), 1)
    segment = int(motion.segment_index[current]) + 1 if len(motion.segment_index) else 1
    return f"frame {current} / {total}   {current / FPS:.2f} s   segment {segment} / {segments}"


def overlay_font() -> QFont:
    """Monospace at the interface's text size, in pixels: measured and painted alike whatever
    resolution the image it is painted into claims."""
    font = QFont("monospace")
    font.setStyleHint(QFont.StyleHint.TypeWriter)
    font.setPixelSize(QFontInfo(QGuiApplication.font()).pixelSize())
    return font


class OverlayText:
    """One line of text over the view: what it says, whether it shows, and its picture."""

    def __init__(self, name: str, text: str = "", visible: bool = True):
        self.name = name
        self.visible = visible
        self._text = text
        self._font = overlay_font()
        self._pixels: np.ndarray | None = None
        self._ratio = 0.0

    @property
    def text(self) -> str:
        return self._text

    def set_text(self, text: str) -> None:
        if text != self._text:
            self._text, self._pixels = text, None

    def size(self) -> tuple[int, int]:
        """Width and height of the box, in logical pixels."""
        metrics = QFontMetrics(self._font)
        return metrics.horizontalAdvance(self._text) + 2 * PADDING[0], metrics.height() + 2 * PADDING[1]

    def pixels(self, ratio: float) -> np.ndarray:
        """The box at `ratio` device pixels per logical one: (H, W, 4) uint8, premultiplied RGBA,
        the top row first. The same array until the text or the ratio changes."""
        if self._pixels is None or ratio != self._ratio:
            self._pixels, self._ratio = self._paint(ratio), ratio
        return self._pixels

    def _paint(self, ratio: float) -> np.ndarray:
        width, height = self.size()
        image = QImage(max(round(width * ratio), 1), max(round(height * ratio), 1),
                       QImage.Format.Format_RGBA8888_Premultiplied)
        image.setDevicePixelRatio(ratio)
        image.fill(Qt.GlobalColor.transparent)
        painter = QPainter(image)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setRenderHint(QPainter.RenderHint.TextAntialiasing)
        painter.setPen(Qt.PenStyle.NoPen)
        painter.setBrush(BOX_COLOUR)
        box = QRectF(0, 0, width, height)
        painter.drawRoundedRect(box, CORNER_RADIUS, CORNER_RADIUS)
        painter.setFont(self._font)
        painter.setPen(TEXT_COLOUR)
        painter.drawText(box, Qt.AlignmentFlag.AlignCenter, self._text)
        painter.end()
        rows, row_bytes = image.height(), image.bytesPerLine()
        data = np.frombuffer(image.constBits(), np.uint8, count=row_bytes * rows).reshape(rows, row_bytes)
        return data[:, : image.width() * 4].reshape(rows, image.width(), 4).copy()
