"""planner=pouct for several targets (docs/design.md §9; plugins/planners/pouct/compiled_multi.py): Find's judged
target and its prior value by hand, the simulated judging rule against the alternative, forced Finds, the search
for one target unchanged, reproducibility, refusals, and whole runs through the agent and the app."""

from __future__ import annotations

import numpy as np
import pytest

from lcom.model.actions import Find, Look, Move
from lcom.model.belief import Belief
from lcom.model.factored import FactoredBelief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.observation_model import LCOM
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection
from lcom.plugin.testing import small_problem
from lcom.run.episode import Limits, run_episode
from lcom_plugins.detectors.simulated import PerfectDetector, SimulatedDetector
from lcom_plugins.environments.grid import GridEnvironment
from lcom_plugins.planners.pouct import PouctPlanner
from lcom_plugins.planners.pouct.compiled import FOUND, NOT_FOUND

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
NOISE = NoiseParams(0.827, 0.8, 0.9)
PERFECT = NoiseParams(0.05, 1.0, 1.0)
CAL = Calibration.from_config({"static": {"sigma": 0.827, "tpr": 0.6, "tnr": 0.918}, "threshold": 1.0,
                               "high": {"sigma": 0.6, "tpr": 0.7}, "low": {"sigma": 1.0, "tpr": 0.5}})
A, B, C = (2, 2), (9, 8), (4, 7)
START = Pose(5, 5, 0)


def _problem(repeat_informative: bool = True) -> SearchProblem:
    grid = GridMap.from_text(ROOM)
    return SearchProblem(grid, FanTable(grid, FanParams(max_range=2.0)), NOISE,
                         repeat_looks_informative=repeat_informative)


def _belief(grid, masses: dict) -> Belief:
    p = np.zeros(grid.n_cells)
    for cell, m in masses.items():
        p[grid.flat(*cell)] = m
    return Belief(grid, p)


def _finds(root):
    return {a.cell: (value, target) for a, _, value, target in root if isinstance(a, Find)}


# ------------------------------------------------------------------ by hand
def test_root_find_values_and_judged_targets_by_hand():
    problem = _problem()
    grid = problem.grid
    # b_0 = {A: 0.6, C: 0.4}, b_1 = {A: 0.4, B: 0.6}: Find(A) is target 0's (0.6 > 0.4)
    fb = FactoredBelief([_belief(grid, {A: 0.6, C: 0.4}), _belief(grid, {A: 0.4, B: 0.6})])
    pl = PouctPlanner(num_sims=1)  # one simulation: the root's expansion, every action at its prior
    pl.reset(problem, 0)
    pl.plan(fb, START)
    finds = _finds(pl.last_root)
    # candidates: each target's top-3 cells holding >= 0.3, target by target, each cell once
    assert [a.cell for a, *_ in pl.last_root if isinstance(a, Find)] == [A, C, B]
    # Q = b_i*(c) R_find + (1 - b_i*(c)) R_fail with R = +-1000
    assert finds[A] == (pytest.approx(200.0), 0)  # judged for target 0: 0.6 * 1000 - 0.4 * 1000
    assert finds[C] == (pytest.approx(-200.0), 0)
    assert finds[B] == (pytest.approx(200.0), 1)
    assert all(n == pl.config.prior_visits for _, n, _, _ in pl.last_root)
    # equal beliefs at a cell: the lower index is judged (FactoredBelief.owner's rule)
    fb = FactoredBelief([_belief(grid, {A: 0.5, C: 0.5}), _belief(grid, {A: 0.5, B: 0.5})])
    pl.plan(fb, START)
    assert _finds(pl.last_root)[A] == (pytest.approx(0.0), 0) == (pytest.approx(0.0), fb.owner(A))


def test_a_simulated_find_is_judged_for_the_likeliest_target_only():
    # b_0 = {A: 0.6, C: 0.4}, b_1 = {A: 0.4, B: 0.6}. Find(A) is judged for target 0: it succeeds when the
    # simulation drew o_0 = A (0.6), not whenever some target is at A (1 - 0.4 * 0.6 = 0.76).
    problem = _problem()
    grid = problem.grid
    fb = FactoredBelief([_belief(grid, {A: 0.6, C: 0.4}), _belief(grid, {A: 0.4, B: 0.6})])
    pl = PouctPlanner(num_sims=4000, prior_visits=0, exploration_const=1e6, max_depth=1)  # ~uniform at the root
    pl.reset(problem, 3)
    pl.plan(fb, START)
    tree, owner = pl.last_tree
    i = next(k for k, (a, *_) in enumerate(pl.last_root) if a == Find(*A))
    kids, c = {}, int(tree.q_child[i])
    while c >= 0:
        kids[int(tree.v_obs[c])] = int(tree.v_visits[c]) + 1  # + the simulation that created the node
        c = int(tree.v_next[c])
    n = int(tree.q_n[i])
    assert set(kids) == {FOUND, NOT_FOUND} and sum(kids.values()) == n and n > 300
    share = kids[FOUND] / n
    se = (0.6 * 0.4 / n) ** 0.5
    assert abs(share - 0.6) < 4 * se and share < 0.76 - 4 * se


def test_certain_targets_are_found_with_one_find_each():
    problem = _problem()
    grid = problem.grid
    for seed in range(3):
        fb = FactoredBelief([_belief(grid, {A: 1.0}), _belief(grid, {B: 1.0}), _belief(grid, {C: 1.0})])
        pl = PouctPlanner(num_sims=300)
        pl.reset(problem, seed)
        declared = []
        while not fb.done:
            a = pl.plan(fb, START)
            assert isinstance(a, Find) and a.cell in (A, B, C) and a.cell not in declared
            i = fb.owner(a.cell)
            assert (A, B, C)[i] == a.cell  # judged for the target that is there: a right Find
            fb.mark_found(i, a.cell)
            pl.update(a, None, fb, START)
            declared.append(a.cell)
        assert sorted(declared) == sorted([A, B, C])


def test_the_planner_counts_the_episodes_wrong_finds_for_the_simulated_end():
    # the simulated episode ends when the wrong Finds reach N, counting the real ones made so far
    problem = _problem()
    grid = problem.grid
    fb = FactoredBelief([_belief(grid, {A: 0.5, C: 0.5}), _belief(grid, {B: 0.5, (8, 8): 0.5})])
    pl = PouctPlanner(num_sims=200)
    pl.reset(problem, 0)
    pl.plan(fb, START)
    fb.zero(0, A)  # Find(A) was wrong for target 0
    pl.update(Find(*A), None, fb, START)
    assert pl._wrong_finds == 1
    pl.plan(fb, START)
    fb.mark_found(0, C)  # Find(C) was right
    pl.update(Find(*C), None, fb, START)
    assert pl._wrong_finds == 1
    pl.plan(fb, START)  # one target left: the one-target search
    assert pl.last_root == []


def test_a_perfect_sensor_finds_every_target_and_each_find_is_rewarded_for_its_target():
    env = GridEnvironment(n_tasks=4)
    for n in (2, 3):
        for task in env.tasks(2, 0, targets=n):
            problem = SearchProblem(task.grid, small_problem(task.grid).fan, PERFECT)
            res = run_episode(task, env, PerfectDetector(), PouctPlanner(num_sims=300),
                              NoiseModel(Calibration(PERFECT, 0.0), "static"), problem, seed=1,
                              limits=Limits(max_steps=200))
            assert res.success and res.found == [True] * n
            wrong = res.finds - n
            assert res.reward == pytest.approx(1000 * n - 1000 * wrong - 2 * res.moves - res.looks)


# ------------------------------------------------------------------ one target: the search as it was
def _drive(repeat_informative: bool, seed: int, target, steps: int = 25, sims: int = 300) -> list[str]:
    """A search for one target with a seeded simulated look (LCOM.sample), no environment involved."""
    problem = _problem(repeat_informative)
    grid = problem.grid
    lcom = LCOM(problem)
    rng = np.random.default_rng(seed)
    planner = PouctPlanner(num_sims=sims)
    planner.reset(problem, seed)
    belief, pose, out = Belief(grid), Pose(1, 1, 0), []
    for _ in range(steps):
        a = planner.plan(belief, pose)
        out.append(str(a))
        det = None
        if isinstance(a, Move):
            pose = grid.move(pose, a.direction)
        elif isinstance(a, Look):
            z = lcom.sample(pose, target, NOISE, rng)
            det = Detection(z, 1.0)
            if repeat_informative or pose not in belief.looked:
                belief.update(lcom.likelihood(pose, z, NOISE))
            belief.looked[pose] = belief.looked.get(pose, 0) + 1
        elif a.cell == target:
            break
        else:
            belief.zero(a.cell)
        planner.update(a, det, belief, pose)
    return out


# the actions of these searches with planner=pouct before it planned for several targets
ONE_TARGET = {
    (True, 0, (9, 8)): "Look Move(E) Look Look Look Move(E) Look Move(N) Move(N) Look Move(N) Move(N) Move(N) Move(E) "
                       "Look Move(S) Look Move(N) Look Move(E) Look Look Look Look Look",
    (True, 1, (3, 9)): "Move(N) Look Look Find(4,9) Look Find(3,9)",
    (False, 0, (9, 8)): "Look Move(E) Look Move(W) Move(N) Move(E) Look Move(N) Move(W) Move(E) Look Move(N) Move(N) "
                        "Move(N) Move(N) Move(E) Look Move(E) Look Move(N) Move(E) Look Move(S) Look Move(E)",
    (False, 1, (3, 9)): "Move(E) Move(E) Move(N) Look Move(N) Move(E) Move(W) Move(N) Look Find(3,10) Move(N) Look "
                        "Move(N) Look Move(W) Move(N) Look Find(3,9)",
}


@pytest.mark.parametrize("key", list(ONE_TARGET))
def test_a_search_for_one_target_takes_the_same_actions_as_before(key):
    assert " ".join(_drive(*key)) == ONE_TARGET[key]


def test_one_target_left_plans_exactly_as_a_search_for_one():
    problem = _problem()
    grid = problem.grid
    b1 = _belief(grid, {B: 0.3, C: 0.3, (8, 8): 0.4})
    fb = FactoredBelief([_belief(grid, {A: 1.0}), b1.copy()])
    fb.mark_found(0, A)
    for seed in (0, 5):
        joint, one = PouctPlanner(num_sims=500), PouctPlanner(num_sims=500)
        joint.reset(problem, seed)
        one.reset(problem, seed)
        assert joint.plan(fb, START) == one.plan(b1, START)
        np.testing.assert_array_equal(joint._pouct._ctree.q_val, one._pouct._ctree.q_val)  # the same tree
        assert joint.last_root == []  # the one-target search ran, not the joint one


def test_the_evidence_planning_model_plans_for_several_targets():
    from lcom.model.evidence import ConfidenceDensities, EvidenceParams

    knots = np.array([0.0, 0.5, 1.0])
    dens = np.array([[0.5, 1.0, 1.5], [1.0, 1.0, 1.0], [1.5, 1.0, 0.5], [1.2, 1.0, 0.8], [1.5, 1.0, 0.5]])
    area = (0.5 * (dens[:, 1:] + dens[:, :-1]) * np.diff(knots)).sum(axis=1, keepdims=True)
    ev = EvidenceParams(0.6, 0.5, 0.1, 0.9, ConfidenceDensities(knots, dens / area))
    grid = GridMap.from_text(ROOM)
    problem = SearchProblem(grid, FanTable(grid, FanParams(max_range=2.0)), NOISE, delta=0.02, evidence=ev)
    roots = []
    for _ in range(2):
        pl = PouctPlanner(num_sims=400)
        pl.reset(problem, 2)
        assert pl.model == "evidence" and pl.max_targets == 4
        fb = FactoredBelief([_belief(grid, {A: 0.5, C: 0.5}), Belief(grid)])
        a = pl.plan(fb, START)
        assert isinstance(a, (Move, Look, Find)) and pl.last_num_sims == 400
        roots.append(pl.last_root)
    assert roots[0] == roots[1]  # the same seed, the same tree
    fb = FactoredBelief([_belief(grid, {A: 1.0}), _belief(grid, {B: 1.0})])
    assert pl.plan(fb, START).cell in (A, B)  # certain targets: Find one


# ------------------------------------------------------------------ seeds, refusals
def _episode(seed: int, n: int = 2):
    env = GridEnvironment(n_tasks=2)
    task = env.tasks(1, 0, targets=n)[0]
    problem = SearchProblem(task.grid, small_problem(task.grid).fan, CAL.static)
    det = SimulatedDetector()
    det.set_calibration(CAL)
    return run_episode(task, env, det, PouctPlanner(num_sims=300), NoiseModel(CAL, "dynamic_both"), problem,
                       seed=seed, limits=Limits(max_steps=40))


def test_the_same_seed_gives_the_same_search():
    a, b = _episode(4), _episode(4)
    assert [s["action"] for s in a.trace] == [s["action"] for s in b.trace]
    assert a.reward == b.reward and a.found == b.found


def test_targets_planned_at_once_and_refusals():
    assert PouctPlanner().max_targets == 4  # the compiled loop
    assert PouctPlanner(leaf="rollout").max_targets == 1  # pomdp_py's loop: one target after another
    problem = _problem()
    grid = problem.grid
    two = FactoredBelief([_belief(grid, {A: 1.0}), _belief(grid, {B: 1.0})])
    pl = PouctPlanner(num_sims=50, search="pomdp_py")
    pl.reset(problem, 0)
    with pytest.raises(ValueError, match="search=compiled only"):
        pl.plan(two, START)
    five = FactoredBelief([Belief(grid) for _ in range(5)])
    pl = PouctPlanner(num_sims=50)
    pl.reset(problem, 0)
    with pytest.raises(ValueError, match="2 to 4 unfound targets"):
        pl.plan(five, START)


def test_a_deterministic_detector_spends_a_view_for_every_target():
    problem = _problem(repeat_informative=False)
    grid = problem.grid
    fb = FactoredBelief([Belief(grid), Belief(grid)])
    pl = PouctPlanner(num_sims=200)
    pl.reset(problem, 0)
    pl.plan(fb, START)
    assert any(isinstance(a, Look) for a, *_ in pl.last_root)
    fb.looked[START] = 1  # one Look from here served both targets: looking again repeats it
    pl.plan(fb, START)
    assert not any(isinstance(a, Look) for a, *_ in pl.last_root)


# ------------------------------------------------------------------ whole runs
def test_joint_pouct_runs_a_grid_suite_beside_the_sequential_baseline(tmp_path, monkeypatch):
    import json

    from lcom.run.app import run
    from lcom.run.config import compose
    from lcom_plugins.planners.pouct.planner import PouctPlanner as Planner

    joint_plans = []
    plan_targets = Planner._plan_targets
    monkeypatch.setattr(Planner, "_plan_targets", lambda self, b, p: joint_plans.append(1) or plan_targets(self, b, p))
    base = ["env=grid", "detector=simulated", "planner=pouct", "planner.num_sims=300", "tasks=2", "quiet=true",
            "targets=2"]
    out = {}
    for multi in ("joint", "sequential"):
        joint_plans.clear()
        s = run(compose([*base, f"multi={multi}"]), output_dir=str(tmp_path / multi))
        recs = [json.loads(line) for line in (tmp_path / multi / "episodes.jsonl").open()]
        out[multi] = {(r["task_id"], r["seed"]): r for r in recs if r["role"] == "main"}
        assert len(out[multi]) == 2 and all(len(r["found"]) == 2 for r in out[multi].values())
        assert 0.0 <= s["targets_found"] <= 1.0
        assert (len(joint_plans) > 0) == (multi == "joint")  # the joint run planned both targets at once
    assert out["joint"].keys() == out["sequential"].keys()  # paired: the same tasks and seeds


# ------------------------------------------------------------------ the Look edges' index
def _three_target_plan(seed: int = 0, sims: int = 1500):
    problem = _problem()
    pl = PouctPlanner(num_sims=sims)
    pl.reset(problem, seed)
    action = pl.plan(FactoredBelief([Belief(problem.grid) for _ in range(3)]), START)
    return action, pl


def _look_children(tree):
    """(Q-node, observation key, child V-node) of every Look edge, by the sibling lists."""
    from lcom_plugins.planners.pouct.compiled import LOOK

    out = []
    for q in range(int(tree.counts[1])):
        if tree.q_kind[q] == LOOK:
            child = int(tree.q_child[q])
            while child >= 0:
                out.append((q, int(tree.v_obs[child]), child))
                child = int(tree.v_next[child])
    return out


def test_the_edge_index_finds_every_child_of_every_look():
    from lcom_plugins.planners.pouct.compiled_multi import _edge_slot, new_edge_index

    _, pl = _three_target_plan()
    tree, _ = pl.last_tree
    edges = new_edge_index(tree.arrays())
    looks = _look_children(tree)
    root_look = [e for e in looks if e[0] == int(tree.v_nq[0]) - 1]
    assert len(root_look) > 20  # a tuple of three observations: many children, so the index's rows collide
    assert len({(q, obs) for q, obs, _ in looks}) == len(looks)  # the kernel made one child per observation
    for q, obs, child in looks:
        assert tuple(edges[_edge_slot(edges, q, obs)]) == (q, obs, child)
    assert int((edges[:, 0] >= 0).sum()) == len(looks)
    assert edges[_edge_slot(edges, 0, 123456789), 0] == -1  # an edge the tree lacks: an empty row


def test_a_tree_that_grows_is_the_tree_planned_at_full_size(monkeypatch):
    from lcom_plugins.planners.pouct import multi

    a_full, full = _three_target_plan()
    monkeypatch.setattr(multi, "NODES_COUNTED", 50)  # the arrays and the edge index are rebuilt many times
    a_grown, grown = _three_target_plan()
    (t1, o1), (t2, o2) = full.last_tree, grown.last_tree
    nv, nq = (int(x) for x in t1.counts)
    assert nv > 51 and a_full == a_grown  # more nodes than the 51 it started with: it grew
    assert t2.counts.tolist() == [nv, nq]
    for name in ("v_visits", "v_obs", "v_next", "v_firstq", "v_nq"):
        np.testing.assert_array_equal(getattr(t1, name)[:nv], getattr(t2, name)[:nv])
    for name in ("q_kind", "q_arg", "q_n", "q_val", "q_child"):
        np.testing.assert_array_equal(getattr(t1, name)[:nq], getattr(t2, name)[:nq])
    np.testing.assert_array_equal(o1[:nq], o2[:nq])
