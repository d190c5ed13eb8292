"""Captions, HumanML3D tokens, splits and windows: the language and bookkeeping of the builder."""

from __future__ import annotations

import numpy as np
import pytest

from amd_core.data.captions import (
    CAPTIONS_PER_CLIP,
    CONTENT_PHRASES,
    STYLE_PHRASES,
    candidate_captions,
    captions_for_clip,
    clip_seed,
)
from amd_core.data.pos_tags import is_known, token_string, words_of
from amd_core.data.splits import split_clips
from amd_core.data.windows import window_chain
from amd_core.errors import InvalidInputError

UNIVERSAL_POS = {"ADJ", "ADP", "ADV", "AUX", "CCONJ", "DET", "INTJ", "NOUN", "NUM", "PART", "PRON", "PROPN", "SCONJ", "VERB"}


def test_tokens_match_humanml3d_for_its_own_example():
    # The line HumanML3D's README shows for motion 000000's first caption.
    assert token_string("a man kicks something or someone with his left leg.") == (
        "a/DET man/NOUN kick/VERB something/PRON or/CCONJ someone/PRON with/ADP his/DET left/ADJ leg/NOUN"
    )


@pytest.mark.parametrize(
    "caption, expected",
    [
        ("someone waves goodbye with the right hand", "someone/PRON wave/VERB goodbye/NOUN with/ADP the/DET right/ADJ hand/NOUN"),
        ("a person gives a polite bow", "a/DET person/NOUN give/VERB a/DET polite/ADJ bow/NOUN"),
        ("the person walks to the left", "the/DET person/NOUN walk/VERB to/ADP the/DET left/NOUN"),
        ("a tired figure turns around and walks back", "a/DET tired/ADJ figure/NOUN turn/VERB around/ADV and/CCONJ walk/VERB back/ADV"),
        ("somebody lifts both arms up", "somebody/PRON lift/VERB both/DET arm/NOUN up/ADV"),
        ("a cross-legged dancer spins", "a/DET crosslegged/ADJ dancer/NOUN spin/VERB"),
    ],
)
def test_tagger_lemmatises_verbs_and_nouns_and_tags_context(caption, expected):
    assert token_string(caption) == expected


def test_every_content_has_five_phrasings_and_every_style_a_few():
    assert all(len(set(phrases)) >= 5 for phrases in CONTENT_PHRASES.values())
    for style, (adverbials, adjectives) in STYLE_PHRASES.items():
        assert len(set(adverbials)) >= 3 and len({a for a in adjectives if a}) >= 2, style


def test_every_generated_caption_is_tagged_from_the_lexicon():
    unknown = {
        word
        for content in CONTENT_PHRASES
        for style in STYLE_PHRASES
        for caption in candidate_captions(content, style)
        for word in words_of(caption)
        if not is_known(word)
    }
    assert not unknown, f"words the tagger would only guess: {sorted(unknown)}"


def test_clip_captions_are_distinct_reproducible_and_mix_templates():
    first = captions_for_clip("walk", "happy", clip_seed(0, "dataset-2_walk_happy_001"))
    again = captions_for_clip("walk", "happy", clip_seed(0, "dataset-2_walk_happy_001"))
    other_clip = captions_for_clip("walk", "happy", clip_seed(0, "dataset-2_walk_happy_002"))
    assert first == again and first != other_clip
    assert len(set(first)) == CAPTIONS_PER_CLIP
    assert any(c.split()[1] in STYLE_PHRASES["happy"][1] for c in first)  # "a cheerful person ..."
    pool = {c for seed in range(30) for c in captions_for_clip("walk", "happy", clip_seed(seed, "x"))}
    assert len(pool) > 60  # many phrasings reach the text encoder, not a label string


def test_captions_say_which_hand():
    for seed in range(10):
        for caption in captions_for_clip("wave-left-hand", "elderly", clip_seed(seed, "clip")):
            assert "left" in caption.split() and "right" not in caption.split()


def test_unknown_labels_are_refused_with_the_known_ones():
    with pytest.raises(InvalidInputError, match="content label 'moonwalk'.*walk"):
        candidate_captions("moonwalk", "normal")
    with pytest.raises(InvalidInputError, match="style label 'sleepy'"):
        candidate_captions("walk", "sleepy")


def _clips() -> list[tuple[str, str]]:
    return [(f"{content}_{k:03d}", content) for content, count in (("walk", 40), ("bow", 20), ("kick", 2)) for k in range(count)]


def test_splits_are_disjoint_complete_stratified_and_seeded():
    splits = split_clips(_clips(), seed=0)
    names = [name for split in splits.values() for name in split]
    assert sorted(names) == sorted(name for name, _ in _clips()) and len(names) == len(set(names))
    assert sum(n.startswith("walk") for n in splits["test"]) == 4 and sum(n.startswith("walk") for n in splits["val"]) == 2
    assert sum(n.startswith("bow") for n in splits["test"]) == 2 and sum(n.startswith("bow") for n in splits["val"]) == 1
    assert {n for n in names if n.startswith("kick")} <= set(splits["train"])  # too few to hold out
    assert split_clips(list(reversed(_clips())), seed=0) == splits
    assert split_clips(_clips(), seed=1) != splits


def test_bad_split_fractions_are_refused():
    with pytest.raises(InvalidInputError, match="summing to 1"):
        split_clips(_clips(), 0, {"train": 0.9, "val": 0.2, "test": 0.1})


@pytest.mark.parametrize("rows", [40, 79, 80, 150, 196, 197, 400, 1266])
def test_windows_are_back_to_back_within_the_duration_range(rows):
    for seed in range(5):
        chain = window_chain(rows, np.random.default_rng(seed))
        assert chain[0][0] == 0
        assert all(a_end == b_start for (_, a_end), (b_start, _) in zip(chain[:-1], chain[1:]))
        assert all(40 <= end - start <= 196 for start, end in chain)
        assert rows - chain[-1][1] < 40  # whatever is left could not be another window
        if rows >= 80:
            assert len(chain) >= 2  # a clip long enough for a pair always gives one


def test_too_short_a_clip_has_no_window():
    assert window_chain(39, np.random.default_rng(0)) == []
