"""A small rule-based part-of-speech tagger for motion captions, in HumanML3D's token format.

HumanML3D stores each caption with its tokens as ``word/POS`` pairs, made by spaCy: the text
lower-cased, hyphens removed, non-alphabetic tokens dropped, nouns and verbs lemmatised
(except "left", which spaCy would turn into "leave"), Universal POS tags. Evaluators trained
on HumanML3D (T2M's word vectoriser) read exactly these tokens. Captions written by the
dataset builder use a closed vocabulary, so a lexicon plus morphology rules and two context
rules tag them the way spaCy does, without a language model:

- closed-class words (determiners, pronouns, prepositions, conjunctions, auxiliaries) come
  from fixed tables;
- open-class words come from base-form tables (verbs, nouns, adjectives, adverbs); an
  inflected form ("strolls", "waving", "raised", "hands") is reduced to its base by suffix
  rules and checked against the tables;
- a word that can be a noun or a verb ("wave", "bow", "walk") is a NOUN after a determiner,
  a possessive, an adjective or, uninflected, after a noun ("a goodbye wave"), else a VERB;
  "left"/"right" are ADJ before a noun, ADV after a verb ("turns left"), else NOUN;
- an unknown word falls back on its suffix (-ly ADV; -ing and -ed ADJ before a noun phrase's
  head, else VERB; else NOUN).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

DETERMINERS = frozenset({"a", "an", "the", "this", "that", "these", "those", "each", "every", "another", "some", "both", "all"})
POSSESSIVES = frozenset({"his", "her", "their", "its", "my", "your", "our"})
PRONOUNS = frozenset(
    {"he", "she", "they", "it", "him", "them", "someone", "somebody", "something", "anyone",
     "one", "himself", "herself", "themselves", "itself", "nobody", "everyone"}
) | POSSESSIVES
ADPOSITIONS = frozenset(
    {"with", "in", "on", "at", "to", "toward", "towards", "from", "into", "onto", "over", "under",
     "of", "for", "like", "by", "about", "across", "along", "around", "through", "behind",
     "above", "below", "before", "after", "without", "near", "off", "up", "down", "out",
     "as", "than", "upon", "against", "between"}
)
COORDINATORS = frozenset({"and", "or", "but", "then"})
SUBORDINATORS = frozenset({"if", "because", "though", "although", "whether", "while"})
AUXILIARIES = frozenset({"is", "are", "was", "were", "be", "been", "being", "does", "do", "did", "has", "have", "had", "can", "could", "will", "would"})
PARTICLES = frozenset({"not", "s"})
NUMERALS = frozenset({"one", "two", "three", "four", "five", "six", "seven", "eight", "nine", "ten", "ninety", "twice"})

VERBS = frozenset(
    {"walk", "stroll", "stride", "step", "march", "wander", "pace", "amble", "trudge", "strut",
     "saunter", "shuffle", "plod", "stomp", "stamp", "tiptoe", "skip", "hop", "bounce", "run", "jog",
     "sprint", "dash", "race", "rush", "hurry", "bolt", "move", "go", "head", "travel", "turn",
     "veer", "curve", "change", "back", "retreat", "reverse", "bow", "bend", "lean", "nod", "greet",
     "wave", "say", "bid", "gesture", "signal", "point", "show", "guide", "direct", "lead",
     "invite", "indicate", "usher", "respond", "answer", "reply", "acknowledge", "raise",
     "lift", "put", "hold", "reach", "stretch", "call", "shout", "yell", "beckon", "summon",
     "cup", "punch", "strike", "hit", "jab", "throw", "box", "swing", "kick", "slash", "cut",
     "chop", "slice", "sweep", "dance", "spin", "twirl", "sway", "groove", "perform", "keep",
     "make", "take", "give", "look", "seem", "appear", "stand", "straighten", "lower", "drop",
     "come", "get", "sign", "flap", "shake", "wiggle", "swish", "lunge", "fight", "attack", "rock",
     "brandish", "wield", "carry", "drag", "lumber", "stumble", "swagger", "glide", "prance",
     "sashay", "bob", "thrust", "flail", "pump", "stand", "pull", "push", "face", "circle",
     "rotate", "pivot", "sidestep", "fold", "tilt", "drift", "flourish", "clap", "jump", "leap",
     "press", "end", "start", "begin", "finish", "try", "want", "feel", "pause", "return",
     "bring", "let", "send", "catch", "open", "close", "sing", "act", "play", "bend", "cheer",
     "bear", "break", "burst", "use", "crawl", "creep", "dive", "flip", "land", "lurch", "lie", "rise",
     "roll", "shamble", "sit", "sneak", "stagger", "tumble", "cartwheel", "do", "trot", "somersault",
     "crouch"}
)
NOUNS = frozenset(
    {"person", "man", "woman", "figure", "character", "middle", "dancer", "actor", "performer", "fighter",
     "body", "hand", "hands", "arm", "arms", "leg", "legs", "foot", "feet", "head", "waist",
     "knee", "knees", "shoulder", "shoulders", "chest", "back", "hip", "hips", "step", "steps",
     "stride", "strides", "pace", "walk", "run", "jog", "sprint", "dash", "bow", "wave",
     "nod", "gesture", "greeting", "goodbye", "farewell", "direction", "way", "path", "side",
     "left", "right", "front", "circle", "turn", "corner", "punch", "punches",
     "kick", "kicks", "slash", "blade", "sword", "weapon", "dance", "routine", "rhythm", "beat",
     "music", "move", "moves", "mood", "manner", "way", "style", "air", "attitude", "posture",
     "energy", "spring", "bounce", "swagger", "grace", "confidence", "pride", "joy", "anger",
     "sadness", "fatigue", "child", "kid", "giant", "thug", "punk", "delinquent", "elder",
     "musical", "stage", "show", "someone", "somebody", "friend", "crowd", "distance",
     "attention", "air", "hello", "hi", "bye", "response", "call", "answer", "question",
     "sign", "signal", "swing", "strike", "jab", "combination", "combo", "fist", "fists",
     "heel", "toe", "toes", "ground", "floor", "spot", "place", "time", "bit", "lot",
     "effort", "weight", "limb", "limbs", "flourish", "head", "greeting", "sequence",
     "performance", "chin", "face", "gait", "shuffle", "trot", "stamp", "stomp", "lumber",
     "sway", "hip", "elbow", "wrist", "torso", "bob", "twirl", "spin", "swish",
     "youth", "age", "man", "lady", "guy", "strength", "power", "force", "tiredness",
     "exhaustion", "femininity", "masculinity", "pep", "zest", "vigor", "vigour", "flair",
     "cheer", "cheerfulness", "happiness", "sorrow", "fury", "rage", "dignity", "hesitation",
     "doubt", "timidity", "shyness", "drama", "theatre", "theater", "showman", "heaviness",
     "tough", "street", "world", "sky", "air", "overhead", "angle", "diagonal", "curve",
     "arc", "degree", "degrees", "half", "quarter", "slump", "droop", "stoop", "hunch", "line",
     "movement", "speed", "stiffness", "backflip", "cartwheel", "flip", "roll", "somersault",
     "stomach", "zombie", "fours", "tiptoe", "dive", "landing"}
)
ADJECTIVES = frozenset(
    {"left", "right", "forward", "backward", "straight", "happy", "cheerful", "joyful", "glad",
     "merry", "sad", "gloomy", "sorrowful", "unhappy", "dejected", "downcast", "angry", "furious",
     "mad", "irritated", "cross", "proud", "confident", "haughty", "dignified", "timid", "shy",
     "unsure", "hesitant", "insecure", "nervous", "masculine", "manly", "feminine", "graceful",
     "elegant", "dainty", "childish", "childlike", "playful", "youthful", "young", "old",
     "elderly", "aged", "frail", "tired", "weary", "exhausted", "worn", "sleepy", "drained",
     "active", "energetic", "lively", "vigorous", "spirited", "dynamic", "musical", "theatrical",
     "dramatic", "showy", "giant", "huge", "heavy", "massive", "big", "large", "enormous",
     "hulking", "lumbering", "tough", "cocky", "brash", "rough", "swaggering", "menacing",
     "normal", "ordinary", "neutral", "plain", "relaxed", "natural", "casual", "calm", "steady",
     "quick", "fast", "slow", "brisk", "light", "small", "deep", "polite", "respectful",
     "friendly", "warm", "short", "long", "full", "wide", "broad", "high", "low", "open",
     "sharp", "strong", "powerful", "fierce", "aggressive", "bold", "sudden", "swift", "rapid",
     "gentle", "soft", "loud", "clear", "both", "single", "quiet", "little", "firm", "stiff",
     "loose", "bouncy", "springy", "sluggish", "droopy", "slumped", "hunched", "upright",
     "tall", "brave", "sweeping", "flowing", "rhythmic", "elaborate", "complex", "simple",
     "several", "few", "many", "other", "same", "whole", "entire", "own", "sideways", "upward",
     "overhead", "diagonal", "eager", "keen", "enthusiastic", "excited", "jaunty", "gruff",
     "sullen", "mournful", "glum", "upbeat", "peppy", "breezy", "dragging", "shuffling",
     "prancing", "graceful", "macho", "burly", "stern", "grand", "lofty", "arrogant",
     "meek", "wary", "awkward", "clumsy", "bubbly", "giddy", "stately", "heavyweight",
     "sprightly", "nimble", "limp", "lethargic", "unsteady", "shaky", "rigid", "punchy",
     "snappy", "showman", "goodbye", "farewell", "round", "circular", "wavy", "zigzag", "upper", "easy"}
)
ADVERBS = frozenset(
    {"forward", "forwards", "backward", "backwards", "back", "ahead", "away", "around", "again",
     "sideways", "together", "steadily", "fro", "forth", "then", "now", "very", "quite", "rather", "too", "so", "just",
     "still", "slightly", "briefly", "repeatedly", "twice", "once", "high", "low", "overhead",
     "upward", "upwards", "downward", "downwards", "aside", "along", "about", "off", "out",
     "up", "down", "here", "there", "straight", "far", "fast", "hard", "well", "much",
     "little", "more", "less", "almost", "nearly", "over", "round", "alone", "apart", "how",
     "left", "right", "home", "onward", "onwards", "closer", "where", "angrily", "calmly",
     "diagonally", "energetically", "gracefully", "happily", "hesitantly", "playfully", "proudly",
     "sadly", "slowly", "theatrically", "timidly", "tiredly", "vigorously", "wearily", "quickly",
     "gently", "softly", "loudly", "politely", "deeply", "lightly", "heavily", "briskly", "quietly",
     "stealthily"}
)

# Irregular inflections of the verbs and nouns above: form -> lemma.
IRREGULAR_VERBS = {
    "ran": "run", "running": "run", "went": "go", "goes": "go", "going": "go", "took": "take",
    "taken": "take", "gave": "give", "given": "give", "held": "hold", "holding": "hold",
    "swung": "swing", "struck": "strike", "hit": "hit", "cut": "cut", "put": "put",
    "made": "make", "says": "say", "said": "say", "bids": "bid", "shows": "show",
    "stood": "stand", "came": "come", "comes": "come", "got": "get", "threw": "throw",
    "thrown": "throw", "leant": "lean", "bent": "bend", "led": "lead", "kept": "keep",
    "strode": "stride", "spun": "spin", "swept": "sweep", "lets": "let", "sent": "send",
    "brought": "bring", "caught": "catch", "sang": "sing", "felt": "feel", "began": "begin",
    "begun": "begin", "steps": "step", "stepping": "step", "stepped": "step",
    "shuffles": "shuffle", "skipping": "skip", "skipped": "skip", "hopping": "hop",
    "hopped": "hop", "jogging": "jog", "jogged": "jog", "strutting": "strut",
    "strutted": "strut", "plodding": "plod", "plodded": "plod", "stomping": "stomp",
    "bobbing": "bob", "bobbed": "bob", "flapping": "flap", "flapped": "flap",
    "swinging": "swing", "getting": "get", "cutting": "cut", "hitting": "hit",
    "chopping": "chop", "chopped": "chop", "clapping": "clap", "clapped": "clap",
    "cupping": "cup", "cupped": "cup", "dropping": "drop", "dropped": "drop",
    "tiptoes": "tiptoe", "tiptoeing": "tiptoe", "letting": "let", "lying": "lie",
    "lay": "lie", "does": "do", "did": "do", "done": "do", "doing": "do", "rose": "rise", "risen": "rise",
    "sat": "sit", "sitting": "sit", "dove": "dive", "crept": "creep", "rolling": "roll",
}
IRREGULAR_NOUNS = {"feet": "foot", "men": "man", "women": "woman", "children": "child", "people": "person", "teeth": "tooth"}

# Words HumanML3D's spaCy pipeline leaves unlemmatised although it tags them NOUN or VERB.
KEEP_AS_WRITTEN = frozenset({"left"})

_WORD = re.compile(r"[a-z]+")


@dataclass(frozen=True)
class Token:
    """One tagged word: the form stored in HumanML3D token lists and its Universal POS tag."""

    word: str
    pos: str

    def __str__(self) -> str:
        return f"{self.word}/{self.pos}"


def _verb_base(word: str) -> str | None:
    """The base form of an inflected verb in the lexicon, or None."""
    if word in IRREGULAR_VERBS:
        return IRREGULAR_VERBS[word]
    if word in VERBS:
        return word
    candidates: list[str] = []
    if word.endswith("ies"):
        candidates.append(word[:-3] + "y")
    if word.endswith("es"):
        candidates.append(word[:-2])
    if word.endswith("s"):
        candidates.append(word[:-1])
    if word.endswith("ing"):
        stem = word[:-3]
        candidates += [stem, stem + "e"]
        if len(stem) > 2 and stem[-1] == stem[-2]:
            candidates.append(stem[:-1])
    if word.endswith("ed"):
        stem = word[:-2]
        candidates += [stem, stem + "e", word[:-1]]
        if word.endswith("ied"):
            candidates.append(word[:-3] + "y")
        if len(stem) > 2 and stem[-1] == stem[-2]:
            candidates.append(stem[:-1])
    for candidate in candidates:
        if candidate in VERBS:
            return candidate
    return None


def _noun_base(word: str) -> str | None:
    """The singular of a noun in the lexicon, or None."""
    if word in IRREGULAR_NOUNS:
        return IRREGULAR_NOUNS[word]
    if word in NOUNS:
        return word[:-1] if word.endswith("s") and word[:-1] in NOUNS else word
    for candidate in (word[:-3] + "y" if word.endswith("ies") else None, word[:-2] if word.endswith("es") else None, word[:-1] if word.endswith("s") else None):
        if candidate and candidate in NOUNS:
            return candidate
    return None


def words_of(caption: str) -> list[str]:
    """The words HumanML3D keeps of a caption: lower case, hyphens joined, only letters."""
    return _WORD.findall(caption.lower().replace("-", ""))


def _tag_word(word: str, previous: str | None, following: str | None) -> Token:
    """Tag one word from the previous word's tag and the next word."""
    nominal_context = previous in ("DET", "ADJ", "POSS", "NUM")
    after_adposition = previous == "ADP"
    if word in ("left", "right"):
        if following is not None and _noun_base(following) is not None:
            return Token(word, "ADJ")
        return Token(word, "ADV" if previous in ("VERB", "ADV") else "NOUN")
    if word in NUMERALS and following is not None and _noun_base(following) is not None:
        return Token(word, "NUM")
    if word in POSSESSIVES:
        return Token(word, "DET")  # spaCy 2, which made HumanML3D's tokens, tags "his" DET
    main_verb = word in AUXILIARIES and following in DETERMINERS  # "does a cartwheel"
    for table, pos in (
        (DETERMINERS, "DET"), (PRONOUNS, "PRON"), (frozenset() if main_verb else AUXILIARIES, "AUX"), (COORDINATORS, "CCONJ"),
        (SUBORDINATORS, "SCONJ"), (PARTICLES, "PART"),
    ):
        if word in table:
            return Token(word, "ADV" if word == "then" else pos)
    if word == "to" and following is not None and _verb_base(following) is not None and _noun_base(following) is None:
        return Token(word, "PART")
    if word in ADPOSITIONS:
        ends_phrase = following is None or following in COORDINATORS or following in ADVERBS
        return Token(word, "ADV" if ends_phrase and word in ADVERBS else "ADP")
    if word in NUMERALS:
        return Token(word, "NUM")

    verb = _verb_base(word)
    noun = _noun_base(word)
    # A bare form after a noun cannot be a singular subject's verb ("a goodbye wave"): a compound noun.
    uninflected_after_noun = previous == "NOUN" and verb == word
    if nominal_context or uninflected_after_noun or (after_adposition and word == noun):
        if noun is not None:
            return Token(noun, "NOUN")
        if word in ADJECTIVES:
            return Token(word, "ADJ")
    if word in ADVERBS and previous in ("VERB", "ADV", "NOUN", "ADP"):
        return Token(word, "ADV")
    if verb is not None:
        return Token(verb, "VERB")
    if noun is not None:
        return Token(noun, "NOUN")
    if word in ADJECTIVES:
        return Token(word, "ADJ")
    if word in ADVERBS or word.endswith("ly"):
        return Token(word, "ADV")
    if nominal_context and word.endswith(("ed", "ing")):  # "a cross-legged dancer", "a rising arm"
        return Token(word, "ADJ")
    if word.endswith("ing") and len(word) > 5:
        return Token(word[:-3], "VERB")
    if word.endswith("ed") and len(word) > 4:
        return Token(word[:-2], "VERB")
    return Token(word, "NOUN")


def tag(caption: str) -> list[Token]:
    """Tag a caption the way HumanML3D's token lists are written (see the module docstring)."""
    words = words_of(caption)
    tokens: list[Token] = []
    previous: str | None = None
    for index, word in enumerate(words):
        following = words[index + 1] if index + 1 < len(words) else None
        token = _tag_word(word, previous, following)
        tokens.append(token)
        previous = "POSS" if word in POSSESSIVES else token.pos
    return tokens


def is_known(word: str) -> bool:
    """Whether the lexicon (not a suffix guess) tags this word."""
    return any(
        (
            word in DETERMINERS, word in PRONOUNS, word in ADPOSITIONS, word in COORDINATORS,
            word in SUBORDINATORS, word in AUXILIARIES, word in PARTICLES, word in NUMERALS,
            word in ADJECTIVES, word in ADVERBS, _verb_base(word) is not None, _noun_base(word) is not None,
        )
    )


def token_string(caption: str) -> str:
    """The ``word/POS word/POS ...`` field of a HumanML3D text line."""
    return " ".join(str(token) for token in tag(caption))
