"""What a generated take reads as, in words: the kinematic probe's class and its measurements.

A choreographer sees at a glance whether the block did what it says ("waves the right hand"
read as "holds the right hand up": regenerate or snap it) without playing it. The probe is
the benchmark's (`amd_core.evaluation.probe`, >= 90% right on held-out real clips); it knows
the actions of the training data and calls anything else "other".
"""

from __future__ import annotations

from amd_core.evaluation.probe import OTHER, ProbeResult, probe_features

ACTION_WORDS = {
    "walk": "walks forward",
    "run": "runs forward",
    "walk_backward": "walks backward",
    "walk_left": "walks bearing left",
    "walk_right": "walks bearing right",
    "turn_left": "turns left",
    "turn_right": "turns right",
    "bow": "bows",
    "raise_left_hand": "holds the left hand up",
    "raise_right_hand": "holds the right hand up",
    "raise_both_hands": "holds both hands up",
    "wave_left_hand": "waves the left hand",
    "wave_right_hand": "waves the right hand",
    "wave_both_hands": "waves both hands",
    OTHER: "none of the actions it knows (stands, or something else)",
}


def describe_reading(result: ProbeResult) -> str:
    """'waves the right hand (6 swings)', 'walks forward (1.2 m/s)': the class and the number that decided it."""
    m = result.measurements
    words = ACTION_WORDS.get(result.label, result.label)
    if result.label.startswith(("walk", "run")):
        return f"{words} ({m.path_speed:.1f} m/s)"
    if result.label.startswith("turn"):
        return f"{words} ({abs(m.heading_change):.0f}°)"
    if result.label.startswith("wave"):
        swings = {"wave_left_hand": m.left_swings, "wave_right_hand": m.right_swings}.get(
            result.label, min(m.left_swings, m.right_swings))
        return f"{words} ({swings} swings)"
    if result.label == "bow":
        return f"{words} (head down {100 * m.head_drop:.0f} cm)"
    return words


def read_take(features) -> str:
    """The words for a take given as HumanML3D features (F, 263)."""
    return describe_reading(probe_features(features))
