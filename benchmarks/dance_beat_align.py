"""Beat Align Score of a music model's dances against the same dances shuffled in time.

    .venv/bin/python benchmarks/dance_beat_align.py --model dance --songs SONGS [--bandai BANDAI] [--prompts]
    .venv/bin/python benchmarks/dance_beat_align.py --model dance --data DIR [--dances 60]
        [--guidance 2.5 5.0] [--steps 20]

With --songs (a folder filled by scripts/fetch_validation_songs.py): per real song, the
dance's BAS with and without beat guidance, the same dance shuffled in 2-s blocks, the ratio,
and the real dance floor (the Bandai dance clips of --bandai under the song), and FID_k / FID_g
of the dances against those clips (see `amd_core.evaluation.real_songs`). With --prompts, also
held-out prompts on each song: performed (the kinematic probe) with the music and from the text
alone, and the mixed segments' BAS (`amd_core.evaluation.music_text`).

With --data:
For each guidance weight: music-only dances on the test split's synthesised tracks (as
`amd eval --only music` makes them), their Beat Align Score, the same dances shuffled in time
(blocks of 0.5 s, five shuffles each), the paired difference with its 95% interval, and the
dances' FID_k / FID_g against the real test motion. Prints a markdown table.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="dance")
    parser.add_argument("--data", help="dataset folder with synthesised tracks (`amd data music`)")
    parser.add_argument("--songs", help="folder of the real validation songs")
    parser.add_argument("--prompts", action="store_true",
                        help="with --songs: also prompts on the songs (is the text still performed with music?)")
    parser.add_argument("--bandai", help="Bandai dataset folder: its dance clips give the real dance floor")
    parser.add_argument("--dances", type=int, default=60)
    parser.add_argument("--steps", type=int, default=None, help="default: the model's own; 20 with --data")
    parser.add_argument("--guidance", type=float, nargs="+", default=[2.5])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    if args.songs:
        return real_songs(args)
    if not args.data:
        parser.error("give --songs SONGS (real songs) or --data DIR (synthesised tracks)")
    args.steps = args.steps or 20

    from amd_core.audio.beats import beat_align_score, motion_beats
    from amd_core.checkpoint import load_checkpoint
    from amd_core.data.music import load_track_features, read_music_tracks
    from amd_core.evaluation.metrics import confidence_interval
    from amd_core.evaluation.music import geometric_features, kinetic_features, scaled_fid, shuffled_in_time
    from amd_core.generation.dance import segment_lengths
    from amd_core.generation.generator import Generator
    from amd_core.generation.requests import SegmentRequest, SegmentResult
    from amd_core.generation.stitching import stitch

    checkpoint = load_checkpoint(args.model)
    tracks, seen = [], set()
    for track in read_music_tracks(args.data):
        if track.split == "test" and track.motion not in seen and track.rows >= 40 and len(track.beats) >= 2:
            tracks.append(track)
            seen.add(track.motion)
    tracks = tracks[: args.dances]
    real = [np.load(f"{args.data}/new_joints/{t.motion}.npy")[: t.rows] for t in tracks]
    rows = []
    for guidance in args.guidance:
        generator = Generator.from_checkpoint(checkpoint, steps=args.steps, guidance=guidance)
        rng = np.random.default_rng(args.seed)
        started = time.perf_counter()
        scores, shuffled, kinetic, geometric = [], [], [], []
        for index, track in enumerate(tracks):
            features = load_track_features(args.data, track)
            starts = np.cumsum([0] + segment_lengths(len(features), 120))
            requests = [SegmentRequest("", None, args.seed + index * 10 + k, music=features[a:b])
                        for k, (a, b) in enumerate(zip(starts[:-1], starts[1:]))]
            joints = stitch([i for i in generator.generate_timeline(requests) if isinstance(i, SegmentResult)]).joints
            beats = np.asarray(track.beats)
            scores.append(beat_align_score(beats, motion_beats(joints)))
            shuffled.append(np.mean([beat_align_score(beats, motion_beats(shuffled_in_time(joints, rng)))
                                     for _ in range(5)]))
            kinetic.append(kinetic_features(joints))
            geometric.append(geometric_features(joints))
        difference = confidence_interval(np.asarray(scores) - np.asarray(shuffled))
        rows.append((guidance, confidence_interval(scores), confidence_interval(shuffled), difference,
                     float(np.mean(np.asarray(scores) > np.asarray(shuffled))),
                     scaled_fid(np.stack([kinetic_features(r) for r in real]), np.stack(kinetic)),
                     scaled_fid(np.stack([geometric_features(r) for r in real]), np.stack(geometric)),
                     time.perf_counter() - started))
    real_scores = confidence_interval([beat_align_score(np.asarray(t.beats), motion_beats(r))
                                       for t, r in zip(tracks, real)])
    print(f"{len(tracks)} music-only dances, {args.steps} sampling steps, model {checkpoint.name}")
    print("| guidance | BAS dances | BAS shuffled in time | dances - shuffled | dances above | FID_k | FID_g | seconds |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- |")
    for g, bas, shuf, diff, above, fid_k, fid_g, seconds in rows:
        print(f"| {g:g} | {bas.format()} | {shuf.format()} | {diff.format()} | {above:.0%} | {fid_k:.1f} | "
              f"{fid_g:.2f} | {seconds:.0f} |")
    print(f"real motion under its own track: BAS {real_scores.format()}")


def real_songs(args) -> None:
    from amd_core.checkpoint import load_checkpoint
    from amd_core.evaluation.real_songs import dance_fids, evaluate_real_songs, real_dance_clips, real_songs_table
    from amd_core.generation.generator import Generator

    checkpoint = load_checkpoint(args.model)
    generator = Generator.from_checkpoint(checkpoint, steps=args.steps, guidance=args.guidance[0])
    dances = real_dance_clips(args.bandai) if args.bandai else None
    rows = evaluate_real_songs(generator, args.songs, real_dances=dances, seed=args.seed)
    print(f"model {checkpoint.name}, {generator.steps} sampling steps, guidance {generator.guidance:g}")
    print(real_songs_table(rows, dance_fids(rows, dances) if dances else None))
    if args.prompts:
        from amd_core.evaluation.music_text import prompts_on_songs, prompts_on_songs_table

        print()
        print(prompts_on_songs_table(prompts_on_songs(generator, args.songs, seed=args.seed)))


if __name__ == "__main__":
    main()
