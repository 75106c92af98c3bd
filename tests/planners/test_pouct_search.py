"""planner=pouct's search loops: the compiled one against pomdp_py's own (``search="pomdp_py"``).

The compiled loop (``search="compiled"``, numba, the tree in arrays) claims
to be pomdp_py 1.3.5's PO-UCT step for step. The reference is pomdp_py
itself: with the same seed the two loops must grow the same tree — every
node, every action and observation edge, every visit count and value — in
every configuration the compiled loop supports (leaf value with and without
the prior, a root bonus, a deterministic detector, detections and failed
Finds in the simulated history, fan views above numpy's pairwise-sum block,
several real steps), and leave the models' random streams in the same
place. What only pomdp_py's loop runs (rollouts, tree reuse) is checked to
be reproducible from its seed.
"""

from __future__ import annotations

import dataclasses
import random

import numpy as np
import pytest
from pouct_trees import peaked_belief, tree_signature

from lcom.model.actions import Look, Move
from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection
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
def test_pomdp_py_loop_grows_the_same_tree_from_the_same_seed(problem, name, deterministic):
    if deterministic:
        problem = dataclasses.replace(problem, repeat_looks_informative=False)
    grid = problem.grid
    runs = []
    for seed in (3, 3, 4):
        planner = PouctPlanner(num_sims=400, search="pomdp_py", **CONFIGS[name])
        planner.reset(problem, seed)
        belief = peaked_belief(grid)
        if deterministic:
            belief.looked[Pose(5, 5, 0)] = 1
        action = planner.plan(belief, Pose(5, 5, 0))
        runs.append((action, tree_signature(planner._agent.tree), streams(planner)))
    assert runs[0] == runs[1]
    assert runs[0][1][0] == 400 - 1  # the first simulation only creates the root
    assert runs[2][1:] != runs[0][1:]  # another seed samples other root states and observations


@pytest.mark.parametrize("kw", [dict(tree_reuse=True), dict(tree_reuse=True, exploration_const=10000.0, leaf="rollout", prior_visits=0)])
def test_an_episode_with_tree_reuse_is_reproducible_and_reuses_its_tree(problem, kw):
    """Several real steps, the tree pruned and reused between them: the same seed, the same run."""
    grid = problem.grid
    runs = []
    for _ in range(2):
        planner = PouctPlanner(num_sims=300, **kw)
        assert planner.search == "pomdp_py"  # auto: the compiled loop reuses no tree
        planner.reset(problem, 5)
        belief = Belief(grid)
        pose, log = Pose(5, 5, 1), []
        for _ in range(5):
            a = planner.plan(belief, pose)
            log.append((str(a), planner.tree_reused, tree_signature(planner._agent.tree, max_depth=3)))
            if isinstance(a, Move):
                pose = grid.move(pose, a.direction)
            planner.update(a, Detection(None, 0.0) if isinstance(a, Look) else None, belief, pose)
        runs.append(log)
    assert runs[0] == runs[1]
    assert any(reused for _, reused, _ in runs[0]), "the episode never reused a tree"


@pytest.mark.parametrize("search", ["pomdp_py", "compiled"])
def test_planning_time_budget_runs_the_loop(problem, search):
    planner = PouctPlanner(num_sims=None, planning_time=0.05, search=search)
    planner.reset(problem, 0)
    planner.plan(Belief(problem.grid), Pose(5, 5, 0))
    assert planner.last_num_sims > 10


def test_unknown_search_is_refused():
    with pytest.raises(ValueError, match="search"):
        PouctPlanner(search="numba")


# ---------------------------------------------------------------- the compiled loop
def searched_tree(planner):
    """The planner's last tree as pomdp_py nodes, whichever loop grew it."""
    if planner.search == "compiled":
        return planner._pouct.compiled_tree()
    return planner._agent.tree


def streams(planner):
    """Where the models' random streams stand (the next draw of each)."""
    return planner._root.rng.getstate(), planner._pouct._O.rng.getstate()


COMPILED_CONFIGS = {k: CONFIGS[k] for k in ("default", "no_prior", "prior_bonus")}


@pytest.mark.parametrize("name", sorted(COMPILED_CONFIGS))
@pytest.mark.parametrize("deterministic", [False, True], ids=["simulated", "deterministic"])
def test_compiled_loop_grows_pomdp_pys_tree(problem, name, deterministic):
    if deterministic:
        problem = dataclasses.replace(problem, repeat_looks_informative=False)
    out = {}
    for search in ("pomdp_py", "compiled"):
        planner = PouctPlanner(num_sims=400, search=search, **COMPILED_CONFIGS[name])
        assert planner.search == search
        planner.reset(problem, 3)
        belief = peaked_belief(problem.grid)
        if deterministic:
            belief.looked[Pose(5, 5, 0)] = 1
        action = planner.plan(belief, Pose(5, 5, 0))
        out[search] = (action, tree_signature(searched_tree(planner)), streams(planner), planner.last_num_sims)
    assert out["compiled"] == out["pomdp_py"]
    text = str(out["compiled"][1])
    # the tree holds what the compiled posteriors and spent views must get right
    assert "NOT_FOUND" in text and "z=" in text and "FOUND" in text.replace("NOT_FOUND", "")
    if deterministic:
        assert "NONE" in text  # a repeated look, observing nothing


def test_compiled_loop_on_large_views(problem):
    """Fan views above 128 cells (numpy's pairwise-sum block) and multi-look posteriors over them."""
    from lcom_plugins.environments.grid import generate_room

    grid = generate_room(48, 48, np.random.default_rng(4), furniture=6)
    fan = FanTable(grid, FanParams(max_range=8.0))
    assert np.diff(fan.indptr).max() > 128
    big = SearchProblem(grid, fan, NoiseParams(0.827, 0.8, 0.9))
    pose = next(p for p in grid.free_poses() if np.diff(fan.indptr)[(p.y * grid.width + p.x) * 4 + p.theta] > 128)
    view = fan.indices[fan.indptr[(pose.y * grid.width + pose.x) * 4 + pose.theta]:][:150]
    prior = np.full(grid.n_cells, 0.3 / grid.candidate_mask.sum())
    prior[view[::10]] += 0.7 / view[::10].size
    out = {}
    for search in ("pomdp_py", "compiled"):
        planner = PouctPlanner(num_sims=500, search=search)
        planner.reset(big, 11)
        action = planner.plan(Belief(grid, prior * grid.candidate_mask), pose)
        out[search] = (action, tree_signature(searched_tree(planner)), streams(planner))
    assert out["compiled"] == out["pomdp_py"]
    assert str(out["compiled"][1]).count("z=") > 5


@pytest.mark.parametrize("deterministic", [False, True], ids=["simulated", "deterministic"])
def test_compiled_loop_over_an_episode(problem, deterministic):
    """Real steps with detections, a fresh tree each time: the same actions, trees and streams throughout."""
    if deterministic:
        problem = dataclasses.replace(problem, repeat_looks_informative=False)
    grid = problem.grid
    runs = {}
    for search in ("pomdp_py", "compiled"):
        planner = PouctPlanner(num_sims=300, search=search)
        planner.reset(problem, 8)
        belief = peaked_belief(grid)
        pose, log = Pose(5, 5, 1), []
        for step in range(6):
            a = planner.plan(belief, pose)
            log.append((str(a), tree_signature(searched_tree(planner), max_depth=3), streams(planner)))
            if isinstance(a, Move):
                pose = grid.move(pose, a.direction)
            seen = Detection((5, 2), 0.9) if step % 2 else Detection(None, 0.0)
            if isinstance(a, Look):
                belief.looked[pose] = belief.looked.get(pose, 0) + 1
            planner.update(a, seen if isinstance(a, Look) else None, belief, pose)
        runs[search] = log
    assert runs["compiled"] == runs["pomdp_py"]


def test_compiled_time_budget_grows_its_arrays_and_matches_a_sims_budget(problem):
    """A time budget runs in chunks and grows the arrays; the tree equals the same number of sims by count."""
    timed = PouctPlanner(num_sims=None, planning_time=0.1, search="compiled")
    timed.reset(problem, 2)
    a = timed.plan(peaked_belief(problem.grid), Pose(5, 5, 0))
    n = timed.last_num_sims
    assert n > 4097  # past the first allocation (4096 V-nodes)
    counted = PouctPlanner(num_sims=n, search="compiled")
    counted.reset(problem, 2)
    assert counted.plan(peaked_belief(problem.grid), Pose(5, 5, 0)) == a
    assert tree_signature(searched_tree(counted), max_depth=2) == tree_signature(searched_tree(timed), max_depth=2)
    assert searched_tree(counted).num_visits == n - 1


def test_search_auto_picks_the_compiled_loop_where_it_applies():
    assert PouctPlanner().search == "compiled"
    assert PouctPlanner(leaf="rollout").search == "pomdp_py"
    assert PouctPlanner(tree_reuse=True).search == "pomdp_py"


@pytest.mark.parametrize("kw", [dict(leaf="rollout"), dict(tree_reuse=True)])
def test_compiled_refuses_what_it_does_not_support(kw):
    with pytest.raises(ValueError, match="search='pomdp_py'"):
        PouctPlanner(search="compiled", **kw)


def test_compiled_random_matches_cpython_across_a_state_refill():
    from lcom_plugins.planners.pouct import compiled_exact as K

    rng, ref = random.Random(123), random.Random(123)
    mt = K.mt_state(rng)
    got = [K._random(mt) for _ in range(700)]  # > 312 draws: the 624-word state is regenerated
    assert got == [ref.random() for _ in range(700)]
    K.set_mt_state(rng, mt)
    assert rng.random() == ref.random()


def test_compiled_pairwise_sum_is_numpys_sum():
    from lcom_plugins.planners.pouct import compiled_exact as K

    rng = np.random.default_rng(0)
    for n in list(range(0, 140)) + [255, 256, 257, 600, 1031]:
        a = rng.random(n) * rng.random(n) ** 6  # spread magnitudes, so that the order of additions shows
        assert K.pairwise_sum(a, 0, n) == float(a.sum()), n


@pytest.mark.parametrize("size", [12, 48])
def test_view_masses_are_numpys_cumsum_differences(size):
    """values.view_masses (compiled_exact.view_mass_rows) gives the numbers of numpy's formula bit for bit:
    cs = cumsum(b[fan.indices]) with a 0 in front, m(q) = cs[indptr[q + 1]] − cs[indptr[q]], row by row."""
    from lcom_plugins.environments.grid import generate_room
    from lcom_plugins.planners.pouct.values import view_masses

    grid = generate_room(size, size, np.random.default_rng(size), furniture=size // 4)
    fan = FanTable(grid, FanParams())
    rng = np.random.default_rng(1)
    probs = rng.random((3, grid.n_cells)) ** 8 * grid.candidate_mask  # spread magnitudes, exact zeros
    probs /= probs.sum(axis=1, keepdims=True)
    cs = np.concatenate([np.zeros((3, 1)), np.cumsum(probs[:, fan.indices], axis=1)], axis=1)
    expect = cs[:, fan.indptr[1:]] - cs[:, fan.indptr[:-1]]
    assert np.array_equal(view_masses(fan, probs), expect)  # several beliefs at once (several targets)
    got = view_masses(fan, probs[1])
    assert got.shape == (fan.indptr.size - 1,) and np.array_equal(got, expect[1])  # one belief


def _numpy_view_values(policy, mass, S):
    """values.view_values as numpy computes it: all rows at once until every row stays the same."""
    t, g, rm, rl = policy.t, policy.gamma, policy.r_move, policy.r_look
    L = rl + g * mass * t.tpr * S
    if policy.spent_views:
        L[..., np.fromiter(policy.spent_views, np.int64)] = -np.inf
    nxt = t.next_pose_array
    V = L.copy()
    for _ in range(t.n_poses + 1):
        nv = np.maximum(L, (rm + g * V[..., nxt]).max(axis=-1))
        if np.array_equal(nv, V):
            break
        V = nv
    if policy.spent_views and np.isneginf(V).any():
        V[np.isneginf(V)] = rl / (1.0 - g) if g < 1.0 else rl * t.n_poses
    return V, (rm + g * V[..., nxt]).max(axis=-1)


@pytest.mark.parametrize("spent", [0, 3, 1], ids=["fresh", "spent_views", "all_spent"])
def test_view_values_are_numpys_value_iteration(problem, spent):
    """values.view_values (compiled_exact.value_rows) ends where numpy's loop ends, bit for bit, for one
    belief and for rows of several (the unfound sets of several targets), spent views included."""
    from lcom_plugins.planners.pouct.values import view_masses, view_values

    planner = PouctPlanner(num_sims=2)
    planner.reset(problem, 0)
    policy, grid = planner._policy, problem.grid
    rng = np.random.default_rng(2)
    probs = rng.random((4, grid.n_cells)) ** 12 * grid.candidate_mask  # peaked: long walks to the best view
    probs /= probs.sum(axis=1, keepdims=True)
    mass = view_masses(problem.fan, probs)
    policy.spent_views = frozenset(range(0, policy.t.n_poses, spent)) if spent else frozenset()  # 1: nothing left
    S = 731.5
    for m in (mass, mass[2]):
        got, expect = view_values(policy, m.copy(), S), _numpy_view_values(policy, m.copy(), S)
        assert all(np.array_equal(a, b) for a, b in zip(got, expect))
        assert got[0].shape == m.shape


@pytest.mark.parametrize("model", ["static", "evidence"])
@pytest.mark.parametrize("big", [False, True], ids=["room", "large_views"])
def test_compiled_find_posteriors_equal_the_policys(problem, big, model):
    """b(c | looks, failed Finds) and the view masses, compiled vs the Python policy, exactly (float64).

    The trees store values as float32, which can hide a one-ulp difference; this compares the raw numbers
    for random look sequences (detections, NULLs, repeated poses; under the evidence model each with a
    confidence bin, and markers that carry no information) and failed Finds.
    """
    from test_pouct_evidence import hand_made_evidence

    from lcom_plugins.environments.grid import generate_room
    from lcom_plugins.planners.pouct import compiled as K

    if big:
        grid = generate_room(48, 48, np.random.default_rng(4), furniture=6)
        problem = SearchProblem(grid, FanTable(grid, FanParams(max_range=8.0)), NoiseParams(0.827, 0.8, 0.9))
    if model == "evidence":
        problem = dataclasses.replace(problem, delta=0.02, evidence=hand_made_evidence())
    grid, fan = problem.grid, problem.fan
    planner = PouctPlanner(num_sims=20, search="compiled", planning_model=model)
    planner.reset(problem, 0)
    rng = np.random.default_rng(1)
    prior = rng.random(grid.n_cells) ** 4 * grid.candidate_mask
    belief = Belief(grid, prior / prior.sum())
    pose = next(iter(grid.free_poses()))
    planner.plan(belief, pose)
    policy, t = planner._policy, planner._tables
    M = planner._pouct._sensor(t)
    assert M.binned == (model == "evidence")
    sizes = np.diff(fan.indptr)
    poses = rng.choice(np.flatnonzero(sizes > (128 if big else 0)), 24, replace=False)
    t.ensure_rowsums(poses.tolist())
    M = planner._pouct._sensor(t)  # the row sums just pooled
    mass = policy.value_arrays[0]
    w, pos = np.empty(sizes.max()), np.full(grid.n_cells, -1, dtype=np.int64)
    checked = 0
    for _ in range(60):
        looks = []
        for _ in range(rng.integers(1, 4)):
            q = int(rng.choice(poses[:5])) if rng.random() < 0.5 else int(rng.choice(poses))
            view = t.view(q)
            z = int(view[rng.integers(len(view))]) if rng.random() < 0.6 else -1
            b = int(rng.integers(M.n_bins))  # static: one bin, b = 0
            if model == "evidence" and rng.random() < 0.15:
                z, b = -2, -1  # a marker: a Look after the Find succeeded
            looks.append((q, z, b))
        cells = sorted({lk[1] for lk in looks if lk[1] >= 0} | {int(c) for c in rng.choice(grid.n_cells, 4)})
        failed = [int(c) for c in rng.choice(cells, rng.integers(0, 3))]
        lq = np.array([lk[0] for lk in looks], dtype=np.int64)
        lz = np.array([lk[1] for lk in looks], dtype=np.int64)
        lb = np.array([lk[2] for lk in looks], dtype=np.int64)
        fa = np.array(failed, dtype=np.int64)
        post = K._posterior(M, lq, lz, lb, len(looks), policy.root_probs, mass, w, pos)
        assert (pos == -1).all()
        for c in cells:
            want = policy._find_prob(c, looks, failed)
            got = K._find_prob(M, c, *post, lq, lz, lb, fa, len(failed), policy.root_probs, w)
            assert got == want, (looks, failed, c)
            checked += want > 0
        for lk in looks:
            assert K._view_mass(M, lk[0], mass, lq, lz, lb, len(looks)) == policy._view_mass_from(lk[0], looks)
    assert checked > 100
