"""The View menu's tools for judging a phrase: camera presets, a second camera, onion skin,
the frame counter and turntable recording, wired to a window.

    window.viewing = ViewportControls(window)
"""

from __future__ import annotations

from PySide6.QtCore import QObject
from PySide6.QtGui import QAction, QActionGroup
from PySide6.QtWidgets import QDialog, QDialogButtonBox, QFormLayout, QMenu, QSpinBox

from amd_studio.render.camera_presets import PRESETS
from amd_studio.render.onion_skin import MAX_COUNT, MAX_EVERY
from amd_studio.ui.turntable_recorder import TurntableRecorder

VIEW_ACTIONS = {"view_front": "front", "view_side": "side", "view_top": "top", "view_free": None}


class OnionSkinSettings(QDialog):
    """Spacing and number of the ghosts; every change shows at once."""

    def __init__(self, viewport, settings, parent=None):
        super().__init__(parent)
        self.setWindowTitle("Onion skin")
        self._viewport, self._settings = viewport, settings
        options = viewport.options
        self.every = self._box(1, MAX_EVERY, options.onion_every, " frames")
        self.before = self._box(0, MAX_COUNT, options.onion_before, " ghosts")
        self.after = self._box(0, MAX_COUNT, options.onion_after, " ghosts")
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Close)
        buttons.rejected.connect(self.close)
        form = QFormLayout(self)
        form.addRow("A ghost every", self.every)
        form.addRow("Before the playhead", self.before)
        form.addRow("After the playhead", self.after)
        form.addRow(buttons)

    def _box(self, low: int, high: int, value: int, suffix: str) -> QSpinBox:
        box = QSpinBox()
        box.setRange(low, high)  # the box itself keeps values in range: nothing to refuse later
        box.setValue(value)
        box.setSuffix(suffix)
        box.valueChanged.connect(self._apply)
        return box

    def _apply(self) -> None:
        options = self._viewport.options
        options.onion_every, options.onion_before, options.onion_after = (
            self.every.value(), self.before.value(), self.after.value())
        for key, value in (("every", options.onion_every), ("before", options.onion_before),
                           ("after", options.onion_after)):
            self._settings.setValue(f"view/onion_{key}", value)
        self._viewport.update()


class ViewportControls(QObject):
    def __init__(self, window):
        super().__init__(window)
        self.window = window
        viewport = window.viewport
        self._restore_onion_settings()
        menu = _view_menu(window)
        menu.addSeparator()
        self.view_group = QActionGroup(self)
        for name, view in VIEW_ACTIONS.items():
            action = window._action(menu, name, lambda view=view: viewport.set_view(view))
            action.setCheckable(True)
            self.view_group.addAction(action)
        window.actions_by_name["view_free"].setChecked(True)
        viewport.view_changed.connect(self._show_view)

        second = menu.addMenu("Second &camera")
        second.setObjectName("secondCameraMenu")
        self.second_group = QActionGroup(self)
        self.second_actions: dict[str | None, QAction] = {}
        for view, title in ((None, "Off"), *((name, p.title) for name, p in PRESETS.items())):
            action = second.addAction(title)
            action.setCheckable(True)
            action.setChecked(view is None)
            action.triggered.connect(lambda _checked=False, view=view: viewport.set_second_view(view))
            self.second_group.addAction(action)
            self.second_actions[view] = action

        menu.addSeparator()
        self.onion_action = window._action(menu, "onion_skin", self.set_onion_skin, checkable=True)
        window._action(menu, "onion_settings", self.show_onion_settings)
        counter = window._action(menu, "frame_counter", viewport.set_overlay_visible, checkable=True)
        counter.blockSignals(True)
        counter.setChecked(True)  # on by default: the label is shown from the start
        counter.blockSignals(False)
        menu.addSeparator()
        self.recorder = TurntableRecorder(window)
        window._action(menu, "record_turntable", self.recorder.start)
        self.onion_dialog: OnionSkinSettings | None = None

    def set_onion_skin(self, on: bool) -> None:
        self.window.viewport.options.onion_skin = bool(on)
        self.window.viewport.update()

    def show_onion_settings(self) -> None:
        if self.onion_dialog is None:
            self.onion_dialog = OnionSkinSettings(self.window.viewport, self.window.settings, self.window)
        self.onion_dialog.show()
        self.onion_dialog.raise_()

    def _show_view(self, view: str | None) -> None:
        for name, action_view in VIEW_ACTIONS.items():
            if action_view == view:
                self.window.actions_by_name[name].setChecked(True)

    def _restore_onion_settings(self) -> None:
        options = self.window.viewport.options
        settings = self.window.settings
        for key, low, high in (("every", 1, MAX_EVERY), ("before", 0, MAX_COUNT), ("after", 0, MAX_COUNT)):
            try:
                value = int(settings.value(f"view/onion_{key}", getattr(options, f"onion_{key}")))
            except (TypeError, ValueError):
                continue  # a damaged setting keeps the default
            setattr(options, f"onion_{key}", min(max(value, low), high))


def _view_menu(window) -> QMenu:
    for action in window.menuBar().actions():
        if action.menu() is not None and action.text().replace("&", "") == "View":
            return action.menu()
    raise LookupError("the window has no View menu")
