"""The jump at the end seam of a regenerated segment, with and without the in-between's end constraint.

    .venv/bin/python benchmarks/bench_inbetween.py [--model default] [--steps 10]

For each routine of three prompts it generates A, B, C in order, then a new take of B on the
held A twice: plainly, and as an in-between ending on the held C. It prints the position jump
from the new B's last frame to C's first (cm, the largest joint displacement) both ways, and
what one frame of C's own motion moves for comparison.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from amd_core.checkpoint import load_checkpoint  # noqa: E402
from amd_core.features import features_to_joints  # noqa: E402
from amd_core.generation.generator import Generator  # noqa: E402
from amd_core.generation.inbetween import end_seam_jump, generate_inbetween  # noqa: E402
from amd_core.generation.requests import SegmentRequest  # noqa: E402

ROUTINES = (
    ("a person walks forward", "a person waves the right hand", "a person walks backward"),
    ("a person raises both hands", "a person jumps", "a person bows"),
    ("a person waves the left hand", "a person walks and turns left", "someone raises both hands"),
    ("a person stands still", "a person kicks with the right leg", "a person waves both hands"),
    ("a person walks backward", "a person sits down", "a person raises the right hand"),
)


def last(stream):
    item = None
    for item in stream:
        pass
    return item


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", default="default")
    parser.add_argument("--steps", type=int, default=10)
    parser.add_argument("--frames", type=int, default=60)
    args = parser.parse_args()
    torch.set_num_threads(1)
    generator = Generator.from_checkpoint(load_checkpoint(args.model), steps=args.steps)
    rows = []
    for number, (first, middle, after) in enumerate(ROUTINES):
        a = last(generator.generate_segment(SegmentRequest(first, args.frames, seed=1 + number)))
        b = last(generator.generate_segment(SegmentRequest(middle, args.frames, seed=2 + number), a, 1))
        c = last(generator.generate_segment(SegmentRequest(after, args.frames, seed=3 + number), b, 2))
        request = SegmentRequest(middle, args.frames, seed=70 + number)
        plain = last(generator.generate_segment(request, a, 1))
        held = last(generate_inbetween(generator, request, a, c, 1))
        joints = features_to_joints(np.concatenate([a.features, held.features, c.features[:2]]))
        own = float(np.linalg.norm(joints[-1] - joints[-2], axis=-1).max())
        rows.append((middle, end_seam_jump(plain.features, c.features, a.features),
                     end_seam_jump(held.features, c.features, a.features), own))
    print(f"model {args.model}, {args.steps} steps, {args.frames} frames per segment; end seam jump in cm")
    print(f"{'regenerated segment':34s} {'plain':>7s} {'in-between':>11s} {'next own step':>14s}")
    for middle, plain, held, own in rows:
        print(f"{middle:34s} {100 * plain:7.1f} {100 * held:11.1f} {100 * own:14.1f}")
    values = np.array([r[1:] for r in rows])
    print(f"{'mean':34s} {100 * values[:, 0].mean():7.1f} {100 * values[:, 1].mean():11.1f} "
          f"{100 * values[:, 2].mean():14.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
