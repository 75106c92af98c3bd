"""The vectorised LCOM against a slow per-cell reference written from docs/design.md §4."""

import math

import numpy as np
import pytest

from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import LCOM, ObservationError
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


def reference_p(z, o, V, sigma, tpr, tnr, delta):
    """p(z | o, r, c) = α p(z|A) + β p(z|B) + γ p(z|C), one cell at a time."""
    if o in V:
        a, b, g = tpr, 0.0, 1 - tpr
    else:
        a, b, g = 0.0, 1 - tnr, tnr
    nV = len(V)
    if z is None:
        pA, pB, pC = 0.0, 0.0, 1 - delta
    else:
        assert z in V
        if o in V:
            def N(zz):
                return math.exp(-((zz[0] - o[0]) ** 2 + (zz[1] - o[1]) ** 2) / (2 * sigma))
            eta = 1.0 / sum(N(zz) for zz in V)
            pA = eta * N(z)
        else:
            pA = 0.0  # weighted by α = 0 anyway
        pB = 1.0 / nV
        pC = delta / nV
    return a * pA + b * pB + g * pC


@pytest.fixture(scope="module")
def problem():
    g = GridMap.from_text(ROOM)
    return SearchProblem(g, FanTable(g, FanParams(max_range=1.5)), NoiseParams(0.8, 0.6, 0.9), delta=0.01)


@pytest.mark.parametrize("noise", [NoiseParams(0.6, 0.7, 0.918), NoiseParams(2.0, 0.5, 0.3), NoiseParams(0.827, 1.0, 0.1)])
def test_vectorised_matches_reference(problem, noise):
    m = LCOM(problem)
    g = problem.grid
    pose = Pose(2, 4, 1)
    V = [g.unflat(i) for i in problem.view(pose)]
    assert len(V) > 5
    for z in [None, V[0], V[len(V) // 2], V[-1]]:
        fast = m.likelihood(pose, z, noise)
        for o in g.candidate_cells():
            ref = reference_p(z, o, V, noise.sigma, noise.tpr, noise.tnr, problem.delta)
            assert fast[g.flat(*o)] == pytest.approx(ref, rel=1e-10, abs=1e-15), (z, o)


def test_likelihood_is_a_distribution_over_z(problem):
    """For every o, Σ_{z ∈ V ∪ {NULL}} p(z | o) = 1."""
    m = LCOM(problem)
    pose = Pose(6, 2, 0)
    V = [problem.grid.unflat(i) for i in problem.view(pose)]
    noise = NoiseParams(1.0, 0.7, 0.8)
    total = m.likelihood(pose, None, noise) + sum(m.likelihood(pose, z, noise) for z in V)
    assert np.allclose(total, 1.0)


def test_observation_outside_view_is_refused(problem):
    m = LCOM(problem)
    with pytest.raises(ObservationError, match="not in the fan region"):
        m.likelihood(Pose(2, 4, 1), (0, 0), NoiseParams(1.0, 0.7, 0.8))


def test_sampling_follows_the_likelihood(problem):
    """Empirical frequencies of sampled z match p(z | o_d) (chi-square style bound)."""
    m = LCOM(problem)
    g = problem.grid
    pose = Pose(2, 4, 1)
    noise = NoiseParams(0.8, 0.7, 0.8)
    V = [g.unflat(i) for i in problem.view(pose)]
    rng = np.random.default_rng(0)
    for target in [V[3], (8, 8)]:  # in view, out of view
        n = 20000
        counts = {}
        for _ in range(n):
            z = m.sample(pose, target, noise, rng)
            counts[z] = counts.get(z, 0) + 1
        for z in [None] + V:
            p = m.likelihood(pose, z, noise)[g.flat(*target)]
            se = math.sqrt(p * (1 - p) / n) + 1e-4
            assert abs(counts.get(z, 0) / n - p) < 5 * se, (target, z)


def test_empty_view_leaves_belief_unchanged(problem):
    g = problem.grid
    # facing a wall from right next to it: V is empty
    pose = Pose(1, 1, 3)
    assert problem.fan.size(pose) == 0
    lik = LCOM(problem).likelihood(pose, None, NoiseParams(1.0, 0.7, 0.8))
    assert np.allclose(lik, lik[0])
    with pytest.raises(ObservationError):
        LCOM(problem).likelihood(pose, (1, 2), NoiseParams(1.0, 0.7, 0.8))
    assert g.n_cells == lik.size


# ---------------------------------------------------------------- mutation testing
LINE = """
######
#....#
######
"""


def _line_problem(max_range=0.3):
    g = GridMap.from_text(LINE)  # from (1, 1) facing east V is one cell ahead (max_range 0.3) or more
    return SearchProblem(g, FanTable(g, FanParams(fov_deg=90, min_range=0.2, max_range=max_range)),
                         NoiseParams(0.5, 0.6, 0.9))


def test_observations_outside_v_are_refused_wherever_they_are():
    p = _line_problem(0.55)  # V(1, 1, E) = {(2, 1), (3, 1)}
    m = LCOM(p)
    pose = Pose(1, 1, 1)
    for z in [(-1, 1), (6, 1), (1, 1), (4, 1), (0, 0)]:
        with pytest.raises(ObservationError, match="not in the fan region V of pose \\(1, 1, 1\\) \\(\\|V\\|=2\\)"):
            m.likelihood(pose, z, NoiseParams(0.5, 0.6, 0.9))
    with pytest.raises(ObservationError, match="\\|V\\|=0"):
        m.likelihood(Pose(1, 1, 3), (2, 1), NoiseParams(0.5, 0.6, 0.9))  # facing the wall: V is empty


def test_a_one_cell_view_by_hand():
    p = _line_problem()
    m = LCOM(p)
    pose, noise, d = Pose(1, 1, 1), NoiseParams(0.5, 0.6, 0.9), p.delta
    lz = m.likelihood(pose, (2, 1), noise)  # V = {(2, 1)}: the Gaussian over one cell is 1
    g = p.grid
    assert lz[g.flat(2, 1)] == pytest.approx(0.6 + 0.4 * d)
    assert lz[g.flat(4, 1)] == pytest.approx(0.1 + 0.9 * d)
    rng = np.random.default_rng(0)
    draws = [m.sample(pose, (2, 1), NoiseParams(0.5, 1.0, 0.9), rng) for _ in range(20)]
    assert draws == [(2, 1)] * 20  # ε_TPR = 1 and the target in a one-cell V: always detected there
    assert m.sample(Pose(1, 1, 3), (2, 1), noise, rng) is None  # empty V: always NULL


def test_caches_are_keyed_by_pose_and_noise():
    p = _line_problem(0.8)
    m = LCOM(p)
    g, d = p.grid, p.delta
    a, b = NoiseParams(0.5, 0.6, 0.9), NoiseParams(2.0, 0.3, 0.7)
    for pose in (Pose(1, 1, 1), Pose(4, 1, 3), Pose(1, 1, 1)):
        v = p.view(pose)
        for n in (a, b, a):
            null = m.likelihood(pose, None, n)
            assert null[v].tolist() == pytest.approx([(1 - n.tpr) * (1 - d)] * v.size)
            out = np.delete(null, v)
            assert out.tolist() == pytest.approx([n.tnr * (1 - d)] * out.size)
            assert not null.flags.writeable
            view, gm = m.gauss(pose, n.sigma)
            assert np.array_equal(view, v) and gm.shape == (v.size, v.size)
            xy = np.array([[i % g.width, i // g.width] for i in v], float)
            ref = np.exp(-((xy[:, None] - xy[None]) ** 2).sum(-1) / (2 * n.sigma))
            assert gm == pytest.approx(ref / ref.sum(axis=0))


def test_the_cache_keeps_the_most_recent_entries_up_to_its_size():
    p = _line_problem(0.8)
    m = LCOM(p, cache_size=2)
    pose = Pose(1, 1, 1)
    m.gauss(pose, 1.0)
    m.gauss(pose, 2.0)
    m.gauss(pose, 1.0)  # 1.0 is now the most recent
    m.gauss(pose, 3.0)  # evicts 2.0, the least recently used
    assert len(m._cache) == 2 and set(m._cache) == {(p.fan.pose_index(pose), 1.0), (p.fan.pose_index(pose), 3.0)}
