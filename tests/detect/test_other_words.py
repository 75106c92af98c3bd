"""The hand-written phrasings in other words (``paraphrases=other_words``): what they cover, that their words
are other words, and that no training path ever says one of them.

The rule tested: a *substitute word* is a word of the file's colour or noun phrasings that is not a
function word ("the", "you", "from"). No substitute word is a word of the household generator's vocabulary,
and none occurs in anything a detector is trained with: the training phrase bank (lcom/detect/phrasing.py)
as vild's and hu's caption builders use it with ``phrasing=varied``, the generator's own expressions, the
names of the catalogue's training objects and every word the shape generator's code can name an object by.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import numpy as np
import pytest

from lcom.detect import paraphrase as para
from lcom.detect import phrasing

ROOT = Path(__file__).resolve().parents[2]
FUNCTION_WORDS = frozenset("a an the of to in on out off at by for from with you your i it that".split())


def words(text: str) -> set[str]:
    return set(re.findall(r"[a-z]+", text.lower()))


def substitutes(p: para.Paraphrases) -> set[str]:
    """The words the file puts in place of a colour or a noun."""
    return {w for table in (p.colours, p.nouns) for ps in table.values() for x in ps for w in words(x)} - FUNCTION_WORDS


@pytest.fixture(scope="module")
def other():
    return para.load_paraphrases("other_words")


def test_it_is_read_by_its_name_and_covers_every_category_and_colour(other):
    from lcom_plugins.environments.household import assets as C
    from lcom_plugins.environments.household import objects as lib

    assert para.resolve("other_words") == str(ROOT / "lcom" / "data" / "other_words.yaml")
    assert para.load_paraphrases(ROOT / "lcom" / "data" / "other_words.yaml") == other
    assert set(C.all_categories()) | set(lib.CATEGORIES) <= set(other.nouns)
    assert set(other.colours) == set(lib.COLOURS)
    assert all(len(ws) >= 3 for ws in other.colours.values())
    assert all(len(ns) >= 2 for ns in other.nouns.values())
    assert len(other.templates) >= 8
    with pytest.raises(para.ParaphraseError, match="paraphrases=shipped, paraphrases=other_words"):
        para.load_paraphrases("other_wordz")


def test_its_words_are_other_words_than_the_generators(other):
    from lcom_plugins.environments.household import language

    vocab = set(language.VOCABULARY)
    for table in (other.colours, other.nouns):
        for key, phrasings in table.items():
            for x in phrasings:
                assert words(x) - FUNCTION_WORDS, x  # each says something
                assert not (words(x) & vocab) - FUNCTION_WORDS, (key, x, sorted(words(x) & vocab))
    assert not substitutes(other) & vocab


def test_a_word_listed_under_several_categories_names_each_of_them(other):
    import json

    assert {c for c, ns in other.nouns.items() if "container" in ns} >= {"mug", "cup", "bowl", "box", "bottle"}
    k = next(k for k in range(200) if other.words("mug", "blue", k)[2] == "container")
    text = other.phrase("mug", "blue", k)
    seen = lambda *objs: json.dumps([{"id": i, "category": c, "colour": col} for i, (c, col) in enumerate(objs)])  # noqa: E731
    assert other.rewrite("mug", "blue", k, 0, seen(("mug", "blue"), ("box", "red"))) == text
    assert other.rewrite("mug", "blue", k, 0, seen(("mug", "blue"), ("box", "blue"))) is None  # two blue containers
    assert other.rewrite("mug", "blue", k, 0, seen(("mug", "blue"), ("pan", "blue"))) == text  # a pan is not one
    k_stein = next(k for k in range(200) if other.words("mug", "blue", k)[2] == "stein")
    assert other.rewrite("mug", "blue", k_stein, 0, seen(("mug", "blue"), ("box", "blue"))) is not None
    assert other.rewrite("mug", "blue", k_stein, -1, seen(("mug", "blue"))) is None  # a negative: it is in view


def training_texts() -> list[str]:
    """Everything the training paths can say of the household's objects with phrasing=varied, every category,
    colour, size, support and viewpoint relation included (the support wordings and the relations are taken
    whole: the bank says each support the same ways)."""
    from lcom_plugins.environments.household import assets as C
    from lcom_plugins.environments.household import language
    from lcom_plugins.environments.household import objects as lib

    cats = sorted(set(C.all_categories()) | set(lib.CATEGORIES) | set(phrasing.NOUNS))
    out = []
    for cat in cats:
        for col in (None, *lib.COLOURS):
            for size in (None, *language.SIZE_WORDS):
                for sup, rel in ((None, ""), ("coffee_table", "on your left")):
                    out += phrasing.variants((cat, col, size, sup), rel)
    return out


def test_no_substitute_word_is_ever_trained_on(other):
    from lcom_plugins.environments.household import assets as C
    from lcom_plugins.environments.household import language

    subs = substitutes(other)
    trained = set().union(*map(words, training_texts()))
    assert not subs & trained, sorted(subs & trained)
    assert not subs & set(language.all_words())  # the generator's own expressions
    names = {n for e in C.assets().values() if C.in_split(e, "train") for n in e["names"]}
    assert "moka pot" in names and not subs & set().union(*map(words, names)), sorted(subs & set().union(*map(words, names)))
    # the shape generator names its objects with tuples of string literals: none holds a substitute word
    shapes = ROOT / "plugins" / "environments" / "household" / "shapes"
    literals = {e.value for f in shapes.glob("*.py") for n in ast.walk(ast.parse(f.read_text(encoding="utf-8")))
                if isinstance(n, (ast.Tuple, ast.List)) for e in n.elts
                if isinstance(e, ast.Constant) and isinstance(e.value, str)}
    named = set().union(*map(words, literals))
    assert {"skillet", "saucepan", "trainer"} <= named  # (the scan reads the names)
    assert not subs & named, sorted(subs & named)


def test_no_sentence_of_the_file_is_a_training_caption(other):
    from lcom_plugins.environments.household import objects as lib

    n = len(other.templates) * max(len(v) for v in other.colours.values()) * max(len(v) for v in other.nouns.values())
    ours = {other.phrase(cat, col, k) for cat in other.nouns for col in lib.COLOURS for k in range(n)}
    assert len(ours) > 5000
    assert not ours & set(training_texts())


def test_vild_and_hu_caption_builders_never_say_its_words(other):
    from lcom_plugins.detectors.hu.batches import reworded
    from lcom_plugins.detectors.vild.captions import caption_specs, phrase, variant_table
    from lcom_plugins.environments.household import objects as lib

    subs = substitutes(other)
    labels = [(cat, col, size, sup) for cat, c in lib.CATEGORIES.items() for col in c.colours
              for size in (None, "small") for sup in (None, c.supports[0])]
    said: list[str] = []
    variant_table(caption_specs(labels, lib.CATEGORIES), lambda rows: said.extend(rows) or np.zeros((len(rows), 1)))
    assert len(said) > 10000
    for cat, col, size, sup in labels[::7]:
        said += reworded(phrase((cat, col, size, sup, None)) + " on your left", 1000)
    hits = {w for s in said for w in words(s) & subs}
    assert not hits, sorted(hits)


def _phrase_spans(phrase: str, text: str) -> list[tuple[int, int]]:
    return [m.span() for m in re.finditer(rf"\b{re.escape(phrase)}\b", text)]


def test_the_shape_generator_names_nothing_by_another_name_an_evaluation_set_uses(other):
    """Generated objects' names become training captions (vild names a catalogued object by its names;
    the household dataset trains on ``--generated`` catalogues): no name the shape generator produces holds,
    as a whole-word phrase, a phrase that an evaluation set puts in place of a category's noun or a colour
    word: the shipped paraphrases, this file's, and vild's open-vocabulary rewrites. A canonical noun (a
    built-in category's, a catalogue category's name) or colour word is never such a leak, nor is a held-out
    phrase inside one ("teddy" in "teddy bear"). Kind and family labels ("cup/teacup") are metadata, not
    names: the names are read off the shapes each family makes, over many objects of every category."""
    from lcom_plugins.detectors.vild import evaluate
    from lcom_plugins.environments.household import assets as C
    from lcom_plugins.environments.household import objects as lib
    from lcom_plugins.environments.household.shapes import build as B
    from lcom_plugins.environments.household.shapes import families as F

    canonical = ({c.noun.lower() for c in lib.CATEGORIES.values()} | {c.replace("_", " ") for c in C.all_categories()}
                 | {w.lower() for w in lib.COLOURS})
    held_out = {x for p in (para.load_paraphrases("shipped"), other) for table in (p.nouns, p.colours)
                for xs in table.values() for x in xs}
    held_out |= {x for table in (evaluate.CATEGORY_SYNONYMS, evaluate.COLOUR_SYNONYMS) for xs in table.values()
                 for x in xs}
    held_out = {x.lower().strip() for x in held_out} - canonical
    assert {"tumbler", "sneaker", "frying pan"} <= held_out  # (the sets are read)
    names: dict[str, set[str]] = {}
    for category, family in F.FAMILIES.items():
        for seed in (0, 1):
            for i in range(32):
                for n in family(B.object_rng(seed, category, i)).names:
                    names.setdefault(n.lower(), set()).add(category)
    assert {"skillet", "saucepan", "cactus"} <= set(names)  # (the families' names are read)
    assert all(c.replace("_", " ") in names for c in F.FAMILIES)
    said = []
    for name in sorted(names):
        inside = [s for c in canonical for s in _phrase_spans(c, name)]
        for x in sorted(held_out):
            for a, b in _phrase_spans(x, name):
                if not any(lo <= a and b <= hi for lo, hi in inside):
                    said.append((x, name, sorted(names[name])))
    assert said == [], said
