"""planner=pouct's search loop (``search="fast"``) against pomdp_py's own (``search="pomdp_py"``).

The fast loop claims to be pomdp_py 1.3.5's PO-UCT step for step over the
same tree objects. The reference is pomdp_py itself: with the same seed
both loops must grow the same tree — every node, every action and
observation edge, every visit count and value — in every configuration
(leaf value + prior, the paper's rollouts, random rollouts, a
deterministic detector, detections in the simulated history, a reused
tree over several real steps).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lcom.actions import Look, Move
from lcom.belief import Belief
from lcom.fan import FanParams, FanTable
from lcom.grid import GridMap, Pose
from lcom.interfaces import Detection
from lcom.noise import NoiseParams
from lcom.problem import SearchProblem
from lcom_plugins.planners.pouct import PouctPlanner

ROOM = """
############
#..........#
#..........#
#...==.....#
#..........#
#..........#
#.....#....#
#.....#....#
#..........#
#.=........#
#..........#
############
"""


@pytest.fixture(scope="module")
def problem() -> SearchProblem:
    grid = GridMap.from_text(ROOM)
    return SearchProblem(grid, FanTable(grid, FanParams(max_range=3.0)), NoiseParams(0.827, 0.8, 0.9))


def tree_signature(node, depth: int = 0, max_depth: int = 6):
    """The whole tree below ``node`` as nested tuples (edges in insertion order, visits, values)."""
    if node is None or depth > max_depth:
        return None
    out = []
    for a, q in node.children.items():
        obs = tuple((str(o), v.num_visits, tree_signature(v, depth + 1, max_depth)) for o, v in q.children.items())
        out.append((str(a), q.num_visits, q.value, obs))
    return node.num_visits, tuple(out)


def peaked_belief(grid) -> Belief:
    """Mass on a few cells in view of the start pose, so that looks detect and Finds are on offer."""
    prior = np.full(grid.n_cells, 0.2 / grid.candidate_mask.sum())
    for c, w in (((5, 2), 0.5), ((6, 3), 0.2), ((9, 8), 0.1)):
        prior[grid.flat(*c)] += w
    return Belief(grid, prior)


CONFIGS = {
    "default": {},
    "paper": dict(exploration_const=10000.0, leaf="rollout", prior_visits=0),
    "random_rollout": dict(leaf="rollout", rollout="random", prior_visits=0),
    "rollout_with_prior": dict(leaf="rollout", exploration_const=1000.0),
    "no_prior": dict(prior_visits=0, exploration_const=50.0),
    "prior_bonus": dict(prior_bonus=20.0),
}


@pytest.mark.parametrize("name", sorted(CONFIGS))
@pytest.mark.parametrize("deterministic", [False, True], ids=["simulated", "deterministic"])
def test_fast_loop_grows_pomdp_pys_tree(problem, name, deterministic):
    if deterministic:
        problem = dataclasses.replace(problem, repeat_looks_informative=False)
    grid = problem.grid
    trees, actions = {}, {}
    for search in ("pomdp_py", "fast"):
        planner = PouctPlanner(num_sims=400, search=search, **CONFIGS[name])
        planner.reset(problem, 3)
        belief = peaked_belief(grid)
        if deterministic:
            belief.looked[Pose(5, 5, 0)] = 1
        actions[search] = planner.plan(belief, Pose(5, 5, 0))
        trees[search] = tree_signature(planner._agent.tree)
    assert actions["fast"] == actions["pomdp_py"]
    assert trees["fast"] == trees["pomdp_py"]
    assert trees["fast"][0] == 400 - 1  # the first simulation only creates the root


@pytest.mark.parametrize("kw", [dict(tree_reuse=True), dict(tree_reuse=True, exploration_const=10000.0, leaf="rollout", prior_visits=0)])
def test_same_trees_over_an_episode_with_tree_reuse(problem, kw):
    """Several real steps, the tree pruned and reused between them: the two loops stay identical."""
    grid = problem.grid
    runs = {}
    for search in ("pomdp_py", "fast"):
        planner = PouctPlanner(num_sims=300, search=search, **kw)
        planner.reset(problem, 5)
        belief = Belief(grid)
        pose, log = Pose(5, 5, 1), []
        for _ in range(5):
            a = planner.plan(belief, pose)
            log.append((str(a), planner.tree_reused, tree_signature(planner._agent.tree, max_depth=3)))
            if isinstance(a, Move):
                pose = grid.move(pose, a.direction)
            planner.update(a, Detection(None, 0.0) if isinstance(a, Look) else None, belief, pose)
        runs[search] = log
    assert [x[:2] for x in runs["fast"]] == [x[:2] for x in runs["pomdp_py"]]
    assert runs["fast"] == runs["pomdp_py"]
    assert any(reused for _, reused, _ in runs["fast"]), "the episode never reused a tree"


def test_planning_time_budget_runs_the_fast_loop(problem):
    planner = PouctPlanner(num_sims=None, planning_time=0.05)
    planner.reset(problem, 0)
    planner.plan(Belief(problem.grid), Pose(5, 5, 0))
    assert planner.last_num_sims > 10


def test_unknown_search_is_refused():
    with pytest.raises(ValueError, match="search"):
        PouctPlanner(search="numba")
