"""The training phrase bank stays apart from the phrasings that measure generalisation."""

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


def test_no_training_noun_is_an_open_vocabulary_rewrite():
    ev = pytest.importorskip("lcom_plugins.detectors.vild.evaluate")
    rewrites = {w for ws in ev.CATEGORY_SYNONYMS.values() for w in ws}
    assert not rewrites & {n for ns in phrasing.NOUNS.values() for n in ns}
    colour_rewrites = {w for ws in ev.COLOUR_SYNONYMS.values() for w in ws}
    words = {w for t in phrasing.TEMPLATES for w in t.split()}
    assert not colour_rewrites & words


def test_variants_word_every_template_with_every_noun_and_keep_the_relation():
    v = phrasing.variants(("mug", "red", "small", "desk"))
    nouns = ("mug",) + phrasing.NOUNS["mug"]
    assert len(v) == len(phrasing.TEMPLATES) * len(nouns) == len(set(v))
    for n in nouns:
        assert f"a small red {n} on the desk" in v
    assert all("small red " in s and s.count(" on the desk") == 1 for s in v)
    # a catalogued object's own name replaces the nouns
    named = phrasing.variants(("pot", "white", None, None, "moka pot"))
    assert len(named) == len(phrasing.TEMPLATES) and all("white moka pot" in s for s in named)
    assert phrasing.nouns("teddy_bear")[0] == "teddy bear"


def test_every_library_category_has_training_synonyms():
    lib = pytest.importorskip("lcom_plugins.shared.vocabulary")
    assert set(lib.CATEGORIES) <= set(phrasing.NOUNS)
