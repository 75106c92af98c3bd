"""Training command of detector=hu on tiny synthetic shards: the captions of a batch, runs, resumes, negatives=false."""

import json

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from lcom_plugins.detectors.hu import checkpoint as ck  # noqa: E402
from lcom_plugins.detectors.hu.synthetic import write_dataset  # noqa: E402
from lcom_plugins.detectors.hu.train import train  # noqa: E402

TINY = {"widths": [4, 8, 8, 8], "dim": 8, "hidden": 8, "text_hidden": 16}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    return write_dataset(tmp_path_factory.mktemp("syn"), n_train=24, n_val=8, n_test=8, seed=0)


def _cfg(data, **kw):
    c = {"data": str(data), "epochs": 1, "batch_size": 8, "num_threads": 1, "checkpoint_every": 2,
         "limit_val": 8, "model": TINY, "progress_interval": 60}
    c.update(kw)
    return c


def _fake_text(monkeypatch):
    # a fixed embedding per caption (MiniLM itself is exercised by the training runs below)
    import zlib

    from lcom_plugins.detectors.hu import text

    def encode(texts):
        return np.stack([np.random.default_rng(zlib.crc32(t.encode())).standard_normal(384).astype(np.float32)
                         for t in texts])

    monkeypatch.setattr(text, "encode", encode)


@pytest.mark.parametrize("negatives", [True, False])
def test_a_batch_scores_each_image_against_its_objects_and_absent_captions(data, monkeypatch, negatives):
    from lcom.detect.detection_data import load_split
    from lcom_plugins.detectors.hu.batches import FURNITURE, Batches

    _fake_text(monkeypatch)
    d = load_split(data, "train", ("rgb", "mask", "positive", "expression", "segmentation", "objects", "target_id"))
    b = Batches(d, 8, seed=0, flip=False, negatives=negatives, other_objects=3, cross_negatives=2, min_object_pixels=1)
    rgb, pimg, ptxt, pmask, aux = b.batch(0, 0)
    idx = np.sort(np.random.default_rng([0, 0]).permutation(len(b))[:8])
    assert rgb.shape == (8, 3, 48, 64) and len(pimg) == len(ptxt) == len(pmask)
    n_cross = 0
    for j, i in enumerate(idx):
        pairs = [k for k in range(len(pimg)) if pimg[k] == j]
        seg, objs = d["segmentation"][i], json.loads(d["objects"][i])
        # first the image's own expression with its own mask (empty for a negative)
        assert np.array_equal(ptxt[pairs[0]].numpy(), b.emb[b.own[i]])
        assert np.array_equal(pmask[pairs[0]].numpy(), d["mask"][i])
        by_text = {o["expression"]: o for o in objs}
        for k in pairs[1:]:
            caption = next(t for t, e in zip(b.texts, b.emb) if np.array_equal(e, ptxt[k].numpy()))
            if caption in by_text:  # another visible object: its own pixels are the target
                o = by_text[caption]
                assert o["id"] != d["target_id"][i] or not d["positive"][i]
                assert np.array_equal(pmask[k].numpy(), seg == o["id"])
            else:  # a borrowed caption: its category is nowhere in this image, so nothing is the target
                n_cross += 1
                assert caption.split()[-1] not in {o["category"] for o in objs}
                assert not pmask[k].any()
        # auxiliary labels at stride 4: each object's category index + 2, background 0
        cat = aux["category"][j].numpy()
        sub = seg[2::4, 2::4]
        for o in objs:
            if (sub == o["id"]).any():
                assert (cat[sub == o["id"]] == b.classes["category"].index(o["category"]) + 2).all()
        assert (cat[sub == -1] == 0).all() and FURNITURE == 1
    assert (n_cross > 0) == negatives  # the ablation borrows no negative captions


def test_train_writes_a_loadable_model_and_resumes(data, tmp_path):
    out = tmp_path / "run"
    path = train(_cfg(data), str(out))
    model, size, meta = ck.load(path)
    assert size == (48, 64) and meta["negatives"] is True and meta["steps"] == 3 and meta["n_train"] == 24
    assert meta["classes"]["category"] == ["ball", "block"] and set(model.aux) == {"category", "colour", "size"}
    # same folder, more epochs: continues from last.pt instead of starting over
    train(_cfg(data, epochs=2), str(out))
    raw = ck.load_raw(out / "last.pt")
    assert raw["progress"]["global_step"] == 6 and raw["progress"]["epoch"] == 2
    assert len(raw["progress"]["history"]) == 2


def test_resumed_run_equals_an_uninterrupted_one(data, tmp_path):
    a = tmp_path / "a"
    train(_cfg(data, epochs=2, seed=3), str(a))
    b = tmp_path / "b"
    train(_cfg(data, epochs=2, seed=3, max_minutes=1e-9), str(b))  # "killed" after its first step
    assert ck.load_raw(b / "last.pt")["progress"]["global_step"] == 1
    train(_cfg(data, epochs=2, seed=3), str(b))  # the same command again picks up from last.pt
    sa, sb = ck.load_raw(a / "model.pt")["state_dict"], ck.load_raw(b / "model.pt")["state_dict"]
    for k in sa:
        assert torch.allclose(sa[k].float(), sb[k].float(), atol=1e-5), k


def test_init_fine_tunes_a_trained_model_with_a_new_schedule(data, tmp_path):
    first = train(_cfg(data, seed=1), str(tmp_path / "first"))
    start = ck.load_raw(first)
    # lr 1e-12: the fine-tune keeps the weights it starts from (a fresh model would differ everywhere;
    # batch-norm running statistics still move)
    path = train(_cfg(data, init=first, lr=1e-12), str(tmp_path / "ft"))
    tuned = ck.load_raw(path)
    for k, v in start["state_dict"].items():
        if "running_" in k or "num_batches" in k:
            continue
        assert torch.allclose(v.float(), tuned["state_dict"][k].float(), atol=1e-6), k
    meta = tuned["meta"]
    assert meta["init"]["path"] == str(ck.resolve(first)) and meta["steps"] == 3  # its own 3 steps, not 3 + 3
    assert meta["init"]["sha256"] == __import__("hashlib").sha256(open(first, "rb").read()).hexdigest()
    assert meta["classes"] == start["meta"]["classes"]
    # a resumed fine-tune keeps the record of where it started
    train(_cfg(data, init=first, epochs=2), str(tmp_path / "ft"))
    assert ck.load_raw(tmp_path / "ft" / "model.pt")["meta"]["init"]["sha256"] == meta["init"]["sha256"]


def test_fine_tuning_on_data_with_a_new_category_grows_the_aux_heads_and_keeps_the_old_rows(data, tmp_path):
    first = train(_cfg(data, seed=1), str(tmp_path / "first"))
    start = ck.load_raw(first)
    dropped = start["meta"]["classes"]["category"][-1]
    # a start that never saw the data's last category (as the shipped weights never saw "basket")
    start["meta"]["classes"]["category"] = start["meta"]["classes"]["category"][:-1]
    w = start["state_dict"]["aux.category.weight"]
    start["state_dict"]["aux.category.weight"] = w[:-1].clone()
    start["state_dict"]["aux.category.bias"] = start["state_dict"]["aux.category.bias"][:-1].clone()
    start["config"]["aux_classes"]["category"] -= 1
    torch.save(start, tmp_path / "older.pt")
    tuned = ck.load_raw(train(_cfg(data, init=str(tmp_path / "older.pt"), lr=1e-12), str(tmp_path / "ft")))
    cats = tuned["meta"]["classes"]["category"]
    assert cats[-1] == dropped and cats[:-1] == start["meta"]["classes"]["category"]
    tw = tuned["state_dict"]["aux.category.weight"]
    assert tw.shape[0] == w.shape[0] and tuned["config"]["aux_classes"]["category"] == w.shape[0]
    assert torch.allclose(tw[:-1], w[:-1], atol=1e-6)  # lr 1e-12: the old rows are where they were


def test_grown_aux_heads_predict_the_old_classes_as_before():
    from lcom_plugins.detectors.hu.model import HuConfig, HuSegmenter
    from lcom_plugins.detectors.hu.train import grow_aux_heads, grow_classes

    classes = {"category": ["bowl", "mug"], "colour": ["red"], "size": ["small"]}
    objs = [json.dumps([{"category": "mug", "colour": "red", "size": "small"},
                        {"category": "basket", "colour": "brown", "size": "small"}])]
    grown, added = grow_classes(classes, objs)
    assert grown == {"category": ["bowl", "mug", "basket"], "colour": ["red", "brown"], "size": ["small"]}
    assert added == {"category": 1, "colour": 1, "size": 0}
    torch.manual_seed(0)
    m = HuSegmenter(HuConfig(aux_classes={"category": 4, "colour": 1, "size": 1}, **TINY)).eval()
    x = torch.randn(1, TINY["dim"], 6, 8)
    before = {k: h(x) for k, h in m.aux.items()}
    grow_aux_heads(m, {"category": 1, "colour": 1, "size": 0})
    after = {k: h(x) for k, h in m.aux.items()}
    assert after["category"].shape[1] == 5 and after["colour"].shape[1] == 2 and after["size"].shape[1] == 1
    for k in before:
        assert torch.allclose(after[k][:, :before[k].shape[1]], before[k], atol=1e-6), k
    # a new class starts at the old classes' mean bias, with no weight on the features
    assert torch.allclose(after["category"][:, 4], m.aux["category"].bias[:4].mean().expand(1, 6, 8).detach())


def test_init_from_a_missing_checkpoint_or_other_image_size_is_refused(data, tmp_path):
    with pytest.raises(ck.CheckpointError, match="not found"):
        train(_cfg(data, init=str(tmp_path / "nope.pt")), str(tmp_path / "a"))
    other = write_dataset(tmp_path / "big", n_train=8, n_val=4, n_test=4, seed=0, width=128, height=96)
    first = train(_cfg(other), str(tmp_path / "b"))
    with pytest.raises(ValueError, match=r"train.init .* \(96, 128\) images"):
        train(_cfg(data, init=first), str(tmp_path / "c"))


def test_without_negatives_trains_on_positives_only(data, tmp_path):
    path = train(_cfg(data, negatives=False), str(tmp_path / "noneg"))
    meta = ck.load(path)[2]
    assert meta["negatives"] is False and 0 < meta["n_train"] < 24


def test_the_training_device_is_named_or_found_and_cpu_training_is_unchanged_by_it(data, tmp_path):
    from lcom_plugins.detectors.hu.train import training_device

    assert training_device("cpu") == torch.device("cpu")
    assert training_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="must be auto, cpu, cuda or cuda:N"):
        training_device("tpu")
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="torch sees no CUDA GPU; use train.device=cpu"):
            training_device("cuda")
    # the shipped weights were trained before the option existed: device=cpu must give the same weights as a
    # run that never moves a tensor, i.e. device=auto on this CPU-only machine, bit for bit
    a = ck.load_raw(train(_cfg(data, seed=4, device="cpu"), str(tmp_path / "cpu")))
    assert a["meta"]["device"] == "cpu"
    if not torch.cuda.is_available():
        b = ck.load_raw(train(_cfg(data, seed=4, device="auto"), str(tmp_path / "auto")))
        assert all(torch.equal(a["state_dict"][k], b["state_dict"][k]) for k in a["state_dict"])


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU (train.device=cuda)")
def test_training_on_the_gpu_gives_a_cpu_checkpoint_that_resumes_anywhere(data, tmp_path):
    out = tmp_path / "gpu"
    train(_cfg(data, epochs=2, seed=3, device="cuda", max_minutes=1e-9), str(out))  # stopped after one step
    raw = ck.load_raw(out / "last.pt")
    assert raw["meta"]["device"].startswith("cuda") and all(v.device.type == "cpu" for v in raw["state_dict"].values())
    path = train(_cfg(data, epochs=2, seed=3, device="cpu"), str(out))  # resumed on the CPU
    model, _, meta = ck.load(path)
    assert meta["steps"] == 6 and np.isfinite(meta["val"]["tnr"])


def test_lcom_train_app_dispatches_by_detector_name(data, tmp_path):
    from lcom.run.config import compose
    from lcom.tools import train as app

    cfg = compose(config_name="train", overrides=["detector=hu", f"train.data={data}", "train.epochs=1",
                                                  "train.batch_size=8", "train.num_threads=1", "train.limit_val=8",
                                                  *[f"train.model.{k}={v}" for k, v in TINY.items()]])
    assert cfg.train.negatives is True  # the hu plugin's training config was chosen from detector=hu
    path = app.run(cfg, out_dir=str(tmp_path / "app"))
    assert ck.load(path)[2]["n_train"] == 24


def test_a_detector_without_training_is_refused():
    from lcom.tools.train import NotTrainableError, trainer_for

    with pytest.raises(NotTrainableError, match="no training command"):
        trainer_for("simulated")


def test_attribute_swaps_name_a_visible_category_in_another_colour(data, monkeypatch):
    from lcom.detect.detection_data import load_split
    from lcom_plugins.detectors.hu.batches import Batches

    _fake_text(monkeypatch)
    d = load_split(data, "train", ("rgb", "mask", "positive", "expression", "segmentation", "objects", "target_id"))
    for negatives in (True, False):
        b = Batches(d, 8, seed=0, flip=False, negatives=negatives, min_object_pixels=1)
        n_neg = n_pos = 0
        for i in range(len(b)):
            objs = json.loads(d["objects"][i])
            for k in range(6):
                got = b._swap(i, np.random.default_rng([i, k]), d["segmentation"][i])
                if got is None:
                    continue
                t, mask = got
                _, colour, shape = b.texts[t].split()
                assert shape in {o["category"] for o in objs}  # a category that is in view ...
                match = [o for o in objs if o["category"] == shape and o["colour"] == colour]
                if match:  # ... in a colour one visible object has: that object is the target
                    assert len(match) == 1 and np.array_equal(mask, d["segmentation"][i] == match[0]["id"])
                    n_pos += 1
                else:  # ... in a colour none has: a hard negative
                    assert not mask.any()
                    n_neg += 1
        assert n_pos > 0 and (n_neg > 0) == negatives  # the ablation keeps only the positives


def test_varied_phrasing_says_a_caption_another_way_with_the_same_target(data, monkeypatch):
    from lcom.detect import phrasing
    from lcom.detect.detection_data import load_split
    from lcom_plugins.detectors.hu.batches import Batches, reworded
    from lcom_plugins.shared.vocabulary import parse

    _fake_text(monkeypatch)
    d = load_split(data, "train", ("rgb", "mask", "positive", "expression", "segmentation", "objects", "target_id"))
    kw = dict(seed=0, flip=False, other_objects=3, cross_negatives=2, min_object_pixels=1)
    canon = Batches(d, 8, **kw)
    varied = Batches(d, 8, phrasing="varied", variants_per_caption=4, variant_share=0.5, **kw)
    assert not canon.alternatives and varied.alternatives
    _, pi0, pt0, pm0, _ = canon.batch(0, 1)
    _, pi1, pt1, pm1, _ = varied.batch(0, 1)
    # the same images, pairs and masks: only the words change, never what they name
    assert torch.equal(pi0, pi1) and torch.equal(pm0, pm1)

    def said(b, e):
        return next(t for t, x in zip(b.texts, b.emb) if np.array_equal(x, e.numpy()))

    changed = 0
    for e0, e1 in zip(pt0, pt1):
        a, b = said(canon, e0), said(varied, e1)
        if a != b:
            changed += 1
            assert b in reworded(a, 4, seed=0)
            said_b, spec = f" {b} ", parse(a)  # the same attributes, the colour maybe in a shade of it
            assert "size" not in spec or f" {spec['size']} " in said_b
            assert "colour" not in spec or any(f" {w} " in said_b for w in phrasing.colour_words(spec["colour"]))
    assert changed > 0
    # a canonical run draws the captions it always drew: the option adds its own RNG
    again = Batches(d, 8, **kw).batch(0, 1)
    assert torch.equal(again[2], pt0)


def test_reworded_keeps_the_viewpoint_relation_and_names():
    from lcom.detect import phrasing
    from lcom_plugins.detectors.hu.batches import reworded

    out = reworded("where is the small red mug on the desk on your left", 50)
    red = phrasing.colour_words("red")
    assert out and all(any(f"small {w} " in o for w in red) and " on the desk on your left" in o for o in out)
    assert "a small red mug on the desk on your left" in out
    assert len(reworded("the red mug", 3)) == 3 and reworded("the red mug", 3) == reworded("the red mug", 3)
    assert reworded("a thing over there", 3) == []
