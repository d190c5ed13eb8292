"""The sampling settings a person chooses for a project or one segment: steps, guidance, sampler,
how far the prompt is snapped toward the training captions and how hard a prompt that names a
side is guided away from its mirror.

    project = SamplingChoice(steps=20)                 # the rest: what the model's checkpoint says
    segment = SamplingChoice(guidance=4.0)             # a per-segment override of one setting
    segment.over(project)                              # SamplingChoice(steps=20, guidance=4.0)

A setting left at None is inherited: a segment's from its project, a project's from the loaded
checkpoint's stored diffusion settings (`Generator.from_checkpoint`). Torch-free, so the
timeline document and project files can hold it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from amd_core.errors import InvalidInputError

# The samplers of amd_core.diffusion.sampler.SAMPLERS, named for a person.
SAMPLER_LABELS = {
    "ddim": "DDIM",
    "amd": "AMD (denoise and re-diffuse, the paper's)",
}
MAX_STEPS = 1000  # the diffusion schedule's timesteps: more steps than that do not exist
MAX_GUIDANCE = 20.0  # far past any useful weight (the paper uses 2.5); beyond it motion explodes
MAX_SIDE_GUIDANCE = 4.0  # gamma of the guidance away from the mirror; 1 was measured best
FIELDS = ("steps", "guidance", "sampler", "prompt_snap", "side_guidance")
# Named here, torch-free, so `amd generate` lists them without importing torch: what guidance
# drops for its unconditional branch (amd_core.diffusion.guidance), and AMD itself or one of
# the paper's compound baselines (amd_core.generation.baselines).
GUIDANCE_MODES = ("paper", "keep_past")
GENERATION_MODES = ("amd", "joint", "interpolation", "fill")


def check_steps(steps) -> int:
    if isinstance(steps, bool) or not isinstance(steps, int) or not 1 <= steps <= MAX_STEPS:
        raise InvalidInputError(f"sampling steps must be a whole number in 1..{MAX_STEPS}, got {steps!r}")
    return steps


def check_guidance(guidance) -> float:
    if isinstance(guidance, bool) or not isinstance(guidance, (int, float)) or not math.isfinite(guidance) \
            or not 0.0 <= guidance <= MAX_GUIDANCE:
        raise InvalidInputError(
            f"the guidance weight must be a number in 0..{MAX_GUIDANCE:g} (the paper uses 2.5), got {guidance!r}")
    return float(guidance)


def guidance_weight(guidance: float, past_guidance: float | None, has_past: bool) -> float:
    """The weight a segment samples with: `past_guidance` where it continues a past and one is set."""
    return past_guidance if has_past and past_guidance is not None else guidance


def stored_for(asked, stored) -> dict:
    """Stored sampling settings (a mapping) as the defaults of `asked` ones: a guidance asked for
    without a past_guidance is every segment's weight, so the stored past_guidance is dropped."""
    if asked.get("guidance") is not None and asked.get("past_guidance") is None:
        return {key: value for key, value in stored.items() if key != "past_guidance"}
    return dict(stored)


def check_prompt_snap(strength) -> float:
    if isinstance(strength, bool) or not isinstance(strength, (int, float)) or not 0.0 <= strength <= 1.0:
        raise InvalidInputError(
            f"the prompt snap must be a share in 0..1 (0 = the prompt as written, 1 = its nearest training "
            f"captions), got {strength!r}")
    return float(strength)


def check_side_guidance(weight) -> float:
    if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not math.isfinite(weight) \
            or not 0.0 <= weight <= MAX_SIDE_GUIDANCE:
        raise InvalidInputError(
            f"the side guidance (how hard a prompt naming left or right is steered away from the other side) "
            f"must be a number in 0..{MAX_SIDE_GUIDANCE:g} (0 = off), got {weight!r}")
    return float(weight)


def check_sampler(sampler) -> str:
    if sampler not in SAMPLER_LABELS:
        raise InvalidInputError(f"unknown sampler {sampler!r}; choose one of {', '.join(SAMPLER_LABELS)}")
    return sampler


@dataclass(frozen=True)
class SamplingChoice:
    """Steps, guidance weight, sampler, prompt snap and side guidance; None inherits (see the module docstring)."""

    steps: int | None = None
    guidance: float | None = None
    sampler: str | None = None
    prompt_snap: float | None = None  # amd_core.text.prompt_snap: 0 = the prompt as written
    side_guidance: float | None = None  # amd_core.diffusion.guidance: 0 = off

    def __post_init__(self) -> None:
        if self.steps is not None:
            check_steps(self.steps)
        if self.guidance is not None:
            object.__setattr__(self, "guidance", check_guidance(self.guidance))
        if self.sampler is not None:
            check_sampler(self.sampler)
        if self.prompt_snap is not None:
            object.__setattr__(self, "prompt_snap", check_prompt_snap(self.prompt_snap))
        if self.side_guidance is not None:
            object.__setattr__(self, "side_guidance", check_side_guidance(self.side_guidance))

    @property
    def empty(self) -> bool:
        """Nothing chosen: everything is inherited."""
        return all(getattr(self, name) is None for name in FIELDS)

    def over(self, base: "SamplingChoice") -> "SamplingChoice":
        """These settings where chosen, `base`'s elsewhere."""
        return SamplingChoice(**{name: getattr(base, name) if getattr(self, name) is None else getattr(self, name)
                                 for name in FIELDS})

    def replace(self, **changes) -> "SamplingChoice":
        return dataclasses.replace(self, **changes)

    def to_json(self) -> dict:
        return {name: getattr(self, name) for name in FIELDS if getattr(self, name) is not None}

    def describe(self) -> str:
        """A short line for a badge or a tooltip: '20 steps · guidance 4 · DDIM' (chosen settings only)."""
        parts = []
        if self.steps is not None:
            parts.append(f"{self.steps} steps")
        if self.guidance is not None:
            parts.append(f"guidance {self.guidance:g}")
        if self.sampler is not None:
            parts.append(SAMPLER_LABELS[self.sampler].split(" (")[0])
        if self.prompt_snap is not None:
            parts.append(f"snap {self.prompt_snap:.0%}")
        if self.side_guidance is not None:
            parts.append(f"side guidance {self.side_guidance:g}")
        return " · ".join(parts)
