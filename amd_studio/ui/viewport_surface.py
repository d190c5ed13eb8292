"""The viewport's GL surface: a QOpenGLWindow embedded in the viewport widget.

A QOpenGLWidget anywhere in a window makes Qt compose the whole window through OpenGL on
every repaint of any widget in it (16-26 ms a flush of a 1280x800 window on a software
rasteriser, for a label's change); a native GL window of its own leaves the rest of the
window painted as plain widgets (under 1 ms).

The surface only draws and passes input on: the viewport widget (its `host`) does the GL work
in `initialize_gl` / `paint_gl`, and gets every mouse press, move, release and wheel turn as
its own event, at the same place, so event filters on it (the stage tool) see them as before.
It never takes the keyboard focus: a click gives the focus to the viewport widget, so the
studio's shortcuts and the viewport's keys keep working after the user clicks in the view.
"""

from __future__ import annotations

from PySide6.QtCore import QCoreApplication, QPoint, QPointF, Qt
from PySide6.QtGui import QMouseEvent, QWheelEvent
from PySide6.QtOpenGL import QOpenGLWindow


class SceneSurface(QOpenGLWindow):
    def __init__(self, host, surface_format):
        super().__init__(QOpenGLWindow.UpdateBehavior.NoPartialUpdate)
        self.host = host  # the Viewport widget
        self.setFormat(surface_format)
        # a focused child window would take the keys from the widgets (and their shortcuts)
        self.setFlag(Qt.WindowType.WindowDoesNotAcceptFocus)

    def initializeGL(self) -> None:
        self.host.initialize_gl()

    def paintGL(self) -> None:
        self.host.paint_gl(self.defaultFramebufferObject())

    # ----- input, handed to the viewport widget
    def mousePressEvent(self, event: QMouseEvent) -> None:
        self._forward(event)

    def mouseDoubleClickEvent(self, event: QMouseEvent) -> None:
        self._forward(event)

    def mouseMoveEvent(self, event: QMouseEvent) -> None:
        self._forward(event)

    def mouseReleaseEvent(self, event: QMouseEvent) -> None:
        self._forward(event)

    def wheelEvent(self, event: QWheelEvent) -> None:
        self._forward(event)

    def _forward(self, event) -> None:
        host = self.host
        if event.type() in (event.Type.MouseButtonPress, event.Type.MouseButtonDblClick) and \
                host.focusPolicy() & Qt.FocusPolicy.ClickFocus:
            # what a click on a widget does by itself; a forwarded event is not a real click
            host.setFocus(Qt.FocusReason.MouseFocusReason)
        container = host.surface_container  # the surface covers it exactly
        copy = event_for(host, event, QPointF(container.mapTo(host, QPoint(0, 0))))
        QCoreApplication.sendEvent(host, copy)
        event.setAccepted(copy.isAccepted())


def event_for(widget, event, surface_offset: QPointF) -> QMouseEvent | QWheelEvent:
    """`event` (the surface's) as an event of `widget`, at the same point of the screen;
    `surface_offset` is where the surface's top-left corner lies in the widget."""
    local = event.position() + surface_offset
    scene = QPointF(widget.mapTo(widget.window(), local.toPoint()))
    if isinstance(event, QWheelEvent):
        return QWheelEvent(local, event.globalPosition(), event.pixelDelta(), event.angleDelta(), event.buttons(),
                           event.modifiers(), event.phase(), event.inverted(), event.source())
    return QMouseEvent(event.type(), local, scene, event.globalPosition(), event.button(), event.buttons(),
                       event.modifiers())
