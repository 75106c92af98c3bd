"""The training phrase bank: what it says, always the same way, and apart from the phrasings that measure
generalisation (the other-words file: tests/detect/test_other_words.py)."""

from __future__ import annotations

from pathlib import Path

import pytest

from lcom.detect import phrasing
from lcom.detect.paraphrase import load_paraphrases

PARAPHRASES = Path(__file__).resolve().parents[2] / "lcom" / "data" / "paraphrases.yaml"


def test_no_training_phrasing_is_a_paraphrase_set_phrasing():
    p = load_paraphrases(str(PARAPHRASES))
    for cat, test_nouns in p.nouns.items():
        canonical = phrasing.noun_of(cat)
        assert not (set(phrasing.NOUNS.get(cat, ())) & (set(test_nouns) - {canonical})), cat
        for colour, words in p.colours.items():
            tested = {t.format(colour=w, noun=n) for t in p.templates for w in words for n in test_nouns}
            trained = set(phrasing.variants((cat, colour, None, None)))
            assert not (tested & trained), (cat, colour, sorted(tested & trained)[:3])


def test_no_training_noun_or_colour_word_is_an_open_vocabulary_rewrite():
    ev = pytest.importorskip("lcom_plugins.detectors.vild.evaluate")
    rewrites = {w for ws in ev.CATEGORY_SYNONYMS.values() for w in ws}
    assert not rewrites & {n for cat in phrasing.NOUNS for n in phrasing.nouns(cat)[1:]}
    colour_rewrites = {w for ws in ev.COLOUR_SYNONYMS.values() for w in ws}
    words = {w for t in phrasing.TEMPLATES + phrasing.SUPPORT_PHRASES for w in t.split()}
    words |= {w for ws in phrasing.COLOURS.values() for c in ws for w in c.split()}
    assert not colour_rewrites & words


def test_variants_take_every_noun_colour_word_and_support_phrase_and_keep_the_relation():
    v = phrasing.variants(("mug", "red", "small", "desk"), "on your left")
    nouns = phrasing.nouns("mug")
    assert len(nouns) >= 6 and {"mug", "drinkware", "mug with a handle", "mug for hot drinks"} <= set(nouns)
    assert len(v) == len(phrasing.TEMPLATES) // 2 * len(nouns) == len(set(v))
    for n in nouns:
        assert any(f"small red {n} " in s for s in v) and any(f" {n} sitting on the desk" in s for s in v)
    for shade in phrasing.COLOURS["red"]:
        assert sum(f"small {shade} " in s for s in v) >= len(nouns) // 2
    assert sum("small red " in s for s in v) == len(v) // 2  # the canonical colour word every second time
    assert all(s.count(" on the desk on your left") == 1 for s in v)
    for t in phrasing.TEMPLATES:  # every template, with every second noun
        assert any(s.startswith(t.split("{")[0]) and s.endswith(t.split("}")[1]) for s in v)
    # a catalogued object's own name replaces the nouns, said with every template
    named = phrasing.variants(("pot", "white", None, None, "moka pot"))
    assert len(named) == len(phrasing.TEMPLATES) and all("moka pot" in s for s in named)
    assert all(any(f"{w} moka pot" in s for s in named) for w in phrasing.colour_words("white"))
    assert phrasing.nouns("teddy_bear")[0] == "teddy bear"
    assert phrasing.variants(("ball", None, None, None))[0] == "a ball"


def test_variants_are_the_same_phrasings_in_the_same_order_every_time():
    spec = ("bottle", "blue", "large", "shelf")
    assert phrasing.variants(spec) == phrasing.variants(list(spec))
    assert phrasing.variants(spec)[:4] == [
        "a large blue bottle on the shelf", "find me the large cerulean bottle sitting on the shelf",
        "I want the large blue bottle resting on the shelf", "point at the large royal blue bottle on the shelf"]
    # the same list in a new interpreter: nothing depends on the hash seed
    import subprocess
    import sys

    code = "from lcom.detect.phrasing import variants; print(repr(variants(('bottle', 'blue', 'large', 'shelf'))))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={"PYTHONHASHSEED": "7", "PATH": ""}).stdout
    assert out.strip() == repr(phrasing.variants(spec))


def test_the_training_bank_names_each_colour_and_category_without_another_ones_word():
    lib = pytest.importorskip("lcom_plugins.shared.vocabulary")
    assert set(phrasing.COLOURS) == set(lib.COLOURS)
    colours, cats = set(lib.COLOURS), {phrasing.noun_of(c) for c in phrasing.NOUNS}
    for colour, shades in phrasing.COLOURS.items():
        for shade in shades:
            assert not set(shade.split()) & (colours - {colour}) and not set(shade.split()) & cats, shade
    for cat in phrasing.NOUNS:  # no noun says a colour, no hypernym, brand or description another category
        for n in phrasing.nouns(cat)[1:]:
            assert not set(n.split()) & colours, n
        for n in phrasing.HYPERNYMS.get(cat, ()) + phrasing.BRANDS.get(cat, ()) + phrasing.DESCRIPTIONS.get(cat, ()):
            assert not {c for c in cats - {phrasing.noun_of(cat)} if f" {c} " in f" {n} "}, n


def test_every_library_category_has_training_synonyms():
    lib = pytest.importorskip("lcom_plugins.shared.vocabulary")
    assert set(lib.CATEGORIES) <= set(phrasing.NOUNS) and set(phrasing.DESCRIPTIONS) <= set(phrasing.NOUNS)
    assert set(phrasing.HYPERNYMS) | set(phrasing.BRANDS) <= set(phrasing.NOUNS)
    assert all(phrasing.DESCRIPTIONS.get(c) for c in lib.CATEGORIES)
