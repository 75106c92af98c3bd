import math

import pytest

from lcom.model.noise import Calibration, ConfidenceError, NoiseModel, NoiseParams

HU = {"static": {"sigma": 0.827, "tpr": 0.6, "tnr": 0.918}, "threshold": 1.0,
      "high": {"sigma": 0.6, "tpr": 0.7}, "low": {"sigma": 1.0, "tpr": 0.5}}
VILD = {"static": {"sigma": 1.5, "tpr": 0.976, "tnr": 0.118}, "threshold": 0.25,
        "high": {"sigma": 1.0, "tnr": 0.1}, "low": {"sigma": 2.0, "tnr": 0.3}}


def nm(cal, mode, null="low_bin"):
    return NoiseModel(Calibration.from_config(cal), mode, null)


def test_paper_hu_bins():
    g = nm(HU, "dynamic_both")
    assert g(1.3) == NoiseParams(0.6, 0.7, 0.918)
    assert g(1.0) == NoiseParams(0.6, 0.7, 0.918)  # c ≥ 1 is the high bin
    assert g(0.99) == NoiseParams(1.0, 0.5, 0.918)


def test_paper_vild_bins_keep_tpr_fixed():
    g = nm(VILD, "dynamic_both")
    assert g(0.3) == NoiseParams(1.0, 0.976, 0.1)
    assert g(0.1) == NoiseParams(2.0, 0.976, 0.3)


def test_ablation_modes_change_only_their_parameters():
    assert nm(HU, "static")(5.0) == NoiseParams(0.827, 0.6, 0.918)
    assert nm(HU, "dynamic_sigma")(5.0) == NoiseParams(0.6, 0.6, 0.918)
    assert nm(HU, "dynamic_eps")(5.0) == NoiseParams(0.827, 0.7, 0.918)
    assert nm(HU, "dynamic_eps")(0.0) == NoiseParams(0.827, 0.5, 0.918)


def test_the_papers_single_epsilon_modes_take_one_epsilon_from_the_bin():
    from lcom.model.noise import Calibration, NoiseModel

    cal = Calibration.from_config({"static": {"sigma": 1.0, "tpr": 0.6, "tnr": 0.9}, "threshold": 0.5,
                                   "high": {"sigma": 0.5, "tpr": 0.8, "tnr": 0.95},
                                   "low": {"sigma": 2.0, "tpr": 0.3, "tnr": 0.7}})
    assert NoiseModel(cal, "dynamic_tpr")(0.9) == NoiseParams(1.0, 0.8, 0.9)
    assert NoiseModel(cal, "dynamic_tpr")(0.1) == NoiseParams(1.0, 0.3, 0.9)
    assert NoiseModel(cal, "dynamic_tnr")(0.9) == NoiseParams(1.0, 0.6, 0.95)
    assert NoiseModel(cal, "dynamic_tnr")(0.1) == NoiseParams(1.0, 0.6, 0.7)
    assert NoiseModel(cal, "dynamic_eps")(0.1) == NoiseParams(1.0, 0.3, 0.7)


def test_null_policies():
    assert nm(HU, "dynamic_both", "low_bin")(5.0, is_null=True) == NoiseParams(1.0, 0.5, 0.918)
    assert nm(HU, "dynamic_both", "reported")(5.0, is_null=True) == NoiseParams(0.6, 0.7, 0.918)
    assert nm(HU, "dynamic_both", "static")(5.0, is_null=True) == NoiseParams(0.827, 0.6, 0.918)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_confidence_is_refused(bad):
    with pytest.raises(ConfidenceError, match="finite"):
        nm(HU, "static")(bad)


def test_bad_config_names_the_problem():
    with pytest.raises(ValueError, match="unknown noise mode 'dynamic'"):
        nm(HU, "dynamic")
    with pytest.raises(ValueError, match="missing 'threshold'"):
        Calibration.from_config({"static": HU["static"]})
    with pytest.raises(ValueError, match="tpr must be a probability"):
        NoiseParams(1.0, 1.5, 0.5)


CURVE = dict(HU, curve={"confidence": [0.0, 1.0, 2.0], "sigma": [2.0, 1.0, 0.5],
                        "tpr": [0.4, 0.6, 0.9], "tnr": [0.5, 0.7, 0.9]})


def test_calibrated_curve_interpolates_and_clamps():
    g = nm(CURVE, "calibrated", "reported")
    p = g(0.5)
    assert (p.sigma, p.tpr, p.tnr) == (pytest.approx(1.5), pytest.approx(0.5), pytest.approx(0.6))
    assert g(5.0) == NoiseParams(0.5, 0.9, 0.9)
    assert g(-1.0) == NoiseParams(2.0, 0.4, 0.5)
    assert nm(CURVE, "calibrated", "low_bin")(1.5, is_null=True) == NoiseParams(2.0, 0.4, 0.5)


def test_calibrated_needs_a_valid_curve():
    with pytest.raises(ValueError, match="needs calibration.curve"):
        nm(HU, "calibrated")
    bad = dict(HU, curve={"confidence": [1.0, 0.5], "sigma": [1, 1], "tpr": [0.5, 0.5], "tnr": [0.5, 0.5]})
    with pytest.raises(ValueError, match="increase strictly"):
        Calibration.from_config(bad)


# ---------------------------------------------------------------- mutation testing
@pytest.mark.parametrize("sigma", [0.0, -1.0, math.inf, math.nan])
def test_sigma_must_be_a_positive_finite_variance(sigma):
    with pytest.raises(ValueError, match="sigma must be a positive variance"):
        NoiseParams(sigma, 0.5, 0.5)


@pytest.mark.parametrize("k", ["tpr", "tnr"])
def test_rates_must_be_probabilities_and_the_ends_are_allowed(k):
    for ok in (0.0, 1.0):
        NoiseParams(**dict({"sigma": 1.0, "tpr": 0.5, "tnr": 0.5}, **{k: ok}))
    for bad in (-0.01, 1.01):
        with pytest.raises(ValueError, match=f"{k} must be a probability in \\[0, 1\\], got {bad}"):
            NoiseParams(**dict({"sigma": 1.0, "tpr": 0.5, "tnr": 0.5}, **{k: bad}))


def test_calibration_from_config_keeps_every_field():
    cal = Calibration.from_config(CURVE)
    assert cal.static == NoiseParams(0.827, 0.6, 0.918) and cal.threshold == 1.0
    assert dict(cal.high) == {"sigma": 0.6, "tpr": 0.7} and dict(cal.low) == {"sigma": 1.0, "tpr": 0.5}
    assert cal.curve == {"confidence": [0.0, 1.0, 2.0], "sigma": [2.0, 1.0, 0.5], "tpr": [0.4, 0.6, 0.9],
                         "tnr": [0.5, 0.7, 0.9]}
    assert cal.evidence is None
    bare = Calibration.from_config({"static": HU["static"], "threshold": 0.5})  # no bins: every mode is static
    assert bare.high == {} and bare.low == {} and bare.curve is None
    assert NoiseModel(bare, "dynamic_both")(1.0) == bare.static


def test_calibration_errors_name_what_is_missing_or_extra():
    with pytest.raises(ValueError, match="missing 'static'"):
        Calibration.from_config({"threshold": 1.0})
    with pytest.raises(ValueError, match=r"only sigma/tpr/tnr, got \['tpx'\]"):
        Calibration.from_config(dict(HU, high={"tpx": 0.5}))
    with pytest.raises(ValueError, match=r"only sigma/tpr/tnr, got \['sgima'\]"):
        Calibration.from_config(dict(HU, low={"sgima": 0.5}))


@pytest.mark.parametrize("curve, msg", [
    ({"confidence": [0.5], "sigma": [1], "tpr": [0.5], "tnr": [0.5]}, "at least two 'confidence' knots"),
    ({"sigma": [1, 1], "tpr": [0.5, 0.5], "tnr": [0.5, 0.5]}, "at least two 'confidence' knots"),
    ({"confidence": [0.5, 0.5], "sigma": [1, 1], "tpr": [0.5, 0.5], "tnr": [0.5, 0.5]}, "increase strictly"),
    ({"confidence": [0.0, 1.0], "sigma": [1, 1], "tpr": [0.5, 0.5]}, r"curve.tnr needs one value per .* \(2\)"),
    ({"confidence": [0.0, 1.0], "sigma": [1], "tpr": [0.5, 0.5], "tnr": [0.5, 0.5]}, r"curve.sigma needs one"),
])
def test_bad_curves_are_refused(curve, msg):
    with pytest.raises(ValueError, match=msg):
        Calibration.from_config(dict(HU, curve=curve))


def test_a_valid_curve_of_two_knots_is_accepted():
    cal = Calibration.from_config(dict(HU, curve={"confidence": [0, 1], "sigma": [2, 1], "tpr": [0.4, 0.6],
                                                  "tnr": [0.5, 0.7]}))
    p = NoiseModel(cal, "calibrated")(0.25)
    assert (p.sigma, p.tpr, p.tnr) == (1.75, pytest.approx(0.45), pytest.approx(0.55))


def test_model_errors_name_the_choices():
    cal = Calibration.from_config(HU)
    with pytest.raises(ValueError, match="unknown null_policy 'never'; choose one of low_bin, reported, static"):
        NoiseModel(cal, "static", "never")
    with pytest.raises(ValueError, match="choose one of static, dynamic_sigma"):
        NoiseModel(cal, "dynamic")
    from lcom.model.evidence import EvidenceError

    with pytest.raises(EvidenceError, match="detector 'hu'"):
        NoiseModel(cal, "evidence", detector="hu")


def test_calibrated_nulls_by_policy():
    # a NULL at c = 1.5: low_bin reads the curve at its first knot, reported at 1.5, static ignores the curve
    assert nm(CURVE, "calibrated", "low_bin")(1.5, is_null=True) == NoiseParams(2.0, 0.4, 0.5)
    assert nm(CURVE, "calibrated", "reported")(1.5, is_null=True) == NoiseParams(0.75, 0.75, 0.8)
    assert nm(CURVE, "calibrated", "static")(1.5, is_null=True) == NoiseParams(0.827, 0.6, 0.918)
    assert nm(CURVE, "calibrated", "low_bin")(1.5) == NoiseParams(0.75, 0.75, 0.8)  # not a NULL: read at c


def test_static_null_policy_and_evidence_mode_and_planning_params():
    g = nm(HU, "dynamic_both", "static")
    assert g(0.0, is_null=True) == g.calibration.static and g(0.0) == NoiseParams(1.0, 0.5, 0.918)
    assert g.planning_params == NoiseParams(0.827, 0.6, 0.918)
    assert g.evidence is None
    # a non-NULL low confidence under low_bin still bins by c (only NULLs are forced low)
    assert nm(HU, "dynamic_both", "low_bin")(5.0) == NoiseParams(0.6, 0.7, 0.918)


def test_make_noise_model_defaults_to_the_reported_null_policy():
    from lcom.model.noise import DEFAULT_NULL_POLICY, make_noise_model

    g = make_noise_model(HU, "dynamic_both")
    assert g.null_policy == DEFAULT_NULL_POLICY == "reported" and g.mode == "dynamic_both"
    assert g(5.0, is_null=True) == NoiseParams(0.6, 0.7, 0.918)
    assert make_noise_model(HU, "static", "low_bin").null_policy == "low_bin"


def test_the_correlated_objects_densities_are_read_and_fall_back_to_the_targets():
    from lcom.model.evidence import EvidenceParams
    from lcom.model.noise import Calibration, NoiseModel

    ev = {"sigma": 0.1, "rates": {"tpr": 0.8, "wrong_place": 0.1, "tnr": 0.9},
          "confidence": [0.0, 1.0], "density": {k: [1.0, 1.0] for k in ("tp", "wp", "miss", "fp", "tn")}}
    base = {"static": {"sigma": 0.5, "tpr": 0.6, "tnr": 0.9}, "threshold": 0.5, "evidence": ev}
    own = {**ev, "rates": {"tpr": 0.5, "wrong_place": 0.3, "tnr": 0.2}}
    cal = Calibration.from_config({**base, "correlated": {"evidence": own}})
    assert isinstance(cal.correlated_evidence, EvidenceParams) and cal.correlated_evidence.tnr == 0.2
    assert NoiseModel(cal, "evidence").correlated_evidence is cal.correlated_evidence
    assert NoiseModel(cal, "static").correlated_evidence is None
    shared = Calibration.from_config(base)
    assert shared.correlated_evidence is None
    assert NoiseModel(shared, "evidence").correlated_evidence is shared.evidence
    with pytest.raises(ValueError, match="calibration.correlated may hold only evidence"):
        Calibration.from_config({**base, "correlated": {"static": {}}})
