"""The real-song validation set: which songs, where they come from, and copying them into a folder.

    songs = validation_songs()                         # from validation_songs.json (shipped)
    copied, missing = copy_validation_songs(SOURCE, DEST)
    present = songs_in_folder(DEST)                    # [(song, path)] of the songs found there

The songs are real recordings under free licences kept in public repositories. They are
never part of this project's files and never training data: `SOURCE` is a git directory of
one such repository (a bare mirror or a clone's .git), or a plain folder holding the files
(under their repository path or just their file name). Every copy is checked against the
manifest's SHA-256, so a changed upstream file cannot silently change the measurements.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
from dataclasses import dataclass
from importlib import resources
from pathlib import Path, PurePosixPath

from amd_core.errors import FileFormatError, InvalidInputError

MANIFEST_NAME = "validation_songs.json"
SONGS_FOLDER_VARIABLE = "AMD_VALIDATION_SONGS"
_REQUIRED = ("id", "title", "artist", "genre", "repo", "commit", "path", "sha256", "licence",
             "tempo_bpm", "start_seconds", "seconds")


@dataclass(frozen=True)
class ValidationSong:
    id: str
    title: str
    artist: str
    genre: str
    repo: str
    commit: str
    path: str           # inside the repository
    sha256: str
    licence: str
    tempo_bpm: float
    start_seconds: float
    seconds: float

    @property
    def file_name(self) -> str:
        """The name its copy gets: the id with the original's suffix."""
        return self.id + PurePosixPath(self.path).suffix.lower()


def validation_set_name(manifest: dict | None = None) -> str:
    return str((manifest or _read_manifest(None))["name"])


def _read_manifest(path: str | Path | None) -> dict:
    if path is None:
        text = resources.files("amd_core.audio").joinpath(MANIFEST_NAME).read_text(encoding="utf-8")
        where = MANIFEST_NAME
    else:
        where = str(path)
        try:
            text = Path(path).read_text(encoding="utf-8")
        except OSError as error:
            raise FileFormatError(path, f"cannot read the manifest ({error.strerror})") from None
    try:
        manifest = json.loads(text)
    except json.JSONDecodeError as error:
        raise FileFormatError(where, f"not valid JSON ({error.msg})", error.lineno) from None
    if not isinstance(manifest, dict) or not isinstance(manifest.get("songs"), list) or "name" not in manifest:
        raise FileFormatError(where, 'expected {"name": ..., "songs": [...]}')
    return manifest


def validation_songs(manifest_path: str | Path | None = None) -> list[ValidationSong]:
    """The songs of the manifest (the shipped one by default)."""
    manifest = _read_manifest(manifest_path)
    songs = []
    for number, entry in enumerate(manifest["songs"], start=1):
        missing = [key for key in _REQUIRED if key not in entry]
        if missing:
            raise FileFormatError(manifest_path or MANIFEST_NAME, f"song {number} lacks {', '.join(missing)}")
        songs.append(ValidationSong(**{key: entry[key] for key in _REQUIRED}))
    return songs


def file_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _is_git_dir(folder: Path) -> bool:
    return (folder / "HEAD").is_file() and (folder / "objects").is_dir()


def _git_blob(git_dir: Path, song: ValidationSong) -> bytes | None:
    """The song's file at its commit, else at HEAD (a mirror refreshed since); None if absent."""
    for revision in (song.commit, "HEAD"):
        result = subprocess.run(["git", "--git-dir", str(git_dir), "show", f"{revision}:{song.path}"],
                                capture_output=True, check=False)
        if result.returncode == 0:
            return result.stdout
    return None


def _folder_file(folder: Path, song: ValidationSong) -> Path | None:
    for candidate in (folder / song.path, folder / PurePosixPath(song.path).name, folder / song.file_name):
        if candidate.is_file():
            return candidate
    return None


def copy_validation_songs(source: str | Path, destination: str | Path,
                          songs: list[ValidationSong] | None = None) -> tuple[list[Path], list[str]]:
    """Copy every song found in `source` into `destination` as ID.SUFFIX.

    Returns the copied paths and, for each song not copied, why (not there, or a file whose
    SHA-256 differs from the manifest's).
    """
    source, destination = Path(source), Path(destination)
    if not source.is_dir():
        raise InvalidInputError(f"{source} is not a folder: give a git directory of the songs' repository "
                                "or a folder holding the song files")
    if destination.exists() and not destination.is_dir():
        raise InvalidInputError(f"{destination} exists and is not a folder: name a folder for the songs")
    destination.mkdir(parents=True, exist_ok=True)
    git = _is_git_dir(source) or _is_git_dir(source / ".git")
    git_dir = source if _is_git_dir(source) else source / ".git"
    copied, problems = [], []
    for song in songs if songs is not None else validation_songs():
        target = destination / song.file_name
        if git:
            data = _git_blob(git_dir, song)
            if data is None:
                problems.append(f"{song.id}: {song.path} is not in {source}")
                continue
            if hashlib.sha256(data).hexdigest() != song.sha256:
                problems.append(f"{song.id}: {song.path} in {source} differs from the manifest's file (SHA-256)")
                continue
            target.write_bytes(data)
        else:
            found = _folder_file(source, song)
            if found is None:
                problems.append(f"{song.id}: neither {song.path} nor {PurePosixPath(song.path).name} is in {source}")
                continue
            if file_sha256(found) != song.sha256:
                problems.append(f"{song.id}: {found} differs from the manifest's file (SHA-256)")
                continue
            if found.resolve() != target.resolve():
                shutil.copyfile(found, target)
        copied.append(target)
    return copied, problems


def songs_in_folder(folder: str | Path, songs: list[ValidationSong] | None = None) -> list[tuple[ValidationSong, Path]]:
    """The manifest's songs present in `folder` (as copied there), in manifest order."""
    folder = Path(folder)
    if not folder.is_dir():
        raise InvalidInputError(f"{folder} is not a folder: copy the songs there first with "
                                "scripts/fetch_validation_songs.py")
    found = []
    for song in songs if songs is not None else validation_songs():
        path = _folder_file(folder, song)
        if path is not None:
            found.append((song, path))
    return found


def songs_present(folder: str | Path, songs: list[ValidationSong] | None = None) -> list[tuple[ValidationSong, Path]]:
    """`songs_in_folder`, refusing a folder that holds none of them (saying how to fill it)."""
    found = songs_in_folder(folder, songs)
    if not found:
        raise InvalidInputError(f"{folder} holds none of the validation songs: copy them there with "
                                "scripts/fetch_validation_songs.py")
    return found


def validation_song_hashes() -> set[str]:
    """SHA-256 of every validation song: training data must hold none of them."""
    return {song.sha256 for song in validation_songs()}
