"""lcom.tools.stats: TPR / TNR / σ / calibration on a hand-built dataset with a detector of known behaviour."""

import dataclasses
import json
import math

import numpy as np
import pytest

from lcom.detect import calibration
from lcom.detect.detection_data import iter_samples
from lcom.detect.mask_detector import MaskDetector
from lcom.tools import stats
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
    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    assert [r.outcome for r in recs] == ["hit", "hit", "miss", "false_positive", "true_negative"]
    assert (recs[1].dx, recs[1].dy) == (1.0, 0.0)
    s = calibration.summarize(recs)
    assert s["tpr"] == pytest.approx(2 / 3)
    assert s["tnr"] == pytest.approx(1 / 2)
    assert s["sigma"] == pytest.approx((0 + (1 + 0) / 2) / 2)  # mean over hits of (Δx² + Δy²)/2
    assert s["confidence"]["hit"]["mean"] == 2.0 and s["confidence"]["miss"]["mean"] == -1.0


def test_exact_cell_of_each_record_and_its_rate_over_hits(data):
    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    # the hit in the target's cell, the hit one cell east, a null, a false positive, a null
    assert [r.exact_cell for r in recs] == [True, False, False, False, False]
    s = calibration.summarize(recs)
    assert s["exact_cell_rate_of_hits"] == pytest.approx(1 / 2)
    assert "| exact_cell_rate_of_hits | 0.500 |" in stats.table(s, calibration.suggest_calibration(recs))
    # a Record built without the field derives it from (dx, dy); NaN errors (no detection) are not exact
    assert calibration.Record(0, True, True, True, 1.0, 0.0, 0.0, 5, 1.0).exact_cell is True
    assert calibration.Record(0, True, True, True, 1.0, 0.0, -1.0, 5, 1.0).exact_cell is False
    assert calibration.Record(0, True, False, False, 1.0, math.nan, math.nan, 0, 1.0).exact_cell is False
    assert math.isnan(calibration.summarize([recs[2]])["exact_cell_rate_of_hits"])  # no hits


def test_hit_radius_turns_a_far_detection_into_a_miss(data):
    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 0.5, progress=False)
    assert [r.outcome for r in recs][:2] == ["hit", "miss"]


def test_calibration_splits_detections_from_nulls(data):
    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    cal = calibration.suggest_calibration(recs, "reported")
    assert -1.0 < cal["threshold"] <= 2.0
    assert cal["high"]["tpr"] == 1.0 and cal["high"]["tnr"] == 0.0 and cal["high"]["sigma"] == 0.25
    assert cal["low"]["tpr"] == 0.0 and cal["low"]["tnr"] == 1.0
    assert cal["static"] == {"sigma": 0.25, "tpr": pytest.approx(0.667, abs=1e-3), "tnr": 0.5}
    from lcom.model.noise import Calibration

    Calibration.from_config(cal)  # the suggestion is a valid calibration section


def test_stats_app_writes_table_plot_and_calibration(tmp_path):
    torch = pytest.importorskip("torch")
    from lcom.run.config import compose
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

    from lcom.model.noise import Calibration

    section = OmegaConf.to_container(OmegaConf.load(out / "calibration.yaml"))["calibration"]
    cal = Calibration.from_config(section)
    assert set(section) >= {"static", "threshold", "high", "low", "curve"} and cal.curve is not None


def test_stats_refuses_a_detector_without_masks():
    with pytest.raises(TypeError, match="mask detector"):
        stats.build_detector({"name": "simulated"})


def test_curve_is_a_valid_calibration_curve_and_tracks_the_bins(data):
    from lcom.model.noise import Calibration, make_noise_model

    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    cal = calibration.suggest_calibration(recs)
    cal["curve"] = calibration.fit_curve(recs, n_bins=2, prior=0.0)
    c = cal["curve"]
    # bin 1: the two nulls (miss, TN) at c = −1; bin 2: the three detections (hit, hit, FP) at c = 2
    assert c["confidence"] == [-1.0, 2.0]
    assert c["tpr"] == [0.0, 1.0] and c["tnr"] == [1.0, 0.0] and c["sigma"][1] == 0.25
    Calibration.from_config(cal)
    g = make_noise_model(cal, "calibrated")
    assert g(2.0).tpr == 1.0 and g(0.5).tpr == pytest.approx(0.5)


def _rec(i, positive, detected, hit, c):
    return calibration.Record(i, positive, detected, hit, c, 0.0 if hit else math.nan, 0.0 if hit else math.nan, 5, 1.0)


def test_smoothed_density_integrates_to_one_and_peaks_at_the_data():
    import numpy as np

    knots = np.linspace(-2, 4, 61)
    d = calibration.smoothed_density(np.array([1.0] * 50), knots, 0.3)
    assert float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(knots))) == pytest.approx(1.0)
    assert knots[int(np.argmax(d))] == pytest.approx(1.0)
    # a Gaussian of sd 0.3 has density 1/(0.3·√2π) ≈ 1.33 at its mode
    assert d.max() == pytest.approx(1 / (0.3 * math.sqrt(2 * math.pi)), rel=0.05)


def test_fit_evidence_rates_densities_and_a_valid_section():
    import numpy as np

    from lcom.model.evidence import EvidenceParams

    rng = np.random.default_rng(0)
    recs = []
    # 60 hits at c ~ 2, 20 wrong places at c ~ 0.5, 20 misses at c ~ -1; 70 TN at c ~ -2, 30 FP at c ~ 0.5
    for n, pos, det, hit, mu in ((60, True, True, True, 2.0), (20, True, True, False, 0.5),
                                 (20, True, False, False, -1.0), (70, False, False, False, -2.0),
                                 (30, False, True, False, 0.5)):
        recs += [_rec(len(recs), pos, det, hit, float(mu + 0.2 * rng.standard_normal())) for _ in range(n)]
    ev = calibration.fit_evidence(recs, n_knots=80)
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
    ev = calibration.fit_evidence(recs)
    assert ev["counts"]["miss"] == 0 and ev["counts"]["tn"] == 0
    from lcom.model.evidence import RATE_FLOOR

    assert ev["rates"]["tnr"] == RATE_FLOOR
    assert np.allclose(ev["density"]["miss"], ev["density"]["tn"])
    from lcom.model.evidence import EvidenceParams

    EvidenceParams.from_config(ev)  # valid despite the empty events


def _rec(i, positive, detected, hit, c, dx=math.nan, dy=math.nan):
    return calibration.Record(i, positive, detected, hit, c, dx, dy, 5 if detected else 0, 1.0)


def test_sigma_is_the_mean_per_axis_squared_error_of_the_hits_by_hand():
    """σ over hits with Δx ≠ Δy and non-integer errors: ((0.5² + 1.5²)/2 + (2² + 0²)/2) / 2 = 1.625."""
    recs = [_rec(0, True, True, True, 1.0, 0.5, 1.5), _rec(1, True, True, True, 1.0, 2.0, 0.0),
            _rec(2, True, True, False, 1.0, 4.0, 4.0), _rec(3, False, False, False, 0.0)]
    assert calibration.summarize(recs)["sigma"] == pytest.approx(1.625)
    # the curve's per-bin σ shrinks the same per-axis error towards the overall σ: one bin holding both hits
    curve = calibration.fit_curve(recs + [_rec(4, False, False, False, 0.1)], n_bins=2, prior=0.0)
    assert curve["sigma"][-1] == pytest.approx(1.625)


def test_the_evidence_fit_without_a_single_hit_falls_back_to_sigma_one():
    recs = [_rec(i, True, False, False, 0.1 * i) for i in range(6)] + [_rec(6 + i, False, i % 2 == 0, False, 0.2 * i)
                                                                       for i in range(6)]
    assert calibration.fit_evidence(recs)["sigma"] == 1.0


class SlowRedOnly(RedOnly):
    def segment(self, rgb, depth, language):
        import time

        time.sleep(0.003)  # at least 3 ms a frame
        return super().segment(rgb, depth, language)


def test_each_record_times_its_frame_in_milliseconds(tmp_path):
    data = _write(tmp_path / "hand")
    recs = calibration.evaluate_detector(SlowRedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    assert all(3.0 <= r.ms < 10_000 for r in recs)  # milliseconds: not seconds, not microseconds


def test_a_calibration_with_nothing_to_split_on_is_the_static_one_in_both_bins():
    """Every look at one confidence: no threshold separates anything, both bins are the static values."""
    from lcom.model.noise import Calibration

    recs = [_rec(0, True, True, True, 0.5, 0.0, 0.0), _rec(1, True, False, False, 0.5),
            _rec(2, False, False, False, 0.5), _rec(3, False, True, False, 0.5, 1.0, 1.0)]
    cal = calibration.suggest_calibration(recs)
    assert cal["threshold"] == 0.5 and cal["information_gain_bits"] == 0.0
    assert cal["high"] == cal["low"] == cal["static"]
    assert cal["static"]["tpr"] == 0.5 and cal["static"]["tnr"] == 0.5
    Calibration.from_config(cal)


# ----------------------------------------------------------------------------------------------------------
# evaluate: the cell arithmetic, the hit radius's boundary, the pixel count, the progress bar


def test_evaluate_measures_errors_in_cells_of_the_given_resolution(data):
    # at 0.5 m cells the detection at x = 2.375 and the target at x = 2.125 share cell 4: no error
    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.5, 1.5, progress=False)
    assert [(r.dx, r.dy) for r in recs[:2]] == [(0.0, 0.0), (0.0, 0.0)]
    assert [r.exact_cell for r in recs[:2]] == [True, True]
    # a negative has no target: its detection has no error, whatever it found
    assert recs[3].detected and math.isnan(recs[3].dx) and math.isnan(recs[3].dy)


def test_a_detection_exactly_hit_radius_cells_away_is_a_hit(data):
    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.0, progress=False)
    assert [r.outcome for r in recs][:2] == ["hit", "hit"]  # Δ = (1, 0): |Δ| = 1 <= 1
    recs = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 0.999, progress=False)
    assert [r.outcome for r in recs][:2] == ["hit", "miss"]


def test_each_record_counts_the_masks_pixels_and_keeps_the_confidence(data):
    samples = list(iter_samples(data, "test"))
    recs = calibration.evaluate_detector(RedOnly(), samples, 0.25, 1.5, progress=False)
    red = [int(np.all(s.rgb == synthetic.COLOURS["red"], axis=-1).sum()) for s in samples]
    assert [r.pixels for r in recs] == red and red[0] > 0 and red[2] == red[4] == 0
    assert [r.confidence for r in recs] == [2.0, 2.0, -1.0, 2.0, -1.0]
    assert [r.index for r in recs] == [s.index for s in samples]
    assert [r.positive for r in recs] == [True, True, True, False, False]


def test_evaluate_shows_a_progress_bar_only_when_asked(data, capsys):
    calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    assert "stats" not in capsys.readouterr().err
    calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=True)
    assert "stats" in capsys.readouterr().err


# ----------------------------------------------------------------------------------------------------------
# summarize, by hand


def _six():
    """hit (Δ 0), hit (Δx 1), wrong place (Δ (3, 1)), null on a positive, false positive, true negative."""
    recs = [_rec(0, True, True, True, 0.9, 0.0, 0.0), _rec(1, True, True, True, 0.8, 1.0, 0.0),
            _rec(2, True, True, False, 0.5, 3.0, 1.0), _rec(3, True, False, False, 0.1),
            _rec(4, False, True, False, 0.6), _rec(5, False, False, False, 0.0)]
    for r, ms in zip(recs, (2.0, 4.0, 10.0, 1.0, 3.0, 5.0)):
        r.ms = ms
    return recs


def test_summary_of_six_looks_by_hand():
    s = calibration.summarize(_six())
    assert (s["n_pos"], s["n_neg"]) == (4, 2)
    assert s["tpr"] == pytest.approx(2 / 4) and s["tnr"] == pytest.approx(1 / 2)
    assert s["sigma"] == pytest.approx((0 + 0.5) / 2)
    assert s["detection_rate_pos"] == pytest.approx(3 / 4)
    assert s["wrong_place_rate_pos"] == pytest.approx(1 / 4)  # one of the four positives: detected elsewhere
    assert s["sigma_all_detections"] == pytest.approx((0 + 0.5 + (9 + 1) / 2) / 3)
    assert s["exact_cell_rate_of_hits"] == pytest.approx(1 / 2)
    assert s["ms_per_frame"] == pytest.approx(3.5)  # the median of 1, 2, 3, 4, 5, 10
    c = s["confidence"]
    assert {o: c[o]["n"] for o in calibration.OUTCOMES} == {"hit": 2, "miss": 2, "false_positive": 1, "true_negative": 1}
    assert c["hit"] == pytest.approx({"n": 2, "mean": 0.85, "std": 0.05, "p10": 0.81, "median": 0.85, "p90": 0.89})
    # the wrong place (0.5) and the null (0.1) are both misses
    assert c["miss"] == pytest.approx({"n": 2, "mean": 0.3, "std": 0.2, "p10": 0.14, "median": 0.3, "p90": 0.46})
    assert c["false_positive"] == {"n": 1, "mean": 0.6, "std": 0.0, "p10": 0.6, "median": 0.6, "p90": 0.6}


def test_summary_without_positives_negatives_or_looks_is_nan_not_an_error():
    s = calibration.summarize([_rec(0, False, False, False, 0.0)])
    for k in ("tpr", "sigma", "detection_rate_pos", "wrong_place_rate_pos", "sigma_all_detections",
              "exact_cell_rate_of_hits"):
        assert math.isnan(s[k]), k
    assert s["tnr"] == 1.0 and s["confidence"]["hit"] == {"n": 0}
    s = calibration.summarize([_rec(0, True, False, False, 0.0)])
    assert math.isnan(s["tnr"]) and s["tpr"] == 0.0 and s["detection_rate_pos"] == 0.0
    assert math.isnan(calibration.summarize([])["ms_per_frame"])


def test_binary_entropy_in_bits():
    assert calibration._entropy(0.5) == 1.0
    assert calibration._entropy(0.25) == pytest.approx(-(0.25 * math.log2(0.25) + 0.75 * math.log2(0.75)))
    assert calibration._entropy(0.0) == calibration._entropy(1.0) == 0.0
    assert calibration._entropy(-0.1) == calibration._entropy(1.1) == 0.0


# ----------------------------------------------------------------------------------------------------------
# suggest_calibration: the mutual-information threshold by hand


def _eight():
    """8 looks, 4 correct: confident hits and a confident null on a negative; the rest wrong or null."""
    return [_rec(0, True, True, True, 0.9, 0.0, 0.0), _rec(1, True, True, True, 0.8, 1.0, 1.0),
            _rec(2, False, False, False, 0.7), _rec(3, False, True, False, 0.6),
            _rec(4, True, False, False, 0.2), _rec(5, False, False, False, 0.1),
            _rec(6, True, False, False, 0.05), _rec(7, False, True, False, 0.0)]


def _h(p):
    return 0.0 if p in (0, 1) else -(p * math.log2(p) + (1 - p) * math.log2(1 - p))


def test_the_threshold_is_the_split_with_the_most_information_by_hand():
    # correct (in order of confidence): C C C I I C I I. Splitting off the top three leaves 1 of 5 correct
    # below: I(high; correct) = H(1/2) - 5/8·H(1/5) = 0.549 bits; every other split gains less
    cal = calibration.suggest_calibration(_eight())
    assert 0.6 < cal["threshold"] <= 0.7
    assert cal["information_gain_bits"] == pytest.approx(1 - 5 / 8 * _h(1 / 5), abs=1e-4)
    assert cal["high_fraction"] == 0.375 and cal["null_policy"] == "reported"
    # the high bin: both hits (σ = mean of 0 and (1 + 1)/2) and the null on a negative
    assert cal["high"] == {"sigma": 0.5, "tpr": 1.0, "tnr": 1.0}
    # the low bin has no hits: its σ falls back to the static one; 0 of 2 positives, 1 of 3 negatives
    assert cal["low"] == {"sigma": cal["static"]["sigma"], "tpr": 0.0, "tnr": 0.333}
    assert cal["static"] == {"sigma": 0.5, "tpr": 0.5, "tnr": 0.5}


def test_a_low_bin_null_policy_puts_every_null_in_the_low_bin_by_hand():
    # the null at 0.7 now sits below any threshold: the best split keeps the two hits alone above,
    # 2 of the 6 others correct: H(1/2) - 6/8·H(1/3) = 0.311 bits
    cal = calibration.suggest_calibration(_eight(), null_policy="low_bin")
    assert cal["null_policy"] == "low_bin" and cal["high_fraction"] == 0.25
    assert cal["information_gain_bits"] == pytest.approx(1 - 6 / 8 * _h(1 / 3), abs=1e-4)
    assert 0.6 < cal["threshold"] <= 0.8
    assert cal["high"]["tpr"] == 1.0 and cal["high"]["tnr"] == 0.5  # no negatives above: the static TNR


def test_min_fraction_forbids_small_bins_by_hand():
    # with at least 40% of the looks in each bin only the 4 | 4 split is left: 3/4 vs 1/4 correct
    cal = calibration.suggest_calibration(_eight(), min_fraction=0.4)
    assert cal["high_fraction"] == 0.5 and 0.2 < cal["threshold"] <= 0.6
    assert cal["information_gain_bits"] == pytest.approx(1 - _h(1 / 4), abs=1e-4)


def test_equally_good_thresholds_take_the_lowest():
    # 5 wrong looks at 0 and 5 right ones at 1: every threshold in (0, 1] separates them perfectly (1 bit);
    # the candidates are the 5%..95% quantiles, the lowest inside (0, 1] is 0.05
    recs = [_rec(i, False, True, False, 0.0) for i in range(5)] + [_rec(5 + i, True, True, True, 1.0, 0.0, 0.0)
                                                                  for i in range(5)]
    cal = calibration.suggest_calibration(recs)
    assert cal["threshold"] == 0.05 and cal["information_gain_bits"] == 1.0
    assert cal["high"] == {"sigma": 0.05, "tpr": 1.0, "tnr": 0.0}  # σ = 0 floored
    assert calibration.suggest_calibration(recs, sigma_floor=0.2)["high"]["sigma"] == 0.2


def test_a_calibration_of_no_looks_is_the_fallback_static_values():
    cal = calibration.suggest_calibration([])
    assert cal["static"] == cal["high"] == cal["low"] == {"sigma": 1.0, "tpr": 0.5, "tnr": 0.5}
    assert cal["threshold"] == 0.0 and cal["information_gain_bits"] == 0.0


# ----------------------------------------------------------------------------------------------------------
# fit_curve by hand


def _two_bins():
    """At c = 0: a hit (Δ 0), a null, two true negatives; at c = 1: hits with errors 2 and 1, an FP, a TN."""
    return [_rec(0, True, True, True, 0.0, 0.0, 0.0), _rec(1, True, False, False, 0.0),
            _rec(2, False, False, False, 0.0), _rec(3, False, False, False, 0.0),
            _rec(4, True, True, True, 1.0, 2.0, 0.0), _rec(5, True, True, True, 1.0, 1.0, 1.0),
            _rec(6, False, True, False, 1.0), _rec(7, False, False, False, 1.0)]


def test_curve_bins_are_shrunk_towards_the_overall_rates_by_four_pseudo_looks():
    # overall: TPR 3/4, TNR 3/4, σ = (0 + 2 + 1)/3 = 1; each bin: (k + 4·overall) / (n + 4)
    c = calibration.fit_curve(_two_bins(), n_bins=2)
    assert c["confidence"] == [0.0, 1.0]
    assert c["tpr"] == [round((1 + 3) / 6, 4), round((2 + 3) / 6, 4)]
    assert c["tnr"] == [round((2 + 3) / 6, 4), round((1 + 3) / 6, 4)]
    assert c["sigma"] == [round((0 + 4) / 5, 4), round((3 + 4) / 6, 4)]
    # without pseudo-looks each bin is its own rates; σ of a bin of exact hits is floored
    c = calibration.fit_curve(_two_bins(), n_bins=2, prior=0.0)
    assert c["tpr"] == [0.5, 1.0] and c["tnr"] == [1.0, 0.5] and c["sigma"] == [0.05, 1.5]
    assert calibration.fit_curve(_two_bins(), n_bins=2, prior=0.0, sigma_floor=0.3)["sigma"] == [0.3, 1.5]


def test_a_curve_bin_without_positives_or_negatives_keeps_the_overall_rate():
    recs = [_rec(0, True, True, True, 0.0, 1.0, 1.0), _rec(1, True, False, False, 0.0),
            _rec(2, False, False, False, 1.0), _rec(3, False, True, False, 1.0)]
    c = calibration.fit_curve(recs, n_bins=2, prior=0.0)
    assert c["tpr"] == [0.5, 0.5] and c["tnr"] == [0.5, 0.5] and c["sigma"] == [1.0, 1.0]
    # no negatives at all (TNR undefined): 0.5; no hits at all: σ 1
    c = calibration.fit_curve([_rec(0, True, False, False, 0.0), _rec(1, True, False, False, 1.0)], n_bins=2)
    assert c["tnr"] == [0.5, 0.5] and c["sigma"] == [1.0, 1.0] and c["tpr"] == [0.0, 0.0]


def test_curve_knots_are_the_medians_of_quantile_bins():
    recs = [_rec(i, i % 2 == 0, False, False, float(i)) for i in range(10)]
    # quintile edges 1.8, 3.6, 5.4, 7.2: bins {0, 1} {2, 3} {4, 5} {6, 7} {8, 9}
    assert calibration.fit_curve(recs)["confidence"] == [0.5, 2.5, 4.5, 6.5, 8.5]
    # tercile edges 3, 6, and a look at an edge goes to the bin above it: {0, 1, 2} {3, 4, 5} {6..9}
    assert calibration.fit_curve(recs, n_bins=3)["confidence"] == [1.0, 4.0, 7.5]


def test_curve_knots_that_round_to_the_same_value_are_pushed_apart():
    recs = [_rec(0, True, False, False, 0.10001), _rec(1, False, False, False, 0.10004)]
    assert calibration.fit_curve(recs, n_bins=2)["confidence"] == [0.1, 0.101]


def test_a_curve_needs_two_different_confidences():
    for recs in ([], [_rec(0, True, False, False, 0.3), _rec(1, False, False, False, 0.3)]):
        with pytest.raises(ValueError, match="at least two different confidences"):
            calibration.fit_curve(recs)


# ----------------------------------------------------------------------------------------------------------
# smoothed_density against a Gaussian KDE evaluated at the knots


def _kde(c, knots, h):
    d = np.exp(-0.5 * ((knots[:, None] - np.asarray(c)[None, :]) / h) ** 2).sum(1)
    return d / np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(knots))


@pytest.mark.parametrize("h", [0.3, 1.0, 8.0])  # a kernel narrower than, as wide as, wider than the knots
def test_smoothed_density_is_a_gaussian_kde_to_within_the_binning(h):
    knots = np.linspace(-3, 3, 121)
    c = np.random.default_rng(1).normal(0.4, 0.8, 200)
    c = c[np.abs(c) < 2.9]
    assert np.allclose(calibration.smoothed_density(c, knots, h), _kde(c, knots, h), rtol=0.02, atol=1e-3)


def test_smoothed_density_splits_a_point_between_its_two_knots():
    knots = np.arange(0.0, 11.0)  # step 1
    mid = calibration.smoothed_density([4.5], knots, 1.0)
    assert mid[4] == pytest.approx(mid[5]) and mid[3] == pytest.approx(mid[6])
    # a quarter of the way from knot 4 to knot 5: three quarters of its mass at knot 4
    q = calibration.smoothed_density([4.25], knots, 1.0)
    assert q == pytest.approx(_kde_binned([(4, 0.75), (5, 0.25)], knots, 1.0), rel=1e-3, abs=1e-5)
    # looks beyond the knots are counted at the end knots
    assert calibration.smoothed_density([-7.0], knots, 1.0) == pytest.approx(calibration.smoothed_density([0.0], knots, 1.0))
    assert calibration.smoothed_density([99.0], knots, 1.0) == pytest.approx(calibration.smoothed_density([10.0], knots, 1.0))


def _kde_binned(weights, knots, h):
    d = sum(w * np.exp(-0.5 * ((knots - knots[j]) / h) ** 2) for j, w in weights)
    return d / np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(knots))


def test_smoothed_density_bandwidth_is_at_least_half_a_knot_step():
    knots = np.arange(0.0, 11.0)
    d = calibration.smoothed_density([5.0], knots, 1e-6)  # kernel exp(-½ (Δ / ½)²) = exp(-2 Δ²)
    assert d[5] / d[6] == pytest.approx(math.exp(2)) and d[6] / d[7] == pytest.approx(math.exp(6))
    assert d[4] == pytest.approx(d[6])


# ----------------------------------------------------------------------------------------------------------
# fit_evidence: knots, mixing, floors, rates


def _trapz(d, k):
    d, k = np.asarray(d), np.asarray(k)
    return float(np.sum(0.5 * (d[1:] + d[:-1]) * np.diff(k)))


def test_evidence_knots_span_the_central_98_percent_padded_by_two_silverman_bandwidths():
    conf = np.arange(101.0)  # percentiles 1 and 99: 1 and 99
    recs = [_rec(i, i % 2 == 0, False, False, float(c)) for i, c in enumerate(conf)]
    import statistics

    sd = statistics.stdev(conf)  # 29.3, below IQR / 1.34 = 37.3
    h = 0.9 * sd * 101 ** -0.2
    ev = calibration.fit_evidence(recs, n_knots=11)
    k = ev["confidence"]
    assert len(k) == 11
    assert k[0] == pytest.approx(1 - 2 * h, abs=1e-5) and k[-1] == pytest.approx(99 + 2 * h, abs=1e-5)
    assert np.allclose(np.diff(k), (k[-1] - k[0]) / 10, atol=2e-5)


def test_silverman_takes_the_iqr_when_the_tails_are_long():
    # 100 looks, 96 evenly in [0, 1] and 2 far out on each side: sd >> IQR / 1.34
    conf = np.concatenate([np.linspace(0, 1, 96), [-50, -50, 50, 50]])
    recs = [_rec(i, False, False, False, float(c)) for i, c in enumerate(conf)]
    q25, q75 = np.percentile(conf, [25, 75])
    h = 0.9 * (q75 - q25) / 1.34 * 100 ** -0.2
    q1, q99 = np.percentile(conf, [1, 99])
    k = calibration.fit_evidence(recs, n_knots=5)["confidence"]
    assert k[0] == pytest.approx(q1 - 2 * h, abs=1e-5) and k[-1] == pytest.approx(q99 + 2 * h, abs=1e-5)


def test_evidence_knots_stay_distinct_for_a_confidence_that_barely_varies():
    recs = [_rec(i, i % 2 == 0, i % 4 == 0, i % 4 == 0, 0.5 + 1e-8 * i, 0.0, 0.0) for i in range(20)]
    ev = calibration.fit_evidence(recs, n_knots=11)
    k = ev["confidence"]
    # 11 knots 1e-4 apart (what 5 decimals can still tell apart), centred on the looks
    assert k[0] == pytest.approx(0.5 - 5e-4, abs=1e-6) and k[-1] == pytest.approx(0.5 + 5e-4, abs=1e-6)
    assert all(b > a for a, b in zip(k, k[1:]))
    from lcom.model.evidence import EvidenceParams

    EvidenceParams.from_config(ev)


def test_every_evidence_density_integrates_to_one_and_has_a_floor():
    rng = np.random.default_rng(3)
    recs = [_rec(i, True, True, True, float(2 + 0.1 * rng.standard_normal()), 0.0, 0.0) for i in range(50)]
    recs += [_rec(50 + i, False, False, False, float(-2 + 0.1 * rng.standard_normal())) for i in range(50)]
    ev = calibration.fit_evidence(recs, n_knots=64, prior=0.0)
    k = ev["confidence"]
    floor = 0.001 / (k[-1] - k[0])
    for e, d in ev["density"].items():
        assert _trapz(d, k) == pytest.approx(1.0, rel=1e-3), e
        assert min(d) >= 0.999 * floor, e
    # without pseudo-looks a TP density is only the floor where only true negatives were seen
    at = int(np.argmin(np.abs(np.asarray(k) + 2)))
    assert ev["density"]["tp"][at] == pytest.approx(floor, rel=1e-3)
    assert ev["density"]["tn"][at] > 100 * floor
    # events never seen are the pooled density (half the mass at each cluster)
    pooled = np.asarray(ev["density"]["fp"])
    assert np.allclose(ev["density"]["wp"], pooled) and np.allclose(ev["density"]["miss"], pooled)
    top = int(np.argmin(np.abs(np.asarray(k) - 2)))
    assert pooled[at] == pytest.approx(pooled[top], rel=0.1)


def test_evidence_densities_mix_in_the_pooled_one_with_weight_prior_over_n_plus_prior():
    rng = np.random.default_rng(4)
    recs = [_rec(i, True, True, True, float(2 + 0.1 * rng.standard_normal()), 0.0, 0.0) for i in range(15)]
    recs += [_rec(15 + i, False, False, False, float(-2 + 0.1 * rng.standard_normal())) for i in range(15)]
    k = calibration.fit_evidence(recs, prior=0.0)["confidence"]
    floor = 0.001 / (k[-1] - k[0])
    tp0 = np.asarray(calibration.fit_evidence(recs, prior=0.0)["density"]["tp"])
    pooled = np.asarray(calibration.fit_evidence(recs, prior=0.0)["density"]["fp"])
    tp5 = np.asarray(calibration.fit_evidence(recs, prior=5.0)["density"]["tp"])
    w = 5 / (15 + 5)
    assert np.allclose(tp5, (1 - w) * tp0 + w * pooled, rtol=1e-3, atol=floor * 1e-3)
    assert np.allclose(calibration.fit_evidence(recs)["density"]["tp"], tp5)  # the default prior is 5


def test_evidence_rates_floors_and_sigma_by_hand():
    from lcom.model.evidence import RATE_FLOOR

    # 3 hits with errors (1, 0) and (0, 1) and (1, 1): σ = (0.5 + 0.5 + 1)/3; one wrong place; no negatives
    recs = [_rec(0, True, True, True, 1.0, 1.0, 0.0), _rec(1, True, True, True, 1.1, 0.0, 1.0),
            _rec(2, True, True, True, 1.2, 1.0, 1.0), _rec(3, True, True, False, 0.2, 5.0, 0.0)]
    ev = calibration.fit_evidence(recs, n_knots=8)
    assert ev["sigma"] == round(2 / 3, 4)
    assert ev["counts"] == {"tp": 3, "wp": 1, "miss": 0, "fp": 0, "tn": 0}
    # TP 3/4 and WP 1/4 leave no MISS: both scaled down to leave RATE_FLOOR; TNR unknown: 0.5
    s = (1 - RATE_FLOOR)
    assert ev["rates"] == {"tpr": round(0.75 * s, 4), "wrong_place": round(0.25 * s, 4), "tnr": 0.5}
    # a detector that is never right on a negative, and whose hits are exact: floors
    recs = [_rec(0, True, True, True, 1.0, 0.0, 0.0), _rec(1, True, False, False, 0.0),
            _rec(2, False, True, False, 0.5)]
    ev = calibration.fit_evidence(recs, n_knots=8, sigma_floor=0.1)
    assert ev["sigma"] == 0.1
    assert ev["rates"] == {"tpr": 0.5, "wrong_place": RATE_FLOOR, "tnr": RATE_FLOOR}
    with pytest.raises(ValueError, match="at least one look"):
        calibration.fit_evidence([])


def test_evidence_density_values_have_five_significant_digits():
    recs = [_rec(i, i % 3 == 0, i % 2 == 0, i % 6 == 0, math.sin(i), 0.0, 0.0) for i in range(30)]
    ev = calibration.fit_evidence(recs, n_knots=16)
    for d in ev["density"].values():
        assert all(float(f"{v:.5g}") == v for v in d)
    assert all(round(v, 5) == v for v in ev["confidence"])
    assert len(ev["confidence"]) == 16 and all(len(d) == 16 for d in ev["density"].values())


# ----------------------------------------------------------------------------------------------------------
# the table, the YAML, the plots: what a person reads back


def _calibration(recs):
    cal = calibration.suggest_calibration(recs)
    cal["curve"] = calibration.fit_curve(recs, n_bins=2)
    cal["evidence"] = calibration.fit_evidence(recs, n_knots=8)
    return cal


def test_the_table_shows_every_summary_value_and_its_yaml_block_parses_back():
    import yaml

    recs = _six()
    s, cal = calibration.summarize(recs), _calibration(recs)
    md = stats.table(s, cal, "a title")
    lines = md.splitlines()
    assert lines[0] == "## a title" and md.endswith("```\n")
    for row in ("| n_pos | 4 |", "| n_neg | 2 |", "| tpr | 0.500 |", "| tnr | 0.500 |", "| sigma | 0.250 |",
                "| detection_rate_pos | 0.750 |", "| wrong_place_rate_pos | 0.250 |",
                "| sigma_all_detections | 1.833 |", "| exact_cell_rate_of_hits | 0.500 |", "| ms_per_frame | 3.500 |",
                "| hit | 2 | 0.850 | 0.050 | 0.810 | 0.850 | 0.890 |",
                "| false_positive | 1 | 0.600 | 0.000 | 0.600 | 0.600 | 0.600 |"):
        assert row in lines, row
    block = md.split("```yaml\n")[1].split("```")[0]
    back = yaml.safe_load(block)["calibration"]
    assert {k: back[k] for k in ("static", "threshold", "high", "low", "curve")} == {
        k: cal[k] for k in ("static", "threshold", "high", "low", "curve")}
    assert back["evidence"] == {k: cal["evidence"][k] for k in ("sigma", "rates", "counts")}
    assert "suggested calibration (null_policy=reported):" in lines


def test_the_table_without_a_title_curve_or_evidence_and_with_missing_values():
    s = calibration.summarize([_rec(0, False, False, False, 0.0)])
    md = stats.table(s, calibration.suggest_calibration([_rec(0, False, False, False, 0.0)]))
    lines = md.splitlines()
    assert lines[0] == "| metric | value |"
    assert "| tpr | – |" in lines and "| tnr | 1.000 |" in lines and "| n_pos | 0 |" in lines
    assert "| hit | 0 | – | – | – | – | – |" in lines
    assert "  curve:" not in lines and not any(ln.startswith("  evidence:") for ln in lines)


def test_evidence_yaml_parses_back_to_the_section_at_any_indent():
    import yaml

    ev = calibration.fit_evidence(_six(), n_knots=6)
    assert yaml.safe_load(stats.evidence_yaml(ev, indent=0)) == {"evidence": ev}
    text = stats.evidence_yaml(ev, indent=4)
    assert all(ln.startswith("    ") for ln in text.splitlines()) and text.endswith("\n")
    assert yaml.safe_load("calibration:\n" + stats.evidence_yaml(ev)) == {"calibration": {"evidence": ev}}


@pytest.fixture
def figures(monkeypatch):
    """The figures the plot functions close, kept open for the test to read."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    kept = []
    monkeypatch.setattr(plt, "close", lambda fig: kept.append(fig))
    yield kept
    for fig in kept:
        matplotlib.pyplot.figure(fig.number)
    plt.close("all")


def _png_size(path):
    import struct

    with open(path, "rb") as f:
        head = f.read(24)
    assert head[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">II", head[16:24])


def test_the_confidence_plot_histograms_each_outcome(tmp_path, figures):
    recs = _six()
    stats.plot(recs, str(tmp_path / "c.png"), "the title", threshold=0.55)
    assert _png_size(tmp_path / "c.png") == (1100, 396)  # 10 x 3.6 inches at 110 dpi
    (fig,) = figures
    pos, neg = fig.axes
    assert pos.get_title() == "positives (target visible)" and neg.get_title() == "negatives (target absent)"
    assert fig._suptitle.get_text() == "the title"
    assert pos.get_ylabel() == "looks" and pos.get_xlabel() == neg.get_xlabel() == "confidence c"
    labels = [t.get_text() for t in pos.get_legend().get_texts()]
    assert labels == ["hit (2)", "miss (2)", "threshold 0.55"]
    assert [t.get_text() for t in neg.get_legend().get_texts()] == ["true_negative (1)", "false_positive (1)",
                                                                   "threshold 0.55"]
    heights = [sum(p.get_height() for p in c) for c in pos.containers]
    assert heights == [2, 2]
    bars = pos.containers[0]
    assert len(bars) == 39  # 40 edges from the lowest to the highest confidence
    assert bars[0].get_x() == pytest.approx(0.0, abs=1e-5)
    assert bars[-1].get_x() + bars[-1].get_width() == pytest.approx(0.9, abs=1e-5)
    assert [ln.get_xdata()[0] for ln in pos.get_lines()] == [0.55]
    assert [ln.get_color() for ln in pos.get_lines() + neg.get_lines()] == ["k", "k"]  # a black dashed line


def test_the_confidence_plot_without_looks_or_threshold(tmp_path, figures):
    stats.plot([], str(tmp_path / "c.png"))
    (fig,) = figures
    assert fig._suptitle is None and not fig.axes[0].get_lines()
    assert (tmp_path / "c.png").stat().st_size > 0


def test_the_evidence_plot_draws_each_density_and_the_log_ratios(tmp_path, figures):
    ev = calibration.fit_evidence(_six(), n_knots=12)
    stats.plot_evidence(ev, str(tmp_path / "e.png"), "ev")
    assert _png_size(tmp_path / "e.png") == (1100, 396)
    (fig,) = figures
    dens, ratios = fig.axes
    assert [ln.get_label() for ln in dens.get_lines()] == [f"{e} ({ev['counts'][e]})" for e in ev["density"]]
    for ln, e in zip(dens.get_lines(), ev["density"]):
        assert np.allclose(ln.get_xdata(), ev["confidence"]) and np.allclose(ln.get_ydata(), ev["density"][e])
    d = {e: np.asarray(v) for e, v in ev["density"].items()}
    want = [np.log(d["tp"] / d["wp"]), np.log(d["tp"] / d["fp"]), np.log(d["miss"] / d["tn"])]
    lines = [ln for ln in ratios.get_lines() if len(ln.get_xdata()) == 12]
    assert len(lines) == 3 and all(np.allclose(ln.get_ydata(), w) for ln, w in zip(lines, want))
    assert [ln.get_label().split(" (")[0] for ln in lines] == ["log TP / WP", "log TP / FP", "log MISS / TN"]
    assert dens.get_title() == "p(c | e)" and ratios.get_title() == "log likelihood ratios"
    assert dens.get_xlabel() == ratios.get_xlabel() == "confidence c" and fig._suptitle.get_text() == "ev"
    assert dens.get_legend() is not None and ratios.get_legend() is not None
    figures.clear()
    stats.plot_evidence({k: v for k, v in ev.items() if k != "counts"}, str(tmp_path / "e2.png"))
    assert [ln.get_label() for ln in figures[0].axes[0].get_lines()][0] == "tp (?)"
    assert figures[0]._suptitle is None


# ----------------------------------------------------------------------------------------------------------
# records on disk, the detector from a config section, run() and main() in process


def _same(a, b):
    return all(x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
               for x, y in zip(dataclasses.astuple(a), dataclasses.astuple(b))) and type(a) is type(b)


def test_records_written_as_jsonl_load_back(tmp_path):
    recs = _six()
    (tmp_path / "r.jsonl").write_text("".join(json.dumps(dataclasses.asdict(r)) + "\n\n" for r in recs) + "  \n")
    back = stats.load_records(str(tmp_path / "r.jsonl"))
    assert len(back) == len(recs) and all(_same(a, b) for a, b in zip(back, recs))


class Recording(MaskDetector):
    """A mask detector that keeps its constructor's options."""

    def __init__(self, **options):
        self.options = options

    def segment(self, rgb, depth, language):
        return RedOnly.segment(self, rgb, depth, language)


@pytest.fixture
def fake_host(monkeypatch):
    from hydra.core.config_store import ConfigStore

    from lcom.api import hookimpl
    from lcom.plugin import host as plugins_mod
    from lcom.plugin.host import PluginHost

    class Plugin:
        @hookimpl
        def lcom_register_detectors(self, register):
            register("recording", Recording, config={"threshold": 0.5})
            register("notmask", lambda **kw: object())

    monkeypatch.setattr(plugins_mod, "_HOST", PluginHost(extra=[("recording", Plugin())]))
    yield
    for name in ("recording.yaml", "notmask.yaml"):
        ConfigStore.instance().repo.get("detector", {}).pop(name, None)


def test_build_detector_passes_the_options_without_name_or_calibration(fake_host):
    from omegaconf import OmegaConf

    section = {"name": "recording", "threshold": 0.25, "calibration": {"static": {}}}
    det = stats.build_detector(section)
    assert det.options == {"threshold": 0.25}
    assert section == {"name": "recording", "threshold": 0.25, "calibration": {"static": {}}}  # not consumed
    det = stats.build_detector(OmegaConf.create({"name": "recording", "a": 2, "b": "${a}"}))
    assert det.options == {"a": 2, "b": 2} and type(det.options["b"]) is int  # resolved, plain values
    with pytest.raises(TypeError, match="'notmask' is not"):
        stats.build_detector({"name": "notmask"})


def _cfg(data, **kw):
    from omegaconf import OmegaConf

    base = {"detector": {"name": "redonly"}, "data": str(data), "split": "test", "limit": None, "resolution": None,
            "hit_radius": 1.5, "null_policy": "reported", "curve_bins": 5, "evidence_knots": 96, "progress": False,
            "out": None}
    base.update(kw)
    return OmegaConf.create(base)


def test_run_writes_what_it_returns(data, tmp_path, capsys):
    import yaml
    from omegaconf import OmegaConf

    from lcom.model.noise import Calibration

    out = tmp_path / "a" / "b"  # parents created
    result = stats.run(_cfg(data, curve_bins=2, evidence_knots=10), out_dir=str(out), detector=RedOnly())
    assert result["split"] == "test" and result["resolution"] == 0.25 and result["hit_radius"] == 1.5
    assert result["detector"] == {"name": "redonly"} and result["data"] == str(data)
    assert result["summary"]["tpr"] == pytest.approx(2 / 3) and result["summary"]["n_neg"] == 2
    cal = result["calibration"]
    assert len(cal["curve"]["confidence"]) == 2 and len(cal["evidence"]["confidence"]) == 10
    assert cal["null_policy"] == "reported"
    assert json.loads((out / "stats.json").read_text()) == json.loads(json.dumps(result))
    want = calibration.evaluate_detector(RedOnly(), iter_samples(data, "test"), 0.25, 1.5, progress=False)
    back = stats.load_records(str(out / "records.jsonl"))
    assert len(back) == 5 and all(_same(dataclasses.replace(a, ms=0.0), dataclasses.replace(b, ms=0.0))
                                  for a, b in zip(back, want))
    md = (out / "stats.md").read_text()
    assert md.startswith(f"## redonly on {data.name}/test\n") and md == stats.table(result["summary"], cal,
                                                                                  f"redonly on {data.name}/test")
    section = yaml.safe_load((out / "calibration.yaml").read_text())["calibration"]
    assert set(section) == {"static", "threshold", "high", "low", "curve", "evidence"}
    assert section == OmegaConf.to_container(OmegaConf.create({k: cal[k] for k in section}))
    Calibration.from_config(section)
    for f in ("confidence.png", "evidence.png"):
        assert _png_size(out / f) == (1100, 396)
    printed = capsys.readouterr().out
    assert md in printed and f"wrote {out}/stats.json" in printed


def test_run_takes_its_options_from_the_config(data, tmp_path, monkeypatch, capsys):
    (data / "manifest.json").write_text(json.dumps({"resolution": 0.5}))
    monkeypatch.chdir(data.parent)
    out = tmp_path / "o"
    result = stats.run(_cfg(data.name + "/", limit=3, null_policy="low_bin", hit_radius=0.5, out=str(out),
                            progress=True), detector=RedOnly())
    assert result["data"] == str(data)  # a relative path made absolute
    assert result["resolution"] == 0.5 and result["hit_radius"] == 0.5  # the manifest's cells
    assert result["summary"]["n_pos"] == 3 and result["summary"]["n_neg"] == 0  # the first three samples
    assert result["summary"]["tpr"] == pytest.approx(2 / 3)  # 0.5 m cells: the "one cell east" hit is exact
    assert result["calibration"]["null_policy"] == "low_bin"
    assert (out / "stats.md").read_text().startswith(f"## redonly on {data.name}/test")
    assert "stats" in capsys.readouterr().err  # progress=true: a progress bar
    # a resolution given wins over the manifest's
    assert stats.run(_cfg(data, resolution=0.25, out=str(out)), detector=RedOnly())["resolution"] == 0.25


def test_run_shows_progress_unless_told_not_to(data, tmp_path, capsys):
    from omegaconf import OmegaConf

    cfg = _cfg(data)
    OmegaConf.set_struct(cfg, False)
    del cfg["progress"]
    stats.run(cfg, out_dir=str(tmp_path / "o"), detector=RedOnly())
    assert "stats" in capsys.readouterr().err


def test_main_runs_the_stats_app_in_process(data, tmp_path, monkeypatch, capsys, fake_host):
    import sys

    run_dir = tmp_path / "run"
    monkeypatch.setattr(sys, "argv", ["lcom.tools.stats", "detector=recording", f"data={data}", "progress=false",
                                      "curve_bins=2", f"hydra.run.dir={run_dir}"])
    stats.main()
    # no out: Hydra's run directory
    result = json.loads((run_dir / "stats.json").read_text())
    assert result["detector"] == {"name": "recording", "threshold": 0.5}
    assert result["summary"]["n_pos"] == 3 and len(result["calibration"]["curve"]["confidence"]) == 2
    assert "| tpr |" in capsys.readouterr().out


def test_main_reports_a_bad_override_on_one_line(monkeypatch, capsys):
    import sys

    monkeypatch.delenv("LCOM_TRACEBACK", raising=False)
    monkeypatch.setattr(sys, "argv", ["lcom.tools.stats", "detector=nope"])
    with pytest.raises(SystemExit) as e:
        stats.main()
    err = capsys.readouterr().err
    assert e.value.code == 2 and err.startswith("error: ") and err.count("\n") == 1 and "nope" in err


class Witness(RedOnly):
    """RedOnly that keeps what it was given, and reports 0, 1, 2, ... as its confidences."""

    def __init__(self):
        self.seen = []

    def segment(self, rgb, depth, language):
        self.seen.append((rgb, depth, language))
        return super().segment(rgb, depth, language)[0], float(len(self.seen) - 1)


def test_the_detector_sees_each_samples_image_depth_and_expression(data):
    samples = list(iter_samples(data, "test"))
    det = Witness()
    calibration.evaluate_detector(det, samples, 0.25, 1.5, progress=False)
    assert len(det.seen) == len(samples)
    for (rgb, depth, language), s in zip(det.seen, samples):
        assert rgb is s.rgb and depth is s.depth and language == s.expression


def test_run_without_the_optional_keys_uses_their_documented_defaults(data, tmp_path):
    from omegaconf import OmegaConf

    cfg = OmegaConf.create({"detector": {"name": "witness"}, "data": str(data), "split": "test", "hit_radius": 1.5,
                            "progress": False})
    (data / "manifest.json").unlink()  # no resolution anywhere: 0.25 m cells
    result = stats.run(cfg, out_dir=str(tmp_path / "o"), detector=Witness())
    cal = result["calibration"]
    assert result["resolution"] == 0.25 and result["summary"]["n_pos"] == 3  # and no limit
    assert cal["null_policy"] == "reported"
    assert cal["curve"]["confidence"] == [0.0, 1.0, 2.0, 3.0, 4.0]  # 5 bins: one per distinct confidence here
    assert len(cal["evidence"]["confidence"]) == 96


def test_run_takes_curve_bins_and_no_progress_from_the_config(data, tmp_path, capsys):
    result = stats.run(_cfg(data, curve_bins=2), out_dir=str(tmp_path / "o"), detector=Witness())
    assert len(result["calibration"]["curve"]["confidence"]) == 2  # five distinct confidences in two bins
    assert "stats" not in capsys.readouterr().err  # progress=false: no bar


def test_rates_per_split_and_category_by_hand(tmp_path):
    """The six looks labelled by asset split and category: each group's TPR, TNR and exact-cell share of hits
    are those of its own records; the labels come from the dataset's optional arrays, matched by sample index."""
    recs = _six()
    root = tmp_path / "labelled"
    root.mkdir()
    labels = {"asset_split": np.array(["train", "heldout_asset", "heldout_asset", "train", "heldout_asset", ""]),
              "category": np.array(["mug", "mug", "can", "can", "can", "mug"])}
    np.savez_compressed(root / "test-0000.npz", positive=np.zeros(6, bool), **labels)
    got = stats.sample_labels(str(root), "test")
    assert set(got) == {"asset_split", "category"} and list(got["category"]) == list(labels["category"])
    by = stats.by_group(recs, got)
    # train: records 0 (hit, Δ 0) and 3 (null on a positive)
    t = by["asset_split"]["train"]
    assert (t["n_pos"], t["n_neg"], t["tpr"], t["exact_cell_rate_of_hits"]) == (2, 0, 0.5, 1.0) and math.isnan(t["tnr"])
    # heldout_asset: 1 (hit, Δx 1), 2 (wrong place), 4 (false positive)
    h = by["asset_split"]["heldout_asset"]
    assert (h["n_pos"], h["n_neg"], h["tpr"], h["tnr"], h["exact_cell_rate_of_hits"]) == (2, 1, 0.5, 0.0, 0.0)
    assert by["asset_split"][""]["tnr"] == 1.0  # record 5, the true negative
    assert by["category"]["mug"]["tpr"] == 1.0 and by["category"]["can"]["tpr"] == 0.0
    assert "| heldout_asset | 2 | 1 | 0.500 | 0.000 | 0.000 |" in stats.table(
        {**calibration.summarize(recs), "by": by}, calibration.suggest_calibration(recs))
    bare = tmp_path / "bare"
    bare.mkdir()
    np.savez_compressed(bare / "test-0000.npz", positive=np.zeros(6, bool))
    assert stats.sample_labels(str(bare), "test") == {}
