"""Generation with a freshly initialised model of the real architecture and the real MiniLM encoder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from amd_core.checkpoint import create_untrained_checkpoint, load_checkpoint
from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.features import features_to_joints
from amd_core.generation.baselines import generate_compound, seam_half_window
from amd_core.generation.generator import Generator
from amd_core.generation.requests import Progress, SegmentRequest, SegmentResult
from amd_core.generation.stitching import stitch
from amd_core.rotations import qrot, yaw_quaternion

STEPS = 4


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory, shared_data):
    from amd_core.normalizer import Normalizer

    torch.set_num_threads(1)
    folder = tmp_path_factory.mktemp("untrained")
    # The HumanML3D statistics make the untrained output land on the scale of real features.
    normalizer = Normalizer.from_folder(shared_data / "humanml3d_reference")
    create_untrained_checkpoint(folder, "default_small", normalizer=normalizer, latent_dim=64,
                                num_layers=2, num_heads=4, ff_dim=128, max_past_frames=20)
    return load_checkpoint(folder)


@pytest.fixture()
def generator(checkpoint) -> Generator:
    return Generator.from_checkpoint(checkpoint, steps=STEPS)


def results_of(items) -> list[SegmentResult]:
    return [item for item in items if isinstance(item, SegmentResult)]


TIMELINE = [
    SegmentRequest("a person walks forward", 48, seed=1),
    SegmentRequest("a person waves the right hand", 44, seed=2),
    SegmentRequest("someone bows politely", 40, seed=3),
]


def test_progress_then_result_for_every_segment(generator):
    items = list(generator.generate_timeline(TIMELINE[:2]))
    progress = [i for i in items if isinstance(i, Progress)]
    results = results_of(items)
    assert [r.segment_index for r in results] == [0, 1]
    assert [p.step for p in progress if p.segment_index == 0] == list(range(1, STEPS + 1))
    assert all(p.preview_features.shape == (48, 263) for p in progress if p.segment_index == 0)
    assert results[1].features.shape == (44, 263)
    # The last preview is the result itself.
    last = [p for p in progress if p.segment_index == 1][-1]
    np.testing.assert_array_equal(last.preview_features, results[1].features)


def test_same_seed_same_motion_bit_for_bit(generator):
    first = results_of(generator.generate_timeline(TIMELINE))
    second = results_of(generator.generate_timeline(TIMELINE))
    for a, b in zip(first, second):
        assert a.features.tobytes() == b.features.tobytes()
    other = results_of(generator.generate_segment(SegmentRequest(TIMELINE[0].prompt, 48, seed=99)))
    assert not np.array_equal(other[0].features, first[0].features)


def test_regenerating_with_the_previous_segment_held(generator):
    full = results_of(generator.generate_timeline(TIMELINE))
    held = [full[0]]
    again = results_of(generator.generate_timeline(TIMELINE, start=1, held=held))
    assert [r.segment_index for r in again] == [1, 2]
    assert held[0].features.tobytes() == full[0].features.tobytes()
    assert again[0].features.tobytes() == full[1].features.tobytes()
    # A new seed for segment 1 changes it and what follows, never segment 0.
    reseeded = list(TIMELINE)
    reseeded[1] = SegmentRequest(TIMELINE[1].prompt, 44, seed=7)
    changed = results_of(generator.generate_timeline(reseeded, start=1, held=held))
    assert not np.array_equal(changed[0].features, full[1].features)
    assert not np.array_equal(changed[1].features, full[2].features)


def test_second_segment_is_conditioned_on_the_first(generator):
    second = TIMELINE[1]
    a = results_of(generator.generate_segment(TIMELINE[0], None, 0))[0]
    b = results_of(generator.generate_segment(SegmentRequest("someone jumps up", 48, seed=1), None, 0))[0]
    after_a = results_of(generator.generate_segment(second, a, 1))[0]
    after_b = results_of(generator.generate_segment(second, b, 1))[0]
    alone = results_of(generator.generate_segment(second, None, 1))[0]
    assert not np.allclose(after_a.features, after_b.features)
    assert not np.allclose(after_a.features, alone.features)


def test_the_guidance_after_a_past_changes_only_the_segments_that_follow_one(checkpoint):
    plain = results_of(Generator.from_checkpoint(checkpoint, steps=STEPS).generate_timeline(TIMELINE[:2]))
    harder = results_of(Generator.from_checkpoint(checkpoint, steps=STEPS, past_guidance=6.0)
                        .generate_timeline(TIMELINE[:2]))
    assert plain[0].features.tobytes() == harder[0].features.tobytes()  # the first has no past
    assert not np.allclose(plain[1].features, harder[1].features, atol=1e-4)
    with pytest.raises(InvalidInputError, match="guidance after a past"):
        Generator.from_checkpoint(checkpoint, past_guidance=-1.0)


def test_closing_the_generator_cancels_between_steps(generator, monkeypatch):
    calls = []
    original = generator.model.denoise

    def counted(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(generator.model, "denoise", counted)
    run = generator.generate_timeline(TIMELINE)
    first = next(run)
    assert isinstance(first, Progress) and first.step == 1
    run.close()
    assert len(calls) == 1
    with pytest.raises(StopIteration):
        next(run)


def test_stitching_carries_root_path_and_facing_across_seams(generator):
    results = results_of(generator.generate_timeline(TIMELINE))
    motion = stitch(results)
    assert motion.joints.shape == (132, 22, 3)
    assert motion.seam_frames == (48, 92)
    assert list(np.bincount(motion.segment_of_frame)) == [48, 44, 40]
    # Segment 1 on its own starts at the origin facing +Z; stitched it continues from where
    # segment 0 ended: the same motion turned and moved by the root's state at the seam.
    alone = features_to_joints(results[1].features.astype(np.float64))
    placed = motion.joints[48:92].astype(np.float64)
    rot_vel = motion.features[:48, 0].astype(np.float64)
    angle = 2 * rot_vel.sum()
    assert abs(angle) > 1e-3  # the seam really turns, so a restart at +Z would show
    turn = yaw_quaternion(np.array(-angle))  # decoding turns the local pose by the inverse root rotation
    turned = qrot(np.broadcast_to(turn, alone.shape[:-1] + (4,)).copy(), alone)
    shift = placed[0, 0] - turned[0, 0]
    np.testing.assert_allclose(turned + shift, placed, atol=1e-4)
    # No jump: the root's step across the seam is one of the steps the features say.
    steps = np.linalg.norm(np.diff(motion.joints[:, 0, [0, 2]], axis=0), axis=-1)
    assert steps[47] <= steps.max() and np.isfinite(steps).all()
    assert steps[47] <= np.abs(motion.features[:, 1:3]).max() * 1.5 + 1e-6


@pytest.mark.parametrize("mode", ["joint", "interpolation", "fill"])
def test_baselines_run_and_keep_the_requested_lengths(generator, mode):
    requests = TIMELINE[:2]
    items = list(generate_compound(generator, requests, mode))
    results = results_of(items)
    assert [r.frames for r in results] == [48, 44]
    assert all(r.mode == mode for r in results)
    assert stitch(results).frames == 92
    assert all(np.isfinite(r.features).all() for r in results)
    if mode == "fill":
        independent = results_of(generate_compound(generator, requests, "interpolation"))
        plain = [results_of(generator.generate_segment(r, None, i))[0] for i, r in enumerate(requests)]
        half = seam_half_window(48, 44)
        # Only the window around the seam was re-generated; the rest is bit-identical.
        assert results[0].features[: 48 - half].tobytes() == plain[0].features[: 48 - half].tobytes()
        assert results[1].features[half:].tobytes() == plain[1].features[half:].tobytes()
        assert not np.array_equal(results[0].features[48 - half :], plain[0].features[48 - half :])
        assert not np.array_equal(results[1].features, independent[1].features)


def test_joint_baseline_refuses_a_too_long_segment(generator):
    requests = [SegmentRequest("a person walks", 150), SegmentRequest("a person runs", 100)]
    with pytest.raises(InvalidInputError, match="joint baseline"):
        list(generate_compound(generator, requests, "joint"))


def test_auto_length_comes_from_the_duration_predictor(generator):
    result = results_of(generator.generate_segment(SegmentRequest("a person walks forward", None, 0)))[0]
    assert result.duration is not None
    assert 40 <= result.frames <= 196 and result.frames == result.duration.frames
    assert result.duration.probabilities.shape == (41,)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: SegmentRequest("   "), "prompt is empty"),
        (lambda: SegmentRequest("a person walks", 39), "40..196"),
        (lambda: SegmentRequest("a person walks", 197), "40..196"),
        (lambda: SegmentRequest("a person walks", 60, seed=-1), "seed"),
    ],
)
def test_bad_requests_are_refused_clearly(make, message):
    with pytest.raises(InvalidInputError, match=message):
        make()


def test_a_broken_checkpoint_producing_nan_is_reported(checkpoint, tmp_path):
    broken = load_checkpoint(checkpoint.path)
    with torch.no_grad():
        broken.model.motion_out.bias[0] = float("nan")
    generator = Generator.from_checkpoint(broken, steps=STEPS)
    with pytest.raises(CheckpointError, match="NaN"):
        list(generator.generate_segment(SegmentRequest("a person walks", 40)))


def test_regenerating_without_the_held_segments_is_refused(generator):
    with pytest.raises(InvalidInputError, match="held"):
        list(generator.generate_timeline(TIMELINE, start=2, held=[]))


def test_amd_generate_writes_readable_files(checkpoint, tmp_path: Path):
    from amd_core.bvh.reader import read_bvh
    from amd_core.cli import main
    from amd_core.project import load_project

    base = ["generate", "a person walks forward", "a person waves", "--frames", "48", "44",
            "--steps", "2", "--model", str(checkpoint.path), "--no-progress", "--seed", "5"]
    assert main(base + ["--out", str(tmp_path / "take.npy")]) == 0
    joints = np.load(tmp_path / "take.npy")
    features = np.load(tmp_path / "take_features.npy")
    assert joints.shape == (92, 22, 3) and features.shape == (92, 263)
    # the joints the studio would show: the decoded ones on fixed bones, feet locked
    from amd_core.pose.pipeline import posed_motion
    from amd_core.skeleton import JOINT_NAMES

    decoded = features_to_joints(features.astype(np.float64))
    shown = posed_motion(decoded, features, seams=(48,)).joints()
    np.testing.assert_allclose(joints, shown, atol=1e-4)
    assert main(base + ["--out", str(tmp_path / "raw.npy"), "--no-foot-lock"]) == 0
    np.testing.assert_allclose(np.load(tmp_path / "raw.npy"),
                               posed_motion(decoded, features, seams=(48,), foot_lock=False).joints(), atol=1e-4)

    assert main(base + ["--out", str(tmp_path / "take.bvh")]) == 0
    motion = read_bvh(tmp_path / "take.bvh")
    assert motion.units == "m" and motion.positions.shape[0] == 92
    # the file is that same motion, joint for joint
    order = [motion.names.index(name) for name in JOINT_NAMES]
    assert np.abs(motion.positions[:, order] - joints).max() < 1e-3

    assert main(base + ["--out", str(tmp_path / "take.glb"), "--rig", "mixamo", "--fps", "30"]) == 0
    import pygltflib

    glb = pygltflib.GLTF2().load(tmp_path / "take.glb")
    assert glb.nodes[glb.skins[0].joints[0]].name == "mixamorig:Hips"
    assert glb.accessors[glb.animations[0].samplers[0].input].count == 137  # 92 frames (4.55 s) at 20 fps -> 30 fps

    assert main(base + ["--out", str(tmp_path / "take.amdproj")]) == 0
    timeline = load_project(tmp_path / "take.amdproj")
    assert [s.prompt for s in timeline.segments] == ["a person walks forward", "a person waves"]
    assert timeline.settings.foot_lock
    np.testing.assert_array_equal(np.concatenate([s.take.features for s in timeline.segments]), features)
    from amd_core.generation.sampling_choice import SamplingChoice

    assert timeline.settings.sampling == SamplingChoice(steps=2)  # regenerated in the studio as generated

    assert main(base[:-2] + ["--out", str(tmp_path / "take.txt")]) == 2
