"""The adherence benchmark: its prompt set, its timeline, the takes measure, and a run with the shipped model."""

from __future__ import annotations

import importlib.util
import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from amd_core.data.captions import CONTENT_PHRASES, STYLE_PHRASES, candidate_captions
from amd_core.data.mirror import mirror_caption
from amd_core.evaluation.adherence import (
    covered_transitions,
    load_prompts,
    required_transitions,
    AdherenceResult,
    AdherenceSettings,
    Judgement,
    adherence_tables,
    take_distance_cm,
    takes_by_class,
    timeline_order,
)
from amd_core.errors import InvalidInputError
from amd_core.evaluation.probe import CLASSES, kind_of

REPO = Path(__file__).resolve().parents[2]


def _bench():
    spec = importlib.util.spec_from_file_location("bench_adherence", REPO / "benchmarks" / "bench_adherence.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_prompt_set_covers_every_class_with_several_prompts():
    prompts = load_prompts()
    assert set(prompts) == set(CLASSES)
    everything = [p for texts in prompts.values() for p in texts]
    assert len(everything) >= 40 and len(set(everything)) == len(everything)
    assert min(len(texts) for texts in prompts.values()) >= 3


TUNING_PROMPTS = Path(__file__).resolve().parents[2] / "benchmarks" / "tuning_prompts.json"


@pytest.mark.parametrize("prompts_file", [None, TUNING_PROMPTS], ids=["benchmark", "tuning"])
def test_no_prompt_is_a_caption_the_dataset_builder_makes(prompts_file):
    captions = set()
    for content in CONTENT_PHRASES:
        for style in STYLE_PHRASES:
            for caption in candidate_captions(content, style):
                captions.add(caption)
                captions.add(mirror_caption(caption))   # the mirrored clips' captions
    phrases = {p for texts in CONTENT_PHRASES.values() for p in texts}
    for texts in (load_prompts() if prompts_file is None else load_prompts(prompts_file)).values():
        for prompt in texts:
            assert prompt not in captions, prompt
            # Nor a content phrasing behind some other subject ("the woman walks forward").
            assert prompt.split(" ", 2)[-1] not in phrases and prompt.split(" ", 1)[-1] not in phrases, prompt


def test_settings_are_tuned_on_prompts_the_benchmark_does_not_hold():
    tuning, benchmark = load_prompts(TUNING_PROMPTS), load_prompts()
    assert set(tuning) == set(CLASSES)
    assert not {p for texts in tuning.values() for p in texts} & {p for texts in benchmark.values() for p in texts}


def test_the_timeline_puts_every_class_after_every_other_kind():
    classes = list(load_prompts())
    order = timeline_order(classes, 40)
    assert len(order) == 40 and set(order) == set(CLASSES)
    assert all(a != b for a, b in zip(order, order[1:]))
    required = required_transitions(classes)
    assert len(required) == 28     # 14 classes, 3 kinds: each class after the 2 kinds not its own
    assert covered_transitions(order) >= required
    assert ("bow", "wave_left_hand") in required and ("hand", "wave_left_hand") not in required
    assert timeline_order(classes, 40) == order    # seeded: the same every time
    assert Counter(order)["bow"] >= 13             # bow must come before each of the 13 others


def test_takes_distance_ignores_where_the_pelvis_is():
    rng = np.random.default_rng(0)
    motion = rng.normal(size=(30, 22, 3))
    moved = motion + np.array([2.0, 0.0, -1.0])
    assert take_distance_cm(motion, moved) == pytest.approx(0.0, abs=1e-9)
    lifted = motion.copy()
    lifted[:, 21, 1] += 0.22     # the right wrist 22 cm higher in every frame
    assert take_distance_cm(motion, lifted) == pytest.approx(100 * 0.22 / 22)


def test_takes_are_told_apart_by_class_so_a_copied_gesture_is_not_hidden_by_varied_walks():
    settings = AdherenceSettings(seeds=3, timeline_segments=2)
    alone = [Judgement(prompt, label, label, seed, None)
             for prompt, label in (("a stroll", "walk"), ("a hello", "wave_right_hand")) for seed in range(3)]
    timeline = [Judgement("a stroll", "walk", "walk", 0, None), Judgement("a hello", "wave_right_hand", "walk", 1, None)]
    regenerated = [Judgement("a stroll", "walk", "walk", 7, None), Judgement("a hello", "wave_right_hand", "other", 7, None)]
    result = AdherenceResult(settings, alone, timeline, takes_alone_cm=[12.0, 14.0, 13.0, 2.0, 1.0, 3.0],
                             takes_timeline_cm=[11.0, 4.0], regenerated=regenerated, takes_regenerated_cm=[15.0, 9.0])
    takes = takes_by_class(result)
    assert takes["walk"] == pytest.approx((13.0, 15.0, 11.0))
    assert takes["wave_right_hand"] == pytest.approx((2.0, 9.0, 4.0))
    row = next(line for line in adherence_tables(result).splitlines() if line.startswith("| wave_right_hand |"))
    # a regenerated take that stopped waving counts against it, beside its distance
    assert row.endswith("| 0/1 (0%) | 2.0 / 9.0 / 4.0 |")


def test_the_benchmark_runs_end_to_end_with_the_shipped_model(tmp_path, capsys, one_torch_thread):
    out = tmp_path / "adherence.json"
    code = _bench().main(["--steps", "2", "--seeds", "1", "--segments", "6", "--quiet", "--json", str(out),
                          "--option", "seam=inertialize"])
    assert code == 0
    text = capsys.readouterr().out
    assert "| action class | alone |" in text and "| wave_both_hands |" in text
    assert "hand side (left / right / both)" in text and "wave vs raise" in text and "takes:" in text
    saved = json.loads(out.read_text())
    assert len(saved["alone"]) == sum(len(v) for v in load_prompts().values())
    assert len(saved["timeline"]) == 6 and len(saved["takes_timeline_cm"]) == 6
    assert len(saved["regenerated"]) == len(saved["alone"]) and len(saved["regenerated_timeline"]) == 6
    assert "takes: Regenerate" in text
    assert saved["info"]["steps"] == 2
    _saved_results_reach_a_report_only_for_their_own_model(out, saved, text)
    with pytest.raises(SystemExit, match="NAME=VALUE"):
        _bench().generator_options(["no_such_option=1"])


def test_amd_eval_runs_the_adherence_part_into_its_report_without_a_dataset(tmp_path, capsys, one_torch_thread):
    from amd_core.cli import main as amd

    prompts = tmp_path / "prompts.json"
    prompts.write_text(json.dumps({"classes": {"walk": ["a man strolls forward at an easy pace"],
                                               "bow": ["a woman gives a courteous bow"],
                                               "wave_right_hand": ["a person waves hello using the right hand"]}}))
    code = amd(["eval", "--only", "adherence", "--steps", "2", "--adherence-seeds", "2", "--adherence-segments", "7",
                "--adherence-timelines", "2", "--adherence-prompts", str(prompts), "--report", str(tmp_path / "report")])
    assert code == 0
    assert "| wave_right_hand |" in capsys.readouterr().out
    text = (tmp_path / "report" / "README.md").read_text()
    assert "## Prompt adherence" in text and "| action class | alone |" in text and "takes:" in text
    saved = json.loads((tmp_path / "report" / "results.json").read_text())
    assert len(saved["adherence"]["alone"]) == 6 and len(saved["adherence"]["timeline"]) == 14
    # two timelines, so each class is judged more than once or twice: each seeded apart
    assert sorted(j["seed"] for j in saved["adherence"]["timeline"]) == list(range(14))
    assert "2 timelines of 7 segments" in text
    assert saved["adherence"]["transitions_covered"] == saved["adherence"]["transitions_required"] == 6


def _saved_results_reach_a_report_only_for_their_own_model(out, saved, printed):
    """`amd eval --adherence-results` reads the benchmark's file back as it was, and refuses one
    of another model or of settings other than the checkpoint's."""
    from amd_core.checkpoint import load_checkpoint
    from amd_core.evaluation.adherence import load_adherence_results

    own_hash = load_checkpoint("default", load_text_encoder=False).content_hash
    assert saved["info"]["model_hash"] == own_hash
    with pytest.raises(InvalidInputError, match="settings other than the checkpoint's.*steps"):
        load_adherence_results(out, own_hash)  # it was made with --steps 2
    saved["info"]["overrides"] = {}
    out.write_text(json.dumps(saved))
    result = load_adherence_results(out, own_hash)
    assert adherence_tables(result) in printed  # the same tables, read back
    with pytest.raises(InvalidInputError, match="another model"):
        load_adherence_results(out, "0" * 64)
    out.write_text("{not json")
    with pytest.raises(InvalidInputError, match="bench_adherence.py --json"):
        load_adherence_results(out, own_hash)
