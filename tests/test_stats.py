"""lcom.stats: TPR / TNR / σ / calibration on a hand-built dataset with a detector of known behaviour."""

import json
import math

import numpy as np
import pytest

from lcom import stats
from lcom.detection_data import iter_samples
from lcom.mask_detector import MaskDetector
from lcom_plugins.detectors.hu import synthetic


class RedOnly(MaskDetector):
    """Finds pure-red pixels whatever the expression says (colour-blind to the rest)."""

    def segment(self, rgb, depth, language):
        mask = np.all(rgb == synthetic.COLOURS["red"], axis=-1)
        return mask, (2.0 if mask.any() else -1.0)


def _write(root):
    cam = synthetic.camera(64, 48)
    rng = np.random.default_rng(0)

    def obj(x, colour):
        return {"xyz": np.array([x, 2.125, 0.5]), "colour": colour, "shape": "block", "radius_px": 3}

    # (objects drawn, expression, positive, target_xyz)
    cases = [
        ([obj(2.125, "red")], "the red block", True, (2.125, 2.125)),  # hit, error 0
        ([obj(2.375, "red")], "the red block", True, (2.125, 2.125)),  # hit, one cell east: Δx = +1
        ([obj(2.125, "blue")], "the blue block", True, (2.125, 2.125)),  # miss (null)
        ([obj(2.125, "red")], "the green block", False, (np.nan, np.nan)),  # false positive
        ([obj(2.125, "green")], "the red block", False, (np.nan, np.nan)),  # true negative
    ]
    out = {k: [] for k in ("rgb", "depth", "mask", "positive", "expression", "K", "T_world_cam", "target_xyz")}
    for objects, expr, pos, (tx, ty) in cases:
        rgb, depth, masks = synthetic.render(cam, objects, rng)
        out["rgb"].append(rgb)
        out["depth"].append(depth.astype(np.float16))
        out["mask"].append(masks[0] if pos else np.zeros_like(masks[0]))
        out["positive"].append(pos)
        out["expression"].append(expr)
        out["K"].append(cam.intrinsics.K)
        out["T_world_cam"].append(cam.T_world_cam)
        out["target_xyz"].append([tx, ty, 0.5])
    root.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(root / "test-0000.npz", **{k: np.array(v) for k, v in out.items()})
    (root / "manifest.json").write_text(json.dumps({"resolution": 0.25}))
    return root


@pytest.fixture
def data(tmp_path):
    return _write(tmp_path / "hand")


def test_rates_and_sigma_by_hand(data):
    recs = stats.evaluate(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    assert [r.outcome for r in recs] == ["hit", "hit", "miss", "false_positive", "true_negative"]
    assert (recs[1].dx, recs[1].dy) == (1.0, 0.0)
    s = stats.summarize(recs)
    assert s["tpr"] == pytest.approx(2 / 3)
    assert s["tnr"] == pytest.approx(1 / 2)
    assert s["sigma"] == pytest.approx((0 + (1 + 0) / 2) / 2)  # mean over hits of (Δx² + Δy²)/2
    assert s["confidence"]["hit"]["mean"] == 2.0 and s["confidence"]["miss"]["mean"] == -1.0


def test_exact_cell_of_each_record_and_its_rate_over_hits(data):
    recs = stats.evaluate(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    # the hit in the target's cell, the hit one cell east, a null, a false positive, a null
    assert [r.exact_cell for r in recs] == [True, False, False, False, False]
    s = stats.summarize(recs)
    assert s["exact_cell_rate_of_hits"] == pytest.approx(1 / 2)
    assert "| exact_cell_rate_of_hits | 0.500 |" in stats.table(s, stats.suggest_calibration(recs))
    # a Record built without the field derives it from (dx, dy); NaN errors (no detection) are not exact
    assert stats.Record(0, True, True, True, 1.0, 0.0, 0.0, 5, 1.0).exact_cell is True
    assert stats.Record(0, True, True, True, 1.0, 0.0, -1.0, 5, 1.0).exact_cell is False
    assert stats.Record(0, True, False, False, 1.0, math.nan, math.nan, 0, 1.0).exact_cell is False
    assert math.isnan(stats.summarize([recs[2]])["exact_cell_rate_of_hits"])  # no hits


def test_hit_radius_turns_a_far_detection_into_a_miss(data):
    recs = stats.evaluate(RedOnly(), iter_samples(data, "test"), 0.25, 0.5, progress=False)
    assert [r.outcome for r in recs][:2] == ["hit", "miss"]


def test_calibration_splits_detections_from_nulls(data):
    recs = stats.evaluate(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    cal = stats.suggest_calibration(recs, "reported")
    assert -1.0 < cal["threshold"] <= 2.0
    assert cal["high"]["tpr"] == 1.0 and cal["high"]["tnr"] == 0.0 and cal["high"]["sigma"] == 0.25
    assert cal["low"]["tpr"] == 0.0 and cal["low"]["tnr"] == 1.0
    assert cal["static"] == {"sigma": 0.25, "tpr": pytest.approx(0.667, abs=1e-3), "tnr": 0.5}
    from lcom.noise import Calibration

    Calibration.from_config(cal)  # the suggestion is a valid calibration section


def test_stats_app_writes_table_plot_and_calibration(tmp_path):
    torch = pytest.importorskip("torch")
    from lcom.config import compose
    from lcom_plugins.detectors.hu import checkpoint as ck
    from lcom_plugins.detectors.hu.model import HuConfig, HuSegmenter

    data = synthetic.write_dataset(tmp_path / "syn", n_train=0, n_val=0, n_test=6)
    torch.manual_seed(0)
    model = HuSegmenter(HuConfig(widths=(4, 8, 8, 8), dim=8, hidden=8, text_hidden=16))
    ck.save(tmp_path / "tiny.pt", model, (48, 64), {})
    cfg = compose(["detector=hu", f"detector.checkpoint={tmp_path / 'tiny.pt'}", f"data={data}", "progress=false"],
                  config_name="stats")
    out = tmp_path / "out"
    result = stats.run(cfg, out_dir=str(out))
    assert result["summary"]["n_pos"] + result["summary"]["n_neg"] == 6
    for f in ("stats.json", "stats.md", "calibration.yaml", "confidence.png", "records.jsonl"):
        assert (out / f).stat().st_size > 0
    assert "| tpr |" in (out / "stats.md").read_text()
    # the written calibration is what a detector's config takes: it loads as a Calibration, curve included
    from omegaconf import OmegaConf

    from lcom.noise import Calibration

    section = OmegaConf.to_container(OmegaConf.load(out / "calibration.yaml"))["calibration"]
    cal = Calibration.from_config(section)
    assert set(section) >= {"static", "threshold", "high", "low", "curve"} and cal.curve is not None


def test_stats_refuses_a_detector_without_masks():
    with pytest.raises(TypeError, match="mask detector"):
        stats.build_detector({"name": "simulated"})


def test_curve_is_a_valid_calibration_curve_and_tracks_the_bins(data):
    from lcom.noise import Calibration, make_noise_model

    recs = stats.evaluate(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    cal = stats.suggest_calibration(recs)
    cal["curve"] = stats.fit_curve(recs, n_bins=2, prior=0.0)
    c = cal["curve"]
    # bin 1: the two nulls (miss, TN) at c = −1; bin 2: the three detections (hit, hit, FP) at c = 2
    assert c["confidence"] == [-1.0, 2.0]
    assert c["tpr"] == [0.0, 1.0] and c["tnr"] == [1.0, 0.0] and c["sigma"][1] == 0.25
    Calibration.from_config(cal)
    g = make_noise_model(cal, "calibrated")
    assert g(2.0).tpr == 1.0 and g(0.5).tpr == pytest.approx(0.5)


def _rec(i, positive, detected, hit, c):
    return stats.Record(i, positive, detected, hit, c, 0.0 if hit else math.nan, 0.0 if hit else math.nan, 5, 1.0)


def test_smoothed_density_integrates_to_one_and_peaks_at_the_data():
    import numpy as np

    knots = np.linspace(-2, 4, 61)
    d = stats.smoothed_density(np.array([1.0] * 50), knots, 0.3)
    assert float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(knots))) == pytest.approx(1.0)
    assert knots[int(np.argmax(d))] == pytest.approx(1.0)
    # a Gaussian of sd 0.3 has density 1/(0.3·√2π) ≈ 1.33 at its mode
    assert d.max() == pytest.approx(1 / (0.3 * math.sqrt(2 * math.pi)), rel=0.05)


def test_fit_evidence_rates_densities_and_a_valid_section():
    import numpy as np

    from lcom.evidence import EvidenceParams

    rng = np.random.default_rng(0)
    recs = []
    # 60 hits at c ~ 2, 20 wrong places at c ~ 0.5, 20 misses at c ~ -1; 70 TN at c ~ -2, 30 FP at c ~ 0.5
    for n, pos, det, hit, mu in ((60, True, True, True, 2.0), (20, True, True, False, 0.5),
                                 (20, True, False, False, -1.0), (70, False, False, False, -2.0),
                                 (30, False, True, False, 0.5)):
        recs += [_rec(len(recs), pos, det, hit, float(mu + 0.2 * rng.standard_normal())) for _ in range(n)]
    ev = stats.fit_evidence(recs, n_knots=80)
    assert ev["rates"] == {"tpr": 0.6, "wrong_place": 0.2, "tnr": 0.7}
    assert ev["counts"] == {"tp": 60, "wp": 20, "miss": 20, "fp": 30, "tn": 70}
    p = EvidenceParams.from_config(ev)
    k = np.asarray(ev["confidence"])
    for e, mu in (("tp", 2.0), ("wp", 0.5), ("miss", -1.0), ("fp", 0.5), ("tn", -2.0)):
        row = np.asarray(ev["density"][e])
        assert k[int(np.argmax(row))] == pytest.approx(mu, abs=0.25), e
    # a confident look is TP-like, an unconfident one TN-like
    q = p.densities.at(2.0)
    assert q[0] > 10 * q[4]
    assert p.densities.at(-2.0)[4] > 10 * p.densities.at(-2.0)[0]


def test_fit_evidence_event_never_seen_falls_back_to_the_pooled_density():
    import numpy as np

    # ViLD-like: never NULL, so MISS and TN have no looks
    recs = [_rec(i, i % 2 == 0, True, i % 4 == 0, float(i % 7)) for i in range(40)]
    ev = stats.fit_evidence(recs)
    assert ev["counts"]["miss"] == 0 and ev["counts"]["tn"] == 0
    from lcom.evidence import RATE_FLOOR

    assert ev["rates"]["tnr"] == RATE_FLOOR
    assert np.allclose(ev["density"]["miss"], ev["density"]["tn"])
    from lcom.evidence import EvidenceParams

    EvidenceParams.from_config(ev)  # valid despite the empty events


def _rec(i, positive, detected, hit, c, dx=math.nan, dy=math.nan):
    return stats.Record(i, positive, detected, hit, c, dx, dy, 5 if detected else 0, 1.0)


def test_sigma_is_the_mean_per_axis_squared_error_of_the_hits_by_hand():
    """σ over hits with Δx ≠ Δy and non-integer errors: ((0.5² + 1.5²)/2 + (2² + 0²)/2) / 2 = 1.625."""
    recs = [_rec(0, True, True, True, 1.0, 0.5, 1.5), _rec(1, True, True, True, 1.0, 2.0, 0.0),
            _rec(2, True, True, False, 1.0, 4.0, 4.0), _rec(3, False, False, False, 0.0)]
    assert stats.summarize(recs)["sigma"] == pytest.approx(1.625)
    # the curve's per-bin σ shrinks the same per-axis error towards the overall σ: one bin holding both hits
    curve = stats.fit_curve(recs + [_rec(4, False, False, False, 0.1)], n_bins=2, prior=0.0)
    assert curve["sigma"][-1] == pytest.approx(1.625)


def test_the_evidence_fit_without_a_single_hit_falls_back_to_sigma_one():
    recs = [_rec(i, True, False, False, 0.1 * i) for i in range(6)] + [_rec(6 + i, False, i % 2 == 0, False, 0.2 * i)
                                                                       for i in range(6)]
    assert stats.fit_evidence(recs)["sigma"] == 1.0


class SlowRedOnly(RedOnly):
    def segment(self, rgb, depth, language):
        import time

        time.sleep(0.003)  # at least 3 ms a frame
        return super().segment(rgb, depth, language)


def test_each_record_times_its_frame_in_milliseconds(tmp_path):
    data = _write(tmp_path / "hand")
    recs = stats.evaluate(SlowRedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    assert all(3.0 <= r.ms < 10_000 for r in recs)  # milliseconds: not seconds, not microseconds


def test_a_calibration_with_nothing_to_split_on_is_the_static_one_in_both_bins():
    """Every look at one confidence: no threshold separates anything, both bins are the static values."""
    from lcom.noise import Calibration

    recs = [_rec(0, True, True, True, 0.5, 0.0, 0.0), _rec(1, True, False, False, 0.5),
            _rec(2, False, False, False, 0.5), _rec(3, False, True, False, 0.5, 1.0, 1.0)]
    cal = stats.suggest_calibration(recs)
    assert cal["threshold"] == 0.5 and cal["information_gain_bits"] == 0.0
    assert cal["high"] == cal["low"] == cal["static"]
    assert cal["static"]["tpr"] == 0.5 and cal["static"]["tnr"] == 0.5
    Calibration.from_config(cal)
