"""Motions the pose tests share: a timeline made by the shipped model, real Bandai clips."""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

# A walk, a wave and a walk backwards, as in the example timeline; few sampling steps keep it fast.
PROMPTS = ("a person walks forward", "a person waves the right hand", "a person walks backward")
STEPS = 10

# Real clips of the contents the timeline has (walking, turning, running, standing gestures).
REAL_CLIPS = (
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk_normal_001.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_walk-turn-left_youthful_007.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_run_normal_007.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_bow_active_001.bvh",
    "Bandai-Namco-Research-Motiondataset-1/data/dataset-1_punch_normal_002.bvh",
    "Bandai-Namco-Research-Motiondataset-2/data/dataset-2_raise-up-both-hands_youthful_007.bvh",
)


@lru_cache(maxsize=2)
def generated_timeline(plant_feet: float | None = None):
    """The shipped default model's StitchedMotion of PROMPTS (seeds 0, 1, 2, lengths predicted);
    `plant_feet` 0 keeps the model's own feet (the sampler's planting and stance hold off)."""
    import torch

    from amd_core.checkpoint import load_checkpoint
    from amd_core.generation.generator import Generator
    from amd_core.generation.requests import SegmentRequest, SegmentResult
    from amd_core.generation.stitching import stitch

    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        settings = {} if plant_feet is None else {"plant_feet": plant_feet}
        generator = Generator.from_checkpoint(load_checkpoint("default"), steps=STEPS, **settings)
        requests = [SegmentRequest(prompt, None, seed) for seed, prompt in enumerate(PROMPTS)]
        results = [item for item in generator.generate_timeline(requests) if isinstance(item, SegmentResult)]
    finally:
        torch.set_num_threads(threads)
    return stitch(results)


@lru_cache(maxsize=None)
def real_clip(shared_data: Path, name: str) -> np.ndarray:
    """A Bandai clip as the dataset builder converts it: SMPL-22 joints, 20 fps, canonical."""
    from amd_core.bvh import read_bvh
    from amd_core.data.bandai import bandai_to_smpl
    from amd_core.data.clips import resample_positions
    from amd_core.features import canonicalize_joints

    motion = read_bvh(shared_data / "bandai" / name)
    return canonicalize_joints(resample_positions(bandai_to_smpl(motion), motion.fps, 20.0))
