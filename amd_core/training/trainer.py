"""The training loop of the AMD denoiser, then its duration predictor, then the export.

    summary = train(data_dir, out_dir, TrainingConfig(...), resume=False)

One code path for one process and for torchrun's many (see `distributed`): every rank draws
its own batches from its own seeded generator, DDP averages the gradients, rank 0 validates,
saves the resumable state (`state`) every `checkpoint_every` steps and at the end, trains the
duration predictor and exports the averaged weights through `amd_core.checkpoint`.
Resuming restores weights, optimizer, step, loss history and every RNG, so 2 steps + resume
+ 2 steps gives the weights of 4 steps.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch

from amd_core.diffusion.losses import FeatureStatistics, LossWeights, training_losses
from amd_core.diffusion.schedule import GaussianSchedule
from amd_core.errors import AmdError, CheckpointError, InvalidInputError
from amd_core.model.config import DenoiserConfig
from amd_core.model.denoiser import AmdDenoiser
from amd_core.text.factory import make_text_encoder
from amd_core.training import distributed as dist_tools
from amd_core.training.batches import BalancedPool, SegmentPool, TrainingBatch, assemble_batch, sample_items
from amd_core.training.config import TrainingConfig
from amd_core.training.data_source import load_training_data
from amd_core.training.ema import WeightAverage
from amd_core.training.music_source import MusicPool, load_music_pools, sample_music_items
from amd_core.training.state import has_state, load_state, save_state
from amd_core.training.text_cache import TextEmbeddingTable, cached_text_embeddings

# Validation batches are drawn from a generator of their own seed, so every validation sees
# the same samples, timesteps and noise and its losses are comparable across the run.
_VALIDATION_SEED = 20_231_117


@dataclass
class TrainingSummary:
    steps: int
    out_dir: Path
    train_loss: float | None
    val_loss: float | None
    steps_per_second: float
    history: dict[str, list] = field(default_factory=dict)
    duration_metrics: dict[str, float] | None = None
    exported: Path | None = None
    weights_digest: str = ""


def model_config_for(config: TrainingConfig, text_dim: int) -> DenoiserConfig:
    if isinstance(config.model, str):
        base = DenoiserConfig.preset(config.model)
    else:
        base = DenoiserConfig.from_dict(config.model)
    return DenoiserConfig.from_dict(base.to_dict() | {"text_dim": text_dim, "max_frames": config.max_frames})


def learning_rate_at(config: TrainingConfig, step: int) -> float:
    """Linear warm-up to the configured rate, then constant (the paper keeps it fixed) or cosine-annealed."""
    warmup = max(config.warmup_steps, 0)
    if step < warmup:
        return config.learning_rate * (step + 1) / warmup
    if config.lr_schedule == "constant":
        return config.learning_rate
    progress = min(1.0, (step - warmup) / max(1, config.steps - 1 - warmup))
    floor = config.final_lr_fraction
    return config.learning_rate * (floor + (1.0 - floor) * 0.5 * (1.0 + math.cos(math.pi * progress)))


def _autocast(device: torch.device, enabled: bool):
    if not enabled:
        return contextlib.nullcontext()
    return torch.autocast(device_type=device.type, dtype=torch.bfloat16)


def _batch(pool: SegmentPool | BalancedPool, table: TextEmbeddingTable, rows: dict[str, int], config: TrainingConfig,
           past_frames: int, generator: torch.Generator, device: torch.device,
           music: MusicPool | None = None) -> TrainingBatch:
    music_count = 0
    if music and config.music_fraction > 0:
        music_count = int((torch.rand(config.batch_size, generator=generator) < config.music_fraction).sum())
    items = sample_items(pool, config.batch_size - music_count, config.pair_fraction, config.min_frames,
                         config.max_frames, generator)
    if music_count:
        items += sample_music_items(music, music_count, config.min_frames, config.max_frames,
                                    config.pair_fraction, config.music_only_fraction, generator)
    return assemble_batch(items, rows, table.embeddings, past_frames).to(device)


def _parameter_groups(model: AmdDenoiser, config: TrainingConfig) -> list[dict]:
    """One group, or two when the music layer learns at its own rate (`music_lr_scale`)."""
    if config.music_lr_scale == 1.0 or model.config.music_dim == 0:
        return [{"params": list(model.parameters())}]
    music = [p for name, p in model.named_parameters() if name.startswith("music_in.")]
    rest = [p for name, p in model.named_parameters() if not name.startswith("music_in.")]
    return [{"params": rest}, {"params": music, "lr_scale": config.music_lr_scale}]


def _load_initial_weights(model: AmdDenoiser, source: str) -> None:
    """Fine-tuning: the denoiser weights of a checkpoint folder or a training run's state."""
    path = Path(source)
    if has_state(path):
        state = load_state(path, 0)
        weights = state.ema if state.ema is not None else state.model
    elif (path / "config.json").is_file() or not path.exists():
        from amd_core.checkpoint import load_checkpoint

        weights = load_checkpoint(source, load_text_encoder=False).denoiser.state_dict()
    else:
        raise InvalidInputError(f"init_from={source!r} is neither a checkpoint folder nor a training run's folder")
    try:
        missing, unexpected = model.load_state_dict(weights, strict=False)
    except RuntimeError as error:
        raise CheckpointError(f"init_from={source!r}: its weights do not fit this architecture ({error})") from None
    new_only = [k for k in missing if not k.startswith("music_")]
    if new_only or unexpected:
        raise CheckpointError(
            f"init_from={source!r}: its weights do not fit this architecture (missing {new_only[:3]}, "
            f"unexpected {list(unexpected)[:3]}); fine-tune from a model of the same sizes")


def _teacher(model_config: DenoiserConfig, config: TrainingConfig, device: torch.device) -> AmdDenoiser:
    """The frozen model the preserve term holds a stage near: the weights the stage starts from.

    Loaded from `init_from` on a resumed run too, so the teacher never drifts with the student.
    """
    if not config.init_from:
        raise InvalidInputError("the preserve loss term holds a stage near the model it starts from: "
                                "give init_from (a checkpoint or a run folder), or set preserve to 0")
    teacher = AmdDenoiser(model_config).to(device)
    _load_initial_weights(teacher, config.init_from)
    teacher.requires_grad_(False)
    return teacher.eval()


def validation_loss(model: AmdDenoiser, data: SegmentPool, table: TextEmbeddingTable,
                    rows: dict[str, int], config: TrainingConfig, schedule: GaussianSchedule,
                    weights: LossWeights, device: torch.device, bf16: bool,
                    music: MusicPool | None = None, stats: FeatureStatistics | None = None) -> float:
    """Mean total loss over `config.val_batches` fixed batches of the validation split."""
    generator = torch.Generator().manual_seed(_VALIDATION_SEED)
    was_training = model.training
    model.eval()
    total = 0.0
    try:
        with torch.no_grad():
            for _ in range(config.val_batches):
                batch = _batch(data, table, rows, config, model.config.max_past_frames, generator, device, music)
                with _autocast(device, bf16):
                    terms = training_losses(model, schedule, batch.x0, batch.cond, weights, generator, stats=stats)
                total += float(terms["total"])
    finally:
        model.train(was_training)
    return total / config.val_batches


def train(
    data_dir: str | Path,
    out_dir: str | Path,
    config: TrainingConfig,
    *,
    resume: bool = False,
    show_progress: bool = True,
    export: bool = True,
) -> TrainingSummary:
    """Trains (or resumes) up to `config.steps` steps; see the module docstring."""
    group = dist_tools.setup_process_group()
    try:
        return _train(Path(data_dir), Path(out_dir), config, group, resume, show_progress, export)
    finally:
        dist_tools.teardown_process_group(group)


def _train(data_dir: Path, out_dir: Path, config: TrainingConfig, group: dist_tools.ProcessGroup,
           resume: bool, show_progress: bool, export: bool) -> TrainingSummary:
    device = group.device
    if resume and not has_state(out_dir):
        raise InvalidInputError(
            f"--resume was given but {out_dir} holds no training state: train without --resume first")
    out_dir.mkdir(parents=True, exist_ok=True)
    data = load_training_data(data_dir, min_frames=config.min_frames)
    music = load_music_pools(data_dir, data.normalizer, config.min_frames) if config.music_fraction > 0 else None
    if config.music_fraction > 0 and (music is None or not music.train):
        raise InvalidInputError(
            f"music_fraction={config.music_fraction} but {data_dir} has no music segments: "
            "run `amd data music --data DIR` first, or set music_fraction to 0")

    encoder = make_text_encoder(config.text_encoder)
    # Rank 0 fills the disk cache first; the others then read it instead of encoding again.
    if not group.is_main:
        dist_tools.barrier(group)
    table = cached_text_embeddings(encoder, data.train.captions() | data.val.captions(), out_dir / "text_cache")
    if group.is_main:
        dist_tools.barrier(group)
    rows = table.row_index()

    model_config = model_config_for(config, table.dim)
    if music is not None and model_config.music_dim == 0:
        raise InvalidInputError(
            "music_fraction > 0 needs a model that takes music: add \"music_dim\": 438 to the model settings")
    torch.manual_seed(config.seed)  # identical initial weights on every rank
    model = AmdDenoiser(model_config).to(device)
    if config.init_from and not resume:
        _load_initial_weights(model, config.init_from)
    if music is not None:
        model.set_music_statistics(torch.from_numpy(music.mean), torch.from_numpy(music.std))
    ema = WeightAverage(model, config.ema_decay) if config.ema_decay > 0 else None
    optimizer = torch.optim.AdamW(_parameter_groups(model, config), lr=config.learning_rate,
                                  weight_decay=config.weight_decay)
    batch_rng = torch.Generator().manual_seed(config.seed * 1000 + group.rank + 1)
    torch.manual_seed(config.seed * 1000 + group.rank + 7)  # dropout differs per rank
    history: dict[str, list] = {"train": [], "val": []}
    step = 0
    if resume:
        state = load_state(out_dir, group.rank)
        saved_model = state.settings.get("model")
        # Compared as configs, so settings added later with their defaults still match.
        if saved_model is not None and DenoiserConfig.from_dict(saved_model) != model_config:
            raise CheckpointError(
                f"the state in {out_dir} was trained with another architecture ({saved_model}); "
                "resume with the config it was started with, or train into a new --out folder")
        model.load_state_dict(state.model)
        if ema is not None:
            ema.load_state_dict(state.ema if state.ema is not None else state.model)
        optimizer.load_state_dict(state.optimizer)
        torch.set_rng_state(state.torch_rng)
        if state.cuda_rng is not None and device.type == "cuda":
            torch.cuda.set_rng_state(state.cuda_rng)
        batch_rng.set_state(state.batch_rng)
        history = {"train": [], "val": []} | state.history
        step = state.step
    settings = {"config": config.to_dict(), "model": model_config.to_dict(), "world_size": group.world_size}

    schedule = GaussianSchedule()
    weights = LossWeights.from_dict(config.loss_weights)
    teacher = _teacher(model_config, config, device) if weights.preserve > 0 else None
    if teacher is not None and music is not None:
        teacher.set_music_statistics(torch.from_numpy(music.mean), torch.from_numpy(music.std))
    # Validation scores the data terms only, so its loss stays comparable with runs without a teacher.
    val_weights = dataclasses.replace(weights, preserve=0.0)
    stats = FeatureStatistics(torch.from_numpy(data.normalizer.mean), torch.from_numpy(data.normalizer.std)).to(device)
    network = dist_tools.wrap_model(model, group)
    network.config = model_config  # training_losses reads the drop rate from model.config
    model.train()

    progress = None
    if show_progress and group.is_main:
        from tqdm import tqdm

        progress = tqdm(total=config.steps, initial=step, desc="amd train", unit="step", dynamic_ncols=True)

    def save() -> None:
        save_state(out_dir, step=step, rank=group.rank, model=model.state_dict(),
                   ema=ema.state_dict() if ema is not None else None, optimizer=optimizer.state_dict(),
                   batch_rng=batch_rng.get_state(), history=history, settings=settings,
                   write_shared=group.is_main)
        dist_tools.barrier(group)

    started, first_step = time.perf_counter(), step
    running, counted = 0.0, 0
    # Validation keeps drawing uniformly, so its loss stays comparable between runs.
    train_pool = BalancedPool.of(data.train, config.action_balance)
    while step < config.steps:
        for param_group in optimizer.param_groups:
            param_group["lr"] = learning_rate_at(config, step) * param_group.get("lr_scale", 1.0)
        batch = _batch(train_pool, table, rows, config, model_config.max_past_frames, batch_rng, device,
                       music.train if music is not None else None)
        with _autocast(device, config.bf16):
            terms = training_losses(network, schedule, batch.x0, batch.cond, weights, batch_rng, stats=stats,
                                    teacher=teacher)
        loss = terms["total"]
        if not torch.isfinite(loss):
            raise InvalidInputError(
                f"the training loss became {float(loss)} at step {step}: lower learning_rate "
                "or turn bf16 off; resume from the last saved state")
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
        optimizer.step()
        if ema is not None:
            ema.update(model, step)
        step += 1
        running, counted = running + float(loss.detach()), counted + 1

        if step % config.log_every == 0 or step == config.steps:
            mean = dist_tools.mean_across(running / counted, group)
            history["train"].append([step, mean])
            running, counted = 0.0, 0
            if progress is not None:
                progress.set_postfix(loss=f"{mean:.4f}", lr=f"{optimizer.param_groups[0]['lr']:.1e}")
        if group.is_main and (step % config.val_every == 0 or step == config.steps) and data.val.clips:
            val_model = ema.averaged if ema is not None else model
            history["val"].append([step, validation_loss(val_model, data.val, table, rows, config,
                                                         schedule, val_weights, device, config.bf16,
                                                         music.val if music is not None else None, stats)])
            if progress is not None:
                progress.write(f"step {step}: val loss {history['val'][-1][1]:.4f}")
        if step % config.checkpoint_every == 0 and step < config.steps:
            save()
        if progress is not None:
            progress.update(1)
    if progress is not None:
        progress.close()
    elapsed = time.perf_counter() - started
    save()
    digests = dist_tools.replica_digests(model, group)
    if len(set(digests)) != 1:
        raise AmdError(
            f"the {group.world_size} training processes ended with different weights: the "
            "data-parallel group lost sync (mixed torch versions or devices?); resume on one process")

    summary = TrainingSummary(
        steps=step,
        out_dir=out_dir,
        train_loss=history["train"][-1][1] if history["train"] else None,
        val_loss=history["val"][-1][1] if history["val"] else None,
        steps_per_second=(step - first_step) / elapsed if step > first_step and elapsed > 0 else math.nan,
        history=history,
        weights_digest=digests[group.rank],
    )
    if export and group.is_main:
        from amd_core.training.export import export_trained

        exported, duration_metrics = export_trained(
            out_dir, ema.averaged if ema is not None else model, encoder, table, data, config, summary)
        summary.exported, summary.duration_metrics = exported, duration_metrics
    dist_tools.barrier(group)
    return summary


def describe(summary: TrainingSummary) -> dict[str, Any]:
    return {
        "steps": summary.steps,
        "train_loss": summary.train_loss,
        "val_loss": summary.val_loss,
        "steps_per_second": summary.steps_per_second,
        "duration": summary.duration_metrics,
        "exported": str(summary.exported) if summary.exported else None,
    }
