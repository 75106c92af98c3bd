"""Varied phrasing for detector training: more ways to ask for the same object than the generator's templates.

A detector trained only on "the red mug" / "find the red mug" learns the template as much as the object.
Training with ``phrasing=varied`` (``python -m lcom.train detector=vild|hu train.phrasing=varied``) words
an object's attributes with :data:`TEMPLATES` and other words for each attribute:

* its noun: the category's canonical noun, one of :data:`NOUNS`' synonyms, a hypernym (:data:`HYPERNYMS`,
  "drinkware"), a brand-like name (:data:`BRANDS`, "thinkpad"), the noun with an attribute the thing implies
  or a description (:data:`DESCRIPTIONS`, "mug for hot drinks", "box with a lid"), or the catalogued
  object's own name ("the moka pot");
* its colour: the canonical word every second time, else a synonym or shade of it (:data:`COLOURS`,
  "cherry", "royal blue");
* its support: "on the desk", "sitting on the desk" or "resting on the desk" (:data:`SUPPORT_PHRASES`).

    variants(("mug", "red", "small", None, None)) → ["a small red mug", "the small cherry mug please", …]

Each noun is said with every second template (every template if it is the only noun), the colour and
support words taking turns along the list, so a spec gets about as many phrasings as it has nouns times
six, always the same ones in the same order.

The phrasings here are for training only. They are kept apart from the three places that measure how a
detector reads words it never trained on (tested in tests/detect/test_phrasing.py):

* the hand-written paraphrase set ``lcom/data/paraphrases.yaml`` (``lcom.stats paraphrases=shipped``): no
  template here is one of its templates, and no noun here is one of its nouns other than the canonical one;
* the hand-written set of other words ``lcom/data/other_words.yaml`` (``paraphrases=other_words``): no
  word it puts in place of a colour or a noun occurs in any phrasing here, nor in a training object's name;
* ViLD's open-vocabulary rewrites (``plugins/detectors/vild/evaluate.py``: "teacup", "crimson", …):
  no noun here is one of them, and no colour word.

Viewpoint relations ("on your left") are kept as the generator words them, after the support.
"""

from __future__ import annotations

from typing import Sequence

#: the values of the training commands' ``train.phrasing``
PHRASINGS: tuple[str, ...] = ("canonical", "varied")

#: ``{np}`` is the noun phrase ("small red mug"); the relation, if any, follows it.
TEMPLATES: tuple[str, ...] = (
    "a {np}",
    "the {np} please",
    "find me the {np}",
    "could you look for the {np}",
    "I want the {np}",
    "where's the {np}",
    "point at the {np}",
    "search for a {np}",
    "do you see the {np}",
    "fetch the {np}",
    "any {np} here",
    "the {np} over there",
)

#: Training-only synonyms of each category's noun (none of them a test phrasing; see the module docstring).
NOUNS: dict[str, tuple[str, ...]] = {
    "apple": ("eating apple",),
    "ball": ("rubber ball", "play ball"),
    "banana": ("ripe banana",),
    "basket": ("hamper", "woven basket"),
    "book": ("hardcover", "textbook"),
    "bottle": ("drink bottle", "plastic bottle"),
    "bowl": ("soup bowl", "mixing bowl"),
    "box": ("package", "parcel"),
    "caddy": ("organizer", "tool caddy"),
    "can": ("soda can", "food can"),
    "carton": ("drink carton", "cream carton"),
    "clock": ("wall clock", "desk clock"),
    "cup": ("paper cup", "plastic cup"),
    "lamp": ("desk lamp", "table lamp"),
    "laptop": ("notebook", "laptop computer"),
    "mug": ("tea mug", "travel mug"),
    "pan": ("skillet", "saucepan"),
    "pillow": ("throw pillow", "sofa pillow"),
    "plant": ("indoor plant", "pot plant"),
    "plate": ("side plate", "saucer"),
    "pot": ("stock pot", "stew pot"),
    "rack": ("drying rack", "plate rack"),
    "remote": ("clicker", "remote handset"),
    "shoe": ("trainer", "running shoe"),
    "soap": ("soap bar", "hand soap"),
    "teddy_bear": ("toy bear", "bear plushie"),
    "towel": ("bath towel", "dish towel"),
    "tray": ("platter", "tea tray"),
    "vase": ("bud vase", "ceramic vase"),
    "jar": ("storage jar", "preserving jar"),
}

#: Training-only hypernyms: a word for a kind of thing that names the category among others.
HYPERNYMS: dict[str, tuple[str, ...]] = {
    "mug": ("drinkware",), "cup": ("drinkware",), "bowl": ("dishware",), "plate": ("dishware",),
    "apple": ("produce",), "banana": ("produce",), "box": ("packaging",), "carton": ("packaging",),
    "can": ("packaging",), "bottle": ("vessel",), "vase": ("vessel",), "jar": ("vessel",),
    "book": ("publication",), "laptop": ("device",), "remote": ("device",), "lamp": ("light fitting",),
    "pillow": ("soft furnishing",), "towel": ("linen",), "ball": ("toy",), "teddy_bear": ("toy",),
    "plant": ("foliage",), "soap": ("bathroom product",),
}

#: Training-only brand-like names.
BRANDS: dict[str, tuple[str, ...]] = {
    "laptop": ("thinkpad",), "shoe": ("adidas",), "can": ("coke can",), "box": ("amazon box",),
    "cup": ("starbucks cup",), "bottle": ("evian bottle",), "ball": ("wilson ball",), "soap": ("dove soap",),
    "remote": ("roku remote",),
}

#: Training-only descriptions: the canonical noun with an attribute the thing implies or a visible part.
DESCRIPTIONS: dict[str, tuple[str, ...]] = {
    "mug": ("mug with a handle", "mug for hot drinks"), "cup": ("cup for water",),
    "bowl": ("bowl for salad",), "apple": ("crunchy apple", "apple from the orchard"),
    "banana": ("curved banana",), "bottle": ("bottle of water", "bottle with a cap"),
    "book": ("book with pages",), "laptop": ("laptop with a keyboard", "laptop for work"),
    "vase": ("vase for flowers",), "plant": ("leafy plant",), "pillow": ("soft pillow", "pillow for sleeping"),
    "towel": ("fluffy towel",), "soap": ("scented soap",), "remote": ("remote with buttons",),
    "teddy_bear": ("soft teddy bear", "teddy bear with button eyes"), "lamp": ("lamp with a shade",),
    "ball": ("bouncy ball", "round ball"), "shoe": ("shoe with laces",), "clock": ("ticking clock",),
    "box": ("box with a lid", "closed box"), "basket": ("basket with a handle",), "caddy": ("caddy for pens",),
    "can": ("sealed can",), "carton": ("carton of juice",), "pan": ("pan with a long handle",),
    "plate": ("flat plate",), "pot": ("pot with a lid",), "rack": ("rack for dishes",),
    "tray": ("tray with handles",), "jar": ("jar with a lid",),
}

#: Training-only synonyms and shades of each colour word (none of them a test colour word).
COLOURS: dict[str, tuple[str, ...]] = {
    "red": ("cherry", "bright red", "deep red"), "green": ("grass green", "forest green", "kelly green"),
    "blue": ("cerulean", "royal blue", "bright blue"), "yellow": ("sunflower", "saffron", "bright yellow"),
    "orange": ("marigold", "carrot orange", "burnt orange"), "purple": ("grape", "mauve", "deep purple"),
    "pink": ("flamingo", "hot pink", "pale pink"), "white": ("chalk white", "milky", "pure white"),
    "black": ("onyx", "pitch black", "coal black"), "brown": ("cocoa", "mocha", "dark brown"),
    "grey": ("charcoal", "pewter", "pale grey"),
}

#: how a support is said after the noun phrase (``{s}``: "desk", "coffee table")
SUPPORT_PHRASES: tuple[str, ...] = ("on the {s}", "sitting on the {s}", "resting on the {s}")


def noun_of(category: str) -> str:
    """The canonical noun of a category ("teddy_bear" → "teddy bear")."""
    return category.replace("_", " ")


def nouns(category: str, name: str | None = None) -> tuple[str, ...]:
    """The nouns one may train a category's object with: its own name if it has one, else the canonical
    noun, the training synonyms, hypernyms, brand-like names and descriptions, in that order."""
    if name:
        return (name,)
    extra = (NOUNS, HYPERNYMS, BRANDS, DESCRIPTIONS)
    return tuple(dict.fromkeys((noun_of(category),) + sum((t.get(category, ()) for t in extra), ())))


def colour_words(colour: str | None) -> tuple[str | None, ...]:
    """The words a colour is trained with, canonical first ((None,) for no colour)."""
    return (colour,) + COLOURS.get(colour, ()) if colour else (None,)


def variants(spec: Sequence, relation: str = "") -> list[str]:
    """The training phrasings of an attribute spec (category, colour|None, size|None, support|None[, name|None]),
    words ordered size, colour, noun, then the support and ``relation`` (a viewpoint phrase: "on your left").

    Noun ``a`` of :func:`nouns` is said with the templates ``b`` of the same parity (all of them if it is the
    only noun); phrasing ``j`` of the list says the colour canonically when ``j`` is even, else in shade
    ``(j // 2) % S`` of :data:`COLOURS`, and the support as :data:`SUPPORT_PHRASES` ``[j % 3]``."""
    cat, col, size, sup = spec[:4]
    name = spec[4] if len(spec) > 4 else None
    ns, shades = nouns(cat, name), colour_words(col)[1:]
    step = 1 if len(ns) == 1 else 2
    out: list[str] = []
    for a, noun in enumerate(ns):
        for b in range(a % step, len(TEMPLATES), step):
            j = len(out)
            c = col if j % 2 == 0 or not shades else shades[(j // 2) % len(shades)]
            rel = SUPPORT_PHRASES[j % len(SUPPORT_PHRASES)].format(s=sup.replace("_", " ")) if sup else ""
            words = [w for w in (size, c, noun, rel, relation) if w]
            out.append(TEMPLATES[b].format(np=" ".join(words)))
    return out
