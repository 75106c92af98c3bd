"""detector=hu: checkpoints, bad input, the mask → (mask, confidence) rule, the plugin."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from lcom.detect.mask_detector import FrameError  # noqa: E402
from lcom_plugins.detectors.hu import HuDetector  # noqa: E402
from lcom_plugins.detectors.hu import checkpoint as ck  # noqa: E402
from lcom_plugins.detectors.hu.model import HuConfig, HuSegmenter  # noqa: E402


@pytest.fixture(scope="module")
def tiny_ckpt(tmp_path_factory):
    torch.manual_seed(0)
    model = HuSegmenter(HuConfig(widths=(4, 8, 8, 8), dim=8, hidden=8, text_hidden=16))
    with torch.no_grad():  # an untrained net's scores are nearly flat; spread them like a trained one's
        for p in model.parameters():
            p.normal_(0.0, 0.6)
    path = tmp_path_factory.mktemp("ckpt") / "tiny.pt"
    ck.save(path, model, (24, 32), {"note": "test"})
    return path


@pytest.fixture
def det(tiny_ckpt):
    return HuDetector(checkpoint=str(tiny_ckpt))


def _rgb(h=24, w=32):
    return np.random.default_rng(0).integers(0, 255, (h, w, 3), dtype=np.uint8)


def test_checkpoint_loads_with_weights_only(tiny_ckpt):
    raw = torch.load(tiny_ckpt, weights_only=True)
    assert raw["format"] == ck.FORMAT and raw["image_size"] == [24, 32]


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(ck.CheckpointError, match="not found.*python -m lcom.train detector=hu"):
        HuDetector(checkpoint=str(tmp_path / "nope.pt"))


def test_corrupt_checkpoint_is_a_clear_error(tmp_path):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(b"\x00garbage" * 100)
    with pytest.raises(ck.CheckpointError, match="corrupt"):
        HuDetector(checkpoint=str(bad))


def test_truncated_checkpoint_is_a_clear_error(tiny_ckpt, tmp_path):
    cut = tmp_path / "cut.pt"
    cut.write_bytes(tiny_ckpt.read_bytes()[:2000])
    with pytest.raises(ck.CheckpointError):
        HuDetector(checkpoint=str(cut))


def test_foreign_checkpoint_is_refused(tmp_path):
    other = tmp_path / "other.pt"
    torch.save({"state_dict": {}}, other)
    with pytest.raises(ck.CheckpointError, match="not an lcom Hu checkpoint"):
        HuDetector(checkpoint=str(other))


def test_mismatched_weights_are_refused(tiny_ckpt, tmp_path):
    raw = torch.load(tiny_ckpt, weights_only=True)
    raw["config"]["hidden"] = 16
    p = tmp_path / "mismatch.pt"
    torch.save(raw, p)
    with pytest.raises(ck.CheckpointError, match="does not match the model"):
        HuDetector(checkpoint=str(p))


def test_wrong_dtype_and_shape_are_frame_errors(det):
    with pytest.raises(FrameError, match="uint8"):
        det.segment(_rgb().astype(np.float32), None, "the red mug")
    with pytest.raises(FrameError, match="HxWx3"):
        det.segment(_rgb()[..., 0], None, "the red mug")
    with pytest.raises(FrameError, match="aspect ratio"):
        det.segment(_rgb(24, 48), None, "the red mug")
    with pytest.raises(FrameError, match="depth shape"):
        det.segment(_rgb(), np.zeros((5, 5)), "the red mug")


def test_same_aspect_other_size_is_resized(det):
    mask, c = det.segment(_rgb(48, 64), np.ones((48, 64)), "the red mug")
    assert mask.shape == (48, 64) and mask.dtype == bool and np.isfinite(c)


def test_empty_expression_is_an_error(det):
    with pytest.raises(ValueError, match="empty"):
        det.segment(_rgb(), None, "   ")


def test_any_phrasing_is_embedded_once_by_the_sentence_encoder(det):
    # open vocabulary: no word list; the MiniLM embedding of an expression is computed once per expression
    from lcom.detect.text import minilm_encode

    mask, c = det.segment(_rgb(), None, "the chartreuse teapot")
    assert np.isfinite(c) and mask.shape == (24, 32)
    e = det.text_embedding("the chartreuse teapot")
    np.testing.assert_allclose(e, minilm_encode(["the chartreuse teapot"]), atol=1e-6)
    assert det.text_embedding("the chartreuse teapot") is e


def test_confidence_is_mean_over_mask_or_max_when_empty(det):
    s = np.full((24, 32), -3.0, np.float32)
    s[2:4, 2:4] = 2.0  # blob A: 4 px, total 8
    s[10:13, 10:13] = 1.5  # blob B: 9 px, total 13.5 → the strongest component
    s[20, 20] = 5.0  # a single pixel: total 5
    mask, c = det.mask_from_scores(s)
    assert mask.sum() == 9 and mask[11, 11] and c == pytest.approx(1.5)
    s2 = np.full((24, 32), -2.0, np.float32)
    s2[5, 5] = -0.25
    mask, c = det.mask_from_scores(s2)
    assert not mask.any() and c == pytest.approx(-0.25)  # empty: the image's max raw score
    det.component = "peak"  # the blob holding the highest score wins instead
    mask, c = det.mask_from_scores(s)
    assert not mask.any()  # the 5.0 peak is a single pixel < min_pixels → NULL
    s[3, 3] = 6.0
    mask, c = det.mask_from_scores(s)
    assert mask.sum() == 4 and mask[2, 2]
    det.component = "total"
    s3 = np.full((24, 32), -2.0, np.float32)
    s3[5, 5] = 3.0  # one pixel < min_pixels = 2 → NULL, confidence still reported
    mask, c = det.mask_from_scores(s3)
    assert not mask.any() and c == pytest.approx(3.0)


def test_plugin_is_registered():
    from lcom.plugin.host import get_plugin_host

    reg = get_plugin_host().detectors.get("hu")
    assert reg.factory is HuDetector
    assert callable(reg.factory.train_from_config)


def test_plugin_module_does_not_import_torch():
    import subprocess
    import sys

    code = "import sys, lcom_plugins.detectors.hu; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


def test_threshold_null_uses_the_checkpoints_tuned_value(tiny_ckpt, tmp_path):
    raw = torch.load(tiny_ckpt, weights_only=True)
    raw["meta"]["threshold"] = 1.25
    p = tmp_path / "tuned.pt"
    torch.save(raw, p)
    assert HuDetector(checkpoint=str(p)).threshold == 1.25
    assert HuDetector(checkpoint=str(p), threshold=0.5).threshold == 0.5
    assert HuDetector(checkpoint=str(tiny_ckpt)).threshold == 0.0


def test_threshold_sweep_and_choice(tiny_ckpt, tmp_path):
    from lcom.detect.detection_data import iter_samples
    from lcom_plugins.detectors.hu.synthetic import write_dataset
    from lcom_plugins.detectors.hu.tune import choose, sweep

    data = write_dataset(tmp_path / "syn", n_train=0, n_val=6, n_test=0)
    det = HuDetector(checkpoint=str(tiny_ckpt))
    det.image_size = (48, 64)  # the tiny checkpoint was saved for 24x32; same aspect ratio anyway
    rows = sweep(det, iter_samples(data, "val"), [-100.0, 100.0])
    assert rows[0]["tnr"] == 0.0 and rows[1]["tnr"] == 1.0 and rows[1]["tpr"] == 0.0  # all-on / all-off
    assert det.threshold == 0.0  # restored
    rows = [{"threshold": 0.0, "tpr": 0.9, "tnr": 0.7}, {"threshold": 1.0, "tpr": 0.7, "tnr": 0.91},
            {"threshold": 2.0, "tpr": 0.5, "tnr": 0.97}]
    assert choose(rows, 0.9)["threshold"] == 1.0
    assert choose(rows, 0.99)["threshold"] == 2.0  # unreachable → the highest TNR


def test_min_confidence_and_min_pixels_make_weak_masks_null(tiny_ckpt, tmp_path):
    s = np.full((24, 32), -3.0, np.float32)
    s[10:13, 10:13] = 0.4  # a 9-pixel blob, mean raw score 0.4
    det = HuDetector(checkpoint=str(tiny_ckpt), min_confidence=0.5)
    mask, c = det.mask_from_scores(s)
    assert not mask.any() and c == pytest.approx(0.4)  # below min_confidence: NULL, max score reported
    det.min_confidence = 0.3
    mask, c = det.mask_from_scores(s)
    assert mask.sum() == 9 and c == pytest.approx(0.4)
    det.min_pixels = 10
    assert not det.mask_from_scores(s)[0].any()
    # null settings read the checkpoint's tuned values
    raw = torch.load(tiny_ckpt, weights_only=True)
    raw["meta"].update(min_pixels=7, min_confidence=0.25)
    p = tmp_path / "tuned.pt"
    torch.save(raw, p)
    tuned = HuDetector(checkpoint=str(p))
    assert (tuned.min_pixels, tuned.min_confidence) == (7, 0.25)
    plain = HuDetector(checkpoint=str(tiny_ckpt))
    assert plain.min_pixels == 2 and plain.min_confidence == -float("inf")


def test_operating_point_sweep_matches_the_detector(tiny_ckpt, tmp_path):
    """Each (τ, min_pixels, min_confidence) row equals running the detector set to that point."""
    from lcom.detect.detection_data import iter_samples
    from lcom.model.projection import mask_to_point
    from lcom_plugins.detectors.hu.synthetic import write_dataset
    from lcom_plugins.detectors.hu.tune import choose, sweep

    data = write_dataset(tmp_path / "syn", n_train=0, n_val=8, n_test=0)
    det = HuDetector(checkpoint=str(tiny_ckpt))
    det.image_size = (48, 64)
    samples = list(iter_samples(data, "val"))
    scores = [det.scores(s.rgb, s.expression) for s in samples]
    lo, hi = float(min(x.min() for x in scores)), float(max(x.max() for x in scores))
    taus = [lo + (hi - lo) * f for f in (0.3, 0.97)]
    confs = [-np.inf, lo + (hi - lo) * 0.5]
    rows = sweep(det, samples, taus, min_pixels=[1, 30], min_confidence=confs)
    assert len(rows) == 8 and (det.threshold, det.min_pixels) == (0.0, 2)  # restored
    assert len({r["tnr"] for r in rows}) > 1  # the filters change the outcome on these samples
    for r in rows:
        det.threshold, det.min_pixels, det.min_confidence = r["threshold"], r["min_pixels"], r["min_confidence"]
        tn = [mask_to_point(det.mask_from_scores(sc)[0], s.depth, s.camera) is None
              for sc, s in zip(scores, samples) if not s.positive]
        assert r["tnr"] == pytest.approx(np.mean(tn))
    det.threshold, det.min_pixels, det.min_confidence = 0.0, 2, -np.inf
    rows = [{"threshold": 0.0, "min_pixels": 2, "min_confidence": 0.3, "tpr": 0.6, "tnr": 0.92},
            {"threshold": 0.5, "min_pixels": 2, "min_confidence": -np.inf, "tpr": 0.5, "tnr": 0.95},
            {"threshold": 0.0, "min_pixels": 2, "min_confidence": -np.inf, "tpr": 0.8, "tnr": 0.6}]
    assert choose(rows, 0.9) == rows[0]  # the most positives among the points that reach the TNR


# ------------------------------------------------------------------ the trained confidence head
def test_logistic_fit_recovers_the_generating_weights():
    from lcom_plugins.detectors.hu.confidence import Logistic

    rng = np.random.default_rng(0)
    X = rng.normal([1.0, -2.0], [2.0, 0.5], size=(20000, 2))
    z = 1.5 * X[:, 0] - 3.0 * X[:, 1] - 4.0
    y = rng.random(len(X)) < 1 / (1 + np.exp(-z))
    f = Logistic.fit(X, y, l2=1e-6)
    # back from standardised to raw coefficients
    np.testing.assert_allclose(f.w / f.scale, [1.5, -3.0], rtol=0.08)
    np.testing.assert_allclose(f.b - (f.w / f.scale) @ f.mean, -4.0, atol=0.3)
    assert f(np.array([[0.0, 0.0]]))[0] == pytest.approx(1 / (1 + np.exp(4.0)), abs=0.01)
    g = Logistic.from_dict(f.to_dict())
    np.testing.assert_allclose(g(X[:5]), f(X[:5]))


def test_a_quadratic_logistic_reads_the_pairwise_products_by_hand():
    from lcom_plugins.detectors.hu.head import Logistic

    # f = (3, 0) with μ = (1, 2), σ = (2, 1): z = (1, −2), φ = (z1, z2, z1², z1 z2, z2²) = (1, −2, 1, −2, 4)
    m = Logistic([1, 2], [2, 1], [0.5, 0.25, -1.0, 0.125, 0.5], -0.5, quadratic=True)
    logit = 0.5 - 0.5 - 1.0 - 0.25 + 2.0 - 0.5
    assert m(np.array([3.0, 0.0])) == pytest.approx(1 / (1 + np.exp(-logit)))
    back = Logistic.from_dict(m.to_dict())
    assert back.quadratic and back(np.array([3.0, 0.0])) == pytest.approx(m(np.array([3.0, 0.0])))
    old = {k: v for k, v in Logistic([0], [1], [2.0], 0.0).to_dict().items() if k != "quadratic"}
    assert not Logistic.from_dict(old).quadratic  # a head saved before the option reads linear
    with pytest.raises(ValueError, match="quadratic regression on 2 features cannot have 2 weights"):
        Logistic([0, 0], [1, 1], [1, 1], 0.0, quadratic=True)


def test_a_quadratic_fit_learns_what_no_linear_fit_can():
    """y = 1 inside the ring |x| < 1: a linear P(hit) cannot rank it, the quadratic one does."""
    from lcom_plugins.detectors.hu.confidence import auroc
    from lcom_plugins.detectors.hu.head import Logistic

    rng = np.random.default_rng(3)
    X = rng.normal(0, 1, size=(4000, 2))
    y = (X ** 2).sum(1) < 1.0
    lin, quad = Logistic.fit(X, y), Logistic.fit(X, y, quadratic=True)
    assert abs(auroc(lin(X), y) - 0.5) < 0.05
    assert auroc(quad(X), y) > 0.97
    assert not lin.quadratic and quad.quadratic and len(quad.w) == 5


def test_the_reliability_table_and_its_diagram_by_hand(tmp_path):
    from lcom_plugins.detectors.hu.confidence import plot_reliability, reliability

    # bin 0.1–0.2: 0.15, 0.15 (one hit); bin 0.9–1.0: 0.95 and 1.0 (both hits); p = 1 falls in the last bin
    table = reliability([0.15, 0.15, 0.95, 1.0], [1, 0, 1, 1])
    assert [(b["bin"], b["n"]) for b in table] == [("0.1–0.2", 2), ("0.9–1.0", 2)]
    assert table[0]["predicted"] == pytest.approx(0.15) and table[0]["observed"] == 0.5
    assert table[1]["predicted"] == pytest.approx(0.975) and table[1]["observed"] == 1.0
    pred, obs = plot_reliability(table, tmp_path / "rel.png", "test")
    np.testing.assert_allclose(pred, [0.15, 0.975])
    np.testing.assert_allclose(obs, [0.5, 1.0])
    assert (tmp_path / "rel.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="no detections"):
        plot_reliability([], tmp_path / "empty.png")


def test_auroc_equals_the_pairwise_count():
    from lcom_plugins.detectors.hu.confidence import auroc

    rng = np.random.default_rng(1)
    s = rng.integers(0, 5, 60).astype(float)  # many ties
    y = rng.random(60) < 0.4
    pos, neg = s[y], s[~y]
    brute = np.mean([(p > n) + 0.5 * (p == n) for p in pos for n in neg])
    assert auroc(s, y) == pytest.approx(brute)
    assert auroc([1, 2, 3], [False, False, True]) == 1.0 and np.isnan(auroc([1, 2], [True, True]))


def test_confidence_features_by_hand():
    from lcom_plugins.detectors.hu.confidence import features

    s = np.full((40, 40), -4.0, np.float32)
    s[5:7, 5:7] = [[1.0, 2.0], [3.0, 4.0]]
    s[30, 30] = 0.5  # a rival blob far from the mask
    mask = s > 0.75
    depth = np.full((40, 40), 2.0, np.float32)
    f = features(s, mask, depth)
    np.testing.assert_allclose(f, [2.5, 4.0, np.log1p(4), 0.5, np.log(2.0)], rtol=1e-6)
    f0 = features(s, np.zeros_like(mask), depth)  # NULL: image max and the mean of its 16 highest
    top16 = np.sort(s.ravel())[-16:].mean()
    np.testing.assert_allclose(f0, [4.0, top16], rtol=1e-6)


def test_segment_reports_the_checkpoints_head_or_the_raw_score(tiny_ckpt, tmp_path):
    from lcom_plugins.detectors.hu.confidence import ConfidenceHead, Logistic, features

    head = ConfidenceHead(Logistic([0, 0, 0, 0, 0], [1, 1, 1, 1, 1], [0.5, 0, 0, 0, 0], -0.25),
                          Logistic([0, 0], [1, 1], [1.0, 0.0], 0.0))
    raw = torch.load(tiny_ckpt, weights_only=True)
    raw["meta"]["confidence_head"] = head.to_dict()
    p = tmp_path / "head.pt"
    torch.save(raw, p)
    det = HuDetector(checkpoint=str(p))
    plain = HuDetector(checkpoint=str(p), confidence="raw")
    rgb, depth = _rgb(), np.full((24, 32), 1.5)
    s = det.scores(rgb, "the red mug")
    mask, c = det.segment(rgb, depth, "the red mug")
    expected = 1 / (1 + np.exp(-(0.5 * features(s, mask, depth)[0] - 0.25))) if mask.any() else \
        1 / (1 + np.exp(-features(s, mask, depth)[0]))
    assert c == pytest.approx(expected) and 0 < c < 1
    assert plain.segment(rgb, depth, "the red mug")[1] == pytest.approx(det.mask_from_scores(s)[1])
    with pytest.raises(ValueError, match="confidence must be"):
        HuDetector(checkpoint=str(p), confidence="bogus")


def test_the_hit_probability_filter_sweep_by_hand():
    from lcom_plugins.detectors.hu.confidence import ConfidenceHead, Logistic, filter_sweep

    # P(hit) = σ(f0): detections with f0 = 2 (0.88), 0 (0.5), −2 (0.12); one NULL
    head = ConfidenceHead(Logistic([0, 0, 0, 0, 0], [1, 1, 1, 1, 1], [1, 0, 0, 0, 0], 0.0),
                          Logistic([0, 0], [1, 1], [0, 0], 0.0))
    f = lambda x: np.array([x, 0, 0, 0, 0.0])  # noqa: E731
    rows = [(f(2.0), True, True, True),    # a positive, hit, P 0.88
            (f(0.0), True, False, True),   # a positive, wrong place, P 0.5
            (f(-2.0), True, False, False),  # a negative's false positive, P 0.12
            (np.zeros(2), False, False, False)]  # a negative's NULL
    got = {r["min_hit_probability"]: (r["tpr"], r["tnr"]) for r in filter_sweep(head, rows, [0.0, 0.3, 0.9])}
    assert got[0.0] == (0.5, 0.5) and got[0.3] == (0.5, 1.0) and got[0.9] == (0.0, 1.0)


def test_min_hit_probability_makes_unlikely_masks_null(tiny_ckpt, tmp_path):
    from lcom_plugins.detectors.hu.confidence import ConfidenceHead, Logistic

    head = ConfidenceHead(Logistic([0, 0, 0, 0, 0], [1, 1, 1, 1, 1], [0, 0, 0, 0, 0], 0.0),  # P(hit) = 0.5 always
                          Logistic([0, 0], [1, 1], [0, 0], -1.0))  # a NULL's confidence σ(−1)
    raw = torch.load(tiny_ckpt, weights_only=True)
    raw["meta"].update(confidence_head=head.to_dict(), min_hit_probability=0.6, threshold=-1e9)
    p = tmp_path / "filtered.pt"
    torch.save(raw, p)
    rgb, depth = _rgb(), np.full((24, 32), 1.5)
    mask, c = HuDetector(checkpoint=str(p)).segment(rgb, depth, "the red mug")  # every pixel > τ, but P 0.5 < 0.6
    assert not mask.any() and c == pytest.approx(1 / (1 + np.e))
    mask, c = HuDetector(checkpoint=str(p), min_hit_probability=0.4).segment(rgb, depth, "the red mug")
    assert mask.any() and c == pytest.approx(0.5)


def _detector_with_head(ckpt, head, path):
    """A HuDetector on ``ckpt`` with ``head`` as its confidence and every pixel in the mask (τ = −10⁹)."""
    raw = torch.load(ckpt, weights_only=True)
    raw["meta"].update(confidence_head=head.to_dict(), threshold=-1e9)
    torch.save(raw, path)
    return HuDetector(checkpoint=str(path))


# ------------------------------------------------------------------ verification by the auxiliary heads
CLASSES = {"category": ["cup", "teddy_bear"], "colour": ["red", "white", "grey"], "size": ["large", "small"]}


def test_named_classes_are_whole_words_of_the_expression():
    from lcom_plugins.detectors.hu.head import named_classes

    assert named_classes("Find the large WHITE teddy bear!", CLASSES) == {"category": 1, "colour": 1, "size": 0}
    # "cupboard" is not "cup", "reddish" not "red"; nothing named → −1
    assert named_classes("the reddish cupboard", CLASSES) == {"category": -1, "colour": -1, "size": -1}
    assert named_classes("a small cup, grey", CLASSES) == {"category": 0, "colour": 2, "size": 1}
    assert named_classes("the cup", {}) == {"category": -1, "colour": -1, "size": -1}


def test_mask_class_probabilities_weight_each_cell_by_its_mask_pixels():
    from lcom_plugins.detectors.hu.head import mask_class_probabilities

    p = np.zeros((2, 2, 2))  # two classes on a 2×2 stride-4 grid (an 8×8 image)
    p[0] = [[1.0, 0.0], [0.5, 0.5]]
    p[1] = 1 - p[0]
    mask = np.zeros((8, 8), bool)
    mask[0:4, 0:4] = True  # 16 pixels in cell (0, 0)
    mask[4:6, 4:6] = True  # 4 pixels in cell (1, 1)
    q = mask_class_probabilities({"colour": p}, mask)["colour"]
    np.testing.assert_allclose(q, [(16 * 1.0 + 4 * 0.5) / 20, (16 * 0.0 + 4 * 0.5) / 20])
    # a 7×7 image (ceil(7/4) = 2 cells) reads the same cells; a 16×16 mask is resized to 8×8 first
    m2 = np.zeros((8, 8), bool)
    m2[0:4, 0:4] = m2[4:8, 4:8] = True  # cut to 7×7: 16 pixels in cell (0, 0), 9 in cell (1, 1)
    np.testing.assert_allclose(mask_class_probabilities({"colour": p}, m2[:7, :7])["colour"],
                               [(16 + 9 * 0.5) / 25, (9 * 0.5) / 25])
    big = np.kron(mask, np.ones((2, 2), bool))
    np.testing.assert_allclose(mask_class_probabilities({"colour": p}, big)["colour"], q)


def test_verification_features_by_hand():
    from lcom_plugins.detectors.hu.head import VERIFICATION_FEATURES, verification

    q = {"category": np.array([0.5, 0.1, 0.3, 0.1]),  # background, furniture, cup, teddy bear
         "colour": np.array([0.2, 0.0, 0.8]), "size": np.array([0.5, 0.5])}
    f = verification(q, {"category": 0, "colour": 1, "size": -1})
    # the category over the object classes only: 0.3 / 0.4; a zero probability is floored at 1e-4
    np.testing.assert_allclose(f, [np.log(0.75), 1.0, np.log(1e-4), 1.0, 0.0, 0.0])
    assert len(f) == len(VERIFICATION_FEATURES) == 6
    assert verification(q, {}) == [0.0] * 6


def test_a_verifying_head_round_trips_and_checks_its_weights():
    from lcom_plugins.detectors.hu.head import ConfidenceHead, Logistic

    det = Logistic(np.zeros(11), np.ones(11), np.arange(11) / 10, 0.1)
    null = Logistic([0, 0], [1, 1], [1.0, 0.0], 0.0)
    head = ConfidenceHead(det, null, verify=True)
    back = ConfidenceHead.from_dict(head.to_dict())
    assert back.verify and len(head.to_dict()["detection_features"]) == 11
    assert not ConfidenceHead.from_dict(ConfidenceHead(Logistic(np.zeros(5), np.ones(5), np.zeros(5), 0), null)
                                        .to_dict()).verify
    with pytest.raises(ValueError, match="reads 11 features; its features need 5"):
        ConfidenceHead(det, null)
    s, mask = np.zeros((8, 8), np.float32), np.ones((8, 8), bool)
    with pytest.raises(ValueError, match="pass their maps"):
        head(s, mask, None)


@pytest.fixture(scope="module")
def aux_ckpt(tmp_path_factory):
    torch.manual_seed(1)
    model = HuSegmenter(HuConfig(widths=(4, 8, 8, 8), dim=8, hidden=8, text_hidden=16,
                                 aux_classes={"category": 4, "colour": 3, "size": 2}))
    with torch.no_grad():
        for p in model.parameters():
            p.normal_(0.0, 0.6)
    path = tmp_path_factory.mktemp("ckpt") / "aux.pt"
    ck.save(path, model, (24, 32), {"classes": CLASSES})
    return path


def test_segment_with_a_verifying_head_reads_the_auxiliary_heads(aux_ckpt, tmp_path):
    from lcom_plugins.detectors.hu.head import ConfidenceHead, Logistic, features, mask_class_probabilities

    w = np.zeros(11)
    w[5], w[7] = 1.0, 0.5  # P(hit) = σ(log q(category) + 0.5 log q(colour)): the verification alone
    head = ConfidenceHead(Logistic(np.zeros(11), np.ones(11), w, 0.0), Logistic([0, 0], [1, 1], [0, 0], 0.0), True)
    det = _detector_with_head(aux_ckpt, head, tmp_path / "verify.pt")
    rgb, depth = _rgb(), np.full((24, 32), 1.5)
    mask, c = det.segment(rgb, depth, "the red cup")
    assert mask.all()
    model = det.model
    with torch.no_grad():
        e = model.features(torch.from_numpy(rgb).permute(2, 0, 1)[None].float() / 255)
        cat = torch.softmax(model.aux["category"](e), 1)[0].numpy().mean((1, 2))
        col = torch.softmax(model.aux["colour"](e), 1)[0].numpy().mean((1, 2))
    expected = 1 / (1 + np.exp(-(np.log(cat[2] / cat[2:].sum()) + 0.5 * np.log(col[0]))))
    assert c == pytest.approx(expected, rel=1e-5)
    # the features the fitting code collects are the ones segment() scores
    s, aux = det.score_maps(rgb, "the red cup", aux=True)
    f = features(s, mask, depth, aux, det.named_classes("the red cup"))
    assert len(f) == 11 and float(head.detection(f)) == pytest.approx(c)
    assert mask_class_probabilities(aux, mask)["size"].sum() == pytest.approx(1.0)
    # an expression that names nothing the heads know leaves P(hit) at σ(0)
    assert det.segment(rgb, depth, "the thing")[1] == pytest.approx(0.5)


def test_verification_needs_auxiliary_heads(tiny_ckpt, tmp_path):
    from lcom_plugins.detectors.hu.head import ConfidenceHead, Logistic

    det = HuDetector(checkpoint=str(tiny_ckpt))
    with pytest.raises(ValueError, match="no auxiliary heads"):
        det.score_maps(_rgb(), "the red mug", aux=True)
    # a verifying head in a checkpoint whose network has no auxiliary heads is refused at load
    raw = torch.load(tiny_ckpt, weights_only=True)
    raw["meta"]["confidence_head"] = ConfidenceHead(Logistic(np.zeros(11), np.ones(11), np.zeros(11), 0.0),
                                                    Logistic([0, 0], [1, 1], [0, 0], 0.0), True).to_dict()
    p = tmp_path / "no_aux.pt"
    torch.save(raw, p)
    with pytest.raises(ck.CheckpointError, match="auxiliary heads the network lacks"):
        HuDetector(checkpoint=str(p))
    assert HuDetector(checkpoint=str(p), confidence="raw").confidence_head is None


def _looks(folder, n=8, h=24, w=32, seed=2):
    """A detector dataset split ``train`` of ``n`` random images (every second a positive)."""
    rng = np.random.default_rng(seed)
    K = np.tile(np.array([[20.0, 0, w / 2], [0, 20.0, h / 2], [0, 0, 1]]), (n, 1, 1))
    np.savez(folder / "train-0000.npz", rgb=rng.integers(0, 255, (n, h, w, 3), dtype=np.uint8),
             depth=np.full((n, h, w), 1.5, np.float16), mask=np.zeros((n, h, w), bool),
             positive=np.arange(n) % 2 == 0, expression=np.array(["the red cup", "a small teddy bear"] * (n // 2)),
             K=K, T_world_cam=np.tile(np.eye(4), (n, 1, 1)), target_xyz=np.zeros((n, 3)))
    return folder


def test_the_confidence_command_fits_and_reports_a_verifying_head(aux_ckpt, tmp_path):
    from lcom.detect.detection_data import iter_samples
    from lcom_plugins.detectors.hu import confidence as conf

    data = _looks(tmp_path)
    det = HuDetector(checkpoint=str(aux_ckpt))
    peaks = sorted(float(det.scores(s.rgb, s.expression).max()) for s in iter_samples(data, "train"))
    raw = torch.load(aux_ckpt, weights_only=True)
    raw["meta"]["threshold"] = (peaks[3] + peaks[4]) / 2  # half the looks detect something, half are NULL
    p = tmp_path / "fit.pt"
    torch.save(raw, p)
    det = HuDetector(checkpoint=str(p))
    rows = conf.collect(det, iter_samples(data, "train"), verify=True, language=True)
    assert [r[1] for r in rows].count(True) == 4 and len(rows) == 8
    for r, s in zip(rows, iter_samples(data, "train")):  # a detection's 12 features are segment()'s
        sc, aux = det.score_maps(s.rgb, s.expression, aux=True)
        mask, _ = det.mask_from_scores(sc)
        np.testing.assert_allclose(r[0], conf.features(sc, mask, s.depth, aux, det.named_classes(s.expression),
                                                       s.expression))
        assert len(r[0]) == (12 if r[1] else 2)
    assert conf.main(["--data", str(data), "--split", "train", "--checkpoint", str(p), "--write", "--threads", "1"]) == 0
    head = torch.load(p, weights_only=True)["meta"]["confidence_head"]
    assert len(head["detection"]["mean"]) == 12 and head["fitted_on"]["n_looks"] == 8
    assert head["detection"]["quadratic"] and len(head["detection"]["w"]) == 12 + 12 * 13 // 2  # the default
    assert head["detection_features"][-1] == "names_relation"
    assert HuDetector(checkpoint=str(p)).confidence_head.verify and HuDetector(checkpoint=str(p)).confidence_head.language
    assert conf.main(["--data", str(data), "--split", "train", "--checkpoint", str(p), "--write", "--language", "no",
                      "--quadratic", "no"]) == 0
    lin = torch.load(p, weights_only=True)["meta"]["confidence_head"]["detection"]
    assert len(lin["w"]) == 11 and not lin["quadratic"]
    # two --data folders pool their looks (here the same folder twice: every look counted twice)
    assert conf.main(["--data", str(data), str(data), "--split", "train", "--checkpoint", str(p), "--write"]) == 0
    assert torch.load(p, weights_only=True)["meta"]["confidence_head"]["fitted_on"]["n_looks"] == 16
    assert conf.main(["--data", str(data), "--split", "train", "--checkpoint", str(p), "--report",
                      "--plot", str(tmp_path / "rel.png")]) == 0
    assert (tmp_path / "rel.png").read_bytes()[:4] == b"\x89PNG"
    # --verify no fits the five score features only
    assert conf.main(["--data", str(data), "--split", "train", "--checkpoint", str(p), "--write", "--verify", "no"]) == 0
    assert not HuDetector(checkpoint=str(p)).confidence_head.verify


def test_tune_pools_the_validation_samples_of_several_datasets(tiny_ckpt, tmp_path):
    from lcom.detect.detection_data import iter_samples
    from lcom_plugins.detectors.hu.tune import main, sweep

    a, b = (tmp_path / "a", tmp_path / "b")
    a.mkdir(), b.mkdir()
    _looks(a, n=8, seed=3), _looks(b, n=6, seed=4)
    p = tmp_path / "tuned.pt"
    p.write_bytes(tiny_ckpt.read_bytes())
    args = ["--data", str(a), str(b), "--split", "train", "--checkpoint", str(p), "--thresholds", "0,1,2",
            "--target-tnr", "0.5", "--write"]
    assert main(args) == 0
    meta = torch.load(p, weights_only=True)["meta"]
    t = meta["threshold_tuning"]
    assert t["data"] == [str(a), str(b)] and (t["n_pos"], t["n_neg"]) == (4 + 3, 4 + 3)
    det = HuDetector(checkpoint=str(tiny_ckpt), threshold=0.0)
    pooled = sweep(det, [*iter_samples(a, "train"), *iter_samples(b, "train")], [t["threshold"]])
    assert pooled[0]["tpr"] == t["tpr"] and pooled[0]["tnr"] == t["tnr"] and meta["threshold"] == t["threshold"]


def test_tune_with_a_head_per_point_matches_the_gated_detector(aux_ckpt, tmp_path):
    """``tune --head-data``: each (τ, min_pixels, min_confidence, min_hit_probability) row equals the detector
    loaded with that point, the head fitted there and that filter; --write stores all four and the head."""
    from lcom.detect.detection_data import iter_samples
    from lcom.model.projection import mask_to_point
    from lcom_plugins.detectors.hu.confidence import fit
    from lcom_plugins.detectors.hu.tune import gated_sweep, main

    fit_dir, val_dir = tmp_path / "fit", tmp_path / "val"
    fit_dir.mkdir(), val_dir.mkdir()
    _looks(fit_dir, n=16, seed=5), _looks(val_dir, n=16, seed=6)
    det = HuDetector(checkpoint=str(aux_ckpt))
    peaks = sorted(float(det.scores(s.rgb, s.expression).max()) for s in iter_samples(fit_dir, "train"))
    points = [(peaks[4], 2, -np.inf), (peaks[8], 2, -np.inf)]  # most looks detect, or about half
    det.threshold = peaks[4]
    for folder in (fit_dir, val_dir):  # every second positive's target where its mask projects: hits and misses
        z = dict(np.load(folder / "train-0000.npz"))
        for i, s in enumerate(iter_samples(folder, "train")):
            q = mask_to_point(det.mask_from_scores(det.scores(s.rgb, s.expression))[0], s.depth, s.camera)
            if s.positive and q is not None and i % 8 != 2:
                z["target_xyz"][i] = q
            elif s.positive:
                z["target_xyz"][i] = (5.0, 5.0, 0.0)
        np.savez(folder / "train-0000.npz", **z)
    det.threshold = 0.0
    ps = [0.0, 0.3, 0.5, 0.7, 1.0]
    rows, looks = gated_sweep(det, iter_samples(fit_dir, "train"), iter_samples(val_dir, "train"), points, ps,
                              verify=True)
    assert len(rows) == len(points) * len(ps) and set(looks) == set(points)
    assert (det.threshold, det.min_pixels, det.min_hit_probability) == (0.0, 2, 0.0)  # restored
    assert rows[-1]["tnr"] == 1.0 and rows[-1]["tpr"] == 0.0  # P(hit) ≥ 1 never holds: every look NULL
    unfiltered = {(r["threshold"], r["min_pixels"]): (r["tpr"], r["tnr"]) for r in rows if r["min_hit_probability"] == 0}
    changed = [r for r in rows if 0 < r["min_hit_probability"] < 1
               and (r["tpr"], r["tnr"]) != unfiltered[r["threshold"], r["min_pixels"]]]
    assert changed and any(r["tpr"] > 0 for r in changed)  # the filter refuses some masks, not every one
    samples = list(iter_samples(val_dir, "train"))
    for r in rows:
        point = (r["threshold"], r["min_pixels"], r["min_confidence"])
        raw = torch.load(aux_ckpt, weights_only=True)
        head = fit(looks[point], True, r["min_hit_probability"], language=True, quadratic=True)  # gated_sweep's default
        raw["meta"].update(threshold=point[0], min_pixels=point[1], confidence_head=head.to_dict(),
                           min_hit_probability=r["min_hit_probability"])
        p = tmp_path / "gated.pt"
        torch.save(raw, p)
        gated = HuDetector(checkpoint=str(p))
        out = [(s, mask_to_point(gated.segment(s.rgb, s.depth, s.expression)[0], s.depth, s.camera)) for s in samples]
        tn = [q is None for s, q in out if not s.positive]
        hit = [q is not None and np.hypot(*(np.floor(np.array(q[:2]) / 0.25) - np.floor(s.target_xyz[:2] / 0.25))) <= 1.5
               for s, q in out if s.positive]
        assert (r["tnr"], r["tpr"]) == pytest.approx((np.mean(tn), np.mean(hit)))

    p = tmp_path / "tuned.pt"
    p.write_bytes(aux_ckpt.read_bytes())
    args = ["--data", str(val_dir), "--split", "train", "--checkpoint", str(p), "--thresholds",
            ",".join(str(pt[0]) for pt in points), "--min-pixels", "2", "--min-confidence", "none",
            "--head-data", str(fit_dir), "--hit-probabilities", "0,0.3,0.5,0.7,1", "--target-tnr", "0.6", "--write"]
    assert main(args) == 0
    meta = torch.load(p, weights_only=True)["meta"]
    best = meta["threshold_tuning"]
    assert best["tnr"] >= 0.6 and best["head_data"] == [str(fit_dir)]
    assert best["tpr"] == max(r["tpr"] for r in rows if r["tnr"] >= 0.6)
    assert meta["min_hit_probability"] == best["min_hit_probability"]
    assert meta["confidence_head"]["fitted_on"]["operating_point"][0] == pytest.approx(best["threshold"])
    tuned = HuDetector(checkpoint=str(p))
    assert tuned.min_hit_probability == best["min_hit_probability"] and tuned.confidence_head.verify
    # tuning again without a head drops the filter that belonged to the old point
    assert main(["--data", str(val_dir), "--split", "train", "--checkpoint", str(p), "--thresholds", "0", "--write"]) == 0
    assert "min_hit_probability" not in torch.load(p, weights_only=True)["meta"]


def test_the_null_regression_and_the_report_follow_the_hit_probability_filter():
    """With min_hit_probability, a refused mask is a NULL: the NULL regression is fitted on it (its image's
    f_n) and the report scores it with that regression."""
    from lcom_plugins.detectors.hu.confidence import Logistic, fit, report

    rng = np.random.default_rng(3)
    rows = []
    for i in range(60):
        f_null = rng.normal(size=2)
        if i % 3:  # a mask: hit when its first feature is high
            f = rng.normal(size=5)
            rows.append((f, True, bool(f[0] + 0.3 * rng.normal() > 0), bool(i % 2), f_null))
        else:
            rows.append((f_null, False, False, bool(f_null[0] > 0), f_null))
    plain, everything = fit(rows, False, 0.0), fit(rows, False, 1.01)  # no filter / every mask refused
    nul = Logistic.fit(np.stack([r[4] for r in rows if not r[1]]), np.array([r[3] for r in rows if not r[1]]))
    allnul = Logistic.fit(np.stack([r[4] for r in rows]), np.array([r[3] for r in rows]))
    np.testing.assert_allclose(plain.null.w, nul.w)
    np.testing.assert_allclose(everything.null.w, allnul.w)
    np.testing.assert_allclose(plain.detection.w, everything.detection.w)  # P(hit) is fitted on every mask

    p = 0.5
    head = fit(rows, False, p)
    kept = [r for r in rows if r[1] and float(head.detection(r[0])) >= p]
    out = report(head, rows, p)
    assert out["n_detections"] == len(kept) < out["n_masks"] == 40
    assert out["reliability_detections"][0]["predicted"] >= p  # only what the filter keeps is a detection
    c = [float(head.detection(r[0])) if (r[1] and float(head.detection(r[0])) >= p) else float(head.null(r[4]))
         for r in rows]
    from lcom_plugins.detectors.hu.confidence import auroc

    assert out["auroc_all_in_view"] == pytest.approx(auroc(c, [r[3] for r in rows]))
    assert "auroc_masks_hit" not in report(head, rows)  # no filter: every mask is a detection


def test_the_expression_feature_flags_spatial_relations():
    from lcom_plugins.detectors.hu.head import expression_features

    relational = ["the mug on the desk", "look for the small book on your right", "bottle behind you",
                  "the apple on the tv stand in front of you", "a cushion in the box", "the cup next to the lamp"]
    plain = ["find the mug", "where is the yellow book", "can you find the vase", "the teddy bear", "the onion",
             "look for the front door"]  # "on" and "front" inside other words are not relations
    assert [expression_features(e) for e in relational] == [[1.0]] * len(relational)
    assert [expression_features(e) for e in plain] == [[0.0]] * len(plain)


def test_a_language_head_reads_the_expression_and_round_trips(tiny_ckpt, tmp_path):
    from lcom_plugins.detectors.hu.head import ConfidenceHead, Logistic

    w = np.zeros(6)
    w[5] = -2.0  # P(hit) = σ(−2 · names_relation): 0.5 for a plain phrase, σ(−2) for a relational one
    head = ConfidenceHead(Logistic(np.zeros(6), np.ones(6), w, 0.0), Logistic([0, 0], [1, 1], [0, 0], 0.0),
                          language=True)
    back = ConfidenceHead.from_dict(head.to_dict())
    assert (back.verify, back.language) == (False, True) and back.to_dict() == head.to_dict()
    with pytest.raises(ValueError, match="unknown confidence-head features"):
        ConfidenceHead.from_dict({**head.to_dict(), "detection_features": ["mean_score", "names_relation"]})
    det = _detector_with_head(tiny_ckpt, head, tmp_path / "language.pt")
    rgb, depth = _rgb(), np.full((24, 32), 1.5)
    assert det.segment(rgb, depth, "the red mug")[1] == pytest.approx(0.5)
    assert det.segment(rgb, depth, "the red mug on the desk")[1] == pytest.approx(1 / (1 + np.exp(2.0)))
    s = np.zeros((24, 32))
    with pytest.raises(ValueError, match="reads the expression"):
        head(s, np.ones((24, 32), bool), depth)


@pytest.mark.parametrize("tool", ["tune", "confidence"])
def test_the_hu_tools_report_a_missing_dataset_in_one_line(tool, tmp_path):
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", f"lcom_plugins.detectors.hu.{tool}", "--data", str(tmp_path / "none"),
                        "--split", "val"], capture_output=True, text=True, timeout=300)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("error: dataset folder") and "does not exist" in r.stderr
