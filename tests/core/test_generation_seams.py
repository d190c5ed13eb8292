"""Seams between segments: inertialization, the prefix method, and guidance that keeps the past."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from amd_core.checkpoint import load_checkpoint
from amd_core.diffusion.guidance import GuidedDenoiser
from amd_core.errors import InvalidInputError
from amd_core.features import FEATURE_DIM, features_to_joints
from amd_core.generation.generator import Generator
from amd_core.generation.requests import SegmentRequest, SegmentResult
from amd_core.generation.seams import SEAM_FRAMES, inertialize, prefix_split
from amd_core.generation.stitching import stitch
from amd_core.model.condition import DenoiserCondition

STEPS = 8
TIMELINE = [
    SegmentRequest("a person walks forward", 80, seed=1),
    SegmentRequest("a person waves the right hand", 80, seed=2),
    SegmentRequest("a person walks backward", 80, seed=3),
]


@pytest.fixture(scope="module")
def default_checkpoint():
    torch.set_num_threads(1)
    return load_checkpoint("default")


def _results(generator: Generator) -> list[SegmentResult]:
    return [item for item in generator.generate_timeline(TIMELINE) if isinstance(item, SegmentResult)]


def _seam_jumps(results: list[SegmentResult]) -> tuple[float, float]:
    """Largest joint step across the seams, and the 99th percentile of steps inside segments (m/frame)."""
    motion = stitch(results)
    steps = np.linalg.norm(np.diff(motion.joints, axis=0), axis=-1).max(axis=-1)  # (N-1,) fastest joint
    at_seams = [steps[seam - 1] for seam in motion.seam_frames]  # frame seam-1 -> seam
    inside = np.delete(steps, [seam - 1 for seam in motion.seam_frames])
    return float(max(at_seams)), float(np.percentile(inside, 99))


def test_inertialize_continues_the_previous_pose_and_fades_out():
    rng = np.random.default_rng(0)
    previous = np.cumsum(rng.normal(0, 0.01, (40, FEATURE_DIM)), axis=0)
    after = np.cumsum(rng.normal(0, 0.01, (60, FEATURE_DIM)), axis=0) + 0.5  # starts far away
    blended = inertialize(previous, after, frames=10)
    ric = slice(4, 67)
    expected_first = previous[-1, ric] + (previous[-1, ric] - previous[-2, ric])
    np.testing.assert_allclose(blended[0, ric], expected_first, atol=1e-5)
    np.testing.assert_allclose(blended[10:], after[10:], atol=1e-5)  # untouched once faded out
    raw_jump = np.abs(after[0, ric] - previous[-1, ric]).max()
    # the offset of ~0.5 is spread over the blend: no step on the way is a third of it
    assert np.abs(np.diff(np.concatenate([previous[-1:, ric], blended[:12, ric]]), axis=0)).max() < raw_jump / 3
    np.testing.assert_allclose(blended[0, 193:259], previous[-1, 193:259], atol=1e-5)  # velocities run on
    with pytest.raises(InvalidInputError):
        inertialize(previous, after[:, :10])


def test_prefix_split_leads_the_past_into_the_prefix():
    previous = np.arange(50)[:, None] * np.ones((1, FEATURE_DIM))
    past, prefix = prefix_split(previous, past_frames=20, prefix_frames=10)
    assert past[:, 0].tolist() == list(range(20, 40)) and prefix[:, 0].tolist() == list(range(40, 50))


def test_the_shipped_model_joins_segments_without_a_pop(default_checkpoint):
    raw = _results(Generator.from_checkpoint(default_checkpoint, steps=STEPS, seam="none"))
    joined = _results(Generator.from_checkpoint(default_checkpoint, steps=STEPS, seam="inertialize"))
    raw_jump, _ = _seam_jumps(raw)
    jump, inside = _seam_jumps(joined)
    # The raw model's seam is the biggest jump of the timeline; blended, a seam moves no joint
    # further in one frame than the motion does inside its segments.
    assert jump < raw_jump and jump <= 1.2 * inside, (jump, raw_jump, inside)
    # Only the start of each later segment changes; the first segment is the model's own.
    np.testing.assert_array_equal(raw[0].features, joined[0].features)
    assert joined[1].extra["seam"] == "inertialize" and joined[0].extra["seam"] == "none"


def test_the_prefix_method_keeps_lengths_and_is_reproducible(default_checkpoint):
    generator = Generator.from_checkpoint(default_checkpoint, steps=4, seam="prefix")
    first, second = _results(generator), _results(generator)
    assert [r.frames for r in first] == [80, 80, 80] and [r.features.shape[0] for r in first] == [80, 80, 80]
    np.testing.assert_array_equal(first[2].features, second[2].features)
    assert np.isfinite(features_to_joints(stitch(first).features)).all()
    assert first[1].extra["seam"] == "prefix"


def test_keep_past_guidance_drops_only_the_text(default_checkpoint):
    model = default_checkpoint.model
    seen = []
    original = model.encode_context

    def spy(cond):
        seen.append(cond)
        return original(cond)

    model.encode_context = spy
    try:
        text = torch.randn(1, model.config.text_dim)
        cond = DenoiserCondition.create(text, 40, prev_text=text, prev_motion=torch.zeros(1, 20, FEATURE_DIM))
        GuidedDenoiser.prepare(model, cond, 2.5, "keep_past")
        GuidedDenoiser.prepare(model, cond, 2.5, "paper")
    finally:
        del model.encode_context
    keep, paper = seen
    assert keep.has_past.tolist() == [True, True] and keep.drop.tolist() == [False, False]
    assert keep.has_text.tolist() == [True, False]
    assert paper.drop.tolist() == [False, True]
    with pytest.raises(InvalidInputError, match="guidance mode"):
        GuidedDenoiser.prepare(model, cond, 2.5, "sideways")
    with pytest.raises(InvalidInputError, match="seam"):
        Generator.from_checkpoint(default_checkpoint, seam="glue")
    assert SEAM_FRAMES >= 4


def test_a_jump_the_model_makes_just_after_the_seam_is_blended_away():
    rng = np.random.default_rng(1)
    previous = np.cumsum(rng.normal(0, 0.002, (40, FEATURE_DIM)), axis=0)
    after = np.cumsum(rng.normal(0, 0.002, (80, FEATURE_DIM)), axis=0)
    after[:3] = previous[-1]  # the model holds the past pose for three rows...
    after[3:] += 0.3 - after[3] + previous[-1]  # ...then jumps 30 cm at once
    blended = inertialize(previous, after)
    ric = slice(4, 67)
    steps = np.abs(np.diff(np.concatenate([previous[-1:], blended])[:, ric], axis=0)).max(axis=-1)
    assert steps.max() < 0.1, steps[:12]
    np.testing.assert_allclose(blended[20:], after[20:], atol=1e-5)  # the rest is the model's own
    # A limb moving at the seam keeps moving into the blend: it does not stop dead for the
    # model's held rows (2 cm a frame to nothing in one frame is a pop at 20 fps).
    ramp = np.zeros((40, FEATURE_DIM))
    ramp[:, ric] = 0.02 * np.arange(40)[:, None]
    after = np.zeros((80, FEATURE_DIM))
    after[:3, ric] = ramp[-1, ric]
    after[3:, ric] = ramp[-1, ric] + 0.3 + 0.02 * np.arange(77)[:, None]
    joined = np.concatenate([ramp[-6:], inertialize(ramp, after)[:20]])[:, ric]
    jerk = np.abs(np.diff(joined, n=3, axis=0)).max()
    assert jerk < 0.005, jerk


def test_smoothing_takes_the_tremor_out_and_keeps_the_motion(default_checkpoint):
    from amd_core.evaluation.seams import jerk_magnitude
    from amd_core.generation.seams import smooth_rows

    # the feet planted in neither: the contacts the low-pass softens would move the root otherwise
    raw = _results(Generator.from_checkpoint(default_checkpoint, steps=STEPS, smoothing=0.0, plant_feet=0.0))
    smooth = _results(Generator.from_checkpoint(default_checkpoint, steps=STEPS, smoothing=1.0, plant_feet=0.0))
    raw_joints, smooth_joints = stitch(raw).joints, stitch(smooth).joints
    assert np.median(jerk_magnitude(smooth_joints)) < 0.5 * np.median(jerk_magnitude(raw_joints))
    # the walk still travels as far, the hand still goes as high
    assert abs(smooth_joints[79, 0, 2] - raw_joints[79, 0, 2]) < 0.05
    assert abs(smooth_joints[80:160, 21, 1].max() - raw_joints[80:160, 21, 1].max()) < 0.1
    # the previous segment is read, never changed; contacts stay as the model set them
    rows = np.random.default_rng(0).normal(size=(30, FEATURE_DIM))
    previous = np.random.default_rng(1).normal(size=(30, FEATURE_DIM))
    kept = previous.copy()
    smoothed = smooth_rows(previous, rows, 1.0)
    np.testing.assert_array_equal(previous, kept)
    np.testing.assert_allclose(smoothed[:, 259:], rows[:, 259:], atol=1e-6)
