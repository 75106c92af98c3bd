"""planner=pouct with a deterministic detector: a Look from a spent pose is worth its cost only.

With ``problem.repeat_looks_informative`` False the core skips the belief
update of a Look from a pose in ``belief.looked``; the planning model must
agree, or the planner Looks at one pose forever (seen on env=household with
detector=hu).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lcom.model.actions import LOOK, Find, Move
from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection, Detector
from lcom.run.episode import Limits, run_episode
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
"""  # the room of test_pouct.py

POSE = Pose(5, 5, 0)


@pytest.fixture(scope="module")
def informative() -> SearchProblem:
    grid = GridMap.from_text(ROOM)
    return SearchProblem(grid, FanTable(grid, FanParams(max_range=2.0)), NoiseParams(0.827, 0.8, 0.9))


@pytest.fixture(scope="module")
def deterministic(informative) -> SearchProblem:
    return dataclasses.replace(informative, repeat_looks_informative=False)


def point_mass(grid: GridMap, cells, weights) -> Belief:
    prior = np.zeros(grid.n_cells)
    for c, w in zip(cells, weights):
        prior[grid.flat(*c)] += w
    return Belief(grid, prior)


def in_view_belief(problem, looked: bool) -> Belief:
    """Half the mass spread over the view from POSE (no cell worth a Find), half elsewhere."""
    grid = problem.grid
    view = [grid.unflat(int(c)) for c in problem.view(POSE)]
    far = [(1, 1), (10, 1), (2, 2), (9, 2)]
    b = point_mass(grid, view + far, [1.0 / len(view)] * len(view) + [0.25] * len(far))
    if looked:
        b.looked[POSE] = 1
    return b


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_spent_view_is_not_looked_at_again(informative, deterministic, seed):
    planner = PouctPlanner(num_sims=500)
    # control: the view holds half the mass, so a fresh view is worth a look ...
    planner.reset(deterministic, seed)
    assert planner.plan(in_view_belief(deterministic, looked=False), POSE) == LOOK
    # ... and with a simulated sensor a second look still informs: today's behaviour
    planner.reset(informative, seed)
    assert planner.plan(in_view_belief(informative, looked=True), POSE) == LOOK
    # a deterministic detector has already given this view's answer: go elsewhere
    planner.reset(deterministic, seed)
    assert isinstance(planner.plan(in_view_belief(deterministic, looked=True), POSE), Move)


@pytest.mark.parametrize("prune", [True, False])
def test_confident_at_a_spent_view_finds(deterministic, prune):
    grid = deterministic.grid
    cell = grid.unflat(int(deterministic.view(POSE)[10]))
    b = point_mass(grid, [cell, (1, 1), (10, 1)], [0.9, 0.05, 0.05])
    b.looked[POSE] = 3
    planner = PouctPlanner(num_sims=500, prune_spent_looks=prune)
    planner.reset(deterministic, 0)
    assert planner.plan(b, POSE) == Find(*cell)


def test_model_values_a_repeated_look_as_its_cost(deterministic):
    from lcom_plugins.planners.pouct.state import SearchState

    planner = PouctPlanner(num_sims=20, prune_spent_looks=False)
    planner.reset(deterministic, 0)
    belief = in_view_belief(deterministic, looked=True)
    planner.plan(belief, POSE)
    t, T, Om, policy = planner._tables, planner._T, planner._pouct._O, planner._policy
    acts, obs = planner._actions, planner._obs
    p = t.pose_index(POSE)
    assert T.root_spent == {p}
    target = int(deterministic.view(POSE)[0])
    s = SearchState(p, target)
    # root pose spent: the Look leads to the same pose, flagged repeat, observing nothing
    s2 = T.sample(s, acts.look)
    assert s2.repeat and s2.pose == p and not s2.found
    assert all(Om.sample(s2, acts.look) is obs.none for _ in range(50))
    assert Om.probability(obs.none, s2, acts.look) == 1.0 and Om.probability(obs.null, s2, acts.look) == 0.0
    # its leaf value is the walk on; its prior is R_look + γ · walk, below the best Move
    walk = policy._Vmove[p]
    assert policy.leaf_value(s, ()) == walk
    prior = dict(policy.prior_values(s, ()))
    assert np.isclose(prior[acts.look], -1.0 + 0.9 * walk)
    assert prior[acts.look] < max(prior[m] for m in acts.moves)
    # a fresh pose: the first simulated look samples the sensor, the second repeats it
    q = T.sample(s, acts.moves[1])  # turn east: a new view
    assert not T.is_spent(q.pose, q.looked)
    q1 = T.sample(q, acts.look)
    assert not q1.repeat and q1.looked == {q.pose}
    q2 = T.sample(q1, acts.look)
    assert q2.repeat and Om.sample(q2, acts.look) is obs.none
    assert policy.leaf_value(q2, ()) == policy._Vmove[q.pose]
    # a repeated look in the history (NONE) is no evidence for the Find prior
    c = int(deterministic.view(POSE)[3])
    h = ((acts.look, obs.none),)
    assert np.isclose(policy.find_prob(c, h), belief.probs[c])
    # the value tables walk to unspent views only
    assert policy._V[p] == walk


def test_pruned_node_offers_no_look_at_a_spent_pose(deterministic, informative):
    from lcom_plugins.planners.pouct.state import SearchState

    planner = PouctPlanner(num_sims=20)
    planner.reset(deterministic, 0)
    planner.plan(in_view_belief(deterministic, looked=True), POSE)
    policy, acts, p = planner._policy, planner._actions, planner._tables.pose_index(POSE)
    s = SearchState(p, 0)
    assert acts.look not in policy.get_all_actions(s, ())
    assert acts.look not in policy.get_all_actions(None, planner._agent.history)
    assert acts.look not in dict(policy.prior_values(s, ()))
    nxt = planner._tables.next_pose
    assert {m for m in acts.moves if nxt[p * 4 + m.arg] != p} == {a for a in policy.get_all_actions(s, ()) if a.kind == 0}
    # with a simulated sensor the node keeps its Look
    planner.reset(informative, 0)
    planner.plan(in_view_belief(informative, looked=True), POSE)
    assert planner._actions.look in planner._policy.get_all_actions(SearchState(p, 0), ())


class NullDetector(Detector):
    """Deterministic: sees nothing, ever (a trained net on a static scene without the object in view)."""

    needs_images = False

    def detect(self, frame, language, problem):
        return Detection(None, 0.9)


def _episode(seed, **kw):
    from lcom_plugins.environments.grid import GridEnvironment

    env = GridEnvironment(width=12, height=12, n_tasks=1)
    task = env.tasks(1, seed=2)[0]
    cal = Calibration(NoiseParams(0.827, 0.8, 0.9), 0.0)
    noise = NoiseModel(cal, "static")
    problem = SearchProblem(task.grid, FanTable(task.grid, env.fan_params), noise.planning_params,
                            repeat_looks_informative=False)
    res = run_episode(task, env, NullDetector(), PouctPlanner(num_sims=150, **kw), noise, problem, seed,
                      Limits(max_steps=15))
    return [(s["action"], s.get("repeat", False)) for s in res.trace]


@pytest.mark.parametrize("kw", [{}, {"leaf": "rollout"}, {"leaf": "rollout", "rollout": "random", "tree_reuse": True}])
def test_episode_never_repeats_a_view_and_is_reproducible(kw):
    a = _episode(4, **kw)
    assert a == _episode(4, **kw)  # same seed, same actions
    looks = [r for act, r in a if act == str(LOOK)]
    assert looks or kw, a  # the defaults look (random rollouts may wander for 15 steps)
    assert not any(looks), f"a Look from a spent pose: {a}"


def test_a_real_repeated_look_maps_to_no_observation(deterministic):
    planner = PouctPlanner(num_sims=20, tree_reuse=True)
    planner.reset(deterministic, 0)
    b = in_view_belief(deterministic, looked=True)
    planner.plan(b, POSE)
    b.looked[POSE] = 2  # the core counted a second look from POSE
    cell = deterministic.grid.unflat(int(deterministic.view(POSE)[0]))
    planner.update(LOOK, Detection(cell, 0.9), b, POSE)
    assert planner._agent.history[-1][1] is planner._obs.none
