"""Varied phrasing for detector training: more ways to ask for the same object than the generator's templates.

A detector trained only on "the red mug" / "find the red mug" learns the template as much as the object.
Training with ``phrasing=varied`` (``python -m lcom.train detector=vild|hu train.phrasing=varied``) words
an object's attributes with :data:`TEMPLATES` and, for its noun, the category's canonical noun, one of
:data:`NOUNS`' synonyms or the catalogued object's own name ("the moka pot"):

    variants(("mug", "red", "small", None, None)) → ["a small red mug", "the small red travel mug please", …]

The phrasings here are for training only. They are kept apart from the two places that measure how a
detector reads words it never trained on (tested in tests/detect/test_phrasing.py):

* the hand-written paraphrase set ``lcom/data/paraphrases.yaml`` (``lcom.stats paraphrases=…``): no
  template here is one of its templates, and no noun here is one of its nouns other than the canonical one;
* ViLD's open-vocabulary rewrites (``plugins/detectors/vild/evaluate.py``: "teacup", "crimson", …):
  no noun here is one of them, and colours keep their canonical words.

Relations ("on the table") are kept as the generator words them, right after the noun phrase.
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
}


def noun_of(category: str) -> str:
    """The canonical noun of a category ("teddy_bear" → "teddy bear")."""
    return category.replace("_", " ")


def nouns(category: str, name: str | None = None) -> tuple[str, ...]:
    """The nouns one may train a category's object with: its own name if it has one, else the canonical
    noun and the training synonyms."""
    if name:
        return (name,)
    return (noun_of(category),) + NOUNS.get(category, ())


def variants(spec: Sequence, relation: str = "") -> list[str]:
    """Every training phrasing of an attribute spec (category, colour|None, size|None, support|None[, name|None]):
    each template with each of :func:`nouns`, the words ordered size, colour, noun, then "on the <support>" and
    ``relation`` (a viewpoint phrase: "on your left")."""
    cat, col, size, sup = spec[:4]
    name = spec[4] if len(spec) > 4 else None
    rel = (f" on the {sup.replace('_', ' ')}" if sup else "") + (f" {relation}" if relation else "")  # with its noun
    out = []
    for noun in nouns(cat, name):
        np_ = " ".join([w for w in (size, col) if w] + [noun])
        out += [t.format(np=np_ + rel) for t in TEMPLATES]
    return out
