import numpy as np
import pytest

from lcom.belief import Belief, BeliefError
from lcom.fan import FanParams, FanTable
from lcom.grid import GridMap, Pose
from lcom.noise import NoiseParams
from lcom.observation_model import LCOM
from lcom.problem import SearchProblem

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
