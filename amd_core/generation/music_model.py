"""Which model dances: the shipped music model stands in when the chosen one takes no music.

    name, note = model_for_music("default")   # -> ("dance", "the model 'default' ... using 'dance'")

Only the checkpoint's config.json is read (no weights, no torch), so the choice is made
before seconds of loading, not after.
"""

from __future__ import annotations

from amd_core.errors import CheckpointError

SHIPPED_MUSIC_MODEL = "dance"


def takes_music(name_or_path: str) -> bool:
    """Whether the checkpoint was trained with music (its denoiser has a music input)."""
    from amd_core.checkpoint import CONFIG_FILE, CheckpointConfig, find_checkpoint

    config = CheckpointConfig.read(find_checkpoint(name_or_path) / CONFIG_FILE)
    return int(config.denoiser.get("music_dim", 0) or 0) > 0


def model_for_music(name_or_path: str | None) -> tuple[str, str | None]:
    """The model to dance with, and a note for the user when it is not the one asked for.

    None (no model chosen) and a model without music both give the shipped music model;
    a checkpoint that cannot be read is left for the loader to report.
    """
    chosen = name_or_path or "default"
    try:
        if takes_music(chosen):
            return chosen, None
    except CheckpointError:
        return chosen, None
    if not takes_music(SHIPPED_MUSIC_MODEL):
        raise CheckpointError(f"the shipped music model {SHIPPED_MUSIC_MODEL!r} takes no music: reinstall AMD Studio")
    return SHIPPED_MUSIC_MODEL, (f"the model {chosen!r} was trained without music; "
                                 f"dancing with the music model {SHIPPED_MUSIC_MODEL!r}")
