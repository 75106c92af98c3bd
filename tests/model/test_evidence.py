"""The evidence model p(z, c | o, r) of docs/design.md §4b: reference, reduction to the LCOM, sampling, errors."""

import math

import numpy as np
import pytest

from lcom.model.evidence import EVENTS, ConfidenceDensities, EvidenceError, EvidenceParams
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap
from lcom.model.noise import Calibration, ConfidenceError, NoiseModel, NoiseParams
from lcom.model.observation_model import LCOM, EvidenceModel, ObservationError
from lcom.model.problem import SearchProblem

ROOM = """
##########
#........#
#..==....#
#........#
#....#...#
#....#...#
#........#
#.=......#
#........#
##########
"""

KNOTS = np.array([0.0, 0.5, 1.0, 2.0])
# distinct densities per event (rows tp, wp, miss, fp, tn), each linear between knots
TABLE = np.array([
    [0.1, 0.3, 0.9, 1.2],
    [0.6, 0.8, 0.4, 0.1],
    [1.0, 0.7, 0.2, 0.05],
    [0.5, 0.9, 0.5, 0.2],
    [1.4, 0.6, 0.1, 0.02],
])


def params(table=TABLE, wp=0.15, sigma=0.8, tpr=0.6, tnr=0.85):
    return EvidenceParams(sigma, tpr, wp, tnr, ConfidenceDensities(KNOTS, table))


@pytest.fixture(scope="module")
def problem():
    g = GridMap.from_text(ROOM)
    return SearchProblem(g, FanTable(g, FanParams(max_range=1.5)), NoiseParams(0.8, 0.6, 0.85), delta=0.01)


def q_ref(event, c):
    """p(c | e) by hand: linear between knots, flat outside."""
    row = TABLE[EVENTS.index(event)]
    return float(np.interp(c, KNOTS, row))


def reference(z, o, V, c, ev: EvidenceParams, delta):
    """Σ_e P(e | o) p(z | e, o) p(c | e), one cell at a time, straight from the equation."""
    nv = len(V)
    total = 0.0
    if o in V:
        rates = {"tp": ev.tpr, "wp": ev.wrong_place, "miss": 1 - ev.tpr - ev.wrong_place}
    else:
        rates = {"fp": 1 - ev.tnr, "tn": ev.tnr}
    for e, rate in rates.items():
        if e == "tp":
            if z is None:
                pz = 0.0
            else:
                def n(zz):
                    return math.exp(-((zz[0] - o[0]) ** 2 + (zz[1] - o[1]) ** 2) / (2 * ev.sigma))
                pz = n(z) / sum(n(zz) for zz in V)
        elif e in ("wp", "fp"):
            pz = 0.0 if z is None else 1.0 / nv
        else:  # miss, tn: NULL, δ-smoothed
            pz = (1 - delta) if z is None else delta / nv
        total += rate * pz * q_ref(e, c)
    return total


@pytest.mark.parametrize("c", [-0.5, 0.0, 0.3, 0.75, 1.6, 5.0])
def test_vectorised_matches_per_cell_reference(problem, c):
    ev = params()
    m = EvidenceModel(problem, ev)
    g = problem.grid
    pose = (4, 3, 0)
    V = [g.unflat(i) for i in problem.view(pose)]
    assert len(V) > 3
    for z in [None, V[0], V[len(V) // 2], V[-1]]:
        lik = m.likelihood(pose, z, c)
        for o in [g.unflat(i) for i in np.flatnonzero(g.candidate_mask)]:
            assert lik[g.flat(*o)] == pytest.approx(reference(z, o, V, c, ev, problem.delta), rel=1e-10, abs=1e-15)


def test_equal_densities_and_no_wrong_place_reduce_to_the_lcom(problem):
    flat = np.ones_like(TABLE) * 0.7
    ev = params(flat, wp=0.0)
    m, lcom = EvidenceModel(problem, ev), LCOM(problem)
    noise = NoiseParams(ev.sigma, ev.tpr, ev.tnr)
    for pose in [(4, 3, 0), (2, 6, 1), (7, 7, 2)]:
        view = problem.view(pose)
        for z in [None] + [problem.grid.unflat(i) for i in view[:: max(1, view.size // 4)]]:
            a = m.likelihood(pose, z, 0.4)
            b = lcom.likelihood(pose, z, noise)
            # the same up to one constant factor (0.7): the belief update is identical
            ratio = a / b
            assert np.allclose(ratio, 0.7, rtol=1e-12)


def test_equal_densities_give_the_lcom_with_the_wrong_place_event_explicit(problem):
    """Same p(c | e) for all events, ε_WP > 0: the LCOM whose o ∈ V detections mix Gaussian and uniform."""
    ev = params(np.ones_like(TABLE), wp=0.2)
    m = EvidenceModel(problem, ev)
    pose = (4, 3, 0)
    view = problem.view(pose)
    z = problem.grid.unflat(view[2])
    a = m.likelihood(pose, z, 1.3)
    _, gauss = LCOM(problem).gauss(pose, ev.sigma)
    d, nv = problem.delta, view.size
    expect = np.full(problem.grid.n_cells, ((1 - ev.tnr) + ev.tnr * d) / nv)
    expect[view] = ev.tpr * gauss[2, :] + 0.2 / nv + (1 - ev.tpr - 0.2) * d / nv
    assert np.allclose(a, expect, rtol=1e-12)


def test_confidence_makes_a_detection_stronger_or_weaker(problem):
    """A confident detection (TP-like c) moves more mass to z than an unconfident one (WP/FP-like c)."""
    from lcom.model.belief import Belief

    m = EvidenceModel(problem, params())
    pose = (4, 3, 0)
    z = problem.grid.unflat(problem.view(pose)[3])
    post = {}
    for c in (0.0, 2.0):
        b = Belief(problem.grid)
        b.update(m.likelihood(pose, z, c))
        post[c] = b.prob(z)
    assert post[2.0] > 2 * post[0.0]


def test_sampling_matches_the_likelihood(problem):
    """Frequencies of (z is NULL, z == target, c in a bin) under sample() match the model's probabilities."""
    ev = params()
    m = EvidenceModel(problem, ev)
    pose = (4, 3, 0)
    view = problem.view(pose)
    target = problem.grid.unflat(view[4])
    rng = np.random.default_rng(7)
    n = 40000
    draws = [m.sample(pose, target, rng) for _ in range(n)]
    null = np.mean([z is None for z, _, _ in draws])
    assert null == pytest.approx((1 - ev.tpr - ev.wrong_place) * (1 - problem.delta), abs=0.01)
    events = [e for _, _, e in draws]
    for e, rate in (("tp", ev.tpr), ("wp", ev.wrong_place)):
        assert np.mean([x == e for x in events]) == pytest.approx(rate, abs=0.01)
    # c given TP follows the TP density: mean of the piecewise-linear density by quadrature
    grid = np.linspace(0, 2, 20001)
    f = np.interp(grid, KNOTS, TABLE[0])
    mean_tp = float(np.sum(grid * f) / np.sum(f))
    c_tp = np.array([c for _, c, e in draws if e == "tp"])
    assert c_tp.min() >= 0.0 and c_tp.max() <= 2.0
    assert c_tp.mean() == pytest.approx(mean_tp, abs=0.02)
    # an out-of-view target: FP detections are uniform over V, TN are null
    outside = next(problem.grid.unflat(i) for i in np.flatnonzero(problem.grid.candidate_mask)
                   if i not in set(view.tolist()))
    draws = [m.sample(pose, outside, rng) for _ in range(20000)]
    assert np.mean([z is not None for z, _, _ in draws]) == pytest.approx(
        (1 - ev.tnr) + ev.tnr * problem.delta, abs=0.01)


def test_bin_probs_are_the_integrals_of_the_densities():
    d = ConfidenceDensities(KNOTS, TABLE)
    p = d.bin_probs([0.5, 1.5])
    assert p.shape == (5, 3)
    assert np.allclose(p.sum(axis=1), 1.0)
    grid = np.linspace(0, 2, 200001)
    for e in range(5):
        f = np.interp(grid, KNOTS, TABLE[e])
        tot = np.trapezoid(f, grid) if hasattr(np, "trapezoid") else np.trapz(f, grid)
        lo = grid <= 0.5
        assert p[e, 0] == pytest.approx(np.sum(f[lo][1:] + f[lo][:-1]) / 2 * (grid[1] - grid[0]) / tot, rel=1e-3)


def test_errors(problem):
    m = EvidenceModel(problem, params())
    with pytest.raises(ConfidenceError, match="finite"):
        m.likelihood((4, 3, 0), None, float("nan"))
    with pytest.raises(ConfidenceError, match="finite"):
        m.likelihood((4, 3, 0), None, float("inf"))
    with pytest.raises(ObservationError, match="not in the fan region"):
        m.likelihood((4, 3, 0), (8, 8), 0.5)
    with pytest.raises(EvidenceError, match="increasing"):
        ConfidenceDensities(np.array([0.0, 0.0, 1.0]), np.ones((5, 3)))
    with pytest.raises(EvidenceError, match="rows"):
        ConfidenceDensities(KNOTS, np.ones((4, 4)))
    with pytest.raises(EvidenceError, match="leave no room"):
        params(tpr=0.7, wp=0.3)
    cal = Calibration(NoiseParams(0.5, 0.6, 0.9), 0.5)
    with pytest.raises(EvidenceError, match=r"python -m lcom.stats detector=hu split=val"):
        NoiseModel(cal, "evidence", "reported", detector="hu")
    with pytest.raises(EvidenceError, match="lacks 'density'"):
        EvidenceParams.from_config({"sigma": 1, "rates": {"tpr": 0.5, "wrong_place": 0.1, "tnr": 0.9},
                                    "confidence": [0, 1]}, "vild")


def test_noise_model_evidence_mode_round_trips_a_config():
    cfg = {
        "static": {"sigma": 0.5, "tpr": 0.6, "tnr": 0.9}, "threshold": 0.5,
        "evidence": {"sigma": 0.8, "rates": {"tpr": 0.6, "wrong_place": 0.15, "tnr": 0.85},
                     "confidence": KNOTS.tolist(), "density": {e: TABLE[i].tolist() for i, e in enumerate(EVENTS)}},
    }
    nm = NoiseModel(Calibration.from_config(cfg), "evidence")
    assert nm.evidence is not None and nm.evidence.wrong_place == 0.15
    assert nm(0.3) == nm.calibration.static  # traces and planners see the static noise
    assert NoiseModel(Calibration.from_config(cfg), "static").evidence is None


# ---------------------------------------------------------------- mutation testing
FLAT = np.ones((5, 2))


def test_density_tables_are_checked():
    ConfidenceDensities([0.0, 1.0], FLAT)  # two knots are enough
    ConfidenceDensities([0.0, 1.0], np.array([[0.0, 1.0]] * 5))  # zeros are allowed, not a zero row
    for knots, table, msg in (([0.0], np.ones((5, 1)), "at least two strictly increasing knots"),
                              ([[0.0, 1.0]], FLAT, "at least two"), ([1.0, 1.0], FLAT, "strictly increasing"),
                              ([0.0, 1.0], np.ones((4, 2)), "5 rows"),
                              ([0.0, 1.0], np.array([[1.0, -0.1]] * 5), "non-negative"),
                              ([0.0, 1.0], np.array([[1.0, math.inf]] * 5), "finite"),
                              ([0.0, 1.0], np.vstack([np.zeros((1, 2)), np.ones((4, 2))]), "not all zero per event")):
        with pytest.raises(EvidenceError, match=msg):
            ConfidenceDensities(knots, table)


def test_density_lookup_by_hand():
    dens = ConfidenceDensities([0.0, 1.0, 3.0], np.array([[1.0, 3.0, 5.0]] * 5))
    assert dens.pdf("tp", -1.0) == 1.0 and dens.pdf("tn", 0.0) == 1.0 and dens.pdf("wp", 9.0) == 5.0
    assert dens.pdf("miss", 3.0) == 5.0 and dens.pdf("fp", 1.0) == 3.0 and dens.pdf("fp", 2.0) == 4.0
    assert dens.pdf("tp", 0.25) == 1.5
    rows = ConfidenceDensities([0.0, 1.0], np.arange(10.0).reshape(5, 2))
    assert [rows.pdf(e, 0.5) for e in EVENTS] == [0.5, 2.5, 4.5, 6.5, 8.5]


def test_sampling_a_linear_and_a_flat_density():
    rng = np.random.default_rng(0)
    lin = ConfidenceDensities([0.0, 1.0], np.array([[0.0, 2.0]] * 5))  # p(c) = 2c: CDF c², mean 2/3
    draws = np.array([lin.sample("tp", rng) for _ in range(4000)])
    assert draws.min() >= 0.0 and draws.max() <= 1.0
    assert draws.mean() == pytest.approx(2 / 3, abs=0.015) and np.mean(draws < 0.5) == pytest.approx(0.25, abs=0.02)
    flat = ConfidenceDensities([1.0, 3.0], 2.0 * FLAT)  # uniform on [1, 3]
    draws = np.array([flat.sample("fp", rng) for _ in range(4000)])
    assert draws.min() >= 1.0 and draws.max() <= 3.0 and draws.mean() == pytest.approx(2.0, abs=0.03)
    two = ConfidenceDensities([0.0, 1.0, 2.0], np.array([[1.0, 1.0, 0.0]] * 5))  # mass 1 on [0, 1], ½ on [1, 2]
    draws = np.array([two.sample("wp", rng) for _ in range(6000)])
    assert np.mean(draws > 1.0) == pytest.approx(1 / 3, abs=0.02)


def test_evidence_rates_bounds():
    d = ConfidenceDensities([0.0, 1.0], FLAT)
    EvidenceParams(0.5, 0.5, 0.0, 1.0, d)  # tnr = 1 and wrong_place = 0 are allowed
    EvidenceParams(0.5, 0.5, 0.5 - 0.0025, 0.0025, d)  # both floors exactly: allowed
    for args, msg in (((0.0, 0.5, 0.1, 0.5), "sigma must be a positive variance"),
                      ((math.inf, 0.5, 0.1, 0.5), "sigma"),
                      ((0.5, 1.5, 0.1, 0.5), "tpr=1.5 must be a probability"),
                      ((0.5, 0.5, 0.1, 1.01), "tnr=1.01 must be a probability"),
                      ((0.5, 0.5, 0.1, 0.0024), "tnr=0.0024 is below 0.0025"),
                      ((0.5, 0.5, 0.4976, 0.5), "leave no room for a miss \\(below 0.0025\\)")):
        with pytest.raises(EvidenceError, match=msg):
            EvidenceParams(*args, d)


def test_a_malformed_config_is_named():
    cfg = {"sigma": "wide", "rates": {"tpr": 0.5, "wrong_place": 0.1, "tnr": 0.5}, "confidence": [0, 1],
           "density": {e: [1, 1] for e in EVENTS}}
    with pytest.raises(EvidenceError, match="detector 'hu' is malformed"):
        EvidenceParams.from_config(cfg, "hu")
    ok = EvidenceParams.from_config(dict(cfg, sigma=0.7))
    assert (ok.sigma, ok.tpr, ok.wrong_place, ok.tnr) == (0.7, 0.5, 0.1, 0.5)
    assert ok.densities.knots.tolist() == [0.0, 1.0] and ok.densities.table.shape == (5, 2)


def test_the_model_shares_the_lcom_it_is_given(problem):
    lc = LCOM(problem)
    assert EvidenceModel(problem, params(), lc).lcom is lc
    assert isinstance(EvidenceModel(problem, params()).lcom, LCOM)


def test_sampling_with_an_empty_view_or_the_target_past_it(problem):
    g = problem.grid
    m = EvidenceModel(problem, params(tpr=0.9, wp=0.05, tnr=0.5))
    rng = np.random.default_rng(0)
    empty = next(p for p in g.free_poses() if problem.view(p).size == 0)
    for _ in range(20):
        z, c, e = m.sample(empty, g.candidate_cells()[0], rng)
        assert z is None and e in ("fp", "tn")  # nothing in view: the target is not in V
    last = g.candidate_cells()[-1]
    pose = next(p for p in g.free_poses() if 0 < problem.view(p).size and problem.view(p).max() < g.flat(*last))
    assert {m.sample(pose, last, rng)[2] for _ in range(50)} <= {"fp", "tn"}  # past the end of V: not in view
