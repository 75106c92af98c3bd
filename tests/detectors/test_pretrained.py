"""detector=clipseg and detector=owl over tiny random models of the real classes, loaded through the same code as a
real checkpoint: the logits → mask and box → cell paths on rendered looks whose answer is known, detect_many
against single calls, the loading errors, and the runs from the command line."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("transformers")

from lcom.api import ModelUnavailable  # noqa: E402
from lcom.model.projection import RESOLUTION, mask_to_point  # noqa: E402
from lcom_plugins.detectors.pretrained import ClipSegDetector, OwlDetector, hub, random_model  # noqa: E402
from lcom_plugins.detectors.pretrained.owl import pixel_boxes  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


@pytest.fixture(scope="module")
def models(tmp_path_factory):
    root = tmp_path_factory.mktemp("models")
    return {k: str(random_model.write(k, root / k, seed=1)) for k in random_model.KINDS}


@pytest.fixture(scope="module")
def frame():
    rng = np.random.default_rng(0)
    return rng.integers(0, 255, (72, 96, 3), dtype=np.uint8), rng.uniform(1, 3, (72, 96)).astype(np.float32)


@pytest.fixture(scope="module")
def looks(tmp_path_factory):
    """Rendered household search looks with their ground-truth masks, cameras and target positions."""
    pytest.importorskip("mujoco")
    from lcom_plugins.environments.household import dataset

    out = tmp_path_factory.mktemp("looks")
    dataset.main(["--out", str(out), "--scenes", "4", "--samples-per-scene", "10", "--seed", "5", "--width", "160",
                  "--height", "120", "--no-progress", "--looks", "search", "--val-frac", "1", "--test-frac", "0",
                  "--splits", "val"])
    return str(out)


# ------------------------------------------------------------------ loading


def test_the_random_models_are_the_real_classes_and_reload_from_their_folders(models):
    import transformers

    for kind, cls in (("clipseg", "CLIPSegForImageSegmentation"), ("owlv2", "Owlv2ForObjectDetection"),
                      ("owlvit", "OwlViTForObjectDetection")):
        net, processor = hub.load(models[kind], cls, type(random_model.build(kind)[1]).__name__, kind)
        assert isinstance(net, getattr(transformers, cls)) and not net.training
        assert processor.tokenizer("a mug")["input_ids"][0] == processor.tokenizer.bos_token_id
    with pytest.raises(ValueError, match="unknown kind 'yolo'"):
        random_model.build("yolo")
    with pytest.raises(ValueError, match="unknown size 'huge'"):
        random_model.build("clipseg", "huge")


def test_a_folder_holding_another_model_names_the_setting_that_picks_it(models):
    with pytest.raises(ValueError, match=r"holds a model of type owlvit, not owlv2; .* set detector.variant=owlvit"):
        OwlDetector(model=models["owlvit"], variant="owlv2", device="cpu")
    with pytest.raises(ValueError, match="holds a model of type owlv2, not clipseg"):
        ClipSegDetector(model=models["owlv2"], device="cpu")


def test_missing_folders_and_uncached_hub_ids_are_one_clear_error(tmp_path, monkeypatch):
    with pytest.raises(ModelUnavailable, match="detector.model=/no/such/model is not a folder"):
        ClipSegDetector(model="/no/such/model", device="cpu")
    (tmp_path / "empty").mkdir()
    with pytest.raises(ModelUnavailable, match="has no config.json"):
        ClipSegDetector(model=str(tmp_path / "empty"), device="cpu")
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setenv("HF_HOME", str(tmp_path / "hf"))
    with pytest.raises(ModelUnavailable, match=r"lcom-tests/not-a-model is not in the Hugging Face cache and this "
                                               r"machine is offline .*`hf download lcom-tests/not-a-model`"):
        OwlDetector(model="lcom-tests/not-a-model", device="cpu")
    assert issubclass(ModelUnavailable, FileNotFoundError)  # the command line's one-line errors


def test_is_local_tells_folders_from_hub_ids(tmp_path):
    assert hub.is_local(str(tmp_path)) and hub.is_local("./models/x") and hub.is_local("~/x")
    assert not hub.is_local("CIDAS/clipseg-rd64-refined") and not hub.is_local("google/owlv2-base-patch16")


@pytest.mark.parametrize("detector, key, value, says", [
    ("clipseg", "threshold", 1.5, "detector.threshold must be a probability in [0, 1]"),
    ("clipseg", "component", "biggest", "unknown detector.component 'biggest'"),
    ("clipseg", "device", "tpu", "detector.device must be auto, cpu, cuda or cuda:<n>"),
    ("clipseg", "model", " ", "detector.model must be a local model folder or a Hugging Face hub id"),
    ("owl", "variant", "owl3", "unknown detector.variant 'owl3'; choose one of owlv2, owlvit"),
    ("owl", "depth_bin", 0.0, "detector.depth_bin must be a bin width in metres"),
    ("owl", "mode_share", 2.0, "detector.mode_share must be a share in [0, 1]"),
])
def test_bad_options_are_named(detector, key, value, says):
    cls = ClipSegDetector if detector == "clipseg" else OwlDetector
    with pytest.raises(ValueError, match=says.replace("[", r"\[").replace("]", r"\]")):
        cls(**{key: value})


# ------------------------------------------------------------------ clipseg


def test_clipseg_shares_one_image_encoding_and_equals_the_models_own_forward(models, frame):
    import torch

    det = ClipSegDetector(model=models["clipseg"], device="cpu", threshold=0.5)
    rgb, depth = frame
    texts = ["the red mug", "a blue ball on the left"]
    pixels = det.processor.image_processor(images=[rgb], return_tensors="pt")["pixel_values"]
    tok = det.processor.tokenizer(texts, padding=True, return_tensors="pt")
    with torch.inference_mode():
        ours = det._logits(pixels, tok["input_ids"], tok["attention_mask"])
        full = det.model(input_ids=tok["input_ids"], pixel_values=pixels.repeat(2, 1, 1, 1),
                         attention_mask=tok["attention_mask"]).logits
    np.testing.assert_allclose(ours.numpy(), full.numpy(), atol=1e-5)
    many = det.segment_many(rgb, depth, texts)
    for (m, c), t in zip(many, texts):
        m1, c1 = det.segment(rgb, depth, t)
        assert np.array_equal(m, m1) and c == pytest.approx(c1, abs=1e-6)


def test_clipseg_mask_and_confidence_by_hand(models):
    det = ClipSegDetector(model=models["clipseg"], device="cpu", threshold=0.5, min_pixels=3)
    p = np.full((6, 8), 0.1)
    p[1:3, 1:3] = 0.9  # 4 pixels, mean 0.9
    p[4, 6] = 0.7  # a weaker lone pixel: another component
    mask, c = det.mask_from_probabilities(p)
    assert mask.sum() == 4 and mask[1, 1] and c == pytest.approx(0.9)
    small = np.full((6, 8), 0.1)
    small[0, 0] = 0.8  # one pixel < min_pixels: NULL, confidence the image's maximum
    mask, c = det.mask_from_probabilities(small)
    assert not mask.any() and c == pytest.approx(0.8)


def _positives(looks):
    from lcom.detect.detection_data import camera_of, load_split

    d = load_split(looks, "val", ("rgb", "depth", "mask", "positive", "K", "T_world_cam", "target_xyz"))
    h, w = d["mask"].shape[1:]
    for i in np.flatnonzero(d["positive"] & (d["mask"].sum((1, 2)) >= 20)):
        yield (d["rgb"][i], d["depth"][i].astype(np.float32), d["mask"][i],
               camera_of(d["K"][i], d["T_world_cam"][i], h, w), d["target_xyz"][i])


def _exact_share(looks, detect) -> tuple[int, float]:
    n = exact = 0
    for rgb, depth, gt, cam, target in _positives(looks):
        mask, _ = detect(rgb, depth, gt)
        p = mask_to_point(mask, depth, cam)
        n += 1
        exact += p is not None and all(np.floor(p[k] / RESOLUTION) == np.floor(target[k] / RESOLUTION)
                                       for k in (0, 1))
    return n, exact / max(n, 1)


def test_clipseg_logits_on_the_targets_pixels_project_to_the_targets_cell(models, looks):
    import cv2
    import torch

    det = ClipSegDetector(model=models["clipseg"], device="cpu")
    size = det.processor.image_processor.size["height"]

    def detect(rgb, depth, gt):
        small = cv2.resize(gt.astype(np.float32), (size, size), interpolation=cv2.INTER_AREA) > 0.5
        det._logits = lambda *a: torch.from_numpy(np.where(small, 6.0, -6.0)[None].astype(np.float32))
        return det.segment(rgb, depth, "the target")

    n, share = _exact_share(looks, detect)
    assert n >= 8 and share >= 0.8, (n, share)


# ------------------------------------------------------------------ owl


def test_pixel_boxes_by_hand():
    b = np.array([[0.5, 0.25, 0.2, 0.1]])  # centre (0.5, 0.25), 0.2 wide, 0.1 high
    # OWL-ViT: each axis scales by its own side (W = 200, H = 100)
    np.testing.assert_allclose(pixel_boxes(b, (100, 200), "owlvit"), [[80, 20, 120, 30]])
    # OWLv2: the image was padded to a 200×200 square at the bottom: both axes scale by 200
    np.testing.assert_allclose(pixel_boxes(b, (100, 200), "owlv2"), [[80, 40, 120, 60]])
    np.testing.assert_allclose(pixel_boxes(np.array([[0.9, 0.9, 0.6, 0.6]]), (100, 200), "owlvit"),
                               [[120, 60, 200, 100]])  # clipped to the image


@pytest.mark.parametrize("variant", ["owlv2", "owlvit"])
def test_owl_boxes_agree_with_the_processors_post_processing(models, frame, variant):
    import torch

    det = OwlDetector(model=models[variant], variant=variant, device="cpu", threshold=0.0)
    rgb, _ = frame
    h, w = rgb.shape[:2]
    boxes, s = det.scores(rgb, ["the red mug"])
    pixels = det.processor.image_processor(images=[rgb], return_tensors="pt")["pixel_values"]
    tok = det.processor.tokenizer(["the red mug"], padding=True, return_tensors="pt")
    with torch.inference_mode():
        out = det.model(input_ids=tok["input_ids"], pixel_values=pixels, attention_mask=tok["attention_mask"])
    side = (max(h, w), max(h, w)) if variant == "owlv2" else (h, w)
    ref = det.processor.image_processor.post_process_object_detection(out, threshold=0.0, target_sizes=[side])[0]
    best = int(ref["scores"].argmax())
    np.testing.assert_allclose(np.clip(ref["boxes"][best].numpy(), 0, [w, h, w, h]), boxes[int(s[:, 0].argmax())],
                               atol=1e-3)
    assert s.max() == pytest.approx(float(ref["scores"].max()), abs=1e-5)


def test_owl_detect_many_is_one_pass_and_equals_single_calls(models, frame):
    det = OwlDetector(model=models["owlv2"], device="cpu", threshold=0.0)
    rgb, depth = frame
    calls = []
    forward = det.model.forward
    det.model.forward = lambda *a, **k: calls.append(k["input_ids"].shape[0]) or forward(*a, **k)
    texts = ["the red mug", "green", "a book on the shelf"]
    many = det.segment_many(rgb, depth, texts)
    assert calls == [3]
    for (m, c), t in zip(many, texts):
        m1, c1 = det.segment(rgb, depth, t)
        assert np.array_equal(m, m1) and c == pytest.approx(c1, abs=1e-5)


def test_owl_below_the_threshold_is_null_with_its_score(models, frame):
    import torch

    det = OwlDetector(model=models["owlv2"], device="cpu", threshold=0.5)
    rgb, depth = frame
    logits = torch.tensor([[[-2.0, 1.0], [-3.0, -1.0]]])  # 2 boxes × 2 queries: the best scores σ(-2), σ(1)
    boxes = torch.tensor([[[0.5, 0.5, 0.2, 0.2], [0.2, 0.2, 0.1, 0.1]]])
    det.model = lambda **k: SimpleNamespace(logits=logits[..., : len(k["input_ids"])], pred_boxes=boxes)
    (none, c0), (box, c1) = det.boxes(rgb, ["the red mug", "green"])
    assert none is None and c0 == pytest.approx(1 / (1 + np.exp(2.0)))
    np.testing.assert_allclose(box, [38.4, 38.4, 57.6, 57.6])  # OWLv2: the 96×72 image padded to 96×96
    assert c1 == pytest.approx(1 / (1 + np.exp(-1.0)))
    mask, c = det.segment(rgb, depth, "the red mug")
    assert not mask.any() and c == pytest.approx(c0)


@pytest.mark.parametrize("variant", ["owlv2", "owlvit"])
def test_owl_the_targets_box_projects_to_the_targets_cell(models, looks, variant):
    import torch

    det = OwlDetector(model=models[variant], variant=variant, device="cpu")

    def detect(rgb, depth, gt):
        h, w = gt.shape
        vs, us = np.nonzero(gt)
        x0, y0, x1, y1 = us.min(), vs.min(), us.max() + 1, vs.max() + 1
        sx, sy = (max(h, w), max(h, w)) if variant == "owlv2" else (w, h)
        target = [(x0 + x1) / 2 / sx, (y0 + y1) / 2 / sy, (x1 - x0) / sx, (y1 - y0) / sy]
        decoy = [0.5, 0.5, 1.0, 1.0]  # the whole image, scored lower
        out = SimpleNamespace(logits=torch.tensor([[[-1.0], [3.0]]]), pred_boxes=torch.tensor([[decoy, target]]))
        det.model = lambda **k: out
        return det.segment(rgb, depth, "the target")

    n, share = _exact_share(looks, detect)
    assert n >= 8 and share >= 0.8, (n, share)


# ------------------------------------------------------------------ the command line


def _lcom(args, tmp_path, **env):
    e = {**os.environ, "MUJOCO_GL": "egl", "HF_HUB_OFFLINE": "1", **env}
    e.pop("LCOM_TRACEBACK", None)
    return subprocess.run([sys.executable, "-m", "lcom", *args, f"hydra.run.dir={tmp_path}"], cwd=ROOT, env=e,
                          capture_output=True, text=True, timeout=600)


@pytest.mark.slow
@pytest.mark.render
@pytest.mark.parametrize("preset, kind", [("clipseg", "clipseg"), ("owl", "owlv2")])
def test_a_household_search_runs_with_a_local_model(models, tmp_path, preset, kind):
    r = _lcom([f"detector={preset}", f"detector.model={models[kind]}", "tasks=1"], tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    episodes = [json.loads(x) for x in (tmp_path / "episodes.jsonl").read_text().splitlines()]
    main = [e for e in episodes if e["role"] == "main"]
    assert len(main) == 1 and main[0]["detector"] == preset and main[0]["actions"] > 0 and main[0]["error"] is None


@pytest.mark.parametrize("args, says", [
    (["detector=clipseg"], "detector.model=CIDAS/clipseg-rd64-refined is not in the Hugging Face cache"),
    (["detector=owl"], "detector.model=google/owlv2-base-patch16-ensemble is not in the Hugging Face cache"),
    (["detector=owl", "detector.variant=owlvit"], "detector.model=google/owlvit-base-patch32 is not in the"),
    (["detector=vild_clip"], "detector.pretrained=openai of open_clip model ViT-B-32 is not in the cache"),
])
def test_offline_with_nothing_cached_is_one_line_and_exit_2(tmp_path, args, says):
    r = _lcom([*args, "tasks=1"], tmp_path / "run", HF_HOME=str(tmp_path / "hf"))
    assert r.returncode == 2, r.stderr[-2000:]
    assert r.stderr.startswith("error: ") and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert says in r.stderr and ("hf download" in r.stderr or "open_clip.create_model" in r.stderr)


def test_listing_and_help_do_not_import_transformers():
    code = ("import runpy, sys; sys.argv = ['lcom', '{}']\n"
            "try: runpy.run_module('lcom', run_name='__main__')\n"
            "except SystemExit: pass\n"
            "bad = [m for m in ('transformers', 'torch', 'open_clip') if m in sys.modules]; assert not bad, bad")
    for arg in ("plugins", "--help"):
        subprocess.run([sys.executable, "-c", code.format(arg)], check=True, cwd=ROOT, capture_output=True)


def test_the_vild_clip_preset_loads_a_local_checkpoint_through_the_same_code(tmp_path):
    from lcom.model.noise import Calibration
    from lcom.run.config import compose
    from lcom.tools.stats import build_detector

    with pytest.importorskip("lcom.api").hide_triton():
        pytest.importorskip("open_clip")
    import torch

    from lcom_plugins.detectors.vild.backends import OpenClipBackend

    tiny = tmp_path / "lcom-tiny-clip.json"
    tiny.write_text(json.dumps({
        "embed_dim": 32, "vision_cfg": {"image_size": 32, "layers": 1, "width": 32, "head_width": 16,
                                        "patch_size": 8},
        "text_cfg": {"context_length": 77, "vocab_size": 49408, "width": 32, "heads": 2, "layers": 1}}))
    ckpt = tmp_path / "tiny.pt"
    torch.save(OpenClipBackend(str(tiny), pretrained=None).model.state_dict(), ckpt)
    cfg = compose(["detector=vild_clip", "env=household", f"detector.model={tiny}", f"detector.pretrained={ckpt}"])
    assert cfg.detector.backend == "open_clip" and cfg.detector.device == "auto"
    cal = Calibration.from_config(cfg.detector.calibration)
    assert cal.evidence is None and cal.curve is None  # not the MiniLM weights' fitted densities
    det = build_detector(cfg.detector)
    ref = OpenClipBackend(str(tiny), pretrained=str(ckpt))
    np.testing.assert_allclose(det.backend.encode_text(["a mug"]), ref.encode_text(["a mug"]), atol=1e-5)


def test_lcom_stats_fits_g_l_for_clipseg(models, looks, tmp_path, monkeypatch):
    from lcom.tools import stats

    monkeypatch.setattr(sys, "argv", ["lcom.tools.stats", "detector=clipseg", f"detector.model={models['clipseg']}",
                                      "detector.device=cpu", f"data={looks}", "split=val", "progress=false",
                                      f"hydra.run.dir={tmp_path}"])
    stats.main()
    result = json.loads((tmp_path / "stats.json").read_text())
    assert result["summary"]["n_pos"] > 0 and result["summary"]["n_neg"] > 0
    assert set(result["calibration"]) >= {"static", "threshold", "high", "low"}
