"""Beat guidance: the sampler steers a music segment's kinematic beats onto the music's beats."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from amd_core.audio.beats import beat_align_score, motion_beats
from amd_core.audio.synthesis import synthesize_music
from amd_core.checkpoint import load_checkpoint
from amd_core.errors import InvalidInputError
from amd_core.features import features_to_joints
from amd_core.generation.beat_guidance import BeatGuidance, smoothed_speed, target_beats
from amd_core.generation.dance import dance_requests
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.stitching import stitch
from amd_core.normalizer import Normalizer


def test_fast_music_is_followed_at_half_time():
    beats = np.arange(0, 120, 8)  # 150 bpm at 20 fps: dips 8 frames apart cannot survive the smoothing
    chosen, half = target_beats(beats, 120)
    assert np.all(np.diff(chosen) == 16) and half == 8
    slow, slow_half = target_beats(np.arange(0, 120, 20), 120)  # 60 bpm: every beat
    assert np.all(np.diff(slow) == 20) and slow_half == 10


def test_one_step_deepens_the_dips_at_the_beats(shared_data):
    normalizer = Normalizer.from_folder(shared_data / "humanml3d_reference")
    features = np.load(shared_data / "humanml3d_reference" / "new_joint_vecs" / "012314.npy")[:120]
    x0 = normalizer.normalize(torch.from_numpy(features.astype(np.float32)))[None]
    guidance = BeatGuidance(np.arange(10, 120, 20), normalizer, 120, strength=0.05)
    before = float(guidance.loss(x0.double()))
    corrected = guidance.correct(x0)
    assert float(guidance.loss(corrected.double())) < before
    assert torch.equal(corrected[0, :5], x0[0, :5])  # the seam's first frames are left alone
    speed = smoothed_speed(features_to_joints(torch.from_numpy(features.astype(np.float64))))
    assert speed.shape == (119,)


def test_strength_must_be_a_non_negative_number(shared_data):
    normalizer = Normalizer.from_folder(shared_data / "humanml3d_reference")
    with pytest.raises(InvalidInputError, match="strength"):
        BeatGuidance(np.arange(10, 100, 20), normalizer, 120, strength=-1)


def test_beats_without_music_are_refused():
    with pytest.raises(InvalidInputError, match="give the music too"):
        SegmentRequest("a person dances", 80, beats=(10, 30))


@pytest.fixture(scope="module")
def dance_checkpoint():
    torch.set_num_threads(1)
    return load_checkpoint("dance")


def test_guided_dance_hits_more_beats_than_unguided(dance_checkpoint):
    """12-s dances to two tracks (120 and 109 bpm): guidance raises the motion's Beat Align Score."""
    scores = {False: [], True: []}
    for seed, period in ((2, 0.5), (5, 0.55)):
        song = synthesize_music(np.arange(0.2, 12.0, period), 12.0, seed=seed)
        for guided in (False, True):
            generator = Generator.from_checkpoint(dance_checkpoint, steps=20, beat_guidance=guided)
            requests, music = dance_requests(song, 0.0, 12.0)
            assert all(r.beats for r in requests)
            results = [r for r in generator.generate_timeline(requests) if isinstance(r, SegmentResult)]
            scores[guided].append(beat_align_score(music.beat_frames, motion_beats(stitch(results).joints)))
    assert np.mean(scores[True]) > np.mean(scores[False]) + 0.1, scores


def test_a_request_can_turn_the_guidance_off(dance_checkpoint):
    song = synthesize_music(np.arange(0.2, 6.0, 0.6), 6.0, seed=2)
    generator = Generator.from_checkpoint(dance_checkpoint, steps=3, beat_guidance=True)
    (on,), _ = dance_requests(song, 0.0, 6.0, segment_seconds=6.0)
    (off,), _ = dance_requests(song, 0.0, 6.0, segment_seconds=6.0, beat_guidance=False)
    plain = Generator.from_checkpoint(dance_checkpoint, steps=3, beat_guidance=False)
    first = [r for r in generator.generate_segment(off) if isinstance(r, SegmentResult)][0]
    reference = [r for r in plain.generate_segment(off) if isinstance(r, SegmentResult)][0]
    guided = [r for r in generator.generate_segment(on) if isinstance(r, SegmentResult)][0]
    np.testing.assert_array_equal(first.features, reference.features)
    assert not np.allclose(guided.features, reference.features)
