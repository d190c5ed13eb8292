"""Music metrics: Beat Align Score of generated dances, and FID_k / FID_g against real motion.

    result = evaluate_music(generator, data_dir, split="test", limit=60)
    print(music_table(result))

Feature extractors (compact versions of the ones Bailando and AIST++ take from `fact`):

  kinetic (66 = 22 joints x 3): per joint, the mean horizontal kinetic energy 0.5 |v_xz|^2,
      the mean vertical kinetic energy 0.5 v_y^2 (unit mass, m/s), and the mean energy
      expenditure |a| (m/s^2), over the clip's frames.
  geometric (GEOMETRIC_RELATIONS, 20): the share of frames in which each boolean pose
      relation of Mueller et al.'s kind holds (hand above head, foot raised, knee bent,
      foot in front, hands apart, bending forward, fast hand or foot, ...), measured in the
      body's own facing frame so that where the dancer stands and faces does not count.

FID_k and FID_g are Frechet distances between the real and generated sets of those features,
both scaled by the real set's per-dimension mean and std first (as Bailando does), so no
feature dominates because of its units. Beat Align Score: `amd_core.audio.beats`.

The music is the test split's synthesised tracks (`amd data music`), each generated as a
music-only dance of its track's length (segments of about 6 s, autoregressively). Next to the
generated dances are two references: the real motion under its own track (the upper end, by
construction of the tracks) and the generated dances with their time shuffled in blocks of
half a second, which keeps how often they move but breaks when: a model that follows the
beats scores clearly above it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from amd_core.audio.beats import beat_align_score, motion_beats
from amd_core.errors import InvalidInputError
from amd_core.evaluation.metrics import Interval, confidence_interval, frechet_distance

from amd_core.motion_format import FPS
SHUFFLE_BLOCK_FRAMES = 10

# Joint indices (SMPL-22).
_PELVIS, _L_HIP, _R_HIP, _L_KNEE, _R_KNEE = 0, 1, 2, 4, 5
_L_ANKLE, _R_ANKLE, _SPINE3, _NECK, _HEAD = 7, 8, 9, 12, 15
_L_SHOULDER, _R_SHOULDER, _L_ELBOW, _R_ELBOW, _L_WRIST, _R_WRIST = 16, 17, 18, 19, 20, 21

GEOMETRIC_RELATIONS = (
    "left hand above head", "right hand above head", "left hand above shoulder", "right hand above shoulder",
    "left hand in front", "right hand in front", "hands apart", "left foot raised", "right foot raised",
    "left knee bent", "right knee bent", "left elbow bent", "right elbow bent", "left foot in front",
    "right foot in front", "feet apart", "bending forward", "hands fast", "feet fast", "body moving",
)


def _check(joints: np.ndarray) -> np.ndarray:
    joints = np.asarray(joints, dtype=np.float64)
    if joints.ndim != 3 or joints.shape[1:] != (22, 3) or len(joints) < 3:
        raise InvalidInputError(f"joints must have shape (frames >= 3, 22, 3), got {joints.shape}")
    return joints


def kinetic_features(joints: np.ndarray, fps: float = FPS) -> np.ndarray:
    """(66,) per joint: mean horizontal and vertical kinetic energy, mean |acceleration|."""
    joints = _check(joints)
    velocity = np.diff(joints, axis=0) * fps
    acceleration = np.diff(velocity, axis=0) * fps
    horizontal = 0.5 * (velocity[..., 0] ** 2 + velocity[..., 2] ** 2).mean(axis=0)
    vertical = 0.5 * (velocity[..., 1] ** 2).mean(axis=0)
    expenditure = np.linalg.norm(acceleration, axis=-1).mean(axis=0)
    return np.stack([horizontal, vertical, expenditure], axis=1).reshape(-1)


def _angle(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Angle at b (degrees) between b->a and b->c, per frame."""
    u, v = a - b, c - b
    cosine = (u * v).sum(-1) / (np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1) + 1e-9)
    return np.degrees(np.arccos(np.clip(cosine, -1.0, 1.0)))


def geometric_features(joints: np.ndarray, fps: float = FPS) -> np.ndarray:
    """(20,) share of frames where each relation of GEOMETRIC_RELATIONS holds."""
    j = _check(joints)
    # Facing frame per frame: forward = up x (right hip -> left hip), horizontal.
    across = j[:, _L_HIP] - j[:, _R_HIP]
    forward = np.stack([-across[:, 2], np.zeros(len(j)), across[:, 0]], axis=1)
    forward /= np.linalg.norm(forward, axis=1, keepdims=True) + 1e-9
    hip_width = np.linalg.norm(across, axis=1).mean()

    def ahead(point: int, reference: np.ndarray) -> np.ndarray:
        return ((j[:, point] - reference) * forward).sum(-1)

    chest = j[:, _SPINE3]
    speed = np.linalg.norm(np.diff(j, axis=0), axis=-1) * fps
    speed = np.concatenate([speed[:1], speed], axis=0)
    torso = j[:, _NECK] - j[:, _PELVIS]
    tilt = np.degrees(np.arccos(np.clip(torso[:, 1] / (np.linalg.norm(torso, axis=1) + 1e-9), -1, 1)))
    relations = [
        j[:, _L_WRIST, 1] > j[:, _HEAD, 1],
        j[:, _R_WRIST, 1] > j[:, _HEAD, 1],
        j[:, _L_WRIST, 1] > j[:, _L_SHOULDER, 1],
        j[:, _R_WRIST, 1] > j[:, _R_SHOULDER, 1],
        ahead(_L_WRIST, chest) > 0.2,
        ahead(_R_WRIST, chest) > 0.2,
        np.linalg.norm(j[:, _L_WRIST] - j[:, _R_WRIST], axis=1) > 2.5 * hip_width,
        j[:, _L_ANKLE, 1] - j[:, _R_ANKLE, 1] > 0.1,
        j[:, _R_ANKLE, 1] - j[:, _L_ANKLE, 1] > 0.1,
        _angle(j[:, _L_HIP], j[:, _L_KNEE], j[:, _L_ANKLE]) < 140,
        _angle(j[:, _R_HIP], j[:, _R_KNEE], j[:, _R_ANKLE]) < 140,
        _angle(j[:, _L_SHOULDER], j[:, _L_ELBOW], j[:, _L_WRIST]) < 120,
        _angle(j[:, _R_SHOULDER], j[:, _R_ELBOW], j[:, _R_WRIST]) < 120,
        ahead(_L_ANKLE, j[:, _R_ANKLE]) > 0.15,
        ahead(_R_ANKLE, j[:, _L_ANKLE]) > 0.15,
        np.linalg.norm((j[:, _L_ANKLE] - j[:, _R_ANKLE])[:, [0, 2]], axis=1) > 2.0 * hip_width,
        tilt > 30,
        np.maximum(speed[:, _L_WRIST], speed[:, _R_WRIST]) > 1.5,
        np.maximum(speed[:, _L_ANKLE], speed[:, _R_ANKLE]) > 1.5,
        speed[:, _PELVIS] > 0.5,
    ]
    return np.stack(relations, axis=1).mean(axis=0).astype(np.float64)


def scaled_fid(real: np.ndarray, generated: np.ndarray) -> float:
    """Frechet distance after scaling both sets by the real set's mean and std per dimension."""
    real, generated = np.asarray(real, np.float64), np.asarray(generated, np.float64)
    mean, std = real.mean(axis=0), real.std(axis=0)
    std = np.where(std < 1e-8, 1.0, std)
    return frechet_distance((real - mean) / std, (generated - mean) / std)


def require_music_model(generator) -> None:
    """Refuses a Generator whose model takes no music, naming one that does."""
    if not generator.takes_music:
        raise InvalidInputError("this model takes no music: evaluate a music model such as 'dance'")


def shuffled_in_time(joints: np.ndarray, rng: np.random.Generator, block: int = SHUFFLE_BLOCK_FRAMES) -> np.ndarray:
    """The same frames in a random order of `block`-frame blocks (the Beat Align baseline)."""
    blocks = [joints[k:k + block] for k in range(0, len(joints), block)]
    order = rng.permutation(len(blocks))
    return np.concatenate([blocks[k] for k in order], axis=0)


@dataclass(frozen=True)
class MusicEvaluation:
    dances: int
    beat_align: Interval            # generated dances under their music
    beat_align_shuffled: Interval   # the same dances shuffled in time
    beat_align_real: Interval       # the real motion under its own track
    fid_k: float
    fid_g: float
    fid_k_real_split: float         # real train motion against real test motion: the floor
    fid_g_real_split: float

    def to_dict(self) -> dict:
        return {
            "dances": self.dances,
            "beat_align_score": self.beat_align.to_dict(),
            "beat_align_score_shuffled": self.beat_align_shuffled.to_dict(),
            "beat_align_score_real": self.beat_align_real.to_dict(),
            "fid_k": self.fid_k, "fid_g": self.fid_g,
            "fid_k_real_train_vs_test": self.fid_k_real_split, "fid_g_real_train_vs_test": self.fid_g_real_split,
        }


def music_table(result: MusicEvaluation) -> str:
    rows = [
        ("generated dances", result.beat_align.format(), f"{result.fid_k:.2f}", f"{result.fid_g:.2f}"),
        ("same dances shuffled in time", result.beat_align_shuffled.format(), "-", "-"),
        ("real motion (its own track)", result.beat_align_real.format(),
         f"{result.fid_k_real_split:.2f}", f"{result.fid_g_real_split:.2f}"),
    ]
    lines = [f"Music: {result.dances} music-only dances on the test split's synthesised tracks",
             "| motion | Beat Align Score | FID_k | FID_g |", "| --- | --- | --- | --- |"]
    lines += [f"| {a} | {b} | {c} | {d} |" for a, b, c, d in rows]
    lines.append("(real motion's FIDs: the train split's motion against the test split's)")
    return "\n".join(lines)


def evaluate_music(
    generator,
    data_dir: str | Path,
    split: str = "test",
    limit: int | None = 60,
    seed: int = 0,
    log: Callable[[str], None] | None = None,
) -> MusicEvaluation:
    """Generate a dance for each track of `split` (one per motion) and score them."""
    from amd_core.data.music import load_track_features, read_music_tracks
    from amd_core.generation.dance import segment_lengths
    from amd_core.generation.requests import MIN_FRAMES, SegmentRequest, SegmentResult
    from amd_core.generation.stitching import stitch

    data_dir = Path(data_dir)
    require_music_model(generator)
    tracks = read_music_tracks(data_dir)
    if not tracks:
        raise InvalidInputError(f"{data_dir} has no music tracks: run `amd data music --data {data_dir}` first")
    chosen, seen = [], set()
    for track in tracks:
        if track.split == split and track.motion not in seen and track.rows >= MIN_FRAMES and len(track.beats) >= 2:
            chosen.append(track)
            seen.add(track.motion)
    if len(chosen) < 2:
        raise InvalidInputError(f"the {split} split has {len(chosen)} music tracks; at least 2 are needed")
    chosen = chosen[:limit] if limit else chosen
    rng = np.random.default_rng(seed)
    scores, shuffled, real_scores, real_k, real_g, gen_k, gen_g = [], [], [], [], [], [], []
    for index, track in enumerate(chosen):
        features = load_track_features(data_dir, track)
        starts = np.cumsum([0] + segment_lengths(len(features), 120))
        requests = [SegmentRequest("", None, seed + index * 10 + k, music=features[a:b])
                    for k, (a, b) in enumerate(zip(starts[:-1], starts[1:]))]
        results = [i for i in generator.generate_timeline(requests) if isinstance(i, SegmentResult)]
        joints = stitch(results).joints
        beats = np.asarray(track.beats)
        scores.append(beat_align_score(beats, motion_beats(joints)))
        shuffled.append(beat_align_score(beats, motion_beats(shuffled_in_time(joints, rng))))
        real = np.load(data_dir / "new_joints" / f"{track.motion}.npy")[: len(features)]
        real_scores.append(beat_align_score(beats, motion_beats(real)))
        real_k.append(kinetic_features(real))
        real_g.append(geometric_features(real))
        gen_k.append(kinetic_features(joints))
        gen_g.append(geometric_features(joints))
        if log is not None and (index + 1) % 10 == 0:
            log(f"music: {index + 1}/{len(chosen)} dances, Beat Align Score so far {np.mean(scores):.3f}")
    train_k, train_g = [], []
    for track in [t for t in tracks if t.split == "train"][: 4 * len(chosen): 2]:
        real = np.load(data_dir / "new_joints" / f"{track.motion}.npy")
        train_k.append(kinetic_features(real))
        train_g.append(geometric_features(real))
    return MusicEvaluation(
        dances=len(chosen),
        beat_align=confidence_interval(scores),
        beat_align_shuffled=confidence_interval(shuffled),
        beat_align_real=confidence_interval(real_scores),
        fid_k=scaled_fid(np.stack(real_k), np.stack(gen_k)),
        fid_g=scaled_fid(np.stack(real_g), np.stack(gen_g)),
        # The floor needs real motion of the train split (NaN when the folder lists none).
        fid_k_real_split=scaled_fid(np.stack(real_k), np.stack(train_k)) if len(train_k) > 1 else float("nan"),
        fid_g_real_split=scaled_fid(np.stack(real_g), np.stack(train_g)) if len(train_g) > 1 else float("nan"),
    )
