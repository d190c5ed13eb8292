"""Natural-language captions for labelled motion capture (content label x style label).

Bandai-Namco clips carry two labels: what the actor does (content: walk, bow, wave-left-hand,
...) and how (style: happy, elderly, chimpira, ...). A model trained on the label strings
would learn tags, not language, so each clip gets several sentences combined from phrasings
of its content (at least five verb phrases each) and of its style (a few adverbials that
follow the verb phrase and a few adjectives that describe the subject), in three templates:

    {subject} {content} {style adverbial}      "someone strolls ahead with a cheerful bounce"
    {a/an} {style adjective} {noun} {content}  "a cheerful person walks forward"
    {subject} {content}                        "a person walks forward" (style left unsaid)

Content phrasings describe what the motion shows after the HumanML3D pipeline has turned the
clip to face +Z at its start: Bandai's "walk-left" clips are already heading left when they
begin, so they read as walking forward bearing left. Hands and feet were checked on the data:
"bye" and "guide" use the right hand, "respond" raises the left hand, "kick" kicks with the
right leg, "slash" swings with both hands.

Which sentences a clip gets depends only on the seed and the clip's name, never on the order
in which clips are processed, so a build is reproducible.
"""

from __future__ import annotations

import itertools
import zlib

import numpy as np

from amd_core.errors import InvalidInputError

SUBJECTS = ("a person", "someone", "the person", "a figure", "somebody", "a man", "a woman", "the man", "the woman")
SUBJECT_NOUNS = ("person", "figure", "character", "man", "woman")

# Third-person verb phrases, one tuple per content label (labels without their "dataset-N_" prefix).
CONTENT_PHRASES: dict[str, tuple[str, ...]] = {
    "walk": (
        "walks forward", "strolls ahead", "walks straight ahead", "takes a walk forward",
        "steps forward at a walking pace", "walks in a straight line", "paces forward",
        "walks at an ordinary pace", "takes several steps forward", "walks ahead steadily", "moves forward at a walk",
        "walks on ahead", "heads forward at a walking pace",
    ),
    "run": (
        "runs forward", "jogs ahead", "runs straight ahead", "breaks into a run",
        "runs forward at a steady pace", "jogs forward in a straight line",
        "runs forward quickly", "runs at a fast pace", "races ahead on foot", "runs forward with long strides",
        "jogs along at a brisk pace", "sprints in a straight line",
    ),
    "dash": (
        "dashes forward", "sprints ahead", "bursts into a sprint", "rushes forward at full speed",
        "races forward", "makes a quick dash forward",
        "dashes ahead at full speed", "sprints forward quickly", "makes a fast run forward",
    ),
    "walk-back": (
        "walks backward", "steps backward", "takes steps backwards", "backs away step by step",
        "retreats by walking backward", "moves backward on foot",
        "walks backwards", "goes backwards a few steps", "steps back several paces",
        "walks back while facing forward", "takes a few paces back",
    ),
    "walk-left": (
        "walks to the left", "walks forward bearing left", "heads off to the left",
        "walks diagonally to the left", "strolls toward the left", "steps forward and to the left",
        "walks forward and to the left", "walks ahead toward the left side", "cuts diagonally across to the left",
        "walks toward the front left", "makes its way forward to the left",
    ),
    "walk-right": (
        "walks to the right", "walks forward bearing right", "heads off to the right",
        "walks diagonally to the right", "strolls toward the right", "steps forward and to the right",
        "walks forward and to the right", "walks ahead toward the right side", "cuts diagonally across to the right",
        "walks toward the front right", "makes its way forward to the right",
    ),
    "walk-turn-left": (
        "walks and turns left", "walks forward then turns to the left", "makes a left turn while walking",
        "walks in a curve to the left", "turns left while walking", "walks ahead and veers around to the left",
        "walks and turns to the left", "turns to the left in the middle of a walk", "walks then turns ninety degrees to the left",
        "walks forward and pivots left", "turns a corner to the left",
        "takes a left turn",
    ),
    "walk-turn-right": (
        "walks and turns right", "walks forward then turns to the right", "makes a right turn while walking",
        "walks in a curve to the right", "turns right while walking", "walks ahead and veers around to the right",
        "walks and turns to the right", "turns to the right in the middle of a walk", "walks then turns ninety degrees to the right",
        "walks forward and pivots right", "turns a corner to the right",
        "takes a right turn",
    ),
    "bow": (
        "bows", "takes a bow", "bends forward at the waist in a bow", "gives a polite bow",
        "bows and straightens up again", "bows the head and upper body",
        "bows politely", "bends over in a bow", "bows from the waist", "gives a polite little bow",
        "bows forward and rises again", "makes a low bow",
    ),
    "bye": (
        "waves goodbye with the right hand", "waves the right hand to say goodbye", "says bye with a wave of the right hand",
        "raises the right hand and waves farewell", "waves goodbye", "gives a goodbye wave with one hand",
    ),
    "byebye": (
        "waves goodbye with both hands", "waves both hands to say goodbye", "waves farewell with both arms",
        "raises both hands and waves bye", "gives a big goodbye wave with both hands", "waves both arms in farewell",
    ),
    "guide": (
        "shows the way with the right hand", "gestures with the right arm to guide someone",
        "points the way with an open right hand", "guides someone with a sweep of the right arm",
        "directs someone with the right hand", "gestures to show someone where to go",
    ),
    "respond": (
        "raises the left hand in reply", "responds by raising the left hand", "answers with a raised left hand",
        "lifts the left hand to respond", "raises a hand to answer", "puts up the left hand in response",
    ),
    "call": (
        "calls out to someone", "calls someone over", "beckons someone to come closer",
        "gestures with both hands to call someone", "calls for someone with both hands", "signals someone to come here",
    ),
    "punch": (
        "throws punches", "punches forward", "throws a combination of punches", "punches the air in front",
        "strikes forward with the fists", "jabs and punches forward",
    ),
    "kick": (
        "kicks with the right leg", "throws a kick with the right foot", "kicks forward with the right leg",
        "swings the right leg in a kick", "performs a right kick", "kicks the air with the right foot",
    ),
    "slash": (
        "slashes with a sword held in both hands", "swings a blade with both hands", "slashes through the air",
        "cuts with a sword swung in both hands", "swings a sword", "slashes and swings a weapon",
    ),
    "dance-short": (
        "dances", "performs a dance routine", "breaks into a dance", "dances to the music",
        "moves to the rhythm in a dance", "dances with spins and steps",
    ),
    "dance-long": (
        "dances", "performs a long dance routine", "breaks into a dance", "dances to the music",
        "moves to the rhythm in a long dance", "dances with spins and steps",
    ),
    "wave-both-hands": (
        "waves both hands", "waves with both arms", "raises both hands and waves", "waves both hands in the air",
        "greets someone by waving both hands", "waves hello with both hands",
        "shakes both raised hands to and fro", "waves with both arms held high", "waves both hands in greeting",
        "gives a wave with both hands", "waves hi with both hands", "holds both hands up, waving",
        "sways both raised hands from side to side", "moves both lifted hands sideways to and fro",
        "rocks both hands back and forth above the shoulders", "greets someone with both hands swaying in the air",
        "says hello with both hands held up and swaying",
    ),
    "wave-left-hand": (
        "waves the left hand", "waves with the left hand", "raises the left hand and waves",
        "waves hello with the left hand", "greets someone with a wave of the left hand", "waves the left arm",
        "shakes the raised left hand to and fro", "waves with the left arm raised", "waves the left hand in greeting",
        "gives a wave with the left hand", "waves hi with the left hand", "holds the left hand up, waving",
        "sways the raised left hand from side to side", "moves the lifted left hand sideways to and fro",
        "rocks the left hand back and forth above the shoulder", "greets someone with the left hand swaying in the air",
        "says hello with the left hand held up and swaying",
    ),
    "wave-right-hand": (
        "waves the right hand", "waves with the right hand", "raises the right hand and waves",
        "waves hello with the right hand", "greets someone with a wave of the right hand", "waves the right arm",
        "shakes the raised right hand to and fro", "waves with the right arm raised", "waves the right hand in greeting",
        "gives a wave with the right hand", "waves hi with the right hand", "holds the right hand up, waving",
        "sways the raised right hand from side to side", "moves the lifted right hand sideways to and fro",
        "rocks the right hand back and forth above the shoulder", "greets someone with the right hand swaying in the air",
        "says hello with the right hand held up and swaying",
    ),
    "raise-up-both-hands": (
        "raises both hands", "lifts both arms up", "puts both hands up", "raises both arms over the head",
        "lifts both hands high", "throws both hands up in the air",
        "raises both arms high", "brings both hands up over the head", "holds both arms up",
        "puts both arms up in the air", "stretches both arms upward",
    ),
    "raise-up-left-hand": (
        "raises the left hand", "lifts the left arm up", "puts the left hand up", "raises the left arm over the head",
        "lifts the left hand high", "puts up the left hand",
        "holds the left arm up", "brings the left hand up over the head", "raises the left arm high",
        "holds the left hand straight up", "puts the left arm up in the air",
    ),
    "raise-up-right-hand": (
        "raises the right hand", "lifts the right arm up", "puts the right hand up", "raises the right arm over the head",
        "lifts the right hand high", "puts up the right hand",
        "holds the right arm up", "brings the right hand up over the head", "raises the right arm high",
        "holds the right hand straight up", "puts the right arm up in the air",
    ),
    # DeepMimic's clips (checked on the data: the kick is with the right leg, the punch with the right fist).
    "deepmimic-walk": (
        "walks forward", "strolls ahead", "walks straight ahead", "takes a walk forward", "paces forward",
    ),
    "deepmimic-run": ("runs forward", "runs straight ahead", "sprints forward", "breaks into a run", "runs at a steady pace"),
    "deepmimic-jog": ("jogs forward", "jogs straight ahead", "goes for a jog", "jogs at an easy pace", "trots forward"),
    "deepmimic-stealthy-walk": (
        "sneaks forward", "walks stealthily", "creeps ahead on tiptoe", "tiptoes forward quietly",
        "sneaks ahead crouching low",
    ),
    "deepmimic-zombie-walk": (
        "walks like a zombie", "shuffles forward like a zombie", "lurches ahead with the arms held out",
        "staggers forward like a zombie", "shambles forward with stiff arms out in front",
    ),
    "deepmimic-crawl": (
        "crawls forward", "crawls on hands and knees", "crawls ahead on all fours", "moves forward on all fours",
        "crawls along the floor",
    ),
    "deepmimic-jump": ("jumps forward", "leaps forward", "jumps ahead with both feet", "makes a jump forward", "hops forward with both feet"),
    "deepmimic-kick": (
        "kicks with the right leg", "kicks forward with the right foot", "throws a kick with the right leg",
        "swings the right leg in a high kick", "performs a right kick",
    ),
    "deepmimic-spinkick": (
        "does a spinning kick", "spins around and kicks", "performs a spin kick", "turns around with a high kick",
        "kicks while spinning around",
    ),
    "deepmimic-punch": (
        "punches with the right fist", "throws a right punch", "steps in and punches", "punches forward with the right hand",
        "strikes with the right fist",
    ),
    "deepmimic-backflip": ("does a backflip", "flips backward", "performs a back flip", "jumps and flips over backward", "does a backward somersault"),
    "deepmimic-sideflip": ("does a side flip", "flips sideways", "performs a sideways flip", "jumps and flips over to the side", "does a sideways somersault"),
    "deepmimic-cartwheel": (
        "does a cartwheel", "turns a cartwheel", "cartwheels to the side", "performs a cartwheel on both hands",
        "does a cartwheel and lands on the feet",
    ),
    "deepmimic-roll": (
        "rolls forward on the ground", "does a forward roll", "dives into a roll", "tumbles forward and gets back up",
        "performs a shoulder roll",
    ),
    "deepmimic-spin": ("spins around", "turns around in a full circle", "twirls around", "spins on the spot", "turns a full circle"),
    "deepmimic-dance-a": ("dances", "performs a dance routine", "dances to the music", "moves to the rhythm in a dance", "dances with the arms up"),
    "deepmimic-dance-b": ("dances", "performs a dance routine", "dances to the music", "grooves to the beat", "dances in place"),
    "deepmimic-dance-spin": ("dances and spins", "twirls in a dance", "spins around while dancing", "dances with a spin", "performs a spinning dance move"),
    "deepmimic-getup-facedown": (
        "gets up from lying face down", "stands up from the floor", "pushes up off the ground and stands",
        "rises from lying on the stomach", "gets back on the feet from the floor",
    ),
    "deepmimic-getup-faceup": (
        "gets up from lying on the back", "stands up from the floor", "sits up and rises to the feet",
        "rises from lying face up", "gets back on the feet from the floor",
    ),
}

# How the motion is performed: adverbials follow the verb phrase, adjectives describe the subject.
_HAPPY = (("happily", "with a cheerful bounce", "in a joyful mood", "looking cheerful"), ("happy", "cheerful", "joyful"))
_SAD = (("sadly", "in a gloomy mood", "looking dejected", "with a sorrowful air"), ("sad", "gloomy", "dejected"))
_ANGRY = (("angrily", "in a furious mood", "looking irritated", "with an angry attitude"), ("angry", "furious", "irritated"))
_PROUD = (("proudly", "with a haughty air", "looking confident and proud", "with dignity"), ("proud", "haughty", "dignified"))
_TIMID = (("timidly", "without confidence", "hesitantly", "looking unsure"), ("timid", "hesitant", "insecure"))
_MASCULINE = (("in a masculine manner", "in a manly way", "with a macho attitude"), ("masculine", "manly", "burly"))
_FEMININE = (("in a feminine manner", "gracefully", "in a dainty way", "with feminine grace"), ("feminine", "graceful", "dainty"))
_CHILDISH = (("like a child", "in a childish way", "playfully like a little kid"), ("childish", "childlike", "playful"))
_YOUTHFUL = (("in a youthful way", "with youthful energy", "in a lively young manner"), ("youthful", "young", "sprightly"))
_OLD = (("like an elderly person", "slowly like an old man", "in a frail elderly way", "with the stiffness of old age"), ("elderly", "old", "frail"))
_TIRED = (("tiredly", "wearily", "looking tired", "with a drained slump"), ("tired", "weary", "sleepy"))
_EXHAUSTED = (("wearily", "looking exhausted", "with exhaustion", "as if worn out"), ("exhausted", "worn", "drained"))
_ACTIVE = (("energetically", "with lots of energy", "in a lively way", "vigorously"), ("energetic", "lively", "active"))
_MUSICAL = (("theatrically", "like a musical performer", "with dramatic flair", "in a showy stage manner"), ("theatrical", "dramatic", "showy"))
_GIANT = (("like a giant", "with heavy lumbering movements", "like a huge heavy giant", "with massive heavy steps"), ("giant", "hulking", "massive"))
_CHIMPIRA = (("like a street thug", "with a cocky swagger", "like a tough punk", "in a brash menacing way"), ("cocky", "tough", "swaggering"))
_NORMAL = (("in an ordinary way", "calmly", "in a relaxed way"), ("", "relaxed", "calm"))

STYLE_PHRASES: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "normal": _NORMAL, "happy": _HAPPY, "sad": _SAD, "angry": _ANGRY, "proud": _PROUD,
    "not-confident": _TIMID, "masculinity": _MASCULINE, "masculine": _MASCULINE,
    "feminine": _FEMININE, "childish": _CHILDISH, "youthful": _YOUTHFUL, "old": _OLD,
    "elderly": _OLD, "tired": _TIRED, "exhausted": _EXHAUSTED, "active": _ACTIVE,
    "musical": _MUSICAL, "giant": _GIANT, "chimpira": _CHIMPIRA,
}

CAPTIONS_PER_CLIP = 6


def _article(word: str) -> str:
    return "an" if word[:1] in "aeiou" else "a"


def candidate_captions(content: str, style: str) -> list[str]:
    """Every sentence the templates make for a (content, style) pair, in a fixed order."""
    if content not in CONTENT_PHRASES:
        raise InvalidInputError(
            f"no caption phrasings for the content label {content!r}; known labels: "
            f"{', '.join(sorted(CONTENT_PHRASES))}. Add its phrasings to amd_core/data/captions.py"
        )
    if style not in STYLE_PHRASES:
        raise InvalidInputError(
            f"no caption phrasings for the style label {style!r}; known labels: "
            f"{', '.join(sorted(STYLE_PHRASES))}. Add its phrasings to amd_core/data/captions.py"
        )
    adverbials, adjectives = STYLE_PHRASES[style]
    sentences: list[str] = []
    for subject, phrase, adverbial in itertools.product(SUBJECTS, CONTENT_PHRASES[content], ("", *adverbials)):
        sentences.append(f"{subject} {phrase} {adverbial}".strip())
    for adjective, noun, phrase in itertools.product(adjectives, SUBJECT_NOUNS, CONTENT_PHRASES[content]):
        described = f"{adjective} {noun}".strip()
        sentences.append(f"{_article(described)} {described} {phrase}")
    # The empty style adjective of "normal" repeats plain sentences: keep the first of each.
    return list(dict.fromkeys(sentences))


def clip_seed(seed: int, name: str) -> np.random.Generator:
    """A generator that depends only on the build seed and the clip's name (not Python's salted hash)."""
    return np.random.default_rng([seed, zlib.crc32(name.encode("utf-8"))])


def captions_for_clip(content: str, style: str, rng: np.random.Generator, count: int = CAPTIONS_PER_CLIP) -> list[str]:
    """``count`` different sentences for one clip, mixing templates: styled subject, styled verb, plain."""
    candidates = candidate_captions(content, style)
    adjectives = [a for a in STYLE_PHRASES[style][1] if a]
    styled_subject = [c for c in candidates if any(c.startswith(f"{_article(a)} {a} ") for a in adjectives)]
    others = [c for c in candidates if c not in set(styled_subject)]
    chosen: list[str] = []
    # At least one sentence describes the subject with the style when the style has such words,
    # so neither template dominates what the text encoder sees for a style.
    if styled_subject and count > 1:
        chosen.append(styled_subject[int(rng.integers(len(styled_subject)))])
    remaining = [c for c in others if c not in chosen]
    picks = rng.choice(len(remaining), size=min(count - len(chosen), len(remaining)), replace=False)
    chosen += [remaining[int(i)] for i in sorted(picks)]
    return chosen
