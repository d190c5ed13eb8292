"""Text drawn over the 3D view: the frame counter and the second view's name.

Child labels of the GL widget (Qt composes them over its picture), transparent to the mouse so
dragging over them still orbits the camera.
"""

from __future__ import annotations

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QLabel, QWidget

from amd_core.motion_format import FPS

OVERLAY_STYLE = (
    "QLabel { background: rgba(10, 12, 14, 150); color: #f2f2f2; padding: 3px 7px;"
    " border-radius: 3px; font-family: monospace; }"
)


def frame_counter_text(frame: float, motion) -> str:
    """'frame 42 / 120   2.10 s   segment 2 / 3' for a TimelineMotion at a fractional frame."""
    total = motion.frames if motion is not None else 0
    if total == 0:
        return "no motion yet: generate a segment"
    current = int(min(max(frame, 0.0), total - 1))
    segments = max(len(motion.starts), 1)
    segment = int(motion.segment_index[current]) + 1 if len(motion.segment_index) else 1
    return f"frame {current} / {total}   {current / FPS:.2f} s   segment {segment} / {segments}"


def overlay_label(parent: QWidget, name: str) -> QLabel:
    label = QLabel(parent)
    label.setObjectName(name)
    label.setStyleSheet(OVERLAY_STYLE)
    label.setAttribute(Qt.WidgetAttribute.WA_TransparentForMouseEvents)
    return label
