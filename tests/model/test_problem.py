"""lcom.model.problem: the search POMDP's defaults (the paper's R, γ) and its view of V."""

import numpy as np

from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import Rewards, SearchProblem

ROOM = """
#####
#...#
#...#
#####
"""


def test_rewards_are_the_papers():
    r = Rewards()  # paper §IV-A and docs/design.md §2: Move −2, Look −1, Find ±1000
    assert (r.move, r.look, r.find_success, r.find_failure) == (-2.0, -1.0, 1000.0, -1000.0)


def test_build_makes_the_fan_table_of_the_given_geometry():
    g = GridMap.from_text(ROOM)
    fp = FanParams(fov_deg=90, min_range=0.2, max_range=0.3)
    p = SearchProblem.build(g, fp, NoiseParams(0.5, 0.6, 0.9), discount=0.95)
    assert p.grid is g and p.fan.params == fp and p.discount == 0.95
    assert p.planning_noise == NoiseParams(0.5, 0.6, 0.9)
    assert p.delta == 1e-3 and p.repeat_looks_informative and p.evidence is None
    # one cell ahead only: from (1, 1) facing east, V = {(2, 1)}
    assert p.view(Pose(1, 1, 1)).tolist() == [g.flat(2, 1)]
    ref = FanTable(g, fp)
    for pose in g.free_poses():
        assert np.array_equal(p.view(pose), ref.cells(pose))


def test_default_discount_is_the_designs():  # docs/design.md §2: γ = 0.9
    g = GridMap.from_text(ROOM)
    assert SearchProblem(g, FanTable(g), NoiseParams(0.5, 0.6, 0.9)).discount == 0.9
