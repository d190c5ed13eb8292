"""Files: new, open, save, recent files, autosave, export (BVH, glTF, FBX, NPY onto a rig), import a BVH clip.

Every failure ends in a message box with the clear error; the document is only replaced once
a file was read completely, and the project is only written atomically, so no work is lost.
"""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDialogButtonBox,
    QFileDialog,
    QFormLayout,
    QMessageBox,
)

from amd_core.errors import AmdError, InvalidInputError
from amd_core.export import export_motion, foot_lock_available
from amd_core.export.fbx import find_blender
from amd_core.pose import RigidMotion
from amd_core.project import SUFFIX, discard_autosave, load_project, save_project, write_autosave
from amd_core.skeleton_profiles import RIGS, get_profile
from amd_core.timeline import FPS, Timeline
from amd_studio.ui.clip_import import imported_segment
from amd_studio.ui.motion import build_motion

RECENT_KEY = "recent_files"
RECENT_LIMIT = 8
AUTOSAVE_MS = 20_000
PROJECT_FILTER = f"AMD Studio projects (*{SUFFIX})"


EXPORT_FORMATS = (  # (label, suffix, file dialog filter)
    ("BVH", ".bvh", "BVH motion (*.bvh)"),
    ("glTF binary (GLB)", ".glb", "glTF 2.0 binary (*.glb)"),
    ("FBX (through Blender)", ".fbx", "FBX (*.fbx)"),
    ("NPY (SMPL-22 joints and features)", ".npy", "NumPy arrays (*.npy)"),
)


class ExportOptions(QDialog):
    """Format, rig, frame rate, units, foot lock and range of an export."""

    def __init__(self, parent=None, selected: bool = False, suffix: str = ".bvh", foot_lock: bool = True,
                 selection_text: str = "segment"):
        super().__init__(parent)
        self.setWindowTitle("Export motion")
        self.format = QComboBox()
        for label, format_suffix, _ in EXPORT_FORMATS:
            self.format.addItem(label, format_suffix)
        if find_blender() is None:  # FBX needs Blender's exporter: say so instead of failing later
            fbx = self.format.model().item(self.format.findData(".fbx"))
            fbx.setEnabled(False)
            fbx.setToolTip("needs Blender installed (or AMD_BLENDER set to it)")
        self.format.setCurrentIndex(max(self.format.findData(suffix), 0))
        self.rig = QComboBox()
        for key in RIGS:
            self.rig.addItem(get_profile(key).title, key)
        self.fps = QComboBox()
        for fps in (20, 30, 60):
            self.fps.addItem(f"{fps} fps", fps)
        self.units = QComboBox()
        self.units.addItem("metres", "m")  # what Blender's BVH importer expects
        self.units.addItem("centimetres", "cm")
        self.foot_lock = QCheckBox("Pin the feet while they touch the floor")
        self.foot_lock.setEnabled(foot_lock_available())
        self.foot_lock.setChecked(foot_lock)  # the project's setting: the motion the viewport shows
        self.range = QComboBox()
        self.range.addItem("Whole timeline", False)
        self.range.addItem(f"Selected {selection_text}", True)  # "segment 2", "segments 3-7"
        self.range.setCurrentIndex(1 if selected else 0)
        buttons = QDialogButtonBox(QDialogButtonBox.StandardButton.Ok | QDialogButtonBox.StandardButton.Cancel)
        buttons.accepted.connect(self.accept)
        buttons.rejected.connect(self.reject)
        form = QFormLayout(self)
        form.addRow("Format", self.format)
        form.addRow("Rig", self.rig)
        form.addRow("Frame rate", self.fps)
        form.addRow("Units", self.units)
        form.addRow("Foot lock", self.foot_lock)
        form.addRow("Range", self.range)
        form.addRow(buttons)
        self.format.currentIndexChanged.connect(self._follow_format)
        self._follow_format()

    def _follow_format(self) -> None:
        suffix = self.suffix
        self.rig.setEnabled(suffix != ".npy")  # .npy holds HumanML3D's SMPL-22 joints at 20 fps
        self.fps.setEnabled(suffix != ".npy")
        self.units.setEnabled(suffix == ".bvh")  # glTF and FBX are in metres
        if suffix == ".npy":
            self.rig.setCurrentIndex(self.rig.findData("smpl"))
            self.fps.setCurrentIndex(self.fps.findData(20))

    @property
    def suffix(self) -> str:
        return self.format.currentData()

    def file_filter(self) -> str:
        return next(f for _, s, f in EXPORT_FORMATS if s == self.suffix)


class FileActions:
    def __init__(self, window, autosave_folder: Path, project_path: Path | None = None):
        self.window = window
        self.autosave_folder = Path(autosave_folder)
        self.path: Path | None = Path(project_path) if project_path else None
        self.session = uuid.uuid4().hex[:8]
        # Set by every edit (merged ones and edits after an undo included), cleared by autosave.
        self._changed_since_autosave = False
        window.undo_stack.indexChanged.connect(self._note_change)
        self._autosave_file: Path | None = None
        self._timer = QTimer(window)
        self._timer.setInterval(AUTOSAVE_MS)
        self._timer.timeout.connect(self.autosave)
        self._timer.start()

    # ----- state
    @property
    def dirty(self) -> bool:
        return not self.window.undo_stack.isClean()

    def update_title(self) -> None:
        name = self.path.name if self.path else "Untitled"
        self.window.setWindowTitle(f"{name}{' *' if self.dirty else ''} — AMD Studio")

    def _set_document(self, timeline: Timeline, path: Path | None, clean: bool = True) -> None:
        self.window.set_timeline(timeline)
        self._forget_autosave()
        self.path = path
        if clean:
            self.window.undo_stack.setClean()
        else:
            # a recovered document differs from what is on disk: make it unsaved
            self.window.undo_stack.resetClean()
        self.update_title()

    # ----- new / open / save
    def new_project(self) -> None:
        if self.confirm_discard():
            self._set_document(Timeline(), None)

    def open_dialog(self) -> None:
        if not self.confirm_discard():
            return
        start = str(self.path.parent) if self.path else ""
        path, _ = QFileDialog.getOpenFileName(self.window, "Open project", start, PROJECT_FILTER)
        if path:
            self.open_path(Path(path), confirmed=True)

    def open_path(self, path: Path, confirmed: bool = False) -> bool:
        """Open a project; a damaged one is reported and the current document stays."""
        if not confirmed and not self.confirm_discard():
            return False
        notes: list[str] = []
        try:
            timeline = load_project(path, notes)
        except AmdError as error:
            self.window.report_error("Open project", error)
            return False
        self._set_document(timeline, Path(path))
        self.add_recent(Path(path))
        self.report_left_out("Open project", Path(path), notes)
        return True

    def open_recovered(self, autosave: Path, original: Path | None) -> bool:
        notes: list[str] = []
        try:
            timeline = load_project(autosave, notes)
        except AmdError as error:
            self.window.report_error("Recover project", error)
            return False
        self._set_document(timeline, original, clean=False)
        discard_autosave(autosave)
        self.report_left_out("Recover project", autosave, notes)
        return True

    def report_left_out(self, title: str, path: Path, notes: list[str]) -> None:
        if notes:
            self.window.report_error(title, f"{path.name} was opened without what could not be used:\n"
                                            + "\n".join(notes))

    def save(self) -> bool:
        if self.path is None:
            return self.save_as_dialog()
        return self.save_to(self.path)

    def save_as_dialog(self) -> bool:
        start = str(self.path) if self.path else "untitled" + SUFFIX
        path, _ = QFileDialog.getSaveFileName(self.window, "Save project", start, PROJECT_FILTER)
        if not path:
            return False
        path = Path(path)
        if path.suffix != SUFFIX:
            path = path.with_suffix(SUFFIX)
        return self.save_to(path)

    def save_to(self, path: Path) -> bool:
        try:
            save_project(path, self.window.editor.timeline)
        except (AmdError, OSError) as error:
            self.window.report_error("Save project", error)
            return False
        self.path = Path(path)
        self.window.undo_stack.setClean()
        self._forget_autosave()
        self.add_recent(self.path)
        self.update_title()
        self.window.statusBar().showMessage(f"Saved {self.path}", 4000)
        return True

    def confirm_discard(self) -> bool:
        """True when the current document may be replaced (saved, discarded or unchanged)."""
        if not self.dirty:
            return True
        answer = ask_save_changes(self.window)
        if answer == "save":
            return self.save()
        return answer == "discard"

    # ----- recent files
    def recent(self) -> list[str]:
        value = self.window.settings.value(RECENT_KEY, [])
        if isinstance(value, str):
            value = [value]
        return [str(item) for item in (value or [])]

    def add_recent(self, path: Path) -> None:
        entry = str(Path(path).resolve())
        items = [entry] + [item for item in self.recent() if item != entry]
        self.window.settings.setValue(RECENT_KEY, items[:RECENT_LIMIT])
        self.refresh_recent_menu()

    def refresh_recent_menu(self) -> None:
        menu = getattr(self.window, "recent_menu", None)
        if menu is None:
            return
        menu.clear()
        for item in self.recent():
            action = menu.addAction(item)
            action.triggered.connect(lambda _=False, item=item: self.open_path(Path(item)))
        menu.setEnabled(bool(self.recent()))

    # ----- autosave
    def autosave(self, force: bool = False) -> Path | None:
        """Write the autosave if anything changed since the last one (timer, or on demand)."""
        stack = self.window.undo_stack
        if stack.isClean() or not (self._changed_since_autosave or force):
            return None
        try:
            self._autosave_file = write_autosave(self.autosave_folder, self.window.editor.timeline,
                                                 self.path, self.session)
        except (AmdError, OSError) as error:
            self.window.statusBar().showMessage(f"Autosave failed: {error}", 8000)
            return None
        self._changed_since_autosave = False
        return self._autosave_file

    def _note_change(self, _index: int = 0) -> None:
        self._changed_since_autosave = True

    def _forget_autosave(self) -> None:
        if self._autosave_file is not None:
            discard_autosave(self._autosave_file)
            self._autosave_file = None
        self._changed_since_autosave = False

    def close_cleanly(self) -> None:
        """The window closes normally: its autosave is not needed for recovery."""
        self._timer.stop()
        self._forget_autosave()

    # ----- export
    def _motion_frames(self, selected: bool) -> tuple[np.ndarray, np.ndarray]:
        """Joints and features of the whole timeline or the selected segments."""
        frames, features = self._frames(selected)
        return self.window.motion.joints[frames], features

    def _rigid_frames(self, selected: bool, foot_lock: bool) -> RigidMotion:
        """The posed motion of those frames: the viewport's, or with the feet locked the other way."""
        frames, _ = self._frames(selected)
        motion = self.window.motion
        if foot_lock != motion.foot_lock:
            motion = build_motion(self.window.editor.timeline, self.window.solve_cache, foot_lock=foot_lock)
        return motion.rigid.select(frames)

    def _frames(self, selected: bool) -> tuple[np.ndarray, np.ndarray]:
        """Frame indices and features of the whole timeline or the selected segments."""
        timeline = self.window.editor.timeline
        self.window.refresh_motion()  # edits of this event-loop turn may not be decoded yet
        motion = self.window.motion
        if not len(timeline):
            raise InvalidInputError("the timeline is empty: add and generate a segment first")
        if selected:
            indices = self.window.selection.indices  # one segment, or a Shift+click range
            if not indices:
                raise InvalidInputError("select a segment to export: click its block on the timeline "
                                        "(Shift+click another to export a range)")
        else:
            indices = list(range(len(timeline)))
        missing = [i + 1 for i in indices if timeline[i].take is None]
        if missing:
            raise InvalidInputError(
                f"segment {', '.join(map(str, missing))} has no motion yet: generate it first"
            )
        frames = np.concatenate([np.flatnonzero(motion.segment_index == i) for i in indices])
        features = np.concatenate([timeline[i].take.features for i in indices], axis=0)
        return frames, features

    def export_bvh_dialog(self, selected: bool) -> None:
        self.export_dialog(selected, ".bvh")

    def export_dialog(self, selected: bool = False, suffix: str = ".bvh") -> None:
        """Ask for the format, rig, rate, units, foot lock and range, then for a file name."""
        self._motion_frames(selected)  # fail before asking anything
        options = ExportOptions(self.window, selected=selected, suffix=suffix,
                                foot_lock=self.window.editor.timeline.settings.foot_lock,
                                selection_text=self.window.selection.describe() if self.window.selection.indices
                                else "segment")
        if options.exec() != QDialog.DialogCode.Accepted:
            return
        selected = bool(options.range.currentData())
        start = str(self.path.with_suffix(options.suffix)) if self.path else "motion" + options.suffix
        path, _ = QFileDialog.getSaveFileName(self.window, "Export motion", start, options.file_filter())
        if path:
            path = Path(path) if Path(path).suffix.lower() == options.suffix else Path(path + options.suffix)
            self.export(path, selected, rig=options.rig.currentData(), fps=options.fps.currentData(),
                        units=options.units.currentData(), foot_lock=options.foot_lock.isChecked())

    def export_bvh(self, path: Path, selected: bool = False, fps: int = FPS, units: str = "m",
                   rig: str = "smpl", foot_lock: bool | None = None) -> Path | None:
        return self.export(Path(path).with_suffix(".bvh"), selected, rig=rig, fps=fps, units=units,
                           foot_lock=foot_lock)

    def export(self, path: Path, selected: bool = False, rig: str = "smpl", fps: int = FPS, units: str = "m",
               foot_lock: bool | None = None) -> Path | None:
        """Write the timeline (or the selected segments) to `path`; its suffix picks the format.

        The file holds the motion the viewport shows, rotations and bones as they are (with
        `foot_lock` other than the project's setting, the same takes posed the other way).
        """
        path = Path(path)
        try:
            if foot_lock is None:
                foot_lock = self.window.editor.timeline.settings.foot_lock
            frames, features = self._frames(selected)
            motion = self._rigid_frames(selected, foot_lock)
            result = export_motion(path, motion, rig=rig, fps=fps, units=units, foot_lock=foot_lock,
                                   features=features)
        except (AmdError, OSError) as error:
            self.window.report_error("Export motion", error)
            return None
        song = self._export_song(path, frames) if result.format != ".npy" else None
        written = ", ".join(p.name for p in (result.path, *result.extra, *([song] if song else [])))
        self.window.statusBar().showMessage(
            f"Exported {result.frames} frames ({get_profile(result.rig).title}) to {written}", 5000)
        return result.path

    def _export_song(self, path: Path, frames: np.ndarray) -> Path | None:
        """The song under the exported frames as PATH.wav (frame 0 of the file at second 0), if there is one."""
        from amd_core.export.audio import write_song_excerpt

        song = getattr(getattr(self.window, "music", None), "song", None)
        if song is None or len(frames) == 0:
            return None
        settings = self.window.editor.timeline.settings
        start = int(frames[0]) / settings.fps - settings.audio_offset  # seconds into the song
        try:
            return write_song_excerpt(path.with_suffix(".wav"), song.audio, start, len(frames) / settings.fps)
        except (AmdError, OSError) as error:
            self.window.report_error("Export the song", error)
            return None

    def export_npy_dialog(self) -> None:
        self._motion_frames(False)
        start = str(self.path.with_suffix(".npy")) if self.path else "motion.npy"
        path, _ = QFileDialog.getSaveFileName(self.window, "Export NPY", start, "NumPy arrays (*.npy)")
        if path:
            self.export_npy(Path(path))

    def export_npy(self, path: Path, selected: bool = False) -> tuple[Path, Path]:
        """Joints (N, 22, 3) to `path`, features (N, 263) beside it as `<name>_features.npy`."""
        joints, features = self._motion_frames(selected)
        path = Path(path).with_suffix(".npy")
        features_path = path.with_name(f"{path.stem}_features.npy")
        np.save(path, joints.astype(np.float32))
        np.save(features_path, features.astype(np.float32))
        self.window.statusBar().showMessage(f"Exported {path.name} and {features_path.name}", 5000)
        return path, features_path

    # ----- import
    def import_bvh_dialog(self) -> None:
        path, _ = QFileDialog.getOpenFileName(self.window, "Import BVH clip", "", "BVH motion (*.bvh)")
        if path:
            self.import_bvh(Path(path))

    def import_bvh(self, path: Path) -> int | None:
        """Put the clip after the selected segment (or at the end), locked; returns its index."""
        window = self.window
        try:
            segment = imported_segment(path, seed=window.editor.timeline.next_seed())
        except (AmdError, OSError) as error:
            window.report_error("Import BVH clip", error)
            return None
        selected = window.selection.index
        index = len(window.editor.timeline) if selected is None else selected + 1
        window.editor.insert_segment(index, segment, "Import BVH clip")
        window.selection.select(index)
        return index


def ask_save_changes(parent) -> str:
    """'save', 'discard' or 'cancel'."""
    buttons = QMessageBox.StandardButton
    answer = QMessageBox.question(
        parent, "Unsaved changes", "The project has unsaved changes. Save them first?",
        buttons.Save | buttons.Discard | buttons.Cancel, buttons.Save,
    )
    return {buttons.Save: "save", buttons.Discard: "discard"}.get(answer, "cancel")
