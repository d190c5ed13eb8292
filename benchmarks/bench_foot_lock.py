"""Foot sliding, jerk and bone lengths of raw, rigid and foot-locked motion, as tables.

    .venv/bin/python benchmarks/bench_foot_lock.py [--data ../shared/data] [--steps 50] [--all-clips]

Generated: a few timelines made by the shipped default model. Real: Bandai-Namco clips as the
dataset builder converts them (SMPL-22, 20 fps, canonical), a handful by default, all 874 with
--all-clips. For each motion three versions:

  raw      the joints the features decode to (what the viewport drew before amd_core.pose)
  rigid    amd_core.pose's solve: the same motion on the target skeleton's fixed bones
  locked   rigid, feet pinned on contact: what the studio shows and every export writes

Columns: the share of contact frames whose toe moves faster than 0.25 m/s and the median toe
speed on contact frames (contacts: the model's channels, or HumanML3D's rule for real clips,
confirmed by height and speed: the contacts foot lock holds); FlowMDM's Peak Jerk (the largest
mean joint jerk over time); the largest foot jerk within the blends around contacts; the
largest change of any bone's length; the median distance to the raw joints.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from amd_core.pose.foot_lock import DEFAULT_SETTINGS, _runs
from amd_core.pose.metrics import bone_length_spread, jerk, peak_jerk, toe_sliding
from amd_core.pose.pipeline import posed_motion

DEFAULT_DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
TIMELINES = (
    ("walk, wave, walk back", ("a person walks forward", "a person waves the right hand", "a person walks backward")),
    ("walk, bow, kick", ("a person walks forward", "a person bows politely", "a person kicks")),
    ("run, turn, raise hands", ("a person runs forward", "a person walks and turns left", "a person raises both hands")),
    ("left, punch, right", ("a person walks to the left", "a person punches", "a person walks to the right")),
    ("dance, wave, walk", ("a person dances", "a person waves both hands", "a person walks forward")),
)
CLIPS = (
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk_normal_001.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk-turn-left_youthful_007.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_run_normal_007.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_bow_active_001.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_punch_normal_002.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_raise-up-both-hands_youthful_007.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_dance-short_normal_001.bvh",
)
FEET = [7, 10, 8, 11]


def _table(title: str, header: tuple[str, ...], rows: list[tuple]) -> None:
    print(f"\n{title}\n")
    print("| " + " | ".join(header) + " |")
    print("|" + "|".join(" --- " for _ in header) + "|")
    for row in rows:
        print("| " + " | ".join(str(c) for c in row) + " |")


def boundary_jerk(joints: np.ndarray, contacts: np.ndarray) -> float:
    values = jerk(joints)[:, FEET]
    reach = DEFAULT_SETTINGS.ease_frames + 3
    peaks = [values[max(edge - reach, 0): edge + reach, column].max()
             for column in range(len(FEET)) for start, stop in _runs(contacts[:, column]) for edge in (start, stop)
             if len(values[max(edge - reach, 0): edge + reach])]
    return max(peaks, default=0.0)


def measure(name: str, joints: np.ndarray, features, seams) -> tuple[list[tuple], dict]:
    start = time.perf_counter()
    rigid = posed_motion(joints, features, seams, foot_lock=False)
    solve = time.perf_counter() - start
    start = time.perf_counter()
    locked = posed_motion(joints, features, seams)
    total = time.perf_counter() - start
    contacts = locked.contacts
    rows, pooled = [], {}
    for label, motion in (("raw", np.asarray(joints, dtype=np.float64)), ("rigid", rigid.joints()),
                          ("locked", locked.joints())):
        sliding = toe_sliding(motion, contacts)
        step = np.linalg.norm(np.diff(motion[:, [10, 11]], axis=0), axis=-1) * 20
        pooled[label] = np.concatenate([step, step[-1:]])[contacts[:, [1, 3]]]
        distance = np.median(np.linalg.norm(motion - joints, axis=-1)) * 1000
        rows.append((name, label, sliding.frames, f"{100 * sliding.share:.1f}%", f"{sliding.median_speed:.3f}",
                     f"{peak_jerk(motion):.0f}", f"{boundary_jerk(motion, contacts):.0f}",
                     f"{1000 * bone_length_spread(motion):.2f}", f"{distance:.1f}"))
    pooled["seconds"] = (solve, total)
    return rows, pooled


HEADER = ("motion", "version", "contact frames", "toe > 0.25 m/s", "median toe m/s", "peak jerk m/s^3",
          "blend jerk m/s^3", "bone spread mm", "median to raw mm")


def pooled_rows(title: str, pools: list[dict]) -> list[tuple]:
    rows = []
    for label in ("raw", "rigid", "locked"):
        speeds = np.concatenate([p[label] for p in pools])
        rows.append((title, label, len(speeds), f"{100 * (speeds > 0.25).mean():.1f}%", f"{np.median(speeds):.3f}",
                     "", "", "", ""))
    return rows


def bench_generated(steps: int) -> list[dict]:
    import torch

    from amd_core.checkpoint import load_checkpoint
    from amd_core.generation.generator import Generator
    from amd_core.generation.requests import SegmentRequest, SegmentResult
    from amd_core.generation.stitching import stitch

    torch.set_num_threads(1)
    generator = Generator.from_checkpoint(load_checkpoint("default"), steps=steps)
    rows, pools, timings = [], [], []
    for number, (name, prompts) in enumerate(TIMELINES):
        requests = [SegmentRequest(prompt, None, 10 * number + k) for k, prompt in enumerate(prompts)]
        results = [item for item in generator.generate_timeline(requests) if isinstance(item, SegmentResult)]
        stitched = stitch(results)
        table, pooled = measure(name, stitched.joints, stitched.features, stitched.seam_frames)
        rows += table
        pools.append(pooled)
        timings.append((name, stitched.frames, f"{pooled['seconds'][0]:.2f}", f"{pooled['seconds'][1]:.2f}"))
    _table(f"Generated timelines (shipped default model, {steps} steps, lengths predicted)", HEADER,
           rows + pooled_rows("all generated", pools))
    _table("Time on this machine (solve, then solve and lock, from scratch)", ("timeline", "frames", "solve s",
                                                                              "solve + lock s"), timings)
    return pools


def bench_real(data: Path, all_clips: bool) -> None:
    from amd_core.bvh import read_bvh
    from amd_core.data.bandai import bandai_to_smpl
    from amd_core.data.clips import resample_positions
    from amd_core.features import canonicalize_joints

    paths = sorted((data / "bandai").glob("*/data/*.bvh")) if all_clips else [data / "bandai" / c for c in CLIPS]
    rows, pools = [], []
    for path in paths:
        motion = read_bvh(path)
        joints = canonicalize_joints(resample_positions(bandai_to_smpl(motion), motion.fps, 20.0))
        table, pooled = measure(path.stem.replace("dataset-", "d"), joints, None, ())
        pools.append(pooled)
        if not all_clips:
            rows += table
    _table(f"Real Bandai-Namco clips ({len(paths)}; contacts by HumanML3D's rule, confirmed)", HEADER,
           rows + pooled_rows(f"all {len(paths)} clips", pools))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", type=Path, default=DEFAULT_DATA)
    parser.add_argument("--steps", type=int, default=50, help="sampling steps per segment (default 50)")
    parser.add_argument("--all-clips", action="store_true", help="every Bandai clip, pooled (minutes)")
    args = parser.parse_args()
    bench_generated(args.steps)
    bench_real(args.data, args.all_clips)


if __name__ == "__main__":
    main()
