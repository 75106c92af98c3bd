import math

import pytest

from lcom.noise import Calibration, ConfidenceError, NoiseModel, NoiseParams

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
    from lcom.noise import Calibration, NoiseModel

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
