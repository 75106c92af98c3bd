"""planner=viewpoint: viewpoint sampling, macro costs, the exact look expectation, reproducibility, conformance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcom.model.actions import LOOK, Find, Move
from lcom.model.belief import Belief
from lcom.model.evidence import ConfidenceDensities, EvidenceParams
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.testing import check_planner, small_problem
from lcom_plugins.planners.viewpoint import ViewpointConfig, ViewpointPlanner
from lcom_plugins.planners.viewpoint.planner import pose_graph
from lcom_plugins.planners.viewpoint.search import MacroSearch, Node
from lcom_plugins.planners.viewpoint.sensor import NULL, PlanningSensor
from lcom_plugins.planners.viewpoint.viewpoints import sample_viewpoints, view_mass

CORRIDOR = "\n".join(["#########", "#.......#", "#########"])  # one row of 7 free cells


def corridor_problem(evidence=None) -> SearchProblem:
    grid = GridMap.from_text(CORRIDOR)
    fan = FanTable(grid, FanParams(fov_deg=90.0, min_range=0.0, max_range=0.55))  # sees the next two cells ahead
    return SearchProblem(grid, fan, NoiseParams(0.5, 0.6, 0.9), evidence=evidence)


def hand_evidence() -> EvidenceParams:
    knots = np.array([0.0, 0.5, 1.0])
    table = np.array([[0.2, 1.0, 2.0],   # tp: high confidence
                      [1.0, 1.0, 0.5],   # wp
                      [2.0, 1.0, 0.2],   # miss
                      [1.5, 1.0, 0.3],   # fp
                      [0.5, 1.0, 1.5]])  # tn
    return EvidenceParams(0.4, 0.6, 0.15, 0.8, ConfidenceDensities(knots, table))


def test_the_best_viewpoint_covers_the_mass():
    # corridor, robot at the west end facing east; all mass on cells 5 and 6: (3,1,E) sees 4, 5 (mass ½ at 2 Moves,
    # rate 1/6), (4,1,E) sees 5, 6 (mass 1 at 3 Moves, rate 1/4): the best; nothing else holds uncovered mass
    problem = corridor_problem()
    grid, fan = problem.grid, problem.fan
    probs = np.zeros(grid.n_cells)
    probs[[grid.flat(5, 1), grid.flat(6, 1)]] = 0.5
    dist = pose_graph(grid).dist(fan.pose_index(Pose(1, 1, 1)))
    assert sample_viewpoints(fan, probs, dist, 4, 2) == [fan.pose_index(Pose(4, 1, 1))]
    # the spent view is not offered again; the next best by rate is
    assert sample_viewpoints(fan, probs, dist, 1, 0, exclude={fan.pose_index(Pose(4, 1, 1))}) == [
        fan.pose_index(Pose(3, 1, 1))]


def test_sampled_viewpoints_are_distinct_and_each_adds_mass():
    problem = small_problem()
    grid, fan = problem.grid, problem.fan
    rng = np.random.default_rng(0)
    probs = rng.random(grid.n_cells) * grid.candidate_mask
    probs /= probs.sum()
    start = next(iter(grid.free_poses()))
    dist = pose_graph(grid).dist(fan.pose_index(start))
    vps = sample_viewpoints(fan, probs, dist, 8, 3)
    assert 3 <= len(vps) <= 11 and len(set(vps)) == len(vps) and all(dist[v] >= 0 for v in vps)
    mass = view_mass(fan, probs)
    ok = dist >= 0
    rate = np.where(ok, mass / np.maximum(dist + 1.0, 1.0), -1.0)
    assert rate[vps[0]] == rate.max()
    seen: set = set()
    for v in vps:
        view = set(fan.indices[fan.indptr[v]:fan.indptr[v + 1]].tolist())
        assert probs[list(view - seen)].sum() > 0  # coverage deduplication
        seen |= view


def test_distances_and_first_moves_by_hand():
    problem = corridor_problem()
    g = pose_graph(problem.grid)
    fan = problem.fan
    a = fan.pose_index(Pose(1, 1, 1))  # west end, facing east
    b = fan.pose_index(Pose(4, 1, 1))
    c = fan.pose_index(Pose(1, 1, 3))  # west end, facing the wall
    assert g.dist(a)[b] == 3  # three steps east
    assert g.dist(b)[a] == -1  # facing east at the west end: only where an episode starts
    assert g.dist(b)[fan.pose_index(Pose(1, 1, 3))] == 3  # three steps west, ending facing west
    assert g.dist(a)[c] == 1  # Move(W) into the wall only turns
    assert g.first_moves(a, np.array([b, c, a])).tolist() == [1, 3, -1]


def test_macro_reward_and_discount_by_hand():
    problem = corridor_problem()
    cfg = ViewpointConfig()
    s = MacroSearch(problem, pose_graph(problem.grid), PlanningSensor(problem, 3), np.random.default_rng(0), cfg,
                    0.9, [], True)
    r, g = s.macro(3)  # Moves at steps 0, 1, 2 (−2 each, discounted), the Look at step 3
    assert r == pytest.approx(-2 - 2 * 0.9 - 2 * 0.81 - 0.729)
    assert g == pytest.approx(0.9 ** 4)
    assert s.macro(0) == pytest.approx((-1.0, 0.9))
    # a root LookFrom 3 cells away: the backed-up return of one simulation is R(3) + γ^4 · leaf(child)
    fan = problem.fan
    start, v = fan.pose_index(Pose(1, 1, 1)), fan.pose_index(Pose(4, 1, 1))
    s = MacroSearch(problem, pose_graph(problem.grid), PlanningSensor(problem, 3), np.random.default_rng(0),
                    ViewpointConfig(prior_visits=1), 0.9, [v], True)
    b = problem.grid.candidate_mask / problem.grid.candidate_mask.sum()
    root = Node(b.copy(), start, frozenset())
    s.expand(root, b)
    assert root.actions[0] == v and root.reward[0] == pytest.approx(r) and root.disc[0] == pytest.approx(0.9 ** 4)
    q0, n0 = root.q[0], root.n[0]
    root.q[1:] = -1e9  # make the simulation take the LookFrom
    s.run(root, 1, None)
    kid = next(iter(root.children[0].values()))
    expected = r + 0.9 ** 4 * s.leaf(kid.belief, v, b)
    assert root.q[0] == pytest.approx(q0 + (expected - q0) / (n0 + 1))


@pytest.mark.parametrize("evidence", [None, "hand"])
def test_look_value_is_the_exact_expectation(evidence):
    """look_value equals a brute-force sum over every (z, bin) of p(z, bin) V_leaf(posterior)."""
    problem = corridor_problem(hand_evidence() if evidence else None)
    grid, fan = problem.grid, problem.fan
    sensor = PlanningSensor(problem, 3)
    vps = [fan.pose_index(Pose(x, 1, 1)) for x in (2, 4, 6)]
    s = MacroSearch(problem, pose_graph(grid), sensor, np.random.default_rng(0), ViewpointConfig(), 0.9, vps, True)
    rng = np.random.default_rng(3)
    b = rng.random(grid.n_cells) * grid.candidate_mask
    b /= b.sum()
    v = vps[1]
    view, A, out_det, in_null, out_null = sensor.binned_rows(v)
    inside = np.zeros(grid.n_cells, dtype=bool)
    inside[view] = True
    brute = 0.0
    for k in range(len(A)):
        for i in range(view.size + 1):
            if i < view.size:
                lik = np.full(grid.n_cells, out_det[k])
                lik[view] = A[k][i, :]
            else:
                lik = np.where(inside, in_null[k], out_null[k])
            joint = float((b * lik).sum())
            if joint > 0:
                brute += joint * s.leaf(b * lik / joint, v, b)
    assert s.look_value(b, v, b) == pytest.approx(brute, rel=1e-9)
    # the binned outcomes are a distribution for every target cell
    for j in range(grid.n_cells):
        if grid.candidate_mask[j]:
            tot = 0.0
            for k in range(len(A)):
                tot += (A[k][:, np.searchsorted(view, j)].sum() if inside[j] else out_det[k] * view.size)
                tot += in_null[k] if inside[j] else out_null[k]
            assert tot == pytest.approx(1.0)


def test_sampled_looks_follow_the_model():
    """Simulated (z, c) draws: the in-view detection rate and the null rate out of view match the model."""
    problem = corridor_problem(hand_evidence())
    sensor = PlanningSensor(problem, 3)
    fan, grid = problem.fan, problem.grid
    v = fan.pose_index(Pose(2, 1, 1))
    inside, outside = grid.flat(3, 1), grid.flat(6, 1)
    rng = np.random.default_rng(0)
    n = 20000
    hits = sum(sensor.sample(v, inside, rng)[0] == inside for _ in range(n)) / n
    nulls = sum(sensor.sample(v, outside, rng)[0] == NULL for _ in range(n)) / n
    ev = problem.evidence
    view = fan.indices[fan.indptr[v]:fan.indptr[v + 1]]
    _, gtab = sensor.lcom.gauss(fan.pose_of(v), ev.sigma)
    j = int(np.searchsorted(view, inside))
    p_hit = ev.tpr * gtab[j, j] + (ev.wrong_place + ev.miss * problem.delta) / view.size
    assert hits == pytest.approx(p_hit, abs=4 * math.sqrt(p_hit * (1 - p_hit) / n))
    p_null = ev.tnr * (1 - problem.delta)
    assert nulls == pytest.approx(p_null, abs=4 * math.sqrt(p_null * (1 - p_null) / n))


def test_point_mass_in_view_is_found_and_far_mass_is_walked_to():
    problem = corridor_problem()
    grid = problem.grid
    planner = ViewpointPlanner(num_sims=50, find_failure=None)  # the problem's R_fail = −1000
    planner.reset(problem, 0)
    prior = np.zeros(grid.n_cells)
    prior[grid.flat(2, 1)] = 1.0
    assert planner.plan(Belief(grid, prior), Pose(1, 1, 1)) == Find(2, 1)
    prior = np.zeros(grid.n_cells)
    prior[[grid.flat(x, 1) for x in (4, 5, 6, 7)]] = 0.25
    assert planner.plan(Belief(grid, prior), Pose(1, 1, 1)) == Move(1)  # east, towards the mass
    prior = np.ones(grid.n_cells) * grid.candidate_mask
    prior[grid.flat(2, 1)] = prior[grid.flat(3, 1)] = 20.0
    assert planner.plan(Belief(grid, prior), Pose(1, 1, 1)) == LOOK  # the most mass per cost is in view


def test_same_seed_same_actions_on_a_search():
    problem = small_problem()
    problem = SearchProblem(problem.grid, problem.fan, problem.planning_noise, evidence=hand_evidence())

    def run(seed):
        from lcom.model.observation_model import EvidenceModel

        planner = ViewpointPlanner(num_sims=40)
        planner.reset(problem, seed)
        model = EvidenceModel(problem, problem.evidence)
        rng = np.random.default_rng(1)
        belief, pose, acts = Belief(problem.grid), next(iter(problem.grid.free_poses())), []
        target = (6, 6)
        for _ in range(15):
            a = planner.plan(belief, pose)
            acts.append(str(a))
            if isinstance(a, Move):
                pose = problem.grid.move(pose, a.direction)
            elif isinstance(a, Find):
                if (a.x, a.y) == target:
                    break
                belief.zero((a.x, a.y))
            else:
                z, c, _ = model.sample(pose, target, rng)
                belief.update(model.likelihood(pose, z, c))
            planner.update(a, None, belief, pose)
        return acts

    assert run(5) == run(5)


def test_conformance():
    check_planner(ViewpointPlanner(num_sims=30))
    check_planner(ViewpointPlanner(num_sims=30, tree_reuse=False))


def test_bad_options_name_the_key():
    with pytest.raises(ValueError, match="planner.tour_scale"):
        ViewpointConfig(tour_scale=0.0)
    with pytest.raises(ValueError, match="budget"):
        ViewpointConfig(num_sims=None)
    with pytest.raises(TypeError, match="no option"):
        ViewpointPlanner(depth=3)


def test_a_deterministic_detector_does_not_look_twice_from_a_pose():
    problem = corridor_problem()
    problem = SearchProblem(problem.grid, problem.fan, problem.planning_noise, repeat_looks_informative=False)
    grid = problem.grid
    prior = np.zeros(grid.n_cells)
    prior[[grid.flat(2, 1), grid.flat(3, 1)]] = 0.3
    prior[[grid.flat(5, 1), grid.flat(6, 1)]] = 0.2
    here = Pose(1, 1, 1)
    planner = ViewpointPlanner(find_failure=None)
    planner.reset(problem, 0)
    assert planner.plan(Belief(grid, prior), here) == LOOK  # the most mass per cost is in view
    belief = Belief(grid, prior)
    belief.looked[here] = 1
    planner.reset(problem, 0)
    assert planner.plan(belief, here) != LOOK


def test_a_cheaper_failed_find_finds_earlier():
    # b = 0.3 on a cell: Find is worth 0.3 R_find + 0.7 (R_fail + γ V) — below a Look at R_fail = −1000
    # (300 − 700 + ...), above it at R_fail = −200 (300 − 140 + ...)
    problem = corridor_problem()
    grid = problem.grid
    prior = np.zeros(grid.n_cells)
    prior[[grid.flat(2, 1), grid.flat(3, 1)]] = 0.3
    prior[[grid.flat(5, 1), grid.flat(6, 1)]] = 0.2
    for fail, expected in ((None, LOOK), (-200.0, Find(2, 1))):
        planner = ViewpointPlanner(find_failure=fail)
        planner.reset(problem, 0)
        assert planner.plan(Belief(grid, prior), Pose(1, 1, 1)) == expected
    with pytest.raises(ValueError, match="planner.find_failure"):
        ViewpointConfig(find_failure=5.0)


def deterministic_corridor(evidence=None) -> SearchProblem:
    p = corridor_problem(evidence)
    return SearchProblem(p.grid, p.fan, p.planning_noise, evidence=evidence, repeat_looks_informative=False)


def test_freshness_counts_the_poses_that_saw_each_cell():
    """f(o) = ρ^n(o): from (1,1,E) the fan holds cells 2, 3; from (2,1,E) cells 3, 4 — so n = 1, 2, 1 there."""
    problem = deterministic_corridor()
    grid = problem.grid
    planner = ViewpointPlanner(stale_weight=0.5)
    planner.reset(problem, 0)
    belief = Belief(grid, grid.candidate_mask / grid.candidate_mask.sum())
    belief.looked[Pose(1, 1, 1)] = 3  # repeats from one pose count once: the same image, the same answer
    belief.looked[Pose(2, 1, 1)] = 1
    f = planner._freshness(belief)
    want = np.ones(grid.n_cells)
    want[[grid.flat(2, 1), grid.flat(4, 1)]] = 0.5
    want[grid.flat(3, 1)] = 0.25
    np.testing.assert_allclose(f, want)
    # an informative sensor (fresh noise per look) and stale_weight 1 leave every look fresh
    informative = ViewpointPlanner(stale_weight=0.5)
    informative.reset(corridor_problem(), 0)
    assert informative._freshness(belief) is None
    independent = ViewpointPlanner(stale_weight=1.0)
    independent.reset(problem, 0)
    assert independent._freshness(belief) is None
    with pytest.raises(ValueError, match="planner.stale_weight"):
        ViewpointConfig(stale_weight=1.5)


@pytest.mark.parametrize("evidence", [None, "hand"])
def test_a_stale_view_mixes_the_look_with_no_information(evidence):
    """E V = φ Σ p(z,k) V_leaf(b') + (1 − φ) V_leaf(b), φ the belief-weighted freshness of the view; all fresh is
    the independent-looks expectation and all stale is the leaf value of b itself."""
    problem = deterministic_corridor(hand_evidence() if evidence else None)
    grid, fan = problem.grid, problem.fan
    sensor = PlanningSensor(problem, 3)
    vps = [fan.pose_index(Pose(x, 1, 1)) for x in (2, 4, 6)]
    b = np.random.default_rng(4).random(grid.n_cells) * grid.candidate_mask
    b /= b.sum()
    v = vps[1]
    view = sensor.binned_rows(v)[0]
    fresh = np.ones(grid.n_cells)
    fresh[view[0]] = 0.25  # one of the view's cells seen twice before at ρ = 0.5

    def search(f):
        return MacroSearch(problem, pose_graph(grid), sensor, np.random.default_rng(0), ViewpointConfig(), 0.9,
                           vps, False, f)

    s = search(fresh)
    phi = (0.25 * b[view[0]] + b[view[1:]].sum()) / b[view].sum()
    want = phi * s.look_value(b, v, b) + (1 - phi) * s.leaf(b, v, b)
    assert s.fresh_look_value(b, v, b) == pytest.approx(want, rel=1e-12)
    assert 0 < phi < 1
    plain = search(None)
    assert plain.fresh_look_value(b, v, b) == plain.look_value(b, v, b)
    stale = search(np.zeros(grid.n_cells))
    assert stale.fresh_look_value(b, v, b) == pytest.approx(stale.leaf(b, v, b))
    # the tour's weights carry f: a cell nobody can tell anything more about is worth nothing to the tour but
    # its costs (the whole tour's), and without them nothing at all
    w_stale = stale.tour_weights(v, b)
    assert np.all(w_stale == w_stale[0]) and w_stale[0] < 0
    stale_free = MacroSearch(problem, pose_graph(grid), sensor, np.random.default_rng(0),
                             ViewpointConfig(tour_costs=False), 0.9, vps, False, np.zeros(grid.n_cells))
    assert np.all(stale_free.tour_weights(v, b) == 0.0)
    w_fresh, w_plain = s.tour_weights(v, b), plain.tour_weights(v, b)
    assert w_fresh[view[0]] < w_plain[view[0]]


def test_stale_weight_leaves_an_informative_sensors_plan_unchanged():
    problem = small_problem()
    grid = problem.grid
    rng = np.random.default_rng(2)
    prior = rng.random(grid.n_cells) * grid.candidate_mask
    belief = Belief(grid, prior / prior.sum())
    belief.looked[Pose(1, 1, 0)] = 1
    pose = next(iter(grid.free_poses()))
    actions = []
    for rho in (1.0, 0.3):
        planner = ViewpointPlanner(stale_weight=rho)
        planner.reset(problem, 5)
        actions.append(planner.plan(belief, pose))
    assert actions[0] == actions[1]


def test_the_leaf_tour_pays_its_moves_and_looks():
    """With the mass 7 to 14 cells down a corridor and none in view, Look here (informative sensor) is a step
    that changes nothing: a leaf whose tour walks for free values it at −1 + γ tour and looks again and again;
    with the tour paying its own Moves and Looks the planner walks towards the mass."""
    n = 15
    grid = GridMap.from_text("\n".join(["#" * (n + 2), "#" + "." * n + "#", "#" * (n + 2)]))
    fan = FanTable(grid, FanParams(fov_deg=90.0, min_range=0.0, max_range=0.55))
    problem = SearchProblem(grid, fan, NoiseParams(0.5, 0.6, 0.9))
    prior = np.zeros(grid.n_cells)
    prior[[grid.flat(x, 1) for x in range(n - 7, n + 1)]] = 1.0
    belief = Belief(grid, prior / prior.sum())
    actions = {}
    for costs in (False, True):
        planner = ViewpointPlanner(tour_costs=costs)
        planner.reset(problem, 0)
        actions[costs] = planner.plan(belief, Pose(1, 1, 1))
    assert actions == {False: LOOK, True: Move(1)}
    # the cost part by hand: w(o) with costs − w(o) without = the discounted macro costs up to o's first stop
    sensor = PlanningSensor(problem, 3)
    vps = [fan.pose_index(Pose(x, 1, 1)) for x in (7, 11)]
    p = fan.pose_index(Pose(1, 1, 1))
    b = belief.probs

    def weights(costs):
        return MacroSearch(problem, pose_graph(grid), sensor, np.random.default_rng(0),
                           ViewpointConfig(tour_costs=costs), 0.9, vps, True).tour_weights(p, b)

    s = MacroSearch(problem, pose_graph(grid), sensor, np.random.default_rng(0), ViewpointConfig(), 0.9, vps, True)
    first, _ = s.macro(6)  # (1,1) → (7,1): 6 Moves and a Look, then 4 more and a Look to (11,1)
    second = first + 0.9 ** 7 * s.macro(4)[0]
    rest = second + 0.9 ** 12 * s.macro(3)[0]  # a cell no stop sees pays the tour and a few steps past it
    extra = weights(True) - weights(False)
    assert extra[grid.flat(8, 1)] == pytest.approx(first)
    assert extra[grid.flat(12, 1)] == pytest.approx(second)
    assert extra[grid.flat(15, 1)] == pytest.approx(rest)


def test_greedys_view_is_among_the_candidates():
    """The sampled viewpoints count only mass no earlier pick sees; planner=greedy's pose, the most belief mass in
    view per path cost, is offered too."""
    problem = small_problem()
    grid, fan = problem.grid, problem.fan
    prior = np.random.default_rng(3).random(grid.n_cells) * grid.candidate_mask
    belief = Belief(grid, prior / prior.sum())
    pose = next(iter(grid.free_poses()))
    planner = ViewpointPlanner()
    planner.reset(problem, 0)
    planner.plan(belief, pose)
    dist = pose_graph(grid).dist(fan.pose_index(pose))
    rate = np.where(dist >= 0, view_mass(fan, belief.probs) / (np.maximum(dist, 0) + 1.0), -1.0)
    assert int(np.argmax(rate)) in planner.last_search.viewpoints


def test_a_closer_view_of_cells_already_seen_is_offered():
    """From (6,1,E) the fan holds cell 7 alone, inside the fan of (5,1,E) just looked from: with spent_overlap 1.0
    such a pose is spent; by default (null) it is offered, and the stale-view weights value its look."""
    problem = deterministic_corridor()
    grid, fan = problem.grid, problem.fan
    prior = np.ones(grid.n_cells) * grid.candidate_mask
    prior[grid.flat(7, 1)] = 4.0
    belief = Belief(grid, prior / prior.sum())
    belief.looked[Pose(5, 1, 1)] = 1
    closer = fan.pose_index(Pose(6, 1, 1))
    offered = {}
    for overlap in (None, 1.0):
        planner = ViewpointPlanner(spent_overlap=overlap)
        planner.reset(problem, 0)
        planner.plan(belief, Pose(5, 1, 1))
        offered[overlap] = closer in planner.last_search.viewpoints
    assert offered == {None: True, 1.0: False}
    assert ViewpointConfig().spent_overlap is None
    with pytest.raises(ValueError, match="planner.spent_overlap"):
        ViewpointConfig(spent_overlap=0.0)
