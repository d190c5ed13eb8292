"""Training the evaluator contrastively (InfoNCE) on the training split of a dataset.

    trained = train_evaluator(train_clips, val_clips, text_encoder, EvaluatorTraining(epochs=60))
    trained.evaluator      # the epoch with the best validation R-precision (top 3)
    retrieval = retrieval_accuracy(trained.evaluator, test_clips, text_encoder, repeats=20)

Each step draws a batch of clips, one of each clip's captions, and a random crop of each
motion (at least 40 frames, often the whole clip) so that the motion encoder sees every
length generation asks for. Clips whose captions mean the same thing (cosine similarity of
the frozen sentence embeddings above `same_text_threshold`) are not used as each other's
negatives. All randomness comes from `seed`; the caller's global random state is untouched.

    python -m amd_core.evaluation.train_evaluator --data DIR --out amd_core/assets/evaluator
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch

from amd_core.errors import InvalidInputError
from amd_core.evaluation.dataset import EvalClip, caption_table, crop_window
from amd_core.evaluation.evaluator_model import Evaluator, EvaluatorConfig, info_nce
from amd_core.evaluation.metrics import Interval, confidence_interval, r_precision
from amd_core.text.encoder import TextEncoder

MIN_CROP = 40


@dataclass(frozen=True)
class EvaluatorTraining:
    epochs: int = 60
    batch_size: int = 64
    learning_rate: float = 1e-3
    weight_decay: float = 1e-4
    crop_probability: float = 0.5
    same_text_threshold: float = 0.9
    seed: int = 0
    val_every: int = 2

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 2 or self.val_every < 1:
            raise InvalidInputError("evaluator training needs epochs >= 1, batch_size >= 2 and val_every >= 1")
        if not 0.0 <= self.crop_probability <= 1.0:
            raise InvalidInputError(f"crop_probability must lie in 0..1, got {self.crop_probability}")


@dataclass(frozen=True)
class TrainedEvaluator:
    evaluator: Evaluator
    best_epoch: int
    best_val_top3: float
    history: list[dict] = field(default_factory=list)   # per epoch: loss, val top 1/2/3
    seconds: float = 0.0


@dataclass(frozen=True)
class RetrievalAccuracy:
    """The evaluator's own R-precision on real pairs, over repeated shuffles."""

    top1: Interval
    top2: Interval
    top3: Interval
    samples: int

    def to_dict(self) -> dict:
        return {"top1": self.top1.to_dict(), "top2": self.top2.to_dict(), "top3": self.top3.to_dict(),
                "samples": self.samples}


def _crop(features: np.ndarray, rng: np.random.Generator, probability: float) -> np.ndarray:
    features = crop_window(features, rng)
    frames = features.shape[0]
    if frames <= MIN_CROP or rng.random() >= probability:
        return features
    length = int(rng.integers(MIN_CROP, frames + 1))
    start = int(rng.integers(0, frames - length + 1))
    return features[start : start + length]


def pad_motions(motions: Sequence[np.ndarray]) -> tuple[torch.Tensor, torch.Tensor]:
    """Motions of any lengths -> zero-padded (B, F, 263) float32 and lengths (B,)."""
    lengths = torch.tensor([m.shape[0] for m in motions], dtype=torch.long)
    batch = np.zeros((len(motions), int(lengths.max()), motions[0].shape[1]), dtype=np.float32)
    for row, motion in enumerate(motions):
        batch[row, : motion.shape[0]] = motion
    return torch.from_numpy(batch), lengths


def _validation_top3(evaluator: Evaluator, clips: Sequence[EvalClip], rows: dict[str, int],
                     sentences: torch.Tensor, seed: int, draws: int = 5) -> np.ndarray:
    """Mean top-1/2/3 over a few draws of captions and batches (a small split gives few batches)."""
    rng = np.random.default_rng(seed)
    motion, lengths = pad_motions([crop_window(clip.features, rng) for clip in clips])
    motion_embeddings = evaluator.embed_motion(motion, lengths)
    text_all = evaluator.embed_text(sentences)
    tops = []
    for _ in range(draws):
        chosen = [rows[clip.captions[int(rng.integers(len(clip.captions)))]] for clip in clips]
        tops.append(r_precision(text_all[chosen], motion_embeddings, rng).top_k)
    return np.mean(tops, axis=0)


def train_evaluator(
    train_clips: Sequence[EvalClip],
    val_clips: Sequence[EvalClip],
    text_encoder: TextEncoder,
    settings: EvaluatorTraining = EvaluatorTraining(),
    config: EvaluatorConfig | None = None,
    mean: np.ndarray | None = None,
    std: np.ndarray | None = None,
    log: Callable[[str], None] | None = None,
) -> TrainedEvaluator:
    """Train on `train_clips`, keep the epoch with the best top-3 R-precision on `val_clips`."""
    if len(train_clips) < settings.batch_size:
        raise InvalidInputError(
            f"{len(train_clips)} training clips cannot fill a batch of {settings.batch_size}: lower batch_size")
    if len(val_clips) < 32:
        raise InvalidInputError(f"validation R-precision needs at least 32 clips, got {len(val_clips)}")
    config = config or EvaluatorConfig(text_dim=text_encoder.dim, text_encoder=text_encoder.id)
    if mean is None or std is None:
        stacked = np.concatenate([clip.features for clip in train_clips]).astype(np.float64)
        mean, std = stacked.mean(0), np.maximum(stacked.std(0), 1e-4)
    captions, sentences = caption_table(text_encoder, [*train_clips, *val_clips])
    rows = {caption: row for row, caption in enumerate(captions)}
    unit = torch.nn.functional.normalize(sentences, dim=-1)
    started = time.perf_counter()
    history: list[dict] = []
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(settings.seed)
        rng = np.random.default_rng(settings.seed)
        evaluator = Evaluator(config, mean, std)
        optimiser = torch.optim.AdamW(evaluator.parameters(), lr=settings.learning_rate,
                                      weight_decay=settings.weight_decay)
        steps_per_epoch = len(train_clips) // settings.batch_size
        schedule = torch.optim.lr_scheduler.OneCycleLR(
            optimiser, max_lr=settings.learning_rate, total_steps=settings.epochs * steps_per_epoch, pct_start=0.1)
        best = (-1.0, 0, {k: v.clone() for k, v in evaluator.state_dict().items()})
        for epoch in range(1, settings.epochs + 1):
            evaluator.train()
            order = rng.permutation(len(train_clips))
            losses = []
            for step in range(steps_per_epoch):
                batch = [train_clips[i] for i in order[step * settings.batch_size : (step + 1) * settings.batch_size]]
                chosen = [clip.captions[int(rng.integers(len(clip.captions)))] for clip in batch]
                motion, lengths = pad_motions([_crop(clip.features, rng, settings.crop_probability) for clip in batch])
                caption_rows = torch.tensor([rows[c] for c in chosen])
                similar = unit[caption_rows] @ unit[caption_rows].T > settings.same_text_threshold
                loss = info_nce(evaluator.encode_text(sentences[caption_rows]),
                                evaluator.encode_motion(motion, lengths), evaluator.logit_scale, similar)
                optimiser.zero_grad(set_to_none=True)
                loss.backward()
                torch.nn.utils.clip_grad_norm_(evaluator.parameters(), 1.0)
                optimiser.step()
                schedule.step()
                losses.append(float(loss.detach()))
            record = {"epoch": epoch, "loss": float(np.mean(losses))}
            if epoch % settings.val_every == 0 or epoch == settings.epochs:
                top = _validation_top3(evaluator, val_clips, rows, sentences, settings.seed)
                record |= {"val_top1": float(top[0]), "val_top2": float(top[1]), "val_top3": float(top[2])}
                if top[2] > best[0]:
                    best = (float(top[2]), epoch, {k: v.clone() for k, v in evaluator.state_dict().items()})
            history.append(record)
            if log is not None:
                log(" ".join(f"{k} {v:.4f}" if isinstance(v, float) else f"{k} {v}" for k, v in record.items()))
    evaluator.load_state_dict(best[2])
    evaluator.eval()
    return TrainedEvaluator(evaluator, best[1], best[0], history, time.perf_counter() - started)


def retrieval_accuracy(
    evaluator: Evaluator, clips: Sequence[EvalClip], text_encoder: TextEncoder, repeats: int = 20, seed: int = 0
) -> RetrievalAccuracy:
    """R-precision (batches of 32) of real motions and one random caption each, `repeats` shuffles."""
    if repeats < 1:
        raise InvalidInputError(f"repeats must be at least 1, got {repeats}")
    captions, sentences = caption_table(text_encoder, clips)
    rows = {caption: row for row, caption in enumerate(captions)}
    text_all = evaluator.embed_text(sentences)
    rng = np.random.default_rng(seed)
    motion, lengths = pad_motions([crop_window(clip.features, rng) for clip in clips])
    motion_embeddings = evaluator.embed_motion(motion, lengths)
    tops = []
    for _ in range(repeats):
        chosen = [rows[clip.captions[int(rng.integers(len(clip.captions)))]] for clip in clips]
        tops.append(r_precision(text_all[chosen], motion_embeddings, rng).top_k)
    tops = np.array(tops)
    return RetrievalAccuracy(*(confidence_interval(tops[:, k]) for k in range(3)), samples=len(clips))


def write_evaluator_card(folder: str | Path, metadata: dict) -> Path:
    """CARD.md beside the weights: what the evaluator is, what it was trained on, how well it retrieves."""
    retrieval = metadata["test_retrieval"]
    clips = metadata["clips"]
    row = " | ".join(f"{retrieval[k]['mean']:.3f} ± {retrieval[k]['ci95']:.3f}" for k in ("top1", "top2", "top3"))
    text = f"""# AMD Studio evaluator

Text and motion encoders that map captions and 263-d HumanML3D motion features into one
512-d space, trained contrastively (InfoNCE) as T2M's evaluator was for HumanML3D. `amd eval`
computes FID, R-precision, MultiModal distance, Diversity and MultiModality in this space.

- Text: frozen `{metadata['text_encoder']}` sentence embeddings -> MLP -> 512, unit length.
- Motion: features normalised with the dataset's Mean/Std -> a linear layer over
  patches of 4 frames -> residual 1-D convolutions -> masked mean and max -> 512, unit length.
- Data: `{metadata['data_id']}` ({clips['train']} training clips, {clips['val']} validation clips for
  choosing the epoch, {clips['test']} test clips), built from the Bandai-Namco-Research-Motiondataset
  (CC BY-NC 4.0, non-commercial use only; Bandai Namco Research Inc.).
- Training: {metadata['training']['epochs']} epochs, batch {metadata['training']['batch_size']}, AdamW,
  best epoch {metadata['best_epoch']} by validation R-precision, {metadata['seconds']:.0f} s on the CPU.

Retrieval accuracy on the test split (R-precision, real motion against one of its captions
among 32, {retrieval['repeats']} shuffles, 95% interval):

| top 1 | top 2 | top 3 |
| --- | --- | --- |
| {row} |

Captions of this dataset come from templates over content and style labels, so clips of one
action often share a caption: a retrieval among 32 then has several right answers, and top 1
stays below what a dataset of free captions would give. Distances in this space are between
unit vectors (0 to 2), so FID and Diversity are smaller numbers than T2M's.
"""
    path = Path(folder) / "CARD.md"
    path.write_text(text, encoding="utf-8")
    return path


def main(argv: list[str] | None = None) -> int:
    from amd_core.evaluation.dataset import load_split, load_statistics
    from amd_core.evaluation.evaluator_model import save_evaluator
    from amd_core.text import make_text_encoder

    parser = argparse.ArgumentParser(description="Train the evaluator's text and motion encoders.")
    parser.add_argument("--data", required=True, help="a HumanML3D-format dataset folder")
    parser.add_argument("--out", required=True, help="folder for model.safetensors, config.json and CARD.md")
    parser.add_argument("--epochs", type=int, default=EvaluatorTraining.epochs)
    parser.add_argument("--batch-size", type=int, default=EvaluatorTraining.batch_size)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    encoder = make_text_encoder("minilm")
    train, val, test = (load_split(args.data, name) for name in ("train", "val", "test"))
    print(f"clips: train {len(train)}, val {len(val)}, test {len(test)}", flush=True)
    settings = EvaluatorTraining(epochs=args.epochs, batch_size=args.batch_size, seed=args.seed)
    mean, std = load_statistics(args.data)
    trained = train_evaluator(train, val, encoder, settings, mean=mean, std=std,
                              log=lambda line: print(line, flush=True))
    repeats = 20
    accuracy = retrieval_accuracy(trained.evaluator, test, encoder, repeats=repeats)
    info_path = Path(args.data) / "dataset.json"
    data_id = json.loads(info_path.read_text())["id"] if info_path.is_file() else Path(args.data).name
    metadata = {
        "data_id": data_id, "text_encoder": encoder.id,
        "clips": {"train": len(train), "val": len(val), "test": len(test)},
        "training": asdict(settings), "best_epoch": trained.best_epoch, "seconds": round(trained.seconds, 1),
        "test_retrieval": accuracy.to_dict() | {"repeats": repeats},
        "history": trained.history,
    }
    save_evaluator(trained.evaluator, args.out, metadata)
    write_evaluator_card(args.out, metadata)
    print(f"test R-precision top1 {accuracy.top1.format()} top2 {accuracy.top2.format()} "
          f"top3 {accuracy.top3.format()} ({len(test)} clips)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
