"""`amd train`: train the AMD denoiser and its duration predictor on a HumanML3D-format folder.

    amd train --data DIR --out CHECKPOINT_DIR [--config FILE] [--resume] [--steps N] [--bf16]
              [--init-from MODEL_OR_RUN]
    torchrun --nproc_per_node 2 -m amd_core.cli train ...     (data parallel, unchanged flags)

The out folder receives the resumable state (training_state/), the text embedding cache and,
at the end, the checkpoint itself (model.safetensors + config.json), loadable with
`amd generate --model CHECKPOINT_DIR`.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from amd_core.errors import InvalidInputError


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "train",
        help="train the AMD model on a HumanML3D-format dataset folder",
        description="Train the AMD denoiser (and its duration predictor) on a HumanML3D-format folder. "
        "Launch with torchrun for data-parallel training on several processes or GPUs.",
    )
    parser.add_argument("--data", required=True, type=Path, help="dataset folder (amd data build makes one)")
    parser.add_argument("--out", required=True, type=Path, help="checkpoint folder to write")
    parser.add_argument("--config", type=Path, help="training config JSON (see configs/)")
    parser.add_argument("--resume", action="store_true", help="continue from the state saved in --out")
    parser.add_argument("--steps", type=int, help="train up to this many steps in all (overrides the config)")
    parser.add_argument("--init-from", metavar="MODEL_OR_RUN",
                        help="fine-tune: start from this checkpoint (a name such as 'default', or a folder) or "
                        "training run folder (overrides the config's init_from)")
    parser.add_argument("--bf16", action="store_true", help="bfloat16 autocast (faster where the CPU or GPU has it)")
    parser.add_argument("--no-progress", action="store_true", help="no progress bar (for logs)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from amd_core.training.config import TrainingConfig
    from amd_core.training.trainer import describe, train

    config = TrainingConfig.from_json(args.config) if args.config else TrainingConfig()
    if args.steps is not None:
        if args.steps < 1:
            raise InvalidInputError(f"--steps must be at least 1, got {args.steps}")
        config = config.replace(steps=args.steps)
    if args.bf16:
        config = config.replace(bf16=True)
    if args.init_from:
        config = config.replace(init_from=args.init_from)
    summary = train(args.data, args.out, config, resume=args.resume, show_progress=not args.no_progress)
    if summary.exported is not None:
        print(json.dumps(describe(summary), indent=2))
    return 0
