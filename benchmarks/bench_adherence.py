"""Prompt adherence of a checkpoint, judged by the kinematic probe: alone and in a long timeline.

    .venv/bin/python benchmarks/bench_adherence.py [--model NAME|PATH] [--steps N] [--guidance W]
        [--sampler amd|ddim] [--seeds K] [--frames 120] [--segments 40] [--timelines 1]
        [--only alone|timeline]
        [--option NAME=VALUE ...] [--json FILE] [--threads 1]

Generates every prompt of `amd_core/evaluation/adherence_prompts.json` (paraphrases written
for the benchmark, several per action class) alone with K seeds, and all classes in one long
timeline where every class follows every other kind of action, and prints per class how
often the probe (`amd_core.evaluation.probe`) saw the asked action, the grouped accuracies
(hand side, wave vs raise, kind of action), the lowest class, and the takes measure (how far
two seeds of the same prompt and past lie apart, cm). Sampling settings not given come from
the checkpoint (its `diffusion` settings), then from the generator's defaults. `--option`
passes any other keyword the Generator accepts (`dtype=bfloat16`, `guidance_mode=...`,
`eta=0.5`, `seam=raw`, ...); values are read as JSON where they parse, else as text.
The same part runs in `amd eval --only adherence` and goes into its report.
"""

from __future__ import annotations

import argparse
import inspect
import json
import sys
import time
from pathlib import Path

import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.evaluation.adherence import AdherenceSettings, adherence_tables, evaluate_adherence, load_prompts
from amd_core.generation.generator import Generator

DTYPES = {"bfloat16": torch.bfloat16, "bf16": torch.bfloat16, "float32": None, "fp32": None}


def generator_options(pairs: list[str]) -> dict:
    """NAME=VALUE pairs -> keyword arguments of `Generator`, checked against its signature."""
    accepted = {name for name, p in inspect.signature(Generator.__init__).parameters.items()
                if p.kind is inspect.Parameter.KEYWORD_ONLY}
    options = {}
    for pair in pairs:
        name, sep, text = pair.partition("=")
        if not sep or name not in accepted:
            raise SystemExit(f"--option {pair!r}: give NAME=VALUE with NAME one of {', '.join(sorted(accepted))}")
        try:
            value = json.loads(text)
        except json.JSONDecodeError:
            value = text
        if name == "dtype":
            if str(value) not in DTYPES:
                raise SystemExit(f"--option dtype=...: choose one of {', '.join(DTYPES)}")
            value = DTYPES[str(value)]
        options[name] = value
    return options


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default", help="checkpoint name or folder (default: default)")
    parser.add_argument("--steps", type=int, help="sampling steps (default: the checkpoint's)")
    parser.add_argument("--guidance", type=float, help="classifier-free guidance weight (default: the checkpoint's)")
    parser.add_argument("--sampler", choices=("amd", "ddim"), help="sampler (default: the checkpoint's)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per prompt generated alone (default 3)")
    parser.add_argument("--frames", type=int, default=120,
                        help="frames per segment, 20 fps (default 120; 0: the duration predictor's)")
    parser.add_argument("--segments", type=int, default=40, help="segments of the timeline (default 40)")
    parser.add_argument("--timelines", type=int, default=1,
                        help="timelines, each ordered and seeded differently (default 1; 3 give 6+ segments a class)")
    parser.add_argument("--only", action="append", choices=("alone", "timeline"), help="run only this part")
    parser.add_argument("--prompts", type=Path, help="a prompts file like adherence_prompts.json")
    parser.add_argument("--option", action="append", default=[], metavar="NAME=VALUE",
                        help="another Generator keyword (repeatable)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", type=Path, help="write every judgement and measurement here")
    parser.add_argument("--threads", type=int, default=1, help="torch threads (default 1)")
    parser.add_argument("--quiet", action="store_true", help="no line per generated prompt")
    args = parser.parse_args(argv)

    torch.set_num_threads(args.threads)
    options = generator_options(args.option)
    checkpoint = load_checkpoint(args.model)
    generator = Generator.from_checkpoint(checkpoint, steps=args.steps, guidance=args.guidance,
                                          sampler=args.sampler, **options)
    settings = AdherenceSettings(frames=args.frames or None, seeds=args.seeds, timeline_segments=args.segments,
                                 timelines=args.timelines,
                                 seed=args.seed, parts=tuple(args.only or ("alone", "timeline")))
    prompts = load_prompts(args.prompts)
    started = time.perf_counter()
    result = evaluate_adherence(generator, prompts, settings,
                                log=None if args.quiet else lambda line: print(line, file=sys.stderr, flush=True))
    seconds = time.perf_counter() - started
    print(f"# adherence of {checkpoint.name} (step {checkpoint.config.step}): {generator.steps} steps of "
          f"{generator.sampler}, guidance {generator.guidance}"
          + "".join(f", {k}={getattr(generator, k)}" for k in ("past_guidance", "guidance_mode", "eta", "seam") if hasattr(generator, k))
          + f"; {sum(len(v) for v in prompts.values())} prompts x {args.seeds} seeds alone, "
          f"{args.timelines} x {args.segments}-segment timeline; {settings.frames or 'predicted'} frames a segment; {seconds:.0f} s\n")
    print(adherence_tables(result))
    if args.json is not None:
        payload = result.to_dict()
        # The hash and the overrides let `amd eval --adherence-results` check that these are the
        # checkpoint's own settings before it puts them in a report.
        overrides = {k: v for k, v in (("steps", args.steps), ("guidance", args.guidance), ("sampler", args.sampler),
                                        ("prompts", args.prompts and str(args.prompts)))
                     if v is not None}
        payload["info"].update(model=checkpoint.name, model_hash=checkpoint.content_hash,
                               model_step=checkpoint.config.step, seconds=round(seconds, 1),
                               overrides=overrides | dict(options))
        args.json.write_text(json.dumps(payload, indent=1) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
