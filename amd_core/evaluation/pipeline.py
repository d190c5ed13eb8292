"""Everything `amd eval` does, in order: load, score single segments, compound motion, durations,
prompt adherence.

    results = run_evaluation(EvaluationPlan(model="default", data=Path(...)), log=print)
    write_report("docs/report", results)
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

from amd_core.errors import InvalidInputError
from amd_core.evaluation.adherence import AdherenceSettings
from amd_core.evaluation.compound import CompoundSettings, evaluate_compound
from amd_core.evaluation.dataset import load_pairs, load_split
from amd_core.evaluation.duration_cv import cross_validated_duration, shipped_duration_scores
from amd_core.evaluation.evaluator_model import load_evaluator, read_evaluator_config
from amd_core.evaluation.protocol import EmbeddingSpace, ProtocolSettings, evaluate_single_segments
from amd_core.evaluation.report import EvaluationResults

PARTS = ("single", "compound", "duration", "adherence")
# Parts that read the dataset (adherence needs only the model).
DATA_PARTS = ("single", "compound", "duration")


def bundled_evaluator_dir() -> Path:
    from amd_core.resources import bundled_asset

    return bundled_asset("evaluator")


@dataclass(frozen=True)
class EvaluationPlan:
    model: str = "default"
    data: Path | None = None
    evaluator: Path = field(default_factory=bundled_evaluator_dir)
    protocol: ProtocolSettings = field(default_factory=ProtocolSettings)
    compound: CompoundSettings = field(default_factory=CompoundSettings)
    adherence: AdherenceSettings = field(default_factory=AdherenceSettings)
    adherence_prompts: Path | None = None   # None: the package's adherence_prompts.json
    # Results bench_adherence.py saved for this model at its own settings, instead of generating again.
    adherence_results: Path | None = None
    parts: tuple[str, ...] = PARTS
    limit: int | None = None          # at most this many test clips (a quick look)

    def __post_init__(self) -> None:
        if self.data is None and set(self.parts) & set(DATA_PARTS):
            raise InvalidInputError(
                "no dataset given: pass --data DIR, a HumanML3D-format folder made by `amd data build`")
        unknown = set(self.parts) - set(PARTS)
        if unknown:
            raise InvalidInputError(f"unknown parts {sorted(unknown)}; choose from {', '.join(PARTS)}")


def _data_id(folder: Path) -> str:
    info = folder / "dataset.json"
    if info.is_file():
        try:
            return str(json.loads(info.read_text(encoding="utf-8")).get("id", folder.name))
        except json.JSONDecodeError:
            pass
    return folder.name


def _shown_path(path: Path) -> str:
    """A path inside the repository relative to it, any other by its folder's name only: reports
    are committed, and one machine's folders mean nothing on another (the data's id says which)."""
    import amd_core

    root = Path(amd_core.__file__).resolve().parents[1]
    try:
        return str(Path(path).resolve().relative_to(root))
    except ValueError:
        return Path(path).name


def run_evaluation(plan: EvaluationPlan, log: Callable[[str], None] | None = None) -> EvaluationResults:
    from amd_core.checkpoint import load_checkpoint
    from amd_core.text import make_text_encoder

    say = log or (lambda line: None)
    started = time.perf_counter()
    checkpoint = load_checkpoint(plan.model)
    uses_data = bool(set(plan.parts) & set(DATA_PARTS))
    evaluator_config, clips = {}, []
    if uses_data:
        evaluator_config = read_evaluator_config(plan.evaluator)
        clips = load_split(plan.data, "test", limit=plan.limit)
        say(f"model {checkpoint.name} ({checkpoint.config.data_id}, step {checkpoint.config.step}); "
            f"{len(clips)} test clips, {sum(len(c.captions) for c in clips)} captions")
    space = None
    if "single" in plan.parts or "compound" in plan.parts:
        evaluator = load_evaluator(plan.evaluator)
        wanted = evaluator.config.text_encoder
        model_encoder = checkpoint.text_encoder
        text_encoder = model_encoder if model_encoder.id == wanted else make_text_encoder(wanted)
        space = EmbeddingSpace(evaluator, text_encoder)
    sampling = plan.protocol.sampling
    info = {
        "model": checkpoint.name, "model_hash": checkpoint.content_hash, "model_data": checkpoint.config.data_id,
        "model_step": checkpoint.config.step, "data": None if plan.data is None else _shown_path(plan.data),
        "data_id": None if plan.data is None else _data_id(Path(plan.data)),
        "evaluator": _shown_path(plan.evaluator), "test_clips": len(clips),
        "steps": sampling.steps, "sampler": sampling.sampler, "guidance": sampling.guidance,
        "past_guidance": sampling.past_guidance, "side_guidance": sampling.side_guidance, "bf16": sampling.bf16,
        "repeats": plan.protocol.repeats, "mm_runs": plan.protocol.mm_runs, "mm_texts": plan.protocol.mm_texts,
        "mm_repeats": plan.protocol.mm_repeats, "mm_pairs": plan.protocol.mm_pairs,
        "compound_repeats": plan.compound.repeats, "seam_window": plan.compound.window, "parts": list(plan.parts),
    }
    notes: list[str] = []
    if checkpoint.config.data_id == "untrained":
        notes.append("This checkpoint is untrained (freshly initialised weights): its numbers show the scale of "
                     "the metrics for noise-like motion, not a model's quality.")
    single = compound = cv = shipped = adherence = None
    if "single" in plan.parts:
        single = evaluate_single_segments(checkpoint, space, clips, plan.protocol, checkpoint.name, log=say)
    if "compound" in plan.parts:
        compound = evaluate_compound(checkpoint, space, load_pairs(plan.data, "test"), plan.compound, log=say)
    if "duration" in plan.parts:
        every = [clip for split in ("train", "val", "test") for clip in load_split(plan.data, split)]
        say(f"duration predictor: four-fold cross-validation over {len(every)} clips")
        cv = cross_validated_duration(every, checkpoint.text_encoder, seed=plan.protocol.seed)
        test_clips = load_split(plan.data, "test")
        shipped = shipped_duration_scores(checkpoint, test_clips) if test_clips else None
        if checkpoint.duration_predictor is None:
            notes.append("The checkpoint has no duration predictor of its own; only the cross-validation is reported.")
        elif not test_clips:
            notes.append("The test split has no clip of 40 frames or more to score the checkpoint's duration predictor on.")
    if "adherence" in plan.parts and plan.adherence_results is not None:
        from amd_core.evaluation.adherence import load_adherence_results

        adherence = load_adherence_results(plan.adherence_results, checkpoint.content_hash)
        say(f"adherence: read from {_shown_path(plan.adherence_results)}")
    elif "adherence" in plan.parts:
        import torch

        from amd_core.evaluation.adherence import evaluate_adherence, load_prompts
        from amd_core.generation.generator import Generator

        generator = Generator.from_checkpoint(checkpoint, steps=sampling.steps, guidance=sampling.guidance,
                                              past_guidance=sampling.past_guidance, sampler=sampling.sampler, eta=sampling.eta,
                                              guidance_mode=sampling.guidance_mode, seam=sampling.seam,
                                              smoothing=sampling.smoothing, side_guidance=sampling.side_guidance,
                                              dtype=torch.bfloat16 if sampling.bf16 else None)
        adherence = evaluate_adherence(generator, load_prompts(plan.adherence_prompts), plan.adherence, log=say)
    info["seconds"] = round(time.perf_counter() - started, 1)
    info["settings"] = {"protocol": asdict(plan.protocol), "compound": asdict(plan.compound),
                        "adherence": asdict(plan.adherence)}
    retrieval = evaluator_config.get("metadata", {}).get("test_retrieval")
    return EvaluationResults(info, single, compound, cv, shipped, retrieval, notes, adherence=adherence)
