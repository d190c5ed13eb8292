"""Generation problems reach the user as clear messages and leave the document as it was."""

from __future__ import annotations

import numpy as np

from amd_core.errors import CheckpointError
from amd_core.timeline import SegmentState, Timeline
from amd_studio.ui.worker import GeneratorHolder, LoadedModel


def two_prompts() -> Timeline:
    timeline = Timeline()
    timeline.add("a person walks forward", frames=40)
    timeline.add("then bows politely", frames=40)
    return timeline


def test_a_checkpoint_that_does_not_load_is_reported(make_studio, qtbot):
    def broken():
        raise CheckpointError("amd_core/assets/models/default/model.safetensors: hash mismatch; reinstall the model")

    window = make_studio(two_prompts(), holder=GeneratorHolder(broken))
    window.actions_by_name["generate_all"].trigger()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=10_000)
    assert any("hash mismatch; reinstall the model" in error for error in window.errors)
    assert [s.status.state for s in window.editor.timeline.segments] == [SegmentState.EMPTY] * 2


class NaNModel:
    """The real generator whose denoiser was broken: its weights turned to NaN."""

    def __init__(self, loaded: LoadedModel):
        import copy

        import torch

        self.generator = copy.copy(loaded.generator)
        self.generator.model = copy.deepcopy(loaded.generator.model)
        with torch.no_grad():
            for parameter in self.generator.model.parameters():
                parameter.fill_(float("nan"))


def test_a_model_that_produces_nan_fails_its_segment_with_the_reason(make_studio, qtbot, loaded_model):
    broken = NaNModel(loaded_model)
    holder = GeneratorHolder(lambda: LoadedModel(broken.generator, "broken", "0" * 64, "broken (NaN weights)"))
    window = make_studio(two_prompts(), holder=holder)
    window.actions_by_name["generate_all"].trigger()
    qtbot.waitUntil(lambda: not window.generation.busy, timeout=60_000)
    first, second = window.editor.timeline.segments
    assert first.status.state is SegmentState.FAILED and "NaN" in first.status.reason
    assert "failed" in first.status.label()
    # the next segment had no condition to continue from: it is left as it was
    assert second.status.state is SegmentState.EMPTY and not second.takes
    assert window.errors and "Segment 1 failed" in window.errors[-1]
    assert not np.isnan(window.motion.joints).any()  # nothing broken reaches the viewport
