"""Seconds per 6-second segment (120 frames at 20 fps) of the AMD sampler, on this machine.

    .venv/bin/python benchmarks/bench_generate.py [--checkpoint NAME|PATH] [--threads N]
                                                  [--repeats 5] [--reference-steps 50]

Every row samples one segment that continues a previous one (40 past frames), with
classifier-free guidance (w = 2.5, so the network runs on a batch of 2), the paper's
sampler, from a fixed seed; the time covers everything `sample_progressive` does (encoding
the condition, every step). "first preview" is the time until the first x0 estimate is
yielded, what the studio shows first. Rows:

  * the default model (`amd_core/assets/models/default/` through `amd_core.checkpoint`; the
    `default_small` architecture freshly initialised while none is shipped) at
    10/25/50/100/1000 steps, fp32 and bf16 autocast;
  * the default model at its 50 steps for a prompt that names a side, guided away from its
    mirror as well (side guidance: a batch of 3);
  * the paper-sized config (6 x 512) at 50 steps;
  * an MDM-sized reference (8 x 512, 4 heads, 1000 steps, guidance). By default it runs
    `--reference-steps` steps and its 1000-step time is extrapolated (encoding + 1000 x the
    measured time per step); the table says so. `--reference-steps 1000` runs it in full.

The reference runs the same network code, context cache included, so the ratio is
conservative: MDM itself re-encodes its condition at every step.
Times are the fastest of `--repeats` runs after a warm-up run (the run least disturbed by
other processes on these shared CPUs); "CPU s" is the process's CPU time of that run, which
contention inflates less than the wall clock: with one thread it is what an idle core takes.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import time
from dataclasses import dataclass

import torch

from amd_core.diffusion import DEFAULT_GUIDANCE, DEFAULT_STEPS, sample_progressive
from amd_core.model import AmdDenoiser, DenoiserCondition, DenoiserConfig

FRAMES = 120       # 6 s at 20 fps
PAST_FRAMES = 40
STEPS = (10, 25, 50, 100, 1000)
PRECISIONS = {"fp32": None, "bf16": torch.bfloat16}
PAPER_LABEL = "paper (6x512, untrained)"
SIDED_NOTE = "a prompt naming a side (side guidance, batch 3)"


@dataclass
class Row:
    model: str
    steps: int
    precision: str
    seconds: float
    first_preview: float
    cpu_seconds: float
    note: str = ""


def _label(name: str, model: AmdDenoiser) -> str:
    return f"{name} ({model.config.num_layers}x{model.config.latent_dim})"


def _default_model() -> tuple[str, AmdDenoiser]:
    from amd_core.checkpoint import find_checkpoint
    from amd_core.errors import CheckpointError
    try:
        find_checkpoint("default")
    except CheckpointError as missing:
        print(f"# no default checkpoint ({missing}); timing the default_small architecture freshly initialised")
        torch.manual_seed(0)
        model = AmdDenoiser(DenoiserConfig.preset("default_small"))
        return _label("default_small, untrained", model), model
    return _model_from("default")


def _model_from(name_or_path: str) -> tuple[str, AmdDenoiser]:
    from amd_core.checkpoint import load_checkpoint
    loaded = load_checkpoint(name_or_path, load_text_encoder=False)
    return _label(loaded.name, loaded.denoiser), loaded.denoiser


def _condition(config: DenoiserConfig) -> DenoiserCondition:
    g = torch.Generator().manual_seed(0)
    text = torch.nn.functional.normalize(torch.randn(1, config.text_dim, generator=g), dim=-1)
    prev_text = torch.nn.functional.normalize(torch.randn(1, config.text_dim, generator=g), dim=-1)
    past = min(PAST_FRAMES, config.max_past_frames)
    prev_motion = torch.randn(1, past, config.feature_dim, generator=g)
    return DenoiserCondition.create(text, FRAMES, prev_text=prev_text, prev_motion=prev_motion)


def _mirrored(cond: DenoiserCondition) -> DenoiserCondition:
    """`cond` with another prompt embedding and the same past: what side guidance steers away from."""
    g = torch.Generator().manual_seed(2)
    return dataclasses.replace(cond, text=torch.nn.functional.normalize(torch.randn(cond.text.shape, generator=g), dim=-1))


def _time_once(model: AmdDenoiser, cond: DenoiserCondition, steps: int, dtype,
               away: DenoiserCondition | None = None) -> tuple[float, float, float]:
    """(wall seconds, seconds to the first preview, CPU seconds) of one sampled segment."""
    generator = torch.Generator().manual_seed(1)
    cpu0, t0 = time.process_time(), time.perf_counter()
    first = None
    for step in sample_progressive(model, cond, FRAMES, steps, DEFAULT_GUIDANCE, "amd", generator,
                                   dtype=dtype, away=away, away_weight=1.0 if away is not None else 0.0):
        if first is None:
            first = time.perf_counter() - t0
    if not torch.isfinite(step.x0).all():
        raise RuntimeError("sampling produced NaN or infinite values")
    return time.perf_counter() - t0, first, time.process_time() - cpu0


def _measure(label: str, model: AmdDenoiser, steps: int, precision: str, repeats: int,
             sided: bool = False) -> Row:
    cond = _condition(model.config)
    away = _mirrored(cond) if sided else None
    dtype = PRECISIONS[precision]
    _time_once(model, cond, 2, dtype, away)  # warm-up: kernels and allocator
    runs = [_time_once(model, cond, steps, dtype, away) for _ in range(repeats)]
    wall, _, cpu = min(runs)
    first = min(r[1] for r in runs)
    return Row(label, steps, precision, wall, first, cpu, SIDED_NOTE if sided else "")


def _extrapolated(label: str, model: AmdDenoiser, measured_steps: int, total_steps: int,
                  precision: str) -> Row:
    cond = _condition(model.config)
    dtype = PRECISIONS[precision]
    _time_once(model, cond, 2, dtype)
    one = min(_time_once(model, cond, 1, dtype) for _ in range(3))
    many = min(_time_once(model, cond, measured_steps, dtype) for _ in range(2))
    per_step = (many[0] - one[0]) / (measured_steps - 1)
    per_step_cpu = (many[2] - one[2]) / (measured_steps - 1)
    setup = one[0] - per_step
    return Row(label, total_steps, precision, setup + per_step * total_steps, one[1],
               (one[2] - per_step_cpu) + per_step_cpu * total_steps,
               f"extrapolated from {measured_steps} steps ({per_step * 1000:.1f} ms/step)")


def _print_table(rows: list[Row]) -> None:
    header = f"| {'model':32} | {'steps':>5} | {'precision':9} | {'s / 6-s segment':>15} | " \
             f"{'first preview s':>15} | {'CPU s':>8} | note"
    print(header)
    print("|" + "|".join("-" * (len(c) + 0) for c in header.split("|")[1:-1]) + "|------")
    for r in rows:
        print(f"| {r.model:32} | {r.steps:>5} | {r.precision:9} | {r.seconds:>15.3f} | "
              f"{r.first_preview:>15.3f} | {r.cpu_seconds:>8.3f} | {r.note}")


def _verdict(ok: bool) -> str:
    return "meets" if ok else "MISSES"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--checkpoint", help="checkpoint name or folder (default: the shipped default)")
    parser.add_argument("--threads", type=int, help="torch intra-op threads (default: torch's choice)")
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--reference-steps", type=int, default=50,
                        help="steps actually run for the 1000-step MDM-sized reference")
    parser.add_argument("--steps", type=int, nargs="+", default=list(STEPS))
    args = parser.parse_args()
    if args.threads:
        torch.set_num_threads(args.threads)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# torch {torch.__version__}, {torch.get_num_threads()} threads, {os.cpu_count()} CPUs, "
          f"load average {load:.2f} at start; {FRAMES} frames, {PAST_FRAMES} past frames, "
          f"guidance {DEFAULT_GUIDANCE} (batch 2), paper sampler")

    label, default = _model_from(args.checkpoint) if args.checkpoint else _default_model()
    default.eval()
    rows: list[Row] = []
    for steps in args.steps:
        for precision in PRECISIONS:
            rows.append(_measure(label, default, steps, precision, 1 if steps >= 500 else args.repeats))
    for precision in PRECISIONS:
        rows.append(_measure(label, default, DEFAULT_STEPS, precision, args.repeats, sided=True))

    torch.manual_seed(0)
    paper = AmdDenoiser(DenoiserConfig.preset("paper")).eval()
    for precision in PRECISIONS:
        rows.append(_measure(PAPER_LABEL, paper, 50, precision, args.repeats))
    del paper

    torch.manual_seed(0)
    reference = AmdDenoiser(DenoiserConfig.preset("mdm_reference")).eval()
    if args.reference_steps >= 1000:
        ref = _measure("MDM-sized (8x512)", reference, 1000, "fp32", 1)
    else:
        ref = _extrapolated("MDM-sized (8x512)", reference, args.reference_steps, 1000, "fp32")
    rows.append(ref)
    _print_table(rows)

    print()
    by_key = {(r.model, r.steps, r.precision): r for r in rows if not r.note}
    sided = {r.precision: r for r in rows if r.note == SIDED_NOTE}
    paper_bf16 = by_key[(PAPER_LABEL, 50, "bf16")]
    print(f"ratios against the MDM-sized reference at 1000 steps fp32 ({ref.seconds:.1f} s wall, "
          f"{ref.cpu_seconds:.1f} CPU s):")
    for precision in PRECISIONS:
        row = by_key.get((label, DEFAULT_STEPS, precision))
        if row is None:
            continue
        print(f"  default model, {DEFAULT_STEPS} steps (the default), {precision}: {row.seconds:.3f} s per segment "
              f"({_verdict(row.seconds <= 0.5)} <= 0.5 s), first preview {row.first_preview:.3f} s "
              f"({_verdict(row.first_preview <= 0.1)} <= 0.1 s), {ref.seconds / row.seconds:.0f}x faster by "
              f"wall clock, {ref.cpu_seconds / row.cpu_seconds:.0f}x by CPU time "
              f"({_verdict(ref.seconds / row.seconds >= 100)} >= 100x)")
        print(f"    a prompt naming a side: {sided[precision].seconds:.3f} s per segment "
              f"({_verdict(sided[precision].seconds <= 0.5)} <= 0.5 s), "
              f"{sided[precision].seconds / row.seconds:.2f}x the plain one")
    print(f"  paper-sized config, 50 steps, bf16: {paper_bf16.seconds:.3f} s per segment "
          f"({_verdict(paper_bf16.seconds <= 1.0)} <= 1 s), {paper_bf16.cpu_seconds:.3f} CPU s")
    load_end = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"# load average {load_end:.2f} at the end (other processes share these CPUs)")


if __name__ == "__main__":
    main()
