import numpy as np
import pytest

from lcom.model.belief import Belief, BeliefError
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import LCOM
from lcom.model.problem import SearchProblem

ROOM = """
########
#......#
#..=...#
#......#
#...#..#
#......#
########
"""


@pytest.fixture(scope="module")
def problem():
    g = GridMap.from_text(ROOM)
    return SearchProblem(g, FanTable(g, FanParams(max_range=1.5)), NoiseParams(0.8, 0.6, 0.9))


def test_uniform_start_over_candidates(problem):
    b = Belief(problem.grid)
    cand = problem.grid.candidate_mask
    assert np.allclose(b.probs[cand], 1 / cand.sum())
    assert (b.probs[~cand] == 0).all()
    assert b.entropy() == pytest.approx(np.log(cand.sum()))


def test_normalised_after_every_update_and_walls_stay_zero(problem):
    rng = np.random.default_rng(1)
    m = LCOM(problem)
    b = Belief(problem.grid)
    poses = list(problem.grid.free_poses())
    target = (5, 3)
    for _ in range(50):
        pose = poses[rng.integers(len(poses))]
        noise = NoiseParams(float(rng.uniform(0.3, 2)), float(rng.uniform(0.3, 0.95)), float(rng.uniform(0.1, 0.95)))
        z = m.sample(pose, target, noise, rng)
        b.update(m.likelihood(pose, z, noise))
        assert b.probs.sum() == pytest.approx(1.0, abs=1e-12)
        assert (b.probs[~problem.grid.candidate_mask] == 0).all()
    assert b.map_cell() == target  # 50 looks concentrate the belief on the truth


def test_bayes_update_equals_pomdp_py_histogram_update(problem):
    import pomdp_py

    g = problem.grid
    m = LCOM(problem)
    pose = Pose(2, 3, 1)
    noise = NoiseParams(0.7, 0.65, 0.85)

    class S(pomdp_py.State):
        def __init__(self, c):
            self.c = c

        def __hash__(self):
            return hash(self.c)

        def __eq__(self, o):
            return isinstance(o, S) and o.c == self.c

    class Z(pomdp_py.Observation):
        def __init__(self, z):
            self.z = z

        def __hash__(self):
            return hash(self.z)

        def __eq__(self, o):
            return isinstance(o, Z) and o.z == self.z

    class OM(pomdp_py.ObservationModel):
        def probability(self, observation, next_state, action):
            return float(m.likelihood(pose, observation.z, noise)[g.flat(*next_state.c)])

    class TM(pomdp_py.TransitionModel):
        def probability(self, next_state, state, action):
            return float(next_state == state)

    rng = np.random.default_rng(3)
    prior = rng.random(g.n_cells) * g.candidate_mask
    ours = Belief(g, prior)
    hist = pomdp_py.Histogram({S(c): float(ours.prob(c)) for c in g.candidate_cells()})
    look = pomdp_py.SimpleAction("look")
    for z in [None, g.unflat(int(problem.view(pose)[2])), None]:
        ours.update(m.likelihood(pose, z, noise))
        hist = pomdp_py.update_histogram_belief(hist, look, Z(z), OM(), TM(), static_transition=True)
        for c in g.candidate_cells():
            assert ours.prob(c) == pytest.approx(hist[S(c)], rel=1e-9, abs=1e-15)


def test_failed_find_zeroes_the_cell(problem):
    b = Belief(problem.grid)
    before = b.prob((2, 2))
    b.zero((1, 1))
    assert b.prob((1, 1)) == 0
    n = problem.grid.candidate_mask.sum()
    assert b.prob((2, 2)) == pytest.approx(before * n / (n - 1))


def test_sampling_matches_the_histogram(problem):
    rng = np.random.default_rng(0)
    prior = np.zeros(problem.grid.n_cells)
    prior[problem.grid.flat(1, 1)] = 3
    prior[problem.grid.flat(5, 4)] = 1
    b = Belief(problem.grid, prior)
    draws = b.sample(rng, size=8000)
    frac = sum(1 for d in draws if d == (1, 1)) / len(draws)
    assert frac == pytest.approx(0.75, abs=0.02)
    assert set(draws) == {(1, 1), (5, 4)}
    assert b.top_k(2) == [(1, 1), (5, 4)]


def test_impossible_observation_is_a_clear_error(problem):
    g = problem.grid
    b = Belief(g)
    with pytest.raises(BeliefError, match="zero probability"):
        b.update(np.zeros(g.n_cells))
    with pytest.raises(BeliefError, match="no mass"):
        Belief(g, np.zeros(g.n_cells))


# ---------------------------------------------------------------- mutation testing
OPEN = """
...
...
"""


@pytest.mark.parametrize("bad", [np.ones(5), -np.ones(6), np.array([1, 1, 1, 1, 1, np.nan])],
                         ids=["wrong-length", "negative", "nan"])
def test_a_bad_prior_is_refused_with_what_is_wrong(bad):
    with pytest.raises(BeliefError, match="6 finite non-negative values"):
        Belief(GridMap.from_text(OPEN), bad)


def test_a_prior_of_total_mass_below_one_is_normalised():
    p = np.zeros(6)
    p[2], p[4] = 0.1, 0.3  # sums to 0.4: a valid (unnormalised) prior
    b = Belief(GridMap.from_text(OPEN), p)
    assert b.probs[2] == pytest.approx(0.25) and b.probs[4] == pytest.approx(0.75)


def test_prior_mass_on_walls_is_dropped():
    g = GridMap.from_text(ROOM)
    p = np.ones(g.n_cells)
    b = Belief(g, p)
    assert (b.probs[~g.candidate_mask] == 0).all()
    assert b.probs[g.candidate_mask] == pytest.approx(1 / g.candidate_mask.sum())


def test_sampling_follows_the_belief_after_an_update_and_a_failed_find():
    g = GridMap.from_text(OPEN)  # no walls: the last flat cell (2, 1) can hold the object
    rng = np.random.default_rng(0)
    b = Belief(g)
    b.sample(rng, 10)  # builds the cached CDF
    like = np.zeros(6)
    like[g.flat(2, 1)] = 1.0
    like[g.flat(0, 0)] = 1.0
    b.update(like)  # only (0, 0) and (2, 1) are left, half each
    draws = b.sample(rng, 400)
    assert set(draws) == {(0, 0), (2, 1)}
    assert 150 < draws.count((2, 1)) < 250
    b.zero((0, 0))  # a failed Find: all mass on the last cell, which sampling must reach
    assert b.sample(rng, 50) == [(2, 1)] * 50
    assert b.sample(rng) == (2, 1)  # size=None: one cell, not a list


def test_a_failed_find_where_all_the_mass_is_is_an_error():
    g = GridMap.from_text(OPEN)
    p = np.zeros(6)
    p[3] = 1.0
    b = Belief(g, p)
    with pytest.raises(BeliefError, match=r"Find at \(0, 1\) failed"):
        b.zero((0, 1))


def test_top_k_by_hand():
    g = GridMap.from_text(OPEN)
    b = Belief(g, np.array([0.1, 0.0, 0.4, 0.0, 0.3, 0.2]))
    assert b.top_k(1) == [(2, 0)]
    assert b.top_k(3) == [(2, 0), (1, 1), (2, 1)]
    assert b.top_k(10) == [(2, 0), (1, 1), (2, 1), (0, 0)]  # never a cell of zero probability
    assert b.map_cell() == (2, 0)


def test_copy_is_independent():
    g = GridMap.from_text(OPEN)
    b = Belief(g)
    b.looked[Pose(0, 0, 1)] = 1
    c = b.copy()
    assert c.grid is g and np.array_equal(c.probs, b.probs) and c.looked == b.looked
    c.zero((0, 0))
    c.looked[Pose(1, 0, 1)] = 2
    assert b.prob((0, 0)) == pytest.approx(1 / 6) and Pose(1, 0, 1) not in b.looked
    rng = np.random.default_rng(1)
    assert (0, 0) not in c.sample(rng, 200)
