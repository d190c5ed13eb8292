"""Copy the real-song validation set (amd_core/audio/validation_songs.json) into a folder.

    .venv/bin/python scripts/fetch_validation_songs.py DEST --source GIT_DIR_OR_FOLDER [--source ...]
    AMD_VALIDATION_SONGS=DEST .venv/bin/python scripts/fetch_validation_songs.py --source ...

Each --source is a git directory of one of the songs' repositories (librosa/data,
themankindproject/audiofp: a bare mirror or a clone's .git) or a plain folder holding the
files. Songs are checked against the manifest's SHA-256 and copied as ID.SUFFIX; the folder
then feeds `benchmarks/dance_beat_align.py --songs DEST` and `amd eval --songs DEST`.
Never copy them into the repository: they are not the project's to ship.
"""

from __future__ import annotations

import argparse
import os
import sys

from amd_core.audio.validation import SONGS_FOLDER_VARIABLE, copy_validation_songs, validation_songs
from amd_core.errors import AmdError


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("dest", nargs="?", default=os.environ.get(SONGS_FOLDER_VARIABLE),
                        help=f"folder for the songs (default: ${SONGS_FOLDER_VARIABLE})")
    parser.add_argument("--source", action="append", required=True,
                        help="git directory or folder holding some of the songs; repeat for several")
    args = parser.parse_args(argv)
    if not args.dest:
        parser.error(f"name the destination folder, or set {SONGS_FOLDER_VARIABLE}")
    songs = validation_songs()
    remaining = {song.id: song for song in songs}
    try:
        for source in args.source:
            copied, _ = copy_validation_songs(source, args.dest, list(remaining.values()))
            for path in copied:
                print(f"copied {path}")
                remaining.pop(path.stem, None)
    except AmdError as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    for song in remaining.values():
        print(f"missing {song.id}: {song.path} of {song.repo} at {song.commit[:12]}", file=sys.stderr)
    print(f"{len(songs) - len(remaining)} of {len(songs)} songs in {args.dest}")
    return 0 if not remaining else 1


if __name__ == "__main__":
    sys.exit(main())
