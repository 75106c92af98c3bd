"""ViLD evaluation helpers: the open-vocabulary rewrites use words outside the generator's vocabulary."""

from __future__ import annotations

from lcom_plugins.detectors.vild.evaluate import CATEGORY_SYNONYMS, COLOUR_SYNONYMS, rewrite


def test_rewrites_replace_exactly_the_named_word():
    assert rewrite("find the small red mug on the table", "mug", "red", "colour") == \
        "find the small crimson mug on the table"
    assert rewrite("the red mug", "mug", "red", "category", 0) == "the red teacup"
    assert rewrite("the teddy bear on your left", "teddy_bear", "pink", "category") == \
        "the stuffed animal on your left"
    assert rewrite("the mug", "mug", "red", "colour") is None  # no colour word to replace


def test_synonyms_are_outside_the_generators_vocabulary():
    from lcom_plugins.environments.household import objects
    from lcom_plugins.environments.household.language import VOCABULARY

    assert set(COLOUR_SYNONYMS) == set(objects.COLOURS)
    assert set(CATEGORY_SYNONYMS) == set(objects.CATEGORIES)
    for table in (COLOUR_SYNONYMS, CATEGORY_SYNONYMS):
        for words in table.values():
            for w in words:
                assert not set(w.split()) <= set(VOCABULARY), w
