"""The studio's main window: wires the document, the views, playback, generation and files."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QCloseEvent, QKeySequence, QUndoStack
from PySide6.QtWidgets import (
    QComboBox,
    QDockWidget,
    QHBoxLayout,
    QLabel,
    QMainWindow,
    QScrollArea,
    QSplitter,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from amd_core.errors import AmdError
from amd_core.pose.pipeline import SolveCache
from amd_core.timeline import FPS, Timeline
from amd_studio.ui import dialogs
from amd_studio.ui.background_imports import import_behind
from amd_studio.ui.file_actions import FileActions
from amd_studio.ui.generation_controller import GenerationController
from amd_studio.ui.inspector import Inspector
from amd_studio.ui.motion import TimelineMotion, build_motion
from amd_studio.ui.music_controls import MusicControls
from amd_studio.ui.piecewise import Piecewise
from amd_studio.ui.playback import SPEEDS, LoopMode, PlaybackDriver
from amd_studio.ui.posing import PoseJob, snapshot
from amd_studio.ui.plots import MotionPlots
from amd_studio.ui.selection import Selection
from amd_studio.ui.shortcuts import SHORTCUTS
from amd_studio.ui.sampling_controls import SamplingControls
from amd_studio.ui.seam_controls import SeamControls
from amd_studio.ui.stage_controls import StageControls
from amd_studio.ui.stall_meter import StallMeter
from amd_studio.ui.timeline_view import TimelineView
from amd_studio.ui.undo import TimelineEditor
from amd_studio.ui.viewport import Viewport
from amd_studio.ui.viewport_controls import ViewportControls
from amd_studio.ui.worker import GeneratorHolder, LoadedModel, WorkerThread


class MainWindow(QMainWindow):
    motion_changed = Signal(object)  # the TimelineMotion, each time `refresh_motion` rebuilds it
    first_painted = Signal()  # the window is on screen: the plots, then the model, load behind it

    def __init__(
        self,
        timeline: Timeline,
        holder: GeneratorHolder,
        settings: QSettings,
        autosave_folder: Path,
        model_name: str = "default",
        project_path: Path | None = None,
        model_note: str | None = None,
    ):
        super().__init__()
        self.setObjectName("AmdStudio")
        self.resize(1400, 880)
        self.settings = settings
        self.model_name = model_name
        # Said for as long as it holds (the untrained stand-in for a missing default model).
        self.model_note = model_note
        self.loaded_model: LoadedModel | None = None
        self.undo_stack = QUndoStack(self)
        self.editor = TimelineEditor(timeline, self.undo_stack)
        self.selection = Selection(timeline, self)
        self.playback = PlaybackDriver(self)
        self.stall_meter = StallMeter(self)
        self.longest_stall: float | None = None
        self.generation = GenerationController(self.editor, holder, self)
        self.solve_cache = SolveCache()  # segments whose joints did not change are not solved again
        self._posing: WorkerThread | None = None  # posing off the GUI thread while the model runs
        self.motion: TimelineMotion = build_motion(timeline, self.solve_cache)
        self._shown_motion_key: tuple | None = None
        self._plots_stale = False
        self._connected_timeline: Timeline | None = None

        self.viewport = Viewport()
        self.setCentralWidget(self.viewport)
        self.timeline_view = TimelineView(self.editor, self.selection)
        self.inspector = Inspector(self.editor, self.selection)
        self.plots = MotionPlots()
        self._build_docks()
        self._build_status_bar()
        self.files = FileActions(self, autosave_folder, project_path)
        self._build_actions()
        self._connect()
        self._bind_timeline()
        self.music = MusicControls(self)
        self.generation.song_source = lambda: self.music.song
        self.blocking = StageControls(self)  # the stage, marks and paths
        self.sampling = SamplingControls(self)  # steps, guidance and sampler, project and segment
        self.seams = SeamControls(self)  # seam scores, regenerate across a seam, in-betweens
        self.viewing = ViewportControls(self)  # views, second camera, onion skin, counter, turntable
        self.selection.select(0 if len(timeline) else None)
        self.files.update_title()
        if self.model_note:
            self.statusBar().showMessage(self.model_note, 30_000)
        self.check_project_model()
        # keys go to the timeline first (Space plays), not to the inspector's text box
        self.timeline_view.setFocus()

    # ----- layout
    def _build_docks(self) -> None:
        transport = QWidget()
        row = QHBoxLayout(transport)
        row.setContentsMargins(4, 2, 4, 2)
        self.play_button = QToolButton()
        self.play_button.setText("Play")
        self.loop_choice = QComboBox()
        for mode, label in ((LoopMode.OFF, "No loop"), (LoopMode.ALL, "Loop all"),
                            (LoopMode.SEGMENT, "Loop segment"), (LoopMode.RANGE, "Loop A-B")):
            self.loop_choice.addItem(label, mode)
        self.loop_choice.setCurrentIndex(1)
        self.speed_choice = QComboBox()
        for speed in SPEEDS:
            self.speed_choice.addItem(f"{speed:g}x", speed)
        self.speed_choice.setCurrentIndex(SPEEDS.index(1.0))
        self.time_label = QLabel()
        self.time_label.setMinimumWidth(190)
        for widget in (self.play_button, self.loop_choice, self.speed_choice, self.time_label):
            row.addWidget(widget)
        row.addStretch(1)
        timeline_panel = QWidget()
        column = QVBoxLayout(timeline_panel)
        column.setContentsMargins(0, 0, 0, 0)
        column.addWidget(transport)
        column.addWidget(self.timeline_view)
        # scrolled when short, so the inspector never keeps the plots and timeline from growing
        inspector_scroll = QScrollArea()
        inspector_scroll.setWidget(self.inspector)
        inspector_scroll.setWidgetResizable(True)
        inspector_scroll.setFrameShape(QScrollArea.Shape.NoFrame)
        inspector_scroll.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.inspector_dock = self._dock("Inspector", inspector_scroll, Qt.DockWidgetArea.RightDockWidgetArea)
        # plots above the timeline, both as wide as the window so their time axes line up, with
        # a handle between them to share the height (the dock's edge gives it to the viewport)
        self.bottom_splitter = QSplitter(Qt.Orientation.Vertical)
        self.bottom_splitter.setObjectName("plotsTimelineSplitter")
        self.bottom_splitter.addWidget(self.plots)
        self.bottom_splitter.addWidget(timeline_panel)
        self.bottom_splitter.setChildrenCollapsible(False)
        self.bottom_splitter.setHandleWidth(7)
        self.bottom_splitter.setStretchFactor(0, 1)
        self.bottom_splitter.setStretchFactor(1, 0)
        self.timeline_dock = self._dock("Timeline and plots", self.bottom_splitter,
                                        Qt.DockWidgetArea.BottomDockWidgetArea)
        self.setStyleSheet("QMainWindow::separator { width: 6px; height: 6px; }")
        self.setCorner(Qt.Corner.BottomRightCorner, Qt.DockWidgetArea.BottomDockWidgetArea)
        self._docks_arranged = False

    def _dock(self, title: str, widget: QWidget, area) -> QDockWidget:
        dock = QDockWidget(title, self)
        dock.setObjectName(f"{title}Dock")
        dock.setWidget(widget)
        dock.setFeatures(QDockWidget.DockWidgetFeature.DockWidgetMovable
                         | QDockWidget.DockWidgetFeature.DockWidgetFloatable
                         | QDockWidget.DockWidgetFeature.DockWidgetClosable)
        self.addDockWidget(area, dock)
        return dock

    def _build_status_bar(self) -> None:
        self.model_label = QLabel()
        self.model_label.setObjectName("modelLabel")
        self._show_model(f"{self.model_name} (loads once the window is open)")
        self._painted = False
        # what runs once the plots are built after the first paint, before the model may load
        self._before_the_model: Piecewise | None = None
        self.stall_label = QLabel("")
        self.statusBar().addPermanentWidget(self.stall_label)
        self.statusBar().addPermanentWidget(self.model_label)

    def _action(self, menu, name: str, slot, checkable: bool = False) -> QAction:
        """An action named in the shortcut table, in `menu`, calling `slot` with errors shown."""
        text, keys = SHORTCUTS[name]
        action = QAction(text, self)
        action.setObjectName(name)
        if keys:
            action.setShortcuts([QKeySequence(key) for key in keys])
            action.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
        action.setCheckable(checkable)
        if checkable:
            action.toggled.connect(lambda checked: self._guard(text, slot, checked))
        else:
            action.triggered.connect(lambda: self._guard(text, slot))
        menu.addAction(action)
        self.addAction(action)  # shortcuts work even when the menu bar is hidden
        self.actions_by_name[name] = action
        return action

    def _guard(self, title: str, slot, *args) -> None:
        try:
            slot(*args)
        except AmdError as error:
            self.report_error(title, error)

    def report_error(self, title: str, error) -> None:
        dialogs.show_error(self, title.replace("&", "").rstrip("…."), error)

    def _build_actions(self) -> None:
        self.actions_by_name: dict[str, QAction] = {}
        bar = self.menuBar()
        files = bar.addMenu("&File")
        self._action(files, "new", self.files.new_project)
        self._action(files, "open", self.files.open_dialog)
        self.recent_menu = files.addMenu("Open &Recent")
        self._action(files, "save", self.files.save)
        self._action(files, "save_as", self.files.save_as_dialog)
        files.addSeparator()
        self._action(files, "import_bvh", self.files.import_bvh_dialog)
        self._action(files, "export_bvh", lambda: self.files.export_bvh_dialog(selected=False))
        self._action(files, "export_selected_bvh", lambda: self.files.export_bvh_dialog(selected=True))
        self._action(files, "export_npy", self.files.export_npy_dialog)
        files.addSeparator()
        self._action(files, "quit", self.close)

        edit = bar.addMenu("&Edit")
        undo = self.undo_stack.createUndoAction(self, "&Undo")
        redo = self.undo_stack.createRedoAction(self, "&Redo")
        for action, name in ((undo, "undo"), (redo, "redo")):
            action.setShortcuts([QKeySequence(key) for key in SHORTCUTS[name][1]])
            action.setObjectName(name)
            edit.addAction(action)
            self.addAction(action)
            self.actions_by_name[name] = action

        segment = bar.addMenu("&Segment")
        self._action(segment, "add_segment", self.add_segment)
        self._action(segment, "insert_segment", self.insert_segment)
        self._action(segment, "duplicate_segment", lambda: self._with_selected(self.editor.duplicate))
        self._action(segment, "delete_segment", self.delete_segment)
        self._action(segment, "edit_prompt", lambda: self._with_selected(self.timeline_view.open_prompt_editor))
        self._action(segment, "move_left", lambda: self._move_selected(-1))
        self._action(segment, "move_right", lambda: self._move_selected(+1))
        self._action(segment, "toggle_lock", self.toggle_lock)
        self._action(segment, "auto_duration", lambda: self._with_selected(lambda i: self.editor.set_frames(i, None)))
        segment.addSeparator()
        self._action(segment, "previous_take", lambda: self._flip_take(-1))
        self._action(segment, "next_take", lambda: self._flip_take(+1))

        generate = bar.addMenu("&Generate")
        self._action(generate, "generate_all", self.generation.generate_all)
        self._action(generate, "generate_from", lambda: self._with_selected(self.generation.generate_from))
        self._action(generate, "regenerate", lambda: self.generation.regenerate_range(*self._selected_range()))
        self._action(generate, "refresh_stale", self.generation.refresh_stale)
        self._action(generate, "cancel", self.generation.cancel).setEnabled(False)

        play = bar.addMenu("&Playback")
        self._action(play, "play_pause", self.playback.toggle)
        self._action(play, "step_back", lambda: self.playback.step(-1))
        self._action(play, "step_forward", lambda: self.playback.step(+1))
        self._action(play, "previous_segment", lambda: self._jump_segment(-1))
        self._action(play, "next_segment", lambda: self._jump_segment(+1))
        self._action(play, "go_start", lambda: self.playback.seek(0))
        self._action(play, "go_end", lambda: self.playback.seek(self.playback.clock.last_frame))
        play.addSeparator()
        self._action(play, "cycle_loop", self._cycle_loop)
        self._action(play, "set_loop_a", lambda: self._set_loop_point("a"))
        self._action(play, "set_loop_b", lambda: self._set_loop_point("b"))
        self._action(play, "slower", lambda: self._change_speed(-1))
        self._action(play, "faster", lambda: self._change_speed(+1))
        self._action(play, "normal_speed", lambda: self.speed_choice.setCurrentIndex(SPEEDS.index(1.0)))

        view = bar.addMenu("&View")
        self.follow_action = self._action(view, "follow", self.viewport.set_follow, checkable=True)
        self.follow_action.setChecked(True)
        self._action(view, "reset_view", self.viewport.reset_view)
        self._action(view, "fit_timeline", self.timeline_view.fit_all)
        self._action(view, "zoom_to_selection", self.timeline_view.zoom_to_selection)
        view.addSeparator()
        for name, option in (("show_grid", "grid"), ("show_shadow", "shadow"), ("show_path", "root_path"),
                             ("show_contacts", "contacts"), ("show_preview", "preview")):
            action = self._action(view, name, lambda checked, option=option: self._set_render_option(option, checked),
                                  checkable=True)
            action.blockSignals(True)
            action.setChecked(True)
            action.blockSignals(False)
        view.addSeparator()
        # a project setting (undoable, saved): the viewport, the plots and every export follow it
        self.foot_lock_action = self._action(view, "foot_lock", self.editor.set_foot_lock, checkable=True)
        self._show_foot_lock(self.editor.timeline.settings.foot_lock)
        view.addSeparator()
        for dock in (self.timeline_dock, self.inspector_dock):
            view.addAction(dock.toggleViewAction())
        self.plots_action = view.addAction("Plots")
        self.plots_action.setCheckable(True)
        self.plots_action.setChecked(True)
        self.plots_action.toggled.connect(self.plots.setVisible)

        help_menu = bar.addMenu("&Help")
        self._action(help_menu, "shortcuts", self.show_shortcuts)
        self.timeline_view.context_actions = [self.actions_by_name[n] for n in (
            "add_segment", "insert_segment", "duplicate_segment", "delete_segment", "edit_prompt",
            "toggle_lock", "auto_duration", "regenerate", "generate_from")]
        self.files.refresh_recent_menu()

    # ----- signals
    def _connect(self) -> None:
        self.play_button.clicked.connect(self.playback.toggle)
        self.playback.playing_changed.connect(lambda playing: self.play_button.setText("Pause" if playing else "Play"))
        self.playback.position_changed.connect(self._on_position)
        self.playback.playing_changed.connect(self.timeline_view.set_playing)
        self.loop_choice.currentIndexChanged.connect(self._on_loop_choice)
        self.speed_choice.currentIndexChanged.connect(
            lambda i: self.playback.clock.set_speed(self.speed_choice.itemData(i)))
        self.timeline_view.seek_requested.connect(self._on_scrub)
        self.selection.changed.connect(self._on_selection)
        self.generation.busy_changed.connect(self._on_busy)
        self.generation.preview.connect(self._on_preview)
        self.generation.message.connect(lambda text: self.statusBar().showMessage(text, 5000))
        self.generation.error.connect(lambda text: self.report_error("Generation", text))
        self.generation.model_ready.connect(self._on_model_ready)
        self.inspector.prompt_checks = self.generation.prompt_checks
        self.generation.prompt_checked.connect(self.inspector.on_prompt_checked)
        self.viewport.gl_failed.connect(lambda text: self.statusBar().showMessage(text))
        self.undo_stack.cleanChanged.connect(self._on_clean_changed)
        self._motion_timer = QTimer(self)
        self._motion_timer.setSingleShot(True)
        self._motion_timer.setInterval(0)
        self._motion_timer.timeout.connect(self.refresh_motion)
        # predictions for "auto" blocks once the user pauses editing
        self._prediction_timer = QTimer(self)
        self._prediction_timer.setSingleShot(True)
        self._prediction_timer.setInterval(300)
        self._prediction_timer.timeout.connect(self._predict_durations)

    def _bind_timeline(self) -> None:
        if self._connected_timeline is not None:
            self._connected_timeline.changed.disconnect(self._on_timeline_changed)
        self._connected_timeline = self.editor.timeline
        self._connected_timeline.changed.connect(self._on_timeline_changed)
        self.refresh_motion(force=True)
        self._prediction_timer.start()

    def set_timeline(self, timeline: Timeline) -> None:
        """Replace the document (open, new, recover): views follow, history starts afresh."""
        self.generation.shutdown()
        self.editor.set_timeline(timeline)
        self.selection.set_timeline(timeline)
        self.timeline_view.bind_timeline()
        self.inspector.bind_timeline()
        self._bind_timeline()
        self.music.bind_timeline()
        self.selection.select(0 if len(timeline) else None)
        self.playback.seek(0)
        self.viewport.reset_view()
        self.check_project_model()

    def _on_timeline_changed(self) -> None:
        # Decoding happens once per event-loop turn however many edits arrived meanwhile.
        self._motion_timer.start()
        if not self.generation.busy:
            self._prediction_timer.start()

    def _motion_key(self) -> tuple:
        # The motion depends only on the active takes and the blocks' lengths, not on
        # statuses or prompts: progress updates during generation must not re-decode it.
        timeline = self.editor.timeline
        return (timeline.settings.foot_lock,) + tuple((id(s.take), s.display_frames) for s in timeline.segments)

    def refresh_motion(self, force: bool = False) -> None:
        """Rebuild the motion from the takes and hand it to the viewport and plots.

        While the model generates, the posing runs on a worker thread and the viewport keeps
        what it shows until it is done; otherwise (and when forced) it is done here and now.
        """
        key = self._motion_key()
        if not force and key == self._shown_motion_key:
            return
        if self.generation.busy and not force:
            self._pose_in_background()
            return
        self._finish_posing()
        if not force and key == self._shown_motion_key:
            return
        self._show_motion(key, build_motion(self.editor.timeline, self.solve_cache))

    def _pose_in_background(self) -> None:
        if self._posing is not None:
            if self._posing.running:
                return  # when it is done, _on_posing_done starts the next one if the key moved on
            self._posing.thread.wait()
            self._posing.thread.deleteLater()
        job = PoseJob(snapshot(self.editor.timeline), self.solve_cache, self._motion_key())
        job.posed.connect(self._on_posed)
        job.failed.connect(lambda text: self.report_error("Motion", text))
        job.finished.connect(self._on_posing_done)
        self._posing = WorkerThread(job, self)
        self._posing.thread.setObjectName("posing")
        self._posing.start()

    def _on_posed(self, key: tuple, motion) -> None:
        if key == self._motion_key() and key != self._shown_motion_key:
            self._show_motion(key, motion)

    def _on_posing_done(self, _cancelled: bool = False) -> None:
        if self._motion_key() != self._shown_motion_key and self.generation.busy:
            self._pose_in_background()  # the timeline moved on meanwhile

    def _finish_posing(self) -> None:
        """Wait for a background posing and show what it made, if it is still the timeline's."""
        if self._posing is None:
            return
        posing, self._posing = self._posing, None
        posing.stop()
        job = posing.worker
        if job.result is not None:
            self._on_posed(job.key, job.result)

    def _show_motion(self, key: tuple, motion) -> None:
        self._shown_motion_key = key
        self.motion = motion
        self._show_foot_lock(motion.foot_lock)
        self.playback.set_length(motion.frames)
        self._update_loop_span()
        self.viewport.set_motion(motion)
        if self.generation.busy:
            self._plots_stale = True  # redrawn once the job ends: plots are slow to rebuild
        else:
            self.plots.set_motion(motion)
        self._on_position(self.playback.position)
        self.motion_changed.emit(motion)

    def _show_foot_lock(self, on: bool) -> None:
        action = getattr(self, "foot_lock_action", None)
        if action is not None and action.isChecked() != on:
            action.blockSignals(True)
            action.setChecked(on)
            action.blockSignals(False)

    def _on_position(self, frame: float) -> None:
        self.timeline_view.set_playhead(frame)
        self.viewport.set_frame(frame)
        self.plots.set_playhead(frame)
        self._update_loop_span()
        total = self.motion.frames
        self.time_label.setText(f"{frame / FPS:6.2f} s / {total / FPS:.2f} s   frame {int(frame)}/{max(total - 1, 0)}")

    def _on_scrub(self, frame: float) -> None:
        self.playback.pause()
        self.playback.seek(frame)

    def _on_selection(self) -> None:
        index = self.selection.index
        if index is not None and not self.playback.playing:
            start = self.editor.timeline.start_frames()[index]
            end = start + self.editor.timeline[index].display_frames
            if not start <= self.playback.position < end:
                self.playback.seek(start)
        self._update_loop_span()

    def _on_busy(self, busy: bool) -> None:
        for name in ("generate_all", "generate_from", "regenerate", "refresh_stale"):
            self.actions_by_name[name].setEnabled(not busy)
        self.actions_by_name["cancel"].setEnabled(busy)
        if busy:
            self.stall_meter.start()
            self.stall_label.setText("generating…")
        else:
            self._prediction_timer.start()
            self.longest_stall = self.stall_meter.stop()
            self.refresh_motion()  # the job is over: the last segment's motion, posed here if need be
            if self._plots_stale:
                self._plots_stale = False
                self.plots.set_motion(self.motion)
            self.stall_label.setText(f"longest GUI stall while generating: {1000 * self.longest_stall:.0f} ms")

    def _on_preview(self, joints, start_frame: int) -> None:
        # With the preview hidden, a denoising step must not cost a (software) GL frame.
        if joints is None or self.actions_by_name["show_preview"].isChecked():
            self.viewport.set_preview(joints, start_frame)

    def _on_clean_changed(self, _clean: bool) -> None:
        self.files.update_title()

    def _show_model(self, description: str) -> None:
        text = f"Model: {description}"
        if self.model_note:
            text = f"⚠ {text} — {self.model_note}"
            self.model_label.setStyleSheet("color: #c0392b")
        self.model_label.setText(text)
        self.model_label.setToolTip(self.model_note or "")

    def _on_model_ready(self, loaded: LoadedModel) -> None:
        first = self.loaded_model is None
        self.loaded_model = loaded
        self._show_model(loaded.description)
        if first:
            self.check_project_model()
        timeline = self.editor.timeline
        if not _has_generated_takes(timeline):
            # replace only the model's fields: the settings carry more (the audio track)
            timeline.set_settings(dataclasses.replace(timeline.settings, model=loaded.name,
                                                      model_hash=loaded.content_hash))

    def project_model_mismatch(self) -> str | None:
        """A sentence when the project's motions were made with another model than the studio's."""
        timeline = self.editor.timeline
        settings = timeline.settings
        if not _has_generated_takes(timeline):
            return None
        loaded = self.loaded_model
        if loaded is not None and settings.model_hash:
            if settings.model_hash == loaded.content_hash:
                return None
            running = f"{loaded.name} (hash {loaded.content_hash[:8]})"
        elif settings.model != self.model_name:
            running = self.model_name
        else:
            return None
        made = settings.model + (f" (hash {settings.model_hash[:8]})" if settings.model_hash else "")
        return (f"This project's motions were made with the model {made}; the studio runs {running}: "
                "segments generated now come from another model, and their seams may not match")

    def check_project_model(self) -> None:
        mismatch = self.project_model_mismatch()
        if mismatch:
            self.statusBar().showMessage(mismatch, 30_000)

    # ----- edits
    def _with_selected(self, action) -> None:
        index = self.selection.index
        if index is None:
            raise_no_selection()
        action(index)

    def add_segment(self) -> None:
        segment = self.editor.add("a person walks forward")
        self.selection.select(self.editor.timeline.index_of(segment.id))
        self.timeline_view.open_prompt_editor(self.selection.index)

    def insert_segment(self) -> None:
        index = self.selection.index if self.selection.index is not None else 0
        segment = self.editor.insert(index, "a person stands still")
        self.selection.select(self.editor.timeline.index_of(segment.id))
        self.timeline_view.open_prompt_editor(self.selection.index)

    def _selected_range(self) -> tuple[int, int]:
        """First and last selected segment (the same one without a Shift+click range)."""
        indices = self.selection.indices
        if not indices:
            raise_no_selection()
        return indices[0], indices[-1]

    def delete_segment(self) -> None:
        first, last = self._selected_range()
        if first == last:
            self.editor.delete(first)
        else:
            self.editor.delete_range(first, last)
        self.selection.select(min(first, len(self.editor.timeline) - 1) if len(self.editor.timeline) else None)

    def _move_selected(self, offset: int) -> None:
        first, last = self._selected_range()
        if not (0 <= first + offset and last + offset < len(self.editor.timeline)):
            return
        if first == last:
            self.editor.move(first, first + offset)
        else:
            self.editor.move_range(first, last, first + offset)

    def toggle_lock(self) -> None:
        """Lock the selected segments, or unlock them when all are locked: one undo step."""
        first, last = self._selected_range()
        segments = self.editor.timeline.segments[first : last + 1]
        self.editor.set_locked_range(first, last, not all(segment.locked for segment in segments))

    def _flip_take(self, offset: int) -> None:
        index = self.selection.index
        if index is None:
            raise_no_selection()
        segment = self.editor.timeline[index]
        if segment.takes:
            current = segment.active_take if segment.active_take is not None else 0
            self.editor.select_take(index, (current + offset) % len(segment.takes))

    # ----- playback
    def _jump_segment(self, offset: int) -> None:
        timeline = self.editor.timeline
        if not len(timeline):
            return
        current = timeline.segment_at_frame(self.playback.position) or 0
        starts = timeline.start_frames()
        # "previous" from inside a segment goes to its own start first, as in video editors
        if offset < 0 and self.playback.position > starts[current] + 0.5:
            target = current
        else:
            target = min(max(current + offset, 0), len(timeline) - 1)
        self.selection.select(target)
        self.playback.seek(starts[target])

    def _on_loop_choice(self, index: int) -> None:
        self.playback.clock.loop = self.loop_choice.itemData(index)
        self._update_loop_span()

    def _cycle_loop(self) -> None:
        self.loop_choice.setCurrentIndex((self.loop_choice.currentIndex() + 1) % self.loop_choice.count())

    def _set_loop_point(self, which: str) -> None:
        clock = self.playback.clock
        if which == "a":
            clock.range_a = self.playback.position
        else:
            clock.range_b = self.playback.position
        if clock.range_a is not None and clock.range_b is not None:
            self.loop_choice.setCurrentIndex(self.loop_choice.findData(LoopMode.RANGE))
        self._update_loop_span()

    def _update_loop_span(self) -> None:
        clock = self.playback.clock
        timeline = self.editor.timeline
        index = self.selection.index
        if index is None and len(timeline):
            index = timeline.segment_at_frame(clock.position)
        if index is not None and index < len(timeline):
            start = timeline.start_frames()[index]
            clock.segment_span = (start, start + timeline[index].display_frames)
        else:
            clock.segment_span = None
        shown = None
        if clock.loop in (LoopMode.SEGMENT, LoopMode.RANGE):
            low, high = clock.loop_span()
            shown = (low, high + (1 if clock.loop is LoopMode.SEGMENT else 0))
        if shown != self.timeline_view.loop_range:
            self.timeline_view.loop_range = shown
            self.timeline_view.update()

    def _change_speed(self, offset: int) -> None:
        index = min(max(self.speed_choice.currentIndex() + offset, 0), self.speed_choice.count() - 1)
        self.speed_choice.setCurrentIndex(index)

    def _set_render_option(self, option: str, value: bool) -> None:
        renderer = self.viewport.renderer
        if renderer is not None:
            setattr(renderer.options, option, bool(value))
            self.viewport.update()

    # ----- help
    def show_shortcuts(self) -> None:
        from PySide6.QtWidgets import QMessageBox

        rows = "".join(f"<tr><td><b>{', '.join(keys)}</b></td><td>{text.replace('&', '')}</td></tr>"
                       for text, keys in SHORTCUTS.values() if keys)
        QMessageBox.information(self, "Keyboard shortcuts", f"<table cellspacing=4>{rows}</table>")

    def paintEvent(self, event) -> None:
        super().paintEvent(event)
        if not self._painted:
            self._painted = True
            QTimer.singleShot(0, self._on_first_paint)  # once this paint is on screen

    def _on_first_paint(self) -> None:
        self.first_painted.emit()
        if not self.isVisible():  # a window closed meanwhile
            return
        # pyqtgraph's import and graphs after the first frame, in pieces, then the model behind
        # them: torch's import (on the preload's or the first prediction's thread) holds the
        # interpreter lock in long stretches, which would hold the plots' pieces up
        self.plots.settled.connect(self._let_the_model_load)
        self.generation.holder.hold_loading()  # an early Generate waits too (GeneratorHolder.hold_loading)
        self.plots.build()

    def _let_the_model_load(self) -> None:
        self._before_the_model = Piecewise(self._import_the_model_loader(), self)
        self._before_the_model.finished.connect(self._preload_model)
        self._before_the_model.start()

    @staticmethod
    def _import_the_model_loader():
        """superqt, whose worker loads the model, imported behind the window."""
        try:
            yield from import_behind(("superqt.utils",))
        except ImportError:
            pass  # the preload says why it cannot start

    def _preload_model(self) -> None:
        self.generation.holder.allow_loading()
        if self.loaded_model is None and self.isVisible():
            self._show_model(f"{self.model_name} (loading…)")
            self.generation.preload_model()
        self._prediction_timer.start()

    def _predict_durations(self) -> None:
        if self._before_the_model is not None:  # else started again once it may (`_let_the_model_load`)
            self.generation.predict_durations()

    # ----- closing
    def showEvent(self, event) -> None:
        super().showEvent(event)
        if not self._docks_arranged:
            # sized once the window has its size and every panel (lanes included) is in place
            self._docks_arranged = True
            height = self.height()
            self.resizeDocks([self.inspector_dock], [340], Qt.Orientation.Horizontal)
            plots = max(int(0.28 * height), self.plots.minimumHeight())
            timeline = self.bottom_splitter.widget(1).sizeHint().height()
            self.resizeDocks([self.timeline_dock], [plots + timeline + self.bottom_splitter.handleWidth()],
                             Qt.Orientation.Vertical)
            self.bottom_splitter.setSizes([plots, timeline])

    def closeEvent(self, event: QCloseEvent) -> None:
        if not self.files.confirm_discard():
            event.ignore()
            return
        self._prediction_timer.stop()  # no new job on a closing window
        self.hide()  # what follows may wait for a model still loading: not on a frozen window
        self.plots.stop_building()
        if self._before_the_model is not None:
            self._before_the_model.stop()
        self.generation.holder.allow_loading()  # a load held for the window's imports must not wait on
        self.generation.shutdown()
        self._finish_posing()
        self.music.shutdown()
        self.playback.pause()
        self.files.close_cleanly()
        self.viewport.release_gl()
        event.accept()


def _has_generated_takes(timeline: Timeline) -> bool:
    """Whether any take was made by a model (imported clips were not)."""
    return any(segment.takes and segment.source is None for segment in timeline.segments)


def raise_no_selection() -> None:
    from amd_core.errors import InvalidInputError

    raise InvalidInputError("select a segment first: click its block on the timeline")
