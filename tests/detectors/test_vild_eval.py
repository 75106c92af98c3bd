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
    from lcom_plugins.shared.vocabulary import CATEGORIES, COLOURS, VOCABULARY

    assert set(COLOUR_SYNONYMS) == set(COLOURS)
    assert set(CATEGORY_SYNONYMS) == set(CATEGORIES)
    for table in (COLOUR_SYNONYMS, CATEGORY_SYNONYMS):
        for words in table.values():
            for w in words:
                assert not set(w.split()) <= set(VOCABULARY), w


def test_threshold_sweep_turns_low_scores_into_nulls():
    from lcom.detect.calibration import Record
    from lcom_plugins.detectors.vild.evaluate import at_threshold, youden_threshold

    def rec(pos, hit, c, dx=0.0):
        return Record(0, pos, True, hit, c, dx, 0.0, 10, 1.0)

    recs = [rec(True, True, 0.5, 1.0), rec(True, True, 0.4), rec(True, False, 0.2),
            rec(False, False, 0.3), rec(False, False, 0.1)]
    always = at_threshold(recs, None)
    assert (always["tpr"], always["tnr"]) == (2 / 3, 0.0)
    m = at_threshold(recs, 0.35)
    assert (m["tpr"], m["tnr"], m["sigma"]) == (2 / 3, 1.0, 0.25)  # hits' (dx²+dy²)/2 = (0.5 + 0) / 2
    assert youden_threshold(recs) == 0.4


def test_the_shared_vocabulary_is_the_household_generators_own():
    from lcom_plugins.environments.household import language, objects
    from lcom_plugins.shared import vocabulary

    assert vocabulary.VOCABULARY is language.VOCABULARY and vocabulary.CATEGORIES is objects.CATEGORIES
    assert vocabulary.VOCABULARY == tuple(language.all_words())  # what the templates and the library can say


def test_vild_reads_another_plugin_only_through_the_shared_modules():
    """The vocabulary is a declared dependency (plugins/shared/vocabulary.py), not an import into household."""
    import ast
    from pathlib import Path

    import lcom_plugins.detectors.vild as vild

    found = {}
    for path in Path(vild.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("lcom_plugins."):
                found.setdefault(path.name, set()).add(node.module)
            elif isinstance(node, ast.Import):
                found.setdefault(path.name, set()).update(a.name for a in node.names
                                                          if a.name.startswith("lcom_plugins."))
    others = {f: sorted(m for m in mods if not m.startswith(("lcom_plugins.detectors.vild", "lcom_plugins.shared.")))
              for f, mods in found.items()}
    assert not {f: m for f, m in others.items() if m}
    assert "lcom_plugins.shared.vocabulary" in found["train.py"] | found["evaluate.py"]


def test_paraphrases_rank_exactly_the_looks_a_paraphrase_can_name(tmp_path):
    """``--paraphrases``: the canonical and paraphrased conditions hold the same looks, those that
    lcom.detect.paraphrase.paraphrase_eligible admits; a paraphrase that spells the canonical expression ranks as it."""
    import json

    import numpy as np
    import pytest

    pytest.importorskip("torch")
    from lcom.detect import paraphrase as para
    from lcom_plugins.detectors.vild.detector import VildDetector
    from lcom_plugins.detectors.vild.evaluate import evaluate
    from lcom_plugins.environments.household.dataset import build

    build(str(tmp_path / "d"), 2, 12, seed=4, val_frac=0, test_frac=1, splits=["test"], progress=False,
          negative_frac=0.0)
    z = np.load(tmp_path / "d" / "test-0000.npz")
    expect = sum(bool(z["positive"][i]) and para.paraphrase_eligible(str(z["category"][i]), str(z["colour"][i]),
                                                          int(z["target_id"][i]), str(z["objects"][i]))
                 for i in range(len(z["positive"])))
    cats = sorted(set(map(str, z["category"])))
    f = tmp_path / "p.yaml"
    # one template, the nouns the generator itself uses: every paraphrase is "the <colour> <noun>"
    f.write_text("templates: ['the {colour} {noun}']\ncolours: {" + ", ".join(f"{c}: [{c}]" for c in
                 sorted(set(map(str, z["colour"])))) + "}\nnouns: {" +
                 ", ".join(f"{c}: ['{c.replace('_', ' ')}']" for c in cats) + "}\n")
    out = evaluate(VildDetector(), str(tmp_path / "d"), "test", progress=False, paraphrases=str(f))
    assert out["canonical"]["n"] == out["paraphrase"]["n"] == expect > 0
    assert out["canonical"]["n"] <= out["original"]["n"]
    same = [i for i in range(len(z["positive"])) if z["positive"][i]
            and str(z["expression"][i]) == f"the {z['colour'][i]} {str(z['category'][i]).replace('_', ' ')}"]
    if len(same) == out["canonical"]["n"]:  # every paraphrase spells its canonical expression
        assert out["canonical"]["object_rank"] == out["paraphrase"]["object_rank"]
    json.dumps(out)  # the report is plain JSON
    # the other-words set by its name, from the command line: the looks its phrasings can name
    from lcom_plugins.detectors.vild.evaluate import main

    other = para.load_paraphrases("other_words")
    expect = sum(bool(z["positive"][i]) and other.rewrite(str(z["category"][i]), str(z["colour"][i]), i,
                                                          int(z["target_id"][i]), str(z["objects"][i])) is not None
                 for i in range(len(z["positive"])))
    assert main(["--data", str(tmp_path / "d"), "--paraphrases", "other_words", "--json", str(tmp_path / "o.json")]) == 0
    got = json.loads((tmp_path / "o.json").read_text())
    assert got["canonical"]["n"] == got["paraphrase"]["n"] == expect > 0
    assert main(["--data", str(tmp_path / "d"), "--paraphrases", "other_wordz"]) == 2  # one line, not a traceback


def test_object_rank_is_also_reported_per_asset_split(tmp_path):
    import pytest

    pytest.importorskip("torch")
    from lcom_plugins.environments.household import assets as C

    if not C.packs_installed():
        pytest.skip('needs the asset packs: pip install -e ".[assets]"')
    import numpy as np

    from lcom_plugins.detectors.vild.detector import VildDetector
    from lcom_plugins.detectors.vild.evaluate import evaluate
    from lcom_plugins.environments.household.dataset import build

    build(str(tmp_path / "d"), 2, 10, seed=4, val_frac=0, test_frac=1, splits=["test"], progress=False,
          negative_frac=0.0, objects="assets", asset_split="all")
    z = np.load(tmp_path / "d" / "test-0000.npz")
    out = evaluate(VildDetector(), str(tmp_path / "d"), "test", progress=False)
    splits = {k: v for k, v in out.items() if k.startswith("split:")}
    assert splits and sum(v["n"] for v in splits.values()) == out["original"]["n"]
    assert set(splits) <= {f"split:{s}" for s in (*C.SPLITS, "primitive")}
    for k, v in splits.items():  # each split's looks are the positives of that split that had proposals
        assert 0 < v["n"] <= int(sum(bool(p) and (str(a) or "primitive") == k[6:]
                                     for p, a in zip(z["positive"], z["asset_split"])))


def test_evaluation_command_names_a_missing_dataset_in_one_line_with_exit_code_2(tmp_path, capsys):
    from lcom_plugins.detectors.vild.evaluate import main

    (tmp_path / "data").mkdir()  # a folder with no test shards
    assert main(["--data", str(tmp_path / "data"), "--split", "test"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("error: ") and "no test-*.npz shards" in err
