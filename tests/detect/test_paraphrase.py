"""Paraphrased expressions: the hand-written set, its rewriting rule, and lcom.stats scoring both phrasings."""

import json
from pathlib import Path

import numpy as np
import pytest

from lcom.detect import paraphrase as para
from lcom.detect.mask_detector import MaskDetector
from lcom.tools import stats
from lcom_plugins.detectors.hu import synthetic

SHIPPED = Path(__file__).resolve().parents[2] / "lcom" / "data" / "paraphrases.yaml"


def test_the_shipped_set_covers_every_category_and_colour():
    from lcom_plugins.environments.household import assets as C
    from lcom_plugins.environments.household import objects as lib

    p = para.load_paraphrases(str(SHIPPED))
    assert set(lib.CATEGORIES) | set(C.asset_categories()) <= set(p.nouns)
    assert set(lib.COLOURS) <= set(p.colours)
    assert len(p.templates) >= 12


def test_no_paraphrase_is_an_expression_the_generator_makes():
    from lcom_plugins.environments.household import language
    from lcom_plugins.environments.household import objects as lib

    p = para.load_paraphrases(str(SHIPPED))
    made = set()
    for cat in p.nouns:
        noun = cat.replace("_", " ")
        for col in lib.COLOURS:
            for np_ in (noun, f"{col} {noun}", *(f"{s} {col} {noun}" for s in language.SIZE_WORDS),
                        *(f"{s} {noun}" for s in language.SIZE_WORDS)):
                made |= {t.format(np=np_, rel="") for t in language.TEMPLATES}
    n_phr = len(p.templates) * 6
    ours = {p.phrase(cat, col, k) for cat in p.nouns for col in lib.COLOURS for k in range(n_phr)}
    assert len(ours) > 1000 and not (ours & made)


def test_a_look_gets_the_same_phrasing_every_time_and_all_words_take_turns():
    p = para.Paraphrases(("my {colour} {noun}", "the {noun} that is {colour}"), {"grey": ("grey", "gray")},
                         {"mug": ("mug", "coffee cup", "beaker")})
    got = [p.phrase("mug", "grey", k) for k in range(4)]
    assert got == ["my grey mug", "the coffee cup that is grey", "my gray beaker", "the mug that is gray"]
    assert p.phrase("mug", "grey", 1) == got[1]
    assert p.phrase("sofa", "grey", 0) is None and p.phrase("mug", "red", 0) is None


def test_only_looks_the_pair_alone_names_are_rewritten():
    objs = json.dumps([{"id": 0, "category": "mug", "colour": "red"}, {"id": 1, "category": "mug", "colour": "blue"}])
    assert para.paraphrase_eligible("mug", "red", 0, objs)  # the other mug is blue
    twin = json.dumps([{"id": 0, "category": "mug", "colour": "red"}, {"id": 3, "category": "mug", "colour": "red"}])
    assert not para.paraphrase_eligible("mug", "red", 0, twin)  # "my red mug" would name both
    assert not para.paraphrase_eligible("mug", "red", -1, objs)  # a negative: a red mug is in view
    assert para.paraphrase_eligible("bowl", "red", -1, objs)


def test_a_malformed_file_names_its_field(tmp_path):
    f = tmp_path / "p.yaml"
    f.write_text("templates: ['my {noun}']\ncolours: {red: [red]}\nnouns: {mug: [mug]}\n")
    with pytest.raises(para.ParaphraseError, match=r"template 'my \{noun\}' must hold both"):
        para.load_paraphrases(str(f))
    f.write_text("templates: ['my {colour} {noun}']\ncolours: {red: []}\nnouns: {mug: [mug]}\n")
    with pytest.raises(para.ParaphraseError, match=r"'colours.red' must be a non-empty list"):
        para.load_paraphrases(str(f))
    with pytest.raises(para.ParaphraseError, match="not found"):
        para.load_paraphrases(str(tmp_path / "nope.yaml"))


class WordBound(MaskDetector):
    """Finds the red pixels, but only when the expression says 'red <category>' (a detector bound to its words)."""

    def __init__(self, category: str = "block"):
        self.words = f"red {category}"

    def segment(self, rgb, depth, language):
        mask = np.all(rgb == synthetic.COLOURS["red"], axis=-1) & (self.words in language)
        return mask, (2.0 if mask.any() else -1.0)


def _write(root, category: str = "block"):
    cam = synthetic.camera(64, 48)
    rng = np.random.default_rng(0)

    def obj(x, colour):
        return {"xyz": np.array([x, 2.125, 0.5]), "colour": colour, "shape": "block", "radius_px": 3}

    def seen(*pairs):
        return json.dumps([{"id": i, "category": category, "colour": c} for i, c in pairs])

    # (objects drawn, expression, positive, target id, visible objects)
    noun = category.replace("_", " ")
    cases = [
        ([obj(2.125, "red")], f"the red {noun}", True, 0, seen((0, "red"))),  # hit; its paraphrase: a miss
        ([obj(2.375, "red")], f"find the red {noun}", True, 0, seen((0, "red"))),  # the same
        ([obj(2.125, "red")], f"the small red {noun}", True, 0, seen((0, "red"), (1, "red"))),  # not rewritten
        ([obj(2.125, "green")], f"the red {noun}", False, -1, seen((0, "green"))),  # a true negative both ways
    ]
    out = {k: [] for k in ("rgb", "depth", "mask", "positive", "expression", "K", "T_world_cam", "target_xyz",
                           "category", "colour", "objects", "target_id")}
    for objects, expr, pos, tid, vis in cases:
        rgb, depth, masks = synthetic.render(cam, objects, rng)
        out["rgb"].append(rgb)
        out["depth"].append(depth.astype(np.float16))
        out["mask"].append(masks[0] if pos else np.zeros_like(masks[0]))
        out["positive"].append(pos)
        out["expression"].append(expr)
        out["K"].append(cam.intrinsics.K)
        out["T_world_cam"].append(cam.T_world_cam)
        out["target_xyz"].append([2.125, 2.125, 0.5] if pos else [np.nan] * 3)
        out["category"].append(category)
        out["colour"].append("red")
        out["objects"].append(vis)
        out["target_id"].append(tid)
    root.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(root / "test-0000.npz", **{k: np.array(v) for k, v in out.items()})
    (root / "manifest.json").write_text(json.dumps({"resolution": 0.25}))
    return root


def _cfg(data, out, paraphrases):
    from omegaconf import OmegaConf

    return OmegaConf.create({"detector": {"name": "wordbound"}, "data": str(data), "split": "test", "limit": None,
                             "resolution": None, "hit_radius": 1.5, "null_policy": "reported", "curve_bins": 5,
                             "evidence_knots": 16, "progress": False, "out": str(out), "paraphrases": paraphrases})


def test_stats_scores_the_rewritable_looks_with_both_phrasings(tmp_path, capsys):
    data = _write(tmp_path / "d")
    f = tmp_path / "p.yaml"
    f.write_text("templates: ['my {colour} {noun}', '{noun} that is {colour}']\ncolours: {red: [red]}\n"
                 "nouns: {block: [cube]}\n")
    cfg = _cfg(data, tmp_path / "out", str(f))
    result = stats.run(cfg, out_dir=str(tmp_path / "out"), detector=WordBound())
    p = result["summary"]["paraphrase"]
    assert p["looks"] == 3  # the look beside a second red block keeps its canonical expression only
    assert p["canonical"]["tpr"] == 1.0 and p["paraphrased"]["tpr"] == 0.0 and p["tpr_ratio"] == 0.0
    assert p["canonical"]["tnr"] == p["paraphrased"]["tnr"] == 1.0
    assert p["examples"] == ["my red cube", "cube that is red", "cube that is red"]
    assert "paraphrases (3 looks): TPR 0.000 vs canonical 1.000" in capsys.readouterr().out
    assert result["summary"]["tpr"] == 1.0  # the canonical scores of every look are as before


@pytest.mark.parametrize("name", ["other_words", "shipped"])
def test_stats_reads_a_shipped_set_by_its_name(tmp_path, name):
    data = _write(tmp_path / "d", "mug")
    result = stats.run(_cfg(data, tmp_path / "out", name), out_dir=str(tmp_path / "out"), detector=WordBound("mug"))
    p = result["summary"]["paraphrase"]
    assert p["file"] == str(para.NAMED[name]) and p["looks"] == 3
    table = para.load_paraphrases(name)
    assert p["examples"] == [table.phrase("mug", "red", k) for k in (0, 1, 3)]
    if name == "other_words":  # no "red mug" left in what it says: the word-bound detector finds nothing
        assert p["canonical"]["tpr"] == 1.0 and p["paraphrased"]["tpr"] == 0.0
        assert not any("red" in e.split() or "mug" in e.split() for e in p["examples"])
