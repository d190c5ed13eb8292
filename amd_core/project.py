"""`.amdproj` project files: versioned JSON holding the timeline, its takes and their motions.

Files are written atomically (a temporary file in the same folder, fsync, rename) so a crash
never leaves half a project; reading checks everything before building the document, so a
damaged or newer file raises `FileFormatError` and nothing is touched. Motions are stored as
base64 of little-endian float32 (lists of numbers are accepted when reading, for hand-written
files). Autosave files are ordinary project files with a note of what they protect.
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from amd_core.atomic_files import write_text_atomically
from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.generation.sampling_choice import FIELDS as SAMPLING_FIELDS
from amd_core.generation.sampling_choice import SamplingChoice
from amd_core.stage import Mark, Stage, StageReport
from amd_core.timeline import (
    FEATURE_DIM,
    Segment,
    SegmentState,
    Settings,
    Status,
    Take,
    Timeline,
    mark_stale_after,
)

FORMAT_NAME = "amdproj"
# 2: stages, marks and floor paths (segments' "mark" and "path", takes' "stage", settings'
# "stage"). Version 1 files read as ever (no stage data); a version 1 studio refuses version 2
# files instead of dropping their marks unseen.
# 3: sampling steps, guidance and sampler chosen for the project (settings' "sampling") and per
# segment (segments' "sampling"). Versions 1 and 2 read as ever (the model's own sampling).
# A turned stage (settings' stage "rotation", degrees, with "front" naming the turn) is no new
# version: a studio from before it refuses a "front" other than "+z" rather than show the stage
# unturned, and an unturned stage is written as before.
FORMAT_VERSION = 3
SUFFIX = ".amdproj"
# Queued/generating describe a running job, which a saved file cannot resume.
_TRANSIENT = (SegmentState.QUEUED, SegmentState.GENERATING)


# ----- writing
def encode_features(features: np.ndarray) -> dict[str, Any]:
    array = np.ascontiguousarray(features, dtype="<f4")
    return {
        "dtype": "float32",
        "shape": list(array.shape),
        "base64": base64.b64encode(array.tobytes()).decode("ascii"),
    }


def _status_to_json(segment: Segment) -> dict[str, Any]:
    status = segment.status
    if status.state in _TRANSIENT:
        state = SegmentState.STALE if segment.has_motion else SegmentState.EMPTY
        return {"state": state.value}
    result: dict[str, Any] = {"state": status.state.value}
    if status.reason:
        result["reason"] = status.reason
    return result


def segment_to_json(segment: Segment) -> dict[str, Any]:
    return {
        "id": segment.id,
        "prompt": segment.prompt,
        "frames": segment.frames,
        "seed": segment.seed,
        "locked": segment.locked,
        "predicted_frames": segment.predicted_frames,
        "predicted_distribution": [list(pair) for pair in segment.predicted_distribution],
        "status": _status_to_json(segment),
        "active_take": segment.active_take,
        "source": segment.source,
        "follow_music": segment.follow_music,
        "mark": None if segment.mark is None else segment.mark.to_json(),
        "path": [list(point) for point in segment.path],
        "sampling": segment.sampling.to_json(),
        "takes": [_take_to_json(take) for take in segment.takes],
    }


def _take_to_json(take: Take) -> dict[str, Any]:
    result: dict[str, Any] = {
        "seed": take.seed,
        "prompt": take.prompt,
        "created": take.created,
        "features": encode_features(take.features),
        "id": take.id,
    }
    if take.past is not None:
        result["past"] = list(take.past)
    if take.stage is not None:
        result["stage"] = take.stage.to_json()
    return result


def timeline_to_json(timeline: Timeline, extra: dict[str, Any] | None = None) -> dict[str, Any]:
    settings = timeline.settings
    document: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "settings": {"fps": settings.fps, "audio": settings.audio, "audio_offset": settings.audio_offset,
                     "foot_lock": settings.foot_lock,
                     "stage": settings.stage.to_json(), "sampling": settings.sampling.to_json()},
        "checkpoint": {"name": settings.model, "hash": settings.model_hash},
        "segments": [segment_to_json(segment) for segment in timeline.segments],
    }
    if extra:
        document.update(extra)
    return document


def write_atomically(path: Path, text: str) -> None:
    """Write `text` to `path` so that readers see the old file or the new one, never a mix."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if not folder.is_dir():
        raise InvalidInputError(f"cannot save {path}: the folder {folder} does not exist")
    write_text_atomically(path, text)


def save_project(path: str | Path, timeline: Timeline, extra: dict[str, Any] | None = None) -> Path:
    path = Path(path)
    text = json.dumps(timeline_to_json(timeline, extra), indent=1)
    write_atomically(path, text)
    return path


# ----- reading
class _Reader:
    """Pulls typed values out of parsed JSON, naming the file and field when something is off."""

    def __init__(self, path: Path):
        self.path = path
        # What was wrong but could be left out (a take with NaN), for the user to read.
        self.notes: list[str] = []

    def fail(self, problem: str) -> FileFormatError:
        return FileFormatError(self.path, problem)

    def get(self, mapping: Any, key: str, kind: type | tuple, where: str, default: Any = ...) -> Any:
        if not isinstance(mapping, dict):
            raise self.fail(f"{where} should be an object")
        if key not in mapping:
            if default is not ...:
                return default
            raise self.fail(f"{where} lacks the field {key!r}")
        value = mapping[key]
        kinds = kind if isinstance(kind, tuple) else (kind,)
        if isinstance(value, bool) and bool not in kinds:
            raise self.fail(f"{where}.{key} should be {_kind_name(kinds)}, got {value!r}")
        if not isinstance(value, kinds):
            raise self.fail(f"{where}.{key} should be {_kind_name(kinds)}, got {type(value).__name__}")
        return value

    def features(self, value: Any, where: str) -> np.ndarray:
        shape = self.get(value, "shape", list, where)
        if len(shape) != 2 or shape[1] != FEATURE_DIM or not all(isinstance(n, int) for n in shape):
            raise self.fail(f"{where}.shape should be [frames, {FEATURE_DIM}], got {shape}")
        if "base64" in value:
            try:
                raw = base64.b64decode(self.get(value, "base64", str, where), validate=True)
            except ValueError as error:
                raise self.fail(f"{where}.base64 is not valid base64 ({error})") from None
            expected = shape[0] * shape[1] * 4
            if len(raw) != expected:
                raise self.fail(
                    f"{where} holds {len(raw)} bytes of motion, {expected} expected for shape {shape}"
                    " (the file is truncated or damaged)"
                )
            array = np.frombuffer(raw, dtype="<f4").reshape(shape).astype(np.float32)
        else:
            rows = self.get(value, "data", list, where)
            try:
                array = np.asarray(rows, dtype=np.float32)
            except (TypeError, ValueError):
                raise self.fail(f"{where}.data should be a list of rows of numbers") from None
            if array.shape != tuple(shape):
                raise self.fail(f"{where}.data has shape {array.shape}, the file says {shape}")
        return array


def _kind_name(kinds: tuple) -> str:
    names = {str: "text", int: "a whole number", float: "a number", bool: "true or false",
             list: "a list", dict: "an object", type(None): "null"}
    return " or ".join(names.get(kind, kind.__name__) for kind in kinds)


def _segment_from_json(reader: _Reader, raw: Any, where: str, number: int) -> tuple[Segment, bool]:
    """The segment, and whether its active take was left out (it held NaN)."""
    get = reader.get
    takes = []
    kept: dict[int, int] = {}  # take number in the file -> position among the kept takes
    raw_takes = get(raw, "takes", list, where, default=[])
    for take_number, raw_take in enumerate(raw_takes):
        take_where = f"{where}.takes[{take_number}]"
        features = reader.features(get(raw_take, "features", dict, take_where), f"{take_where}.features")
        seed = get(raw_take, "seed", int, take_where)
        prompt = get(raw_take, "prompt", str, take_where)
        created = float(get(raw_take, "created", (int, float), take_where))
        if not np.isfinite(features).all():
            reader.notes.append(
                f"segment {number + 1}, take {take_number + 1} held NaN or infinite numbers and was left out")
            continue
        stage = _stage_report(reader, get(raw_take, "stage", dict, take_where, default=None), f"{take_where}.stage")
        identity = get(raw_take, "id", (str, type(None)), take_where, default=None)
        past = get(raw_take, "past", (list, type(None)), take_where, default=None)
        if past is not None and not all(isinstance(take_id, str) for take_id in past):
            raise reader.fail(f"{take_where}.past should be a list of take ids (text)")
        kept[take_number] = len(takes)
        takes.append(Take(features=features, seed=seed, prompt=prompt, created=created, stage=stage,
                          past=None if past is None else tuple(past),
                          **({"id": identity} if identity else {})))
    status_raw = get(raw, "status", dict, where, default={"state": "empty"})
    state_name = get(status_raw, "state", str, f"{where}.status")
    try:
        state = SegmentState(state_name)
    except ValueError:
        names = ", ".join(s.value for s in SegmentState)
        raise reader.fail(f"{where}.status.state is {state_name!r}; expected one of {names}") from None
    distribution = get(raw, "predicted_distribution", list, where, default=[])
    try:
        pairs = tuple((int(f), float(p)) for f, p in distribution)
    except (TypeError, ValueError):
        raise reader.fail(f"{where}.predicted_distribution should be a list of [frames, probability]") from None
    active = get(raw, "active_take", (int, type(None)), where, default=None)
    dropped = active is not None and active not in kept and 0 <= active < len(raw_takes)
    if active is not None and active in kept:
        active = kept[active]
    elif dropped:
        # the motion shown is gone: show the newest take left (its successors lost their past)
        active = len(takes) - 1 if takes else None
        state = SegmentState.STALE if takes else SegmentState.EMPTY
    try:
        segment = Segment(
            id=get(raw, "id", str, where),
            prompt=get(raw, "prompt", str, where),
            frames=get(raw, "frames", (int, type(None)), where, default=None),
            seed=get(raw, "seed", int, where, default=0),
            locked=get(raw, "locked", bool, where, default=False),
            predicted_frames=get(raw, "predicted_frames", (int, type(None)), where, default=None),
            predicted_distribution=pairs,
            status=Status(state, reason="" if dropped else get(status_raw, "reason", str, f"{where}.status", default="")),
            takes=tuple(takes),
            active_take=active,
            source=get(raw, "source", (str, type(None)), where, default=None),
            follow_music=get(raw, "follow_music", bool, where, default=False),
            mark=_mark(reader, get(raw, "mark", (dict, type(None)), where, default=None), f"{where}.mark"),
            path=_path(reader, get(raw, "path", list, where, default=[]), f"{where}.path"),
            sampling=_sampling(reader, get(raw, "sampling", dict, where, default={}), f"{where}.sampling"),
        )
    except InvalidInputError as error:
        raise reader.fail(f"{where}: {error}") from None
    return segment, dropped


def _numbers(reader: _Reader, raw: dict, where: str, required: tuple[str, ...],
             optional: tuple[str, ...] = ()) -> dict[str, float | None]:
    values: dict[str, float | None] = {}
    for key in required + optional:
        value = reader.get(raw, key, (int, float, type(None)) if key in optional else (int, float), where,
                           default=None if key in optional else ...)
        if value is not None and not np.isfinite(value):
            raise reader.fail(f"{where}.{key} should be a finite number, got {value!r}")
        values[key] = None if value is None else float(value)
    return values


def _mark(reader: _Reader, raw: dict | None, where: str) -> Mark | None:
    if raw is None:
        return None
    values = _numbers(reader, raw, where, ("x", "z"), ("facing",))
    return Mark(values["x"], values["z"], values["facing"])


def _path(reader: _Reader, raw: list, where: str) -> tuple[tuple[float, float], ...]:
    points = []
    for number, point in enumerate(raw):
        if (not isinstance(point, list) or len(point) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in point)):
            raise reader.fail(f"{where}[{number}] should be [x, z] in metres, got {point!r}")
        points.append((float(point[0]), float(point[1])))
    return tuple(points)


def _stage_report(reader: _Reader, raw: dict | None, where: str) -> StageReport | None:
    if raw is None:
        return None
    values = _numbers(reader, raw, where, ("end_error",), ("facing_error_degrees", "path_deviation"))
    return StageReport(
        reachable=reader.get(raw, "reachable", bool, where, default=True),
        end_error=values["end_error"],
        facing_error_degrees=values["facing_error_degrees"],
        path_deviation=values["path_deviation"],
        message=reader.get(raw, "message", str, where, default=""),
    )


def _sampling(reader: _Reader, raw: dict, where: str) -> SamplingChoice:
    unknown = sorted(set(raw) - set(SAMPLING_FIELDS))
    if unknown:
        raise reader.fail(f"{where} has unknown field(s) {unknown}; known are {list(SAMPLING_FIELDS)}")
    try:
        return SamplingChoice(
            steps=reader.get(raw, "steps", (int, type(None)), where, default=None),
            guidance=reader.get(raw, "guidance", (int, float, type(None)), where, default=None),
            sampler=reader.get(raw, "sampler", (str, type(None)), where, default=None),
            prompt_snap=reader.get(raw, "prompt_snap", (int, float, type(None)), where, default=None),
            side_guidance=reader.get(raw, "side_guidance", (int, float, type(None)), where, default=None),
        )
    except InvalidInputError as error:
        raise reader.fail(f"{where}: {error}") from None


def _finite(reader: _Reader, value: float, where: str) -> float:
    if not np.isfinite(value):
        raise reader.fail(f"{where} should be a finite number of seconds, got {value!r}")
    return float(value)


def _stage(reader: _Reader, raw: dict | None) -> Stage:
    if raw is None:
        return Stage()
    default = Stage()
    fields = ("width", "depth", "x", "z", "rotation")
    values = _numbers(reader, raw, "settings.stage", (), fields)
    front = reader.get(raw, "front", str, "settings.stage", default="+z")
    if front != "+z" and not values["rotation"]:  # a turned stage's "front" only describes its rotation
        raise reader.fail(f"settings.stage.front is {front!r}; this AMD Studio reads a front edge at \"+z\" "
                          f"turned by settings.stage.rotation (degrees toward +x)")
    try:
        return Stage(*(getattr(default, key) if values[key] is None else values[key] for key in fields))
    except InvalidInputError as error:
        raise reader.fail(f"settings.stage: {error}") from None


def timeline_from_json(document: Any, path: Path, notes: list[str] | None = None) -> Timeline:
    """The document in `document`; what had to be left out is appended to `notes`."""
    reader = _Reader(path)
    if not isinstance(document, dict) or document.get("format") != FORMAT_NAME:
        raise reader.fail(f"this is not an AMD Studio project (no \"format\": \"{FORMAT_NAME}\" field)")
    version = reader.get(document, "version", int, "the project")
    if version > FORMAT_VERSION:
        raise reader.fail(
            f"it was written by a newer AMD Studio (project format {version}; this version reads up "
            f"to {FORMAT_VERSION}): update AMD Studio to open it"
        )
    if version < 1:
        raise reader.fail(f"project format {version} does not exist")
    settings_raw = reader.get(document, "settings", dict, "the project", default={})
    checkpoint = reader.get(document, "checkpoint", dict, "the project", default={})
    settings = Settings(
        fps=reader.get(settings_raw, "fps", int, "settings", default=20),
        model=reader.get(checkpoint, "name", str, "checkpoint", default=Settings().model),
        model_hash=reader.get(checkpoint, "hash", str, "checkpoint", default=""),
        audio=reader.get(settings_raw, "audio", (str, type(None)), "settings", default=None),
        audio_offset=_finite(reader, reader.get(settings_raw, "audio_offset", (int, float), "settings", default=0.0),
                             "settings.audio_offset"),
        foot_lock=reader.get(settings_raw, "foot_lock", bool, "settings", default=True),
        stage=_stage(reader, reader.get(settings_raw, "stage", (dict, type(None)), "settings", default=None)),
        sampling=_sampling(reader, reader.get(settings_raw, "sampling", dict, "settings", default={}),
                           "settings.sampling"),
    )
    segments: list[Segment] = []
    changed: list[int] = []
    for number, raw in enumerate(reader.get(document, "segments", list, "the project")):
        segment, dropped = _segment_from_json(reader, raw, f"segments[{number}]", number)
        segments.append(segment)
        if dropped:
            changed.append(number)
    result = tuple(segments)
    for number in changed:
        result = mark_stale_after(result, number)
    try:
        timeline = Timeline(result, settings)
    except InvalidInputError as error:
        raise reader.fail(str(error)) from None
    if notes is not None:
        notes.extend(reader.notes)
    return timeline


def read_project_json(path: str | Path) -> dict[str, Any]:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileFormatError(path, "the file does not exist") from None
    except UnicodeDecodeError:
        raise FileFormatError(path, "the file is not text (a project is JSON)") from None
    except OSError as error:
        raise FileFormatError(path, f"cannot be read ({error.strerror})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as error:
        raise FileFormatError(path, f"damaged JSON: {error.msg} (column {error.colno})", line=error.lineno) from None


def load_project(path: str | Path, notes: list[str] | None = None) -> Timeline:
    """The project at `path`; what had to be left out of it (a take holding NaN) goes to `notes`."""
    path = Path(path)
    return timeline_from_json(read_project_json(path), path, notes)


# ----- autosave and recovery
def default_autosave_folder() -> Path:
    import platformdirs

    return Path(platformdirs.user_data_dir("amd-studio")) / "autosave"


def autosave_path(folder: Path, project_path: Path | None, session: str) -> Path:
    """Where the autosave of `project_path` (or of an untitled session) goes."""
    if project_path is None:
        return Path(folder) / f"untitled-{session}{SUFFIX}"
    digest = hashlib.sha1(str(Path(project_path).resolve()).encode()).hexdigest()[:10]
    return Path(folder) / f"{Path(project_path).stem}-{digest}{SUFFIX}"


def write_autosave(
    folder: Path, timeline: Timeline, project_path: Path | None, session: str
) -> Path:
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    target = autosave_path(folder, project_path, session)
    extra = {
        "autosave": {
            "of": None if project_path is None else str(Path(project_path).resolve()),
            "saved": time.time(),
            "pid": os.getpid(),
        }
    }
    return save_project(target, timeline, extra)


@dataclass(frozen=True)
class Recovery:
    """An autosave left behind by a session that did not close cleanly."""

    autosave: Path
    original: Path | None
    saved: float


def _process_alive(pid: int) -> bool:
    if pid == os.getpid():
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def find_recoveries(folder: Path) -> list[Recovery]:
    """Autosaves newer than what they protect, whose studio is no longer running; newest first."""
    folder = Path(folder)
    found = []
    for candidate in sorted(folder.glob(f"*{SUFFIX}")) if folder.is_dir() else []:
        try:
            note = read_project_json(candidate).get("autosave") or {}
            saved = float(note.get("saved", candidate.stat().st_mtime))
            pid = int(note.get("pid", -1))
        except (FileFormatError, AttributeError, TypeError, ValueError):
            continue  # an unreadable autosave cannot be offered; it stays for inspection
        if pid > 0 and _process_alive(pid):
            continue
        original = Path(note["of"]) if note.get("of") else None
        if original is not None and original.exists() and original.stat().st_mtime >= saved:
            continue  # the project was saved after this autosave: nothing to recover
        found.append(Recovery(candidate, original, saved))
    return sorted(found, key=lambda recovery: recovery.saved, reverse=True)


def discard_autosave(path: Path) -> None:
    Path(path).unlink(missing_ok=True)
