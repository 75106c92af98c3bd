"""Tests that fail on the plausible one-line bugs a mutation review found the suite missed.

Each test names the bug it catches; each is a hand-computed case.
"""

import math

import numpy as np
import pytest

from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.metrics import summarise
from lcom.model.noise import Calibration, NoiseModel, NoiseParams

ROOM = """
########
#......#
#......#
#......#
#......#
########
"""


def test_failed_find_zeroes_x_y_not_y_x():
    """Bug: Belief.zero((x, y)) zeroing (y, x). Every other test's Find lands on a cell with x = y."""
    g = GridMap.from_text(ROOM)
    b = Belief(g)
    before = b.prob((2, 1))
    b.zero((4, 1))
    assert b.prob((4, 1)) == 0.0
    assert b.prob((1, 4)) > 0.0
    assert b.prob((2, 1)) == pytest.approx(before / (1 - before))


def test_the_robots_own_cell_is_never_in_its_view_even_with_min_range_zero():
    """Bug: the robot's own cell entering V when min_range = 0."""
    g = GridMap.from_text(ROOM)
    fan = FanTable(g, FanParams(fov_deg=90, min_range=0.0, max_range=1.0))
    for pose in [Pose(3, 2, t) for t in range(4)]:
        assert not fan.contains(pose, (3, 2))
        assert fan.size(pose) > 0


def test_dynamic_eps_bins_tnr_as_well_as_tpr():
    """Bug: dynamic_eps taking only ε_TPR from the bin (no test calibration had ε_TNR bins)."""
    cal = Calibration(NoiseParams(0.5, 0.6, 0.8), 1.0, high={"tpr": 0.9, "tnr": 0.95, "sigma": 0.2},
                      low={"tpr": 0.3, "tnr": 0.4, "sigma": 2.0})
    g = NoiseModel(cal, "dynamic_eps", "reported")
    assert (g(2.0).tpr, g(2.0).tnr, g(2.0).sigma) == (0.9, 0.95, 0.5)  # σ stays static
    assert (g(0.0).tpr, g(0.0).tnr) == (0.3, 0.4)
    s = NoiseModel(cal, "dynamic_sigma", "reported")
    assert (s(2.0).sigma, s(2.0).tpr, s(2.0).tnr) == (0.2, 0.6, 0.8)


def test_an_errored_episode_counts_as_a_failure():
    """Bug: errored episodes counted as completed."""
    recs = [
        {"task_id": "a", "success": True, "actions": 4, "seconds": 1.0, "lower_bound": 4},
        {"task_id": "b", "success": False, "actions": 0, "seconds": 0.0, "end": "error", "error": "boom",
         "lower_bound": 4},
    ]
    s = summarise(recs)
    assert s["completion"] == 0.5 and s["errors"] == 1
    assert s["actions"] == 4.0  # the errored episode has no meaningful length


def test_discounted_return_by_hand():
    """Bug: the discounted return off by one factor of γ (no test read it)."""
    from lcom.model.actions import LOOK, Find
    from lcom.model.problem import SearchProblem
    from lcom.plugin.interfaces import Detection, Detector, Environment, Frame, Planner, Task
    from lcom.run.episode import run_episode

    g = GridMap.from_text(ROOM)
    task = Task("t", g, Pose(1, 1, 1), (3, 1), "the cup")

    class Env(Environment):
        def tasks(self, n, seed):
            return [task]

        def reset(self, task):
            pass

        def observe(self, pose):
            return Frame(pose=pose, target_cell=task.target_cell)

    class Det(Detector):
        needs_images = False

        def detect(self, frame, language, problem):
            return Detection(None, 0.0)

    class Script(Planner):
        """Look, a wrong Find, then the right one."""

        def reset(self, problem, seed):
            self.i = 0

        def plan(self, belief, pose):
            self.i += 1
            return [LOOK, Find(2, 1), Find(3, 1)][self.i - 1]

    problem = SearchProblem(g, FanTable(g), NoiseParams(0.5, 0.6, 0.9), discount=0.9)
    cal = Calibration(NoiseParams(0.5, 0.6, 0.9), 0.5)
    res = run_episode(task, Env(), Det(), Script(), NoiseModel(cal, "static"), problem, seed=0)
    assert res.success and res.actions == 3
    assert res.reward == -1 - 1000 + 1000
    assert res.discounted_return == pytest.approx(-1 + 0.9 * -1000 + 0.81 * 1000)


def test_greedy_finds_at_exactly_the_threshold():
    """Bug: greedy's Find threshold `>=` turned into `>`."""
    from lcom.model.actions import Find
    from lcom.model.problem import SearchProblem
    from lcom_plugins.planners.greedy import GreedyPlanner

    g = GridMap.from_text(ROOM)
    prior = np.zeros(g.n_cells)
    prior[g.flat(4, 3)] = 1.0  # half the mass on one cell, half spread over three others
    for c in ((1, 1), (2, 1), (6, 4)):
        prior[g.flat(*c)] = 1.0 / 3
    p = GreedyPlanner(find_threshold=0.5)
    p.reset(SearchProblem(g, FanTable(g), NoiseParams(0.5, 0.6, 0.9)), 0)
    b = Belief(g, prior)
    assert b.prob((4, 3)) == pytest.approx(0.5)
    assert p.plan(b, Pose(1, 1, 0)) == Find(4, 3)
    p2 = GreedyPlanner(find_threshold=math.nextafter(0.5, 1.0))
    p2.reset(p.problem, 0)
    assert not isinstance(p2.plan(b, Pose(1, 1, 0)), Find)


def test_back_projection_uses_fx_for_u_and_fy_for_v():
    """Bug: fx and fy swapped in back-projection (every other test camera has fx = fy)."""
    from lcom.model.camera import Camera, Intrinsics

    cam = Camera(Intrinsics(fx=200.0, fy=100.0, cx=50.0, cy=40.0, width=100, height=80), np.eye(4))
    p = cam.backproject(150.0, 60.0, 2.0)  # camera frame = world frame here
    assert p[0] == pytest.approx((150 - 50) * 2.0 / 200.0)
    assert p[1] == pytest.approx((60 - 40) * 2.0 / 100.0)
    assert p[2] == pytest.approx(2.0)
