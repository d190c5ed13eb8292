"""Plot a checkpoint's training and validation loss (from its config's metrics) to a PNG.

    .venv/bin/python scripts/plot_loss_curve.py --model default --out amd_core/assets/models/default/loss_curve.png

Training losses are the logged means of 10 steps, smoothed over 20 points for the plot; the
validation losses are the EMA weights on fixed validation batches.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from amd_core.checkpoint.search import find_checkpoint  # noqa: E402
from amd_core.checkpoint.store import read_verified_config  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--model", default="default")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--offset", type=int, default=0, help="steps the run started from (a fine-tuning's start)")
    args = parser.parse_args()
    config = read_verified_config(find_checkpoint(args.model))
    history = config.metrics.get("loss_history", {})
    train = np.asarray(history.get("train", []), dtype=float)
    val = np.asarray(history.get("val", []), dtype=float)
    figure, axis = plt.subplots(figsize=(7, 3.5), dpi=110)
    if len(train):
        window = min(20, len(train))
        smooth = np.convolve(train[:, 1], np.ones(window) / window, mode="valid")
        axis.plot(train[window - 1:, 0] + args.offset, smooth, label="training (smoothed)", color="#4878a8")
    if len(val):
        axis.plot(val[:, 0] + args.offset, val[:, 1], "o-", label="validation (EMA weights)", color="#c8553d")
    axis.set_xlabel("step")
    axis.set_ylabel("loss (sum of the terms)")
    axis.grid(alpha=0.3)
    axis.legend()
    figure.tight_layout()
    figure.savefig(args.out)
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
