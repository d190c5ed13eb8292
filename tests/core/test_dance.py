"""Music through the whole chain: fine-tuning a text model with music, a dance to a song, the CLI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import soundfile
import torch

from amd_core.audio.synthesis import synthesize_music
from amd_core.checkpoint import load_checkpoint
from amd_core.data.music import build_music_pairs, music_statistics
from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.generation.dance import dance_beat_align_score, dance_requests, segment_lengths
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.stitching import stitch
from amd_core.training.batches import assemble_batch
from amd_core.training.config import TrainingConfig
from amd_core.training.music_source import load_music_pools, sample_music_items
from amd_core.training.trainer import train
from test_music_pairs import make_music_dataset

TINY = {"latent_dim": 32, "num_layers": 1, "num_heads": 2, "ff_dim": 64, "max_past_frames": 10}
STEPS = 3


def _config(**changes) -> TrainingConfig:
    settings = dict(model=TINY, steps=2, batch_size=4, warmup_steps=1, log_every=1, val_every=2, val_batches=1,
                    checkpoint_every=2, ema_decay=0.0)
    return TrainingConfig(**(settings | changes))


@pytest.fixture(scope="module")
def dataset(tmp_path_factory, shared_data) -> Path:
    torch.set_num_threads(1)
    folder = make_music_dataset(tmp_path_factory.mktemp("dance") / "hml", shared_data / "humanml3d_reference")
    pair = {"kind": "window", "split": "train",
            "previous": {"motion": "walk_a", "start": 0, "end": 60, "captions": ["a person walks forward"]},
            "current": {"motion": "walk_a", "start": 60, "end": 149, "captions": ["someone keeps walking"]}}
    (folder / "pairs.jsonl").write_text(json.dumps(pair) + "\n")
    build_music_pairs(folder, seeds_per_motion=2, seed=0)
    return folder


@pytest.fixture(scope="module")
def dance_model(dataset, tmp_path_factory) -> Path:
    """A text model, then the same model fine-tuned with music (the way the shipped one is made)."""
    runs = tmp_path_factory.mktemp("runs")
    train(dataset, runs / "text", _config(), show_progress=False)
    music_model = dict(TINY, music_dim=438)
    train(dataset, runs / "dance", _config(model=music_model, steps=4, music_fraction=0.75, music_lr_scale=10.0,
                                           init_from=str(runs / "text")), show_progress=False)
    return runs / "dance"


def _song(path: Path, bpm: float, seconds: float, seed: int = 3) -> Path:
    beats = np.arange(0.25, seconds, 60.0 / bpm)
    audio = synthesize_music(beats, seconds, seed=seed)
    soundfile.write(str(path), audio.samples, audio.sample_rate)
    return path


def test_music_batches_mix_music_and_text_segments_and_music_only_ones(dataset):
    from amd_core.normalizer import Normalizer

    pools = load_music_pools(dataset, Normalizer.from_folder(dataset))
    assert len(pools.train.clips) == 2 and len(pools.train.pairs) == 1 and len(pools.val.clips) == 1
    items = sample_music_items(pools.train, 16, 40, 120, 0.5, 0.5, torch.Generator().manual_seed(0))
    assert any(i.prev_motion is not None for i in items) and any(i.prev_motion is None for i in items)
    assert any(not i.has_text for i in items) and any(i.has_text for i in items)
    for item in items:
        assert item.music.shape == (len(item.motion), 438)
    captions = sorted({i.caption for i in items} | {i.prev_caption for i in items if i.prev_caption})
    batch = assemble_batch(items, {c: k for k, c in enumerate(captions)}, torch.randn(len(captions), 8), 10)
    assert batch.cond.music.shape[:2] == batch.x0.shape[:2] and bool(batch.cond.has_music.all())
    music_only_pairs = [r for r, i in enumerate(items) if i.prev_motion is not None and i.prev_caption is None]
    for row in music_only_pairs:  # no previous prompt: zero previous text, as the generator gives
        assert torch.all(batch.cond.prev_text[row] == 0)


def test_fine_tuning_with_music_keeps_the_text_model_and_adds_music(dataset, dance_model):
    checkpoint = load_checkpoint(dance_model)
    assert checkpoint.config.denoiser["music_dim"] == 438
    mean, std = music_statistics(dataset)
    np.testing.assert_allclose(checkpoint.model.music_mean.numpy(), mean, rtol=1e-6)
    assert float(checkpoint.model.music_in.weight.detach().abs().sum()) > 0  # the music layer learned
    text = load_checkpoint(dance_model.parent / "text")
    # 4 steps from the text weights at lr 1e-4 stay close to them: it was fine-tuned, not reinitialised
    a, b = text.model.motion_in.weight, checkpoint.model.motion_in.weight
    assert float((a - b).detach().abs().max()) < 0.01


def test_music_training_without_music_data_or_a_music_model_is_refused(dataset, tmp_path, shared_data):
    with pytest.raises(InvalidInputError, match="music_dim"):
        train(dataset, tmp_path / "a", _config(music_fraction=0.5), show_progress=False)
    plain = make_music_dataset(tmp_path / "plain", shared_data / "humanml3d_reference")
    with pytest.raises(InvalidInputError, match="amd data music"):
        train(plain, tmp_path / "b", _config(model=dict(TINY, music_dim=438), music_fraction=0.5),
              show_progress=False)


def test_a_dance_to_a_synthesised_song_runs_its_length_segment_by_segment(dance_model, tmp_path):
    generator = Generator.from_checkpoint(load_checkpoint(dance_model), steps=STEPS)
    song = _song(tmp_path / "song.wav", bpm=110, seconds=14.0)
    requests, music = dance_requests(song, start=1.0, seconds=12.5)
    assert [r.frames for r in requests] == [125, 125] and music.features.shape == (250, 438)
    results = [i for i in generator.generate_dance(song, start=1.0, seconds=12.5) if isinstance(i, SegmentResult)]
    assert [r.frames for r in results] == [125, 125] and all(r.prompt == "" for r in results)
    motion = stitch(results)
    assert motion.joints.shape == (250, 22, 3) and np.isfinite(motion.joints).all()
    assert 0.0 <= dance_beat_align_score(motion.joints, music) <= 1.0
    # another song under the same seeds gives another dance: the music conditions the motion
    other = _song(tmp_path / "other.wav", bpm=75, seconds=14.0, seed=8)
    other_results = [i for i in generator.generate_dance(other, start=1.0, seconds=12.5)
                     if isinstance(i, SegmentResult)]
    assert not np.allclose(other_results[0].features, results[0].features)


def test_music_with_prompts_and_bad_dance_requests(dance_model, tmp_path):
    song = _song(tmp_path / "song.wav", bpm=100, seconds=20.0)
    requests, _ = dance_requests(song, seconds=18.0, prompts=["a person dances"])
    assert len(requests) == 3 and all(r.prompt == "a person dances" for r in requests)
    with pytest.raises(InvalidInputError, match="one per segment"):
        dance_requests(song, seconds=18.0, prompts=["a", "b"])
    with pytest.raises(InvalidInputError, match="at least 2 s"):
        dance_requests(song, seconds=1.0)
    assert sum(segment_lengths(1000, 120)) == 1000 and max(segment_lengths(1000, 120)) <= 196
    with pytest.raises(InvalidInputError, match="438"):
        SegmentRequest("", music=np.zeros((50, 20)))
    with pytest.raises(InvalidInputError, match="neither a prompt nor music|prompt is empty"):
        SegmentRequest("")


def test_a_text_model_refuses_music_with_a_clear_message(dance_model, tmp_path):
    text_generator = Generator.from_checkpoint(load_checkpoint(dance_model.parent / "text"), steps=STEPS)
    song = _song(tmp_path / "song.wav", bpm=100, seconds=5.0)
    with pytest.raises(CheckpointError, match="without music"):
        list(text_generator.generate_dance(song))


def test_amd_generate_music_writes_the_dance(dance_model, tmp_path, capsys):
    from amd_core.cli import main

    song = _song(tmp_path / "song.wav", bpm=120, seconds=9.0)
    out = tmp_path / "dance.npy"
    code = main(["generate", "--music", str(song), "--seconds", "8", "--model", str(dance_model),
                 "--steps", str(STEPS), "--out", str(out), "--no-progress"])
    assert code == 0
    assert np.load(out).shape == (160, 22, 3)
    assert "Beat Align Score" in capsys.readouterr().out


def test_the_command_line_is_parsed_and_a_song_planned_without_torch(tmp_path):
    # torch takes seconds to import: a dance forks its song's analysis off before it does
    import subprocess
    import sys

    song = _song(tmp_path / "song.wav", bpm=120, seconds=9.0)
    code = ("import sys; from amd_core.cli import build_parser; "
            f"args = build_parser().parse_args(['generate', '--music', {str(song)!r}, '--out', 'dance.bvh']); "
            "from amd_core.generation.dance import DancePlan; "
            "plan = DancePlan.of(args.music, 0.5, 8.0); "
            "print(plan.lengths, 'torch' in sys.modules, 'librosa' in sys.modules)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["(160,)", "False", "False"]


def test_music_evaluation_scores_dances_against_shuffled_and_real_motion(dataset, dance_model):
    from amd_core.evaluation.music import evaluate_music, music_table

    generator = Generator.from_checkpoint(load_checkpoint(dance_model), steps=STEPS)
    result = evaluate_music(generator, dataset, split="train", limit=None)
    assert result.dances == 2
    for value in (result.beat_align, result.beat_align_shuffled, result.beat_align_real):
        assert 0.0 <= value.mean <= 1.0
    assert result.beat_align_real.mean > 0.9  # the tracks were made on the real motion's beats
    assert np.isfinite([result.fid_k, result.fid_g]).all()
    assert "Beat Align Score" in music_table(result)
    text_generator = Generator.from_checkpoint(load_checkpoint(dance_model.parent / "text"), steps=STEPS)
    with pytest.raises(InvalidInputError, match="takes no music"):
        evaluate_music(text_generator, dataset, split="train")


def test_amd_generate_music_to_a_project_puts_the_song_on_its_audio_track(dance_model, tmp_path):
    from amd_core.cli import main
    from amd_core.project import load_project

    song = _song(tmp_path / "song.wav", bpm=120, seconds=5.0)
    out = tmp_path / "dance.amdproj"
    assert main(["generate", "--music", str(song), "--model", str(dance_model), "--steps", str(STEPS),
                 "--out", str(out), "--no-progress"]) == 0
    timeline = load_project(out)
    assert timeline.settings.audio == str(song.resolve())
    assert all(s.follow_music and s.take is not None for s in timeline.segments)
    assert sum(s.take.feature_rows for s in timeline.segments) == 100


def test_the_shipped_dance_model_dances_to_a_song(tmp_path):
    from amd_core.checkpoint import find_checkpoint

    find_checkpoint("dance")  # shipped in amd_core/assets/models: its absence is a failure
    checkpoint = load_checkpoint("dance")
    assert checkpoint.config.denoiser["music_dim"] == 438
    generator = Generator.from_checkpoint(checkpoint, steps=2)
    song = _song(tmp_path / "song.wav", bpm=90, seconds=4.0)
    results = [i for i in generator.generate_dance(song, prompts=["a person waves both hands"])
               if isinstance(i, SegmentResult)]
    joints = stitch(results).joints
    assert joints.shape == (80, 22, 3) and np.isfinite(joints).all()


def test_amd_eval_only_music_reports_beat_align_and_fids(dataset, dance_model, tmp_path, capsys):
    import shutil

    from amd_core.cli import main

    folder = tmp_path / "hml"
    shutil.copytree(dataset, folder)
    listing = folder / "music.jsonl"  # the tiny dataset has no test split: call its train tracks test
    listing.write_text(listing.read_text().replace('"split": "train"', '"split": "test"'))
    report = tmp_path / "report"
    assert main(["eval", "--only", "music", "--model", str(dance_model), "--data", str(folder), "--steps", "2",
                 "--music-dances", "2", "--report", str(report)]) == 0
    result = json.loads((report / "music.json").read_text())
    assert result["dances"] == 2 and 0 <= result["beat_align_score"]["mean"] <= 1
    assert {"fid_k", "fid_g", "beat_align_score_shuffled"} <= set(result)
    assert "Beat Align Score" in capsys.readouterr().out
