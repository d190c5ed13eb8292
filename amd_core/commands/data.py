"""`amd data build`: make a HumanML3D-format training folder from real motion capture.

`amd data music`: add synthesised music under the folder's rhythmic motion (music-dance pairs).
"""

from __future__ import annotations

import argparse
import fnmatch
import os
import time
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("data", help="build datasets in the HumanML3D format")
    actions = parser.add_subparsers(dest="data_command", metavar="ACTION", required=True)
    build = actions.add_parser(
        "build",
        help="convert Bandai-Namco BVH or DeepMimic clips into a HumanML3D-format folder",
        description="Convert motion capture into a HumanML3D-format folder: features, joints, captions, "
        "seeded splits, Mean/Std of the training split and a pairs file of consecutive segments.",
    )
    build.add_argument("--source", required=True, choices=("bandai", "deepmimic"), help="kind of source data")
    build.add_argument("src", type=Path, help="the source folder (for bandai: the folder holding "
                       "Bandai-Namco-Research-Motiondataset-1 and -2, or one of them)")
    build.add_argument("--out", required=True, type=Path, help="folder to write (created if missing)")
    build.add_argument("--seed", type=int, default=0, help="seed of every random choice (default 0)")
    build.add_argument("--workers", type=int, default=min(2, os.cpu_count() or 1), help="processes converting clips")
    build.add_argument("--include", action="append", metavar="PATTERN",
                       help="only clips whose name matches this shell pattern (repeatable)")
    build.add_argument("--overwrite", action="store_true", help="replace a dataset already in --out")
    build.add_argument("--no-mirror", action="store_true",
                       help="leave out the left-right mirror image of each clip (on by default: it doubles the "
                       "data and teaches left from right)")
    build.add_argument("--partners", type=int, default=2,
                       help="clips of other actions each clip leads into, as joined transitions (default 2)")
    build.add_argument("--no-progress", action="store_true", help="no progress bar")
    build.set_defaults(func=run_build)

    music = actions.add_parser(
        "music",
        help="synthesise music on the beats of a dataset's rhythmic motion (music-dance training pairs)",
        description="For every rhythmic motion (walks, runs, waves, dances) of a HumanML3D-format folder, "
        "synthesise tracks whose beats land on the motion's kinematic beats and write their 438-d features "
        "(music_features/, music.jsonl, MusicMean/MusicStd.npy) into the folder.",
    )
    music.add_argument("--data", required=True, type=Path, help="the dataset folder (from `amd data build`)")
    music.add_argument("--seed", type=int, default=0, help="seed of the synthesis (default 0)")
    music.add_argument("--tracks-per-motion", type=int, default=2, help="tracks per motion, each of its own seed")
    music.add_argument("--audio", action="store_true", help="also write each track as music/NAME__sK.wav")
    music.add_argument("--limit", type=int, default=None, help="only the first N rhythmic motions")
    music.add_argument("--reuse", action="store_true",
                       help="keep the feature files an interrupted run with the same --seed already wrote")
    music.add_argument("--only-existing", action="store_true",
                       help="list only the tracks whose features exist (no synthesis; with --reuse's meaning)")
    music.add_argument("--no-progress", action="store_true", help="no progress bar")
    music.set_defaults(func=run_music)


def run_build(args: argparse.Namespace) -> int:
    from amd_core.data.build import build_dataset  # heavy imports only when the command runs

    patterns = args.include or []
    include = (lambda clip: any(fnmatch.fnmatch(clip.name, p) for p in patterns)) if patterns else None
    started = time.perf_counter()
    summary = build_dataset(
        args.source, args.src, args.out, args.seed, workers=args.workers, include=include,
        overwrite=args.overwrite, progress=not args.no_progress, mirror=not args.no_mirror, partners=args.partners,
    )
    print(summary.table())
    print(f"written to {args.out} in {time.perf_counter() - started:.1f} s")
    return 0


def run_music(args: argparse.Namespace) -> int:
    from tqdm import tqdm

    from amd_core.data.music import build_music_pairs

    started = time.perf_counter()
    with tqdm(desc="amd data music", unit="motion", disable=args.no_progress) as bar:
        def progress(done: int, total: int) -> None:
            bar.total = total
            bar.update(done - bar.n)

        summary = build_music_pairs(args.data, args.tracks_per_motion, args.seed, audio=args.audio,
                                    limit=args.limit, progress=progress, reuse=args.reuse,
                                    only_existing=args.only_existing)
    print(summary.table())
    print(f"written to {args.data} in {time.perf_counter() - started:.1f} s")
    return 0
