"""planner=greedy: Find at the threshold, Look where the view is best, walk the first Move of a shortest path."""

import numpy as np
import pytest

from lcom.model.actions import LOOK, Find, Move
from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom_plugins.planners.greedy import GreedyPlanner

CORRIDOR = """
#########
#.......#
#########
"""


def setup(mass_at, repeats=True):
    g = GridMap.from_text(CORRIDOR)
    fan = FanTable(g, FanParams(fov_deg=90, min_range=0.2, max_range=0.3))  # one cell ahead
    prior = g.candidate_mask * (0.4 / 6)  # 0.6 on one cell, the rest spread over the other six
    prior[g.flat(*mass_at)] = 0.6
    p = GreedyPlanner(find_threshold=0.9)
    p.reset(SearchProblem(g, fan, NoiseParams(0.5, 0.6, 0.9), repeat_looks_informative=repeats), 0)
    return g, p, Belief(g, prior)


def test_look_when_the_best_view_is_here_and_move_towards_it_otherwise():
    g, p, b = setup((5, 1))
    assert b.prob((5, 1)) == pytest.approx(0.6)
    # rate b(V)/(d + 1): here 0.067 / 1 against 0.6 / 4 three Moves east
    assert p.plan(b, Pose(4, 1, 1)) == LOOK  # facing the cell
    assert p.plan(b, Pose(1, 1, 1)) == Move(1)  # east along the corridor
    assert p.plan(b, Pose(7, 1, 3)) == Move(3)  # from the east end, west


def test_find_the_map_cell_at_the_threshold():
    g, p, b = setup((5, 1))
    b.update(np.where(np.arange(g.n_cells) == g.flat(5, 1), 100.0, 1.0))
    assert b.prob((5, 1)) >= 0.9
    assert p.plan(b, Pose(1, 1, 1)) == Find(5, 1)


def test_a_spent_view_of_a_deterministic_detector_is_not_looked_at_again():
    g, p, b = setup((5, 1), repeats=False)
    here = Pose(4, 1, 1)
    b.looked[here] = 1
    a = p.plan(b, here)
    assert a != LOOK and isinstance(a, Move)


def test_bad_arguments():
    with pytest.raises(ValueError, match="find_threshold"):
        GreedyPlanner(find_threshold=0.0)
    with pytest.raises(ValueError, match="utility"):
        GreedyPlanner(utility="best")
