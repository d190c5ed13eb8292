"""`amd eval`: score a checkpoint with the paper's metrics and write a report.

    amd eval [--model NAME] --data DIR [--report DIR] [--repeats N] [--steps N] ...

Single segments (FID, R-precision, MultiModal distance, Diversity, MultiModality, each over
repeated runs with a 95% interval, next to the real motion), compound motion (AMD against
the Joint, Interpolation and Fill baselines, with seam jerk, foot skating and ground
penetration), the duration predictor's four-fold cross-validation, and prompt adherence
(paraphrased prompts alone and in a long timeline, judged by the kinematic probe of
`amd_core.evaluation.probe`; needs no dataset). A music model (or
--only music) is also scored on music: Beat Align Score, FID_k and FID_g of music-only dances
on the test split's synthesised tracks (`amd_core.evaluation.music`), and with --songs on the
real validation songs (`amd_core.evaluation.real_songs`: BAS against the same dances shuffled
and the real dance floor, with and without beat guidance; FID_k / FID_g against the Bandai
dance clips of --bandai). With --report, the
tables and plots go to DIR/README.md and PNG files beside it; the tables are printed too.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from amd_core.errors import InvalidInputError

DATA_ENV = "AMD_STUDIO_DATA"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "eval",
        help="evaluate a checkpoint (FID, R-precision, compound motion, seams, durations)",
        description="Evaluate a checkpoint on the test split of a HumanML3D-format dataset with the paper's "
        "metrics, against the real motion, and write a markdown report with plots.",
    )
    parser.add_argument("--model", default="default", help="checkpoint name or folder (default: default)")
    parser.add_argument("--data", type=Path, default=os.environ.get(DATA_ENV) or None,
                        help=f"dataset folder made by `amd data build` (default: ${DATA_ENV})")
    parser.add_argument("--report", type=Path, help="folder for README.md, results.json and the plots")
    parser.add_argument("--evaluator", type=Path, help="evaluator folder (default: the bundled amd_core/assets/evaluator)")
    parser.add_argument("--repeats", type=int, default=20, help="runs of the single-segment metrics (default 20)")
    parser.add_argument("--mm-runs", type=int, default=5, help="runs of MultiModality (default 5, 0 to skip)")
    parser.add_argument("--mm-texts", type=int, default=10, help="captions per MultiModality run (default 10)")
    parser.add_argument("--compound-repeats", type=int, default=3, help="runs of the compound comparison (default 3)")
    parser.add_argument("--compound-pairs", type=int, help="use at most this many test pairs")
    parser.add_argument("--steps", type=int, default=10, help="sampling steps per segment (default 10)")
    parser.add_argument("--guidance", type=float, default=None,
                        help="classifier-free guidance weight (default: the checkpoint's, else 2.5)")
    parser.add_argument("--past-guidance", type=float, default=None,
                        help="guidance weight of segments that continue a past (default: the checkpoint's, or --guidance)")
    parser.add_argument("--sampler", default=None, choices=("amd", "ddim"), help="default: the checkpoint's, else amd")
    parser.add_argument("--eta", type=float, default=None, help="DDIM eta (default: the checkpoint's, else 0)")
    parser.add_argument("--guidance-mode", default=None, choices=("paper", "keep_past"),
                        help="default: the checkpoint's, else paper")
    parser.add_argument("--smoothing", type=float, default=None,
                        help="temporal low-pass of generated segments, Gaussian sigma in frames (default: the checkpoint's)")
    parser.add_argument("--side-guidance", type=float, default=None, metavar="WEIGHT",
                        help="steer a caption that names left or right away from its mirror, 0..4 (default: the checkpoint's)")
    parser.add_argument("--seam", default=None, choices=("none", "inertialize"),
                        help="how continuations join their past (default: the checkpoint's, else inertialize)")
    parser.add_argument("--bf16", action="store_true", help="sample under bfloat16 autocast")
    parser.add_argument("--only", action="append", choices=("single", "compound", "duration", "adherence", "music"),
                        help="run only this part (repeatable); default: all four, and music for a music model")
    parser.add_argument("--adherence-seeds", type=int, default=3, help="seeds per adherence prompt alone (default 3)")
    parser.add_argument("--adherence-segments", type=int, default=40,
                        help="segments of the adherence timeline (default 40)")
    parser.add_argument("--adherence-timelines", type=int, default=1,
                        help="adherence timelines, each ordered and seeded differently (default 1)")
    parser.add_argument("--adherence-frames", type=int, default=120,
                        help="frames per adherence segment (default 120; 0: the duration predictor's)")
    parser.add_argument("--adherence-prompts", type=Path,
                        help="prompts file like amd_core/evaluation/adherence_prompts.json (default: that one)")
    parser.add_argument("--adherence-results", type=Path,
                        help="results of benchmarks/bench_adherence.py --json for this model at its own settings: "
                             "reported instead of generating the adherence part again")
    parser.add_argument("--music-dances", type=int, default=60, help="dances of the music part (default 60)")
    parser.add_argument("--songs", type=Path,
                        help="folder of the real validation songs (scripts/fetch_validation_songs.py): "
                             "the music part also dances to them")
    parser.add_argument("--bandai", type=Path,
                        help="Bandai dataset folder: its dance clips are the real dance floor of --songs")
    parser.add_argument("--limit", type=int, help="use at most this many test clips (a quick look)")
    parser.add_argument("--seed", type=int, default=0)
    parser.set_defaults(func=run)


def _positive(name: str, value: int | None, allow_zero: bool = False) -> None:
    if value is not None and (value < 0 or (value == 0 and not allow_zero)):
        raise InvalidInputError(f"--{name} must be {'>= 0' if allow_zero else 'at least 1'}, got {value}")


def run(args: argparse.Namespace) -> int:
    from amd_core.evaluation.adherence import AdherenceSettings, adherence_tables
    from amd_core.evaluation.compound import CompoundSettings
    from amd_core.evaluation.pipeline import EvaluationPlan, bundled_evaluator_dir, run_evaluation
    from amd_core.evaluation.protocol import ProtocolSettings
    from amd_core.evaluation.report import compound_tables, duration_table, probe_table, single_table, write_report
    from amd_core.evaluation.sampling import SamplingSettings

    for name in ("repeats", "mm_texts", "compound_repeats", "compound_pairs", "steps", "limit", "adherence_seeds"):
        _positive(name.replace("_", "-"), getattr(args, name))
    _positive("mm-runs", args.mm_runs, allow_zero=True)
    _positive("adherence-frames", args.adherence_frames, allow_zero=True)
    if args.adherence_segments < 2:
        raise InvalidInputError(f"--adherence-segments must be at least 2, got {args.adherence_segments}")
    parts = tuple(args.only) if args.only else ("single", "compound", "duration", "adherence")
    if args.data is None and set(parts) - {"adherence"} and not (set(parts) == {"music"} and args.songs):
        raise InvalidInputError(
            f"no dataset: pass --data DIR (a folder made by `amd data build`) or set ${DATA_ENV}")
    if args.only is None and _takes_music(args.model):
        parts += ("music",)
    if "music" in parts:
        if args.data is not None:
            _music_part(args)
        if args.songs is not None:
            _real_songs_part(args)
    parts = tuple(p for p in parts if p != "music")
    if not parts:
        return 0
    sampling = SamplingSettings(steps=args.steps, bf16=args.bf16, **_sampling_choices(args))
    plan = EvaluationPlan(
        model=args.model,
        data=args.data,
        evaluator=args.evaluator or bundled_evaluator_dir(),
        protocol=ProtocolSettings(repeats=args.repeats, mm_runs=args.mm_runs, mm_texts=args.mm_texts,
                                  seed=args.seed, sampling=sampling),
        compound=CompoundSettings(repeats=args.compound_repeats, pairs=args.compound_pairs, seed=args.seed,
                                  sampling=sampling),
        adherence=AdherenceSettings(frames=args.adherence_frames or None, seeds=args.adherence_seeds,
                                    timeline_segments=args.adherence_segments,
                                    timelines=args.adherence_timelines, seed=args.seed),
        adherence_prompts=args.adherence_prompts,
        adherence_results=args.adherence_results,
        parts=parts,
        limit=args.limit,
    )
    results = run_evaluation(plan, log=lambda line: print(line, file=sys.stderr, flush=True))
    if results.single is not None:
        print(single_table(results.single))
        print(probe_table(results.single))
    if results.compound is not None:
        print(compound_tables(results.compound))
    if results.duration_cv is not None or results.duration_shipped is not None:
        print(duration_table(results.duration_cv, results.duration_shipped))
    if results.adherence is not None:
        print(adherence_tables(results.adherence))
    if args.report is not None:
        print(f"report written to {write_report(args.report, results)}")
    return 0


def _sampling_choices(args: argparse.Namespace) -> dict:
    """Guidance (first and after a past), sampler, eta, guidance mode, seam, smoothing and side guidance: the flags,
    else the checkpoint's."""
    from amd_core.checkpoint import find_checkpoint, read_verified_config
    from amd_core.generation.sampling_choice import stored_for

    try:
        stored = read_verified_config(find_checkpoint(args.model)).diffusion
    except Exception:  # an unreadable checkpoint is reported by the evaluation itself
        stored = {}
    stored = stored_for(vars(args), stored)
    choices = {}
    for name in ("guidance", "past_guidance", "sampler", "eta", "guidance_mode", "seam", "smoothing", "side_guidance"):
        value = getattr(args, name)
        if value is None and name in stored:
            value = stored[name]
        if value is not None:
            choices[name] = value
    if choices.get("seam") == "prefix":
        choices["seam"] = "inertialize"  # the batched evaluation joins seams by inertialization
    return choices


def _takes_music(model: str) -> bool:
    from amd_core.checkpoint import find_checkpoint, read_verified_config

    try:
        return int(read_verified_config(find_checkpoint(model)).denoiser.get("music_dim", 0)) > 0
    except Exception:  # an unreadable checkpoint is reported by the evaluation itself
        return False


def _music_generator(args: argparse.Namespace):
    """The music model's Generator with the command line's sampling choices."""
    import torch

    from amd_core.checkpoint import load_checkpoint
    from amd_core.generation.generator import Generator

    return Generator.from_checkpoint(
        load_checkpoint(args.model), steps=args.steps, guidance=args.guidance, sampler=args.sampler,
        dtype=torch.bfloat16 if args.bf16 else None)


def _music_part(args: argparse.Namespace):
    """The music metrics, printed now and written to REPORT/music.md and music.json."""
    import json

    from amd_core.evaluation.music import evaluate_music, music_table

    _positive("music-dances", args.music_dances)
    generator = _music_generator(args)
    result = evaluate_music(generator, args.data, limit=args.music_dances, seed=args.seed,
                            log=lambda line: print(line, file=sys.stderr, flush=True))
    table = music_table(result)
    print(table)
    if args.report is not None:
        args.report.mkdir(parents=True, exist_ok=True)
        (args.report / "music.md").write_text(f"# Music ({args.model})\n\n{table}\n", encoding="utf-8")
        (args.report / "music.json").write_text(json.dumps(result.to_dict(), indent=2), encoding="utf-8")
    return result


def _real_songs_part(args: argparse.Namespace):
    """Dances to the real validation songs, printed and written to REPORT/real_songs.md and .json."""
    import json

    from amd_core.audio.validation import songs_present
    from amd_core.evaluation.real_songs import dance_fids, evaluate_real_songs, real_dance_clips, real_songs_table

    songs_present(args.songs)  # said before the model loads
    generator = _music_generator(args)
    dances = real_dance_clips(args.bandai) if args.bandai is not None else None
    rows = evaluate_real_songs(generator, args.songs, real_dances=dances, seed=args.seed,
                               log=lambda line: print(line, file=sys.stderr, flush=True))
    fids = dance_fids(rows, dances) if dances else None
    table = real_songs_table(rows, fids)
    print(table)
    if args.report is not None:
        args.report.mkdir(parents=True, exist_ok=True)
        (args.report / "real_songs.md").write_text(f"# Real songs ({args.model})\n\n{table}\n", encoding="utf-8")
        result = {"songs": [row.to_dict() for row in rows],
                  "fids": {("beat guidance" if k else "no guidance"): {"fid_k": v[0], "fid_g": v[1]}
                           for k, v in (fids or {}).items()}}
        (args.report / "real_songs.json").write_text(json.dumps(result, indent=2), encoding="utf-8")
    return rows
