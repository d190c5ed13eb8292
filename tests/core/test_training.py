"""Training on a tiny HumanML3D-format folder made from the real reference clip."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from safetensors.torch import load_file

from amd_core.errors import FileFormatError, InvalidInputError
from amd_core.training.batches import Clip, ClipPair, SegmentPool, TrainingItem, assemble_batch, sample_items
from amd_core.training.config import TrainingConfig

TINY_MODEL = {"latent_dim": 32, "num_layers": 1, "num_heads": 2, "ff_dim": 64, "max_past_frames": 10}
CAPTIONS = ["a person walks forward", "someone strolls ahead", "a person walks slowly",
            "somebody takes a few steps", "a figure paces forward"]


def make_reference_dataset(folder: Path, reference: Path) -> Path:
    """Crops of the reference clip as a HumanML3D folder: splits, texts, stats, pairs, dataset.json."""
    features = np.load(reference / "new_joint_vecs" / "012314.npy")
    (folder / "new_joint_vecs").mkdir(parents=True)
    (folder / "texts").mkdir()
    for name in ("Mean.npy", "Std.npy"):
        (folder / name).write_bytes((reference / name).read_bytes())
    names = []
    for index, (start, length) in enumerate([(0, 170), (5, 120), (10, 44), (20, 60), (30, 140), (0, 90),
                                             (40, 100), (60, 48), (70, 96), (8, 150), (15, 72), (50, 112),
                                             (2, 64), (90, 80), (100, 56)]):
        name = f"clip{index:02d}"
        names.append(name)
        np.save(folder / "new_joint_vecs" / f"{name}.npy", features[start : start + length])
        lines = [f"{CAPTIONS[(index + k) % len(CAPTIONS)]}#x/NOUN#0.0#0.0" for k in range(2)]
        (folder / "texts" / f"{name}.txt").write_text("\n".join(lines) + "\n")
    (folder / "train.txt").write_text("\n".join(names[:12]) + "\n")
    (folder / "val.txt").write_text("\n".join(names[12:]) + "\n")
    pair = {"kind": "window", "split": "train",
            "previous": {"motion": "clip00", "start": 0, "end": 80, "captions": ["a person walks forward"]},
            "current": {"motion": "clip00", "start": 80, "end": 170, "captions": ["someone keeps walking"]}}
    (folder / "pairs.jsonl").write_text(json.dumps(pair) + "\n")
    (folder / "dataset.json").write_text(json.dumps({"id": "reference-crops", "license": "MIT"}))
    return folder


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, shared_data) -> Path:
    torch.set_num_threads(1)
    return make_reference_dataset(tmp_path_factory.mktemp("data") / "hml", shared_data / "humanml3d_reference")


def tiny_config(folder: Path, **changes) -> Path:
    settings = {"model": TINY_MODEL, "steps": 4, "batch_size": 4, "warmup_steps": 2, "log_every": 1,
                "val_every": 2, "val_batches": 1, "checkpoint_every": 2} | changes
    path = folder / "config.json"
    path.write_text(json.dumps(settings))
    return path


def run_train(*args: str) -> int:
    from amd_core.cli import main

    return main(["train", *args, "--no-progress"])


def test_resume_gives_the_weights_of_an_uninterrupted_run(dataset, tmp_path):
    config = tiny_config(tmp_path)
    straight, split = tmp_path / "straight", tmp_path / "split"
    assert run_train("--data", str(dataset), "--out", str(straight), "--config", str(config)) == 0
    assert run_train("--data", str(dataset), "--out", str(split), "--config", str(config), "--steps", "2") == 0
    halfway = load_file(str(split / "model.safetensors"))
    assert run_train("--data", str(dataset), "--out", str(split), "--config", str(config), "--resume") == 0
    a, b = load_file(str(straight / "model.safetensors")), load_file(str(split / "model.safetensors"))
    assert a.keys() == b.keys()
    for name in a:
        assert torch.equal(a[name], b[name]), name
    assert any(not torch.equal(halfway[n], b[n]) for n in b if n.startswith("denoiser."))
    state_a = json.loads((straight / "training_state" / "state.json").read_text())
    state_b = json.loads((split / "training_state" / "state.json").read_text())
    assert state_a["step"] == state_b["step"] == 4
    assert state_a["history"] == state_b["history"]


def test_the_exported_checkpoint_loads_and_says_what_it_is(dataset, tmp_path):
    from amd_core.checkpoint import load_checkpoint
    from amd_core.generation.generator import Generator
    from amd_core.generation.requests import SegmentRequest, SegmentResult

    out = tmp_path / "run"
    assert run_train("--data", str(dataset), "--out", str(out), "--config", str(tiny_config(tmp_path))) == 0
    checkpoint = load_checkpoint(out)
    config = checkpoint.config
    assert config.step == 4 and config.data_id == "reference-crops" and config.licence == "MIT"
    assert config.text_encoder["id"] == "minilm"
    np.testing.assert_allclose(checkpoint.normalizer.mean, np.load(dataset / "Mean.npy"), rtol=1e-6)
    metrics = config.metrics
    assert np.isfinite(metrics["train_loss"]) and np.isfinite(metrics["val_loss"])
    assert {"brier", "cross_entropy"} <= set(metrics["duration"])
    assert checkpoint.duration_predictor is not None
    assert checkpoint.model.config.max_past_frames == TINY_MODEL["max_past_frames"]
    generator = Generator.from_checkpoint(checkpoint, steps=2)
    result = [i for i in generator.generate_segment(SegmentRequest(CAPTIONS[0])) if isinstance(i, SegmentResult)]
    assert result[0].features.shape[1] == 263 and np.isfinite(result[0].features).all()


def test_training_lowers_the_loss(dataset, tmp_path):
    from amd_core.training.trainer import train

    config = TrainingConfig.from_json(tiny_config(tmp_path, steps=60, batch_size=8, learning_rate=2e-3,
                                                  val_every=1000, checkpoint_every=1000))
    summary = train(dataset, tmp_path / "run", config, show_progress=False, export=False)
    losses = [loss for _, loss in summary.history["train"]]
    assert np.mean(losses[-10:]) < 0.7 * np.mean(losses[:5])


def test_resume_without_a_saved_state_is_refused(dataset, tmp_path, capsys):
    code = run_train("--data", str(dataset), "--out", str(tmp_path / "none"),
                     "--config", str(tiny_config(tmp_path)), "--resume")
    assert code == 2
    assert "holds no training state" in capsys.readouterr().err


def test_a_stage_held_near_its_teacher_stays_nearer_to_it(dataset, tmp_path, capsys):
    """preserve: the stage's weights move less from the model it starts from; without one it is refused."""
    start = tmp_path / "start"
    assert run_train("--data", str(dataset), "--out", str(start), "--config", str(tiny_config(tmp_path)),
                     "--steps", "2") == 0
    teacher = load_file(str(start / "model.safetensors"))
    moved = {}
    for name, weight in (("free", 0.0), ("held", 50.0)):
        config = tiny_config(tmp_path, steps=12, learning_rate=3e-3, init_from=str(start), val_every=100,
                             checkpoint_every=100, loss_weights={"preserve": weight})
        assert run_train("--data", str(dataset), "--out", str(tmp_path / name), "--config", str(config)) == 0
        stage = load_file(str(tmp_path / name / "model.safetensors"))
        moved[name] = sum(float((stage[k] - teacher[k]).pow(2).sum()) for k in stage if k.startswith("denoiser."))
    assert moved["held"] < 0.8 * moved["free"]
    capsys.readouterr()
    alone = tiny_config(tmp_path, loss_weights={"preserve": 1.0})
    assert run_train("--data", str(dataset), "--out", str(tmp_path / "alone"), "--config", str(alone)) == 2
    assert "init_from" in capsys.readouterr().err


def test_bad_configs_name_the_file_and_the_problem(tmp_path):
    unknown = tmp_path / "unknown.json"
    unknown.write_text(json.dumps({"stepz": 10}))
    with pytest.raises(FileFormatError, match=r"unknown\.json.*stepz"):
        TrainingConfig.from_json(unknown)
    broken = tmp_path / "broken.json"
    broken.write_text('{\n  "steps": 10,\n  "batch_size": \n}')
    with pytest.raises(FileFormatError, match=r"broken\.json, line 4"):
        TrainingConfig.from_json(broken)
    with pytest.raises(InvalidInputError, match="pair_fraction"):
        TrainingConfig(pair_fraction=1.5)


def test_a_cosine_schedule_warms_up_then_anneals_to_its_floor_and_constant_stays():
    from amd_core.training.trainer import learning_rate_at

    cosine = TrainingConfig(steps=1000, learning_rate=2e-4, warmup_steps=100, lr_schedule="cosine",
                            final_lr_fraction=0.05)
    rates = [learning_rate_at(cosine, step) for step in range(1000)]
    assert rates[0] == pytest.approx(2e-6) and rates[99] == pytest.approx(2e-4)
    assert all(later <= earlier for earlier, later in zip(rates[99:], rates[100:]))
    assert rates[-1] == pytest.approx(1e-5)
    assert rates[550] == pytest.approx(0.5 * (2e-4 + 1e-5), rel=0.01)
    constant = cosine.replace(lr_schedule="constant")
    assert learning_rate_at(constant, 999) == pytest.approx(2e-4)
    with pytest.raises(InvalidInputError, match="lr_schedule"):
        TrainingConfig(lr_schedule="linear")


def test_batches_mix_first_segments_and_continuations():
    rng = np.random.default_rng(0)
    previous = Clip(rng.normal(size=(30, 263)).astype(np.float32), ("a person walks",))
    current = Clip(rng.normal(size=(50, 263)).astype(np.float32), ("a person waves",))
    single = Clip(rng.normal(size=(80, 263)).astype(np.float32), ("someone bows",))
    rows = {"a person walks": 0, "a person waves": 1, "someone bows": 2}
    embeddings = torch.eye(3, 8)
    items = [TrainingItem(current.motion, "a person waves", previous.motion, "a person walks"),
             TrainingItem(single.motion[:60], "someone bows")]
    batch = assemble_batch(items, rows, embeddings, past_frames=40)
    cond = batch.cond
    assert batch.x0.shape == (2, 60, 263)
    assert cond.lengths.tolist() == [50, 60] and cond.has_past.tolist() == [True, False]
    # The previous segment's last frames sit right-aligned: row 39 is the frame before the segment.
    assert cond.prev_mask[0].tolist() == [False] * 10 + [True] * 30
    np.testing.assert_array_equal(cond.prev_motion[0, 10:].numpy(), previous.motion)
    assert not cond.prev_mask[1].any()
    assert torch.equal(cond.text[0], embeddings[1]) and torch.equal(cond.prev_text[0], embeddings[0])

    pool = SegmentPool((single,), (ClipPair(previous, current),))
    generator = torch.Generator().manual_seed(0)
    drawn = [item for _ in range(20) for item in sample_items(pool, 8, 0.5, 40, 60, generator)]
    continuations = [item for item in drawn if item.prev_motion is not None]
    assert 0.3 < len(continuations) / len(drawn) < 0.7
    # A continuation always starts where its previous segment stops: it is cut at its end only.
    for item in continuations:
        np.testing.assert_array_equal(item.motion, current.motion[: len(item.motion)])
    assert all(40 <= len(item.motion) <= 60 for item in drawn if item.prev_motion is None)


def test_action_balance_draws_a_rare_action_more_often_and_zero_keeps_uniform():
    from amd_core.training.batches import BalancedPool

    rng = np.random.default_rng(0)

    def clip(name):
        return Clip(rng.normal(size=(40, 263)).astype(np.float32), (name,), name)

    # 9 walking turns for 1 side-step (mirrored: its label is walk-right's mirror).
    clips = tuple(clip(f"dataset-1_walk-turn-left_normal_{i:03d}") for i in range(9))
    clips += (clip("mirror-dataset-1_walk-right_tired_001@0-40"),)
    pool = SegmentPool(clips, ())

    def side_step_share(balance):
        generator = torch.Generator().manual_seed(1)
        weighted = BalancedPool.of(pool, balance)
        drawn = [item for _ in range(100) for item in sample_items(weighted, 10, 0.0, 40, 40, generator)]
        return sum("walk-right" in item.caption for item in drawn) / len(drawn)

    assert 0.05 < side_step_share(0.0) < 0.15
    assert 0.4 < side_step_share(1.0) < 0.6
    assert BalancedPool.of(pool, 0.0).clip_weights is None


def test_text_embeddings_are_computed_once_and_read_back(tmp_path, monkeypatch):
    from amd_core.text.minilm import MiniLMTextEncoder
    from amd_core.training.text_cache import cached_text_embeddings

    encoder = MiniLMTextEncoder()
    first = cached_text_embeddings(encoder, CAPTIONS, tmp_path)
    assert first.embeddings.shape == (len(CAPTIONS), 384)

    def refuse(prompts):
        raise AssertionError(f"the encoder ran again for {prompts}")

    monkeypatch.setattr(encoder, "_encode", refuse)
    again = cached_text_embeddings(encoder, reversed(CAPTIONS), tmp_path)
    assert again.captions == first.captions
    assert torch.equal(again.embeddings, first.embeddings)


def test_resume_with_another_architecture_is_refused(dataset, tmp_path, capsys):
    out = tmp_path / "run"
    assert run_train("--data", str(dataset), "--out", str(out), "--config", str(tiny_config(tmp_path)),
                     "--steps", "1") == 0
    wider = tiny_config(tmp_path, model=TINY_MODEL | {"latent_dim": 64})
    assert run_train("--data", str(dataset), "--out", str(out), "--config", str(wider), "--resume") == 2
    assert "another architecture" in capsys.readouterr().err
