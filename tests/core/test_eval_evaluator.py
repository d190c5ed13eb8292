"""The evaluator's encoders, its loss and its files."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch

from amd_core.errors import CheckpointError, InvalidInputError
from amd_core.evaluation.evaluator_model import (
    Evaluator,
    EvaluatorConfig,
    info_nce,
    load_evaluator,
    save_evaluator,
)

SMALL = EvaluatorConfig(embedding_dim=64, hidden_dim=32, text_hidden_dim=64)


@pytest.fixture()
def evaluator(reference_clip) -> Evaluator:
    torch.manual_seed(0)
    return Evaluator(SMALL, reference_clip["mean"], reference_clip["std"]).eval()


def test_motion_embeddings_are_unit_vectors_that_ignore_padding(evaluator, reference_clip):
    clip = torch.from_numpy(reference_clip["features"]).float()          # 169 real rows
    short = clip[:77]
    alone_long = evaluator.embed_motion(clip[None], [clip.shape[0]])
    alone_short = evaluator.embed_motion(short[None], [77])
    padded = torch.zeros(2, clip.shape[0], 263)
    padded[0] = clip
    padded[1, :77] = short
    padded[1, 77:] = 1e3  # whatever lies in the padding must not matter
    together = evaluator.embed_motion(padded, [clip.shape[0], 77])
    np.testing.assert_allclose(together[0], alone_long[0], atol=1e-5)
    np.testing.assert_allclose(together[1], alone_short[0], atol=1e-5)
    np.testing.assert_allclose(np.linalg.norm(together, axis=1), 1.0, atol=1e-6)
    # A different motion lands elsewhere.
    assert np.linalg.norm(together[0] - together[1]) > 1e-3


def test_bad_inputs_are_refused_with_the_expected_shape(evaluator):
    with pytest.raises(InvalidInputError, match=r"\(B, F, 263\)"):
        evaluator.encode_motion(torch.zeros(2, 50, 262), torch.tensor([50, 50]))
    with pytest.raises(InvalidInputError, match="lengths"):
        evaluator.encode_motion(torch.zeros(2, 50, 263), torch.tensor([50, 51]))
    with pytest.raises(InvalidInputError, match="384-d minilm"):
        evaluator.encode_text(torch.zeros(3, 512))
    with pytest.raises(InvalidInputError, match="positive"):
        Evaluator(SMALL, np.zeros(263), np.zeros(263))


def test_info_nce_prefers_matching_pairs_and_ignores_masked_negatives():
    torch.manual_seed(1)
    text = torch.nn.functional.normalize(torch.randn(8, 16), dim=-1)
    scale = torch.tensor(np.log(10.0))
    matched = info_nce(text, text, scale)
    shuffled = info_nce(text, text.roll(1, 0), scale)
    assert float(matched) < float(shuffled)
    # Two copies of one text in a batch are no negatives of each other once marked as the same.
    doubled = torch.cat([text[:4], text[:4]])
    same = torch.eye(8, dtype=torch.bool) | torch.eye(8, dtype=torch.bool).roll(4, 1)
    assert float(info_nce(doubled, doubled, scale, same)) < float(info_nce(doubled, doubled, scale))


def test_saved_evaluator_loads_with_identical_outputs(tmp_path, evaluator, reference_clip):
    folder = save_evaluator(evaluator, tmp_path / "evaluator", {"test_retrieval": {"top3": 0.5}})
    config = json.loads((folder / "config.json").read_text())
    assert config["format"] == "amd-evaluator" and config["metadata"]["test_retrieval"]["top3"] == 0.5
    loaded = load_evaluator(folder)
    clip = torch.from_numpy(reference_clip["features"][:120]).float()[None]
    np.testing.assert_array_equal(loaded.embed_motion(clip, [120]), evaluator.embed_motion(clip, [120]))
    sentences = torch.randn(5, 384)
    np.testing.assert_array_equal(loaded.embed_text(sentences), evaluator.embed_text(sentences))


def test_damaged_or_missing_evaluator_files_are_named(tmp_path, evaluator):
    with pytest.raises(CheckpointError, match="config.json is missing"):
        load_evaluator(tmp_path / "nowhere")
    folder = save_evaluator(evaluator, tmp_path / "evaluator")
    weights = folder / "model.safetensors"
    data = bytearray(weights.read_bytes())
    data[-1] ^= 0xFF
    weights.write_bytes(bytes(data))
    with pytest.raises(CheckpointError, match="sha256"):
        load_evaluator(folder)
    (folder / "config.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_evaluator(folder)
