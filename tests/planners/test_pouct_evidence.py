"""planner=pouct with ``planning_model: evidence``: simulated looks as (z, confidence bin).

References are brute force and independent of the planner's code: the
probability of (z, b) is the numerical integral over the bin of
``lcom.model.observation_model.EvidenceModel.likelihood`` (exact for its piecewise-linear
densities with the knots on the grid), and the Find priors are checked
against a core ``Belief`` updated with those binned likelihoods.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pouct_trees import peaked_belief, tree_signature

from lcom.model.actions import Look, Move
from lcom.model.belief import Belief
from lcom.model.evidence import ConfidenceDensities, EvidenceParams
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import EvidenceModel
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



KNOTS = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
# p(c | e) rows in EVENTS order (tp, wp, miss, fp, tn): TP confident, nulls unconfident, FP and WP between
TABLE = np.array([
    [0.1, 0.3, 0.8, 1.5, 2.2, 2.5],
    [0.5, 1.0, 1.5, 1.2, 0.8, 0.4],
    [3.0, 2.0, 1.0, 0.5, 0.2, 0.1],
    [0.8, 1.6, 1.4, 1.0, 0.5, 0.2],
    [2.5, 2.2, 1.2, 0.6, 0.3, 0.1],
])


def hand_made_evidence(sigma=0.6, tpr=0.45, wrong_place=0.1, tnr=0.9) -> EvidenceParams:
    """Densities normalised to integrate to 1 over the knots, so that ∫_bin likelihood dc = p(z, b | o)."""
    area = (0.5 * (TABLE[:, 1:] + TABLE[:, :-1]) * np.diff(KNOTS)).sum(axis=1, keepdims=True)
    return EvidenceParams(sigma, tpr, wrong_place, tnr, ConfidenceDensities(KNOTS, TABLE / area))


@pytest.fixture(scope="module")
def problem() -> SearchProblem:
    grid = GridMap.from_text(ROOM)
    return SearchProblem(grid, FanTable(grid, FanParams(max_range=3.0)), NoiseParams(0.827, 0.8, 0.9),
                         delta=0.02, evidence=hand_made_evidence())


def bin_bounds(planner):
    edges = planner.evidence_look.edges
    return list(zip([KNOTS[0]] + edges, edges + [KNOTS[-1]]))


def binned_likelihood(model: EvidenceModel, pose, z, lo, hi) -> np.ndarray:
    """∫_lo^hi EvidenceModel.likelihood(pose, z, c) dc for every cell (trapezoid on a grid holding the knots)."""
    cs = np.unique(np.concatenate([np.linspace(lo, hi, 41), KNOTS[(KNOTS > lo) & (KNOTS < hi)]]))
    vals = np.stack([model.likelihood(pose, z, c) for c in cs])
    return np.trapezoid(vals, cs, axis=0) if hasattr(np, "trapezoid") else np.trapz(vals, cs, axis=0)


def evidence_planner(problem, seed=0, **kw) -> PouctPlanner:
    # three bins (the default): the cases below are written out for B = 3
    planner = PouctPlanner(num_sims=kw.pop("num_sims", 20), confidence_bins=kw.pop("confidence_bins", 3), **kw)
    planner.reset(problem, seed)
    assert planner.model == "evidence"
    return planner


def test_bins_cover_the_confidence_and_carry_information(problem):
    from lcom_plugins.planners.pouct.evidence import bin_edges, information

    ev = problem.evidence
    for n in (2, 3, 4):
        info, quant = bin_edges(ev, n, "info"), bin_edges(ev, n, "quantile")
        assert len(info) == len(quant) == n - 1
        assert np.all(np.diff([0.0] + info + [1.0]) > 0) and np.all(np.diff([0.0] + quant + [1.0]) > 0)
        assert information(ev, info) >= information(ev, quant) - 1e-12
    assert information(ev, bin_edges(ev, 4)) > information(ev, bin_edges(ev, 2)) > 0
    # equal-mass cuts of the pooled confidence at P(o ∈ V) = 1/2
    rates = ev.event_rates * np.array([0.5, 0.5, 0.5, 0.5, 0.5])
    mass = rates @ ev.densities.bin_probs(bin_edges(ev, 3, "quantile"))
    assert np.allclose(mass, 1 / 3, atol=1e-3)


def test_probability_of_z_and_bin_is_the_evidence_likelihood_integrated_over_the_bin(problem):
    from lcom_plugins.planners.pouct.state import SearchState

    planner = evidence_planner(problem)
    grid, t, space, look = problem.grid, planner._tables, planner._obs, planner._actions.look
    model, ref = planner._pouct._O, EvidenceModel(problem, problem.evidence)
    bounds = bin_bounds(planner)
    assert len(bounds) == 3
    checked = 0
    for pose in (Pose(5, 5, 1), Pose(2, 8, 0), Pose(9, 3, 3)):
        view = problem.view(pose)
        p = t.pose_index(pose)
        outside = next(c for c in np.flatnonzero(grid.candidate_mask) if c not in set(view.tolist()))
        for target in (int(view[len(view) // 2]), int(view[0]), int(outside)):
            s = SearchState(p, target)
            total = 0.0
            for b, (lo, hi) in enumerate(bounds):
                exact_null = binned_likelihood(ref, pose, None, lo, hi)[target]
                assert np.isclose(model.probability(space.nulls[b], s, look), exact_null, rtol=1e-9, atol=1e-15)
                total += exact_null
                for z in view.tolist():
                    exact = binned_likelihood(ref, pose, grid.unflat(z), lo, hi)[target]
                    ours = model.probability(space.det(z, b), s, look)
                    assert np.isclose(ours, exact, rtol=1e-9, atol=1e-15), (pose, target, z, b)
                    total += exact
                    checked += 1
            assert np.isclose(total, 1.0)  # Σ over (z, b) of the evidence model
    assert checked > 100
    # an observation outside V, or a bin that does not exist, has probability 0
    s = SearchState(t.pose_index(Pose(5, 5, 1)), int(problem.view(Pose(5, 5, 1))[0]))
    assert model.probability(space.det(grid.flat(1, 10), 0), s, look) == 0.0


@pytest.mark.parametrize("in_view", [True, False], ids=["target_in_view", "target_out_of_view"])
def test_sampled_looks_follow_the_probability(problem, in_view):
    from lcom_plugins.planners.pouct.state import SearchState

    planner = evidence_planner(problem)
    grid, t, space, look = problem.grid, planner._tables, planner._obs, planner._actions.look
    model = planner._pouct._O
    pose = Pose(5, 5, 1)
    view = problem.view(pose)
    target = int(view[len(view) // 2]) if in_view else grid.flat(2, 9)
    assert (target in set(view.tolist())) == in_view
    s = SearchState(t.pose_index(pose), target)
    cats = [space.nulls[b] for b in range(3)] + [space.det(z, b) for b in range(3) for z in view.tolist()]
    expect = np.array([model.probability(o, s, look) for o in cats])
    assert np.isclose(expect.sum(), 1.0)
    n = 60000
    counts = {}
    for _ in range(n):
        o = model.sample(s, look)
        counts[o] = counts.get(o, 0) + 1
    assert set(counts) <= set(cats)
    obs = np.array([counts.get(o, 0) for o in cats], dtype=float)
    big = expect * n >= 10  # chi-square over the categories expected 10+ times, the rest lumped
    o_, e_ = np.append(obs[big], obs[~big].sum()), np.append(expect[big], expect[~big].sum()) * n
    chi2 = float(((o_ - e_) ** 2 / np.maximum(e_, 1e-9)).sum())
    df = big.sum()
    assert chi2 < df + 4 * np.sqrt(2 * df), (chi2, df)
    # the per-bin marginals, tighter: the bins of the nulls and of the detections
    for b in range(3):
        for group in ([0 + b], [3 + b * len(view) + k for k in range(len(view))]):
            f, e = obs[group].sum() / n, expect[group].sum()
            assert abs(f - e) < 4 * np.sqrt(e * (1 - e) / n) + 1e-4


def test_find_prior_and_view_mass_are_the_exact_posterior_of_binned_looks(problem):
    planner = evidence_planner(problem)
    grid = problem.grid
    prior = np.random.default_rng(3).random(grid.n_cells)
    root = Belief(grid, prior)
    pose = Pose(5, 5, 1)
    planner.plan(root, pose)
    policy, space, acts = planner._policy, planner._obs, planner._actions
    ref = EvidenceModel(problem, problem.evidence)
    bounds = bin_bounds(planner)
    view = problem.view(pose)
    vset = set(view.tolist())
    z1, z2 = int(view[len(view) // 2]), int(view[len(view) // 2 - 1])
    outside = grid.flat(2, 9)
    assert outside not in vset
    exact, history = root.copy(), ()
    for z, b in ((z1, 2), (None, 0), (z2, 1), (z1, 0)):  # detections and a null with different bins, one pose
        exact.update(binned_likelihood(ref, pose, None if z is None else grid.unflat(z), *bounds[b]))
        history = history + ((acts.look, space.of_detection(z, b)),)
        for c in (z1, z2, outside, int(view[0])):
            assert np.isclose(policy.find_prob(c, history), exact.probs[c], rtol=1e-7, atol=1e-12), (c, history)
    after = history + ((acts.find(z1), space.not_found),)
    assert policy.find_prob(z1, after) == 0.0
    exact.zero(grid.unflat(z1))
    assert np.isclose(policy.find_prob(z2, after), exact.probs[z2], rtol=1e-7)
    # the prior hands those values to pomdp_py
    from lcom_plugins.planners.pouct.state import SearchState

    p = planner._tables.pose_index(pose)
    prefs = {a: (n, v) for a, n, v in planner._prior.get_preferred_actions(SearchState(p, z1), history)}
    assert np.isclose(prefs[acts.find(z2)][1], 1000 * (2 * policy.find_prob(z2, history) - 1), rtol=1e-5)
    # m'(q) after null looks of each bin is the exact posterior mass of V (every cell of V shares the factor)
    nulls, belief = (), root.copy()
    for b in (0, 2, 1):
        belief.update(binned_likelihood(ref, pose, None, *bounds[b]))
        nulls = nulls + ((acts.look, space.nulls[b]),)
        assert np.isclose(policy._view_mass(p, nulls), belief.probs[view].sum(), rtol=1e-9)
    # ... and a detection's binary update uses P(some detection, b | o ∈ V) against that of o ∉ V
    ev, m = planner.evidence_look, root.probs[view].sum()
    det_in = sum(binned_likelihood(ref, pose, grid.unflat(z), *bounds[2])[view[0]] for z in view.tolist())
    det_out = sum(binned_likelihood(ref, pose, grid.unflat(z), *bounds[2])[outside] for z in view.tolist())
    one = ((acts.look, space.det(z1, 2)),)
    assert np.isclose(policy._view_mass(p, one), m * det_in / (m * det_in + (1 - m) * det_out), rtol=1e-9)
    # the leaf prices a look at the TP rate, with the TP Gaussian at the evidence σ
    assert (planner._tables.tpr, planner._tables.sigma) == (ev.tpr, problem.evidence.sigma)


CONFIGS = {
    "default": {},  # three confidence bins
    "five_bins": dict(confidence_bins=5),
    "no_prior": dict(prior_visits=0, exploration_const=50.0),
    "rollout_with_prior": dict(leaf="rollout", exploration_const=1000.0),
    "random_rollout": dict(leaf="rollout", rollout="random", prior_visits=0),
}


def searched_tree(planner):
    """The planner's last tree as pomdp_py nodes, whichever loop grew it."""
    return planner._pouct.compiled_tree() if planner.search == "compiled" else planner._agent.tree


def grown_trees(problem, searches, kw, deterministic, num_sims=400) -> dict:
    """search → (action, tree, both random streams, simulations run) of one evidence-model plan from (5, 5, N)."""
    if deterministic:
        problem = dataclasses.replace(problem, repeat_looks_informative=False)
    out = {}
    for search in searches:
        planner = PouctPlanner(num_sims=num_sims, search=search, planning_model="evidence", **kw)
        planner.reset(problem, 3)
        assert (planner.model, planner.search) == ("evidence", search)
        belief = peaked_belief(problem.grid)
        if deterministic:
            belief.looked[Pose(5, 5, 0)] = 1
        action = planner.plan(belief, Pose(5, 5, 0))
        out[search] = (action, tree_signature(searched_tree(planner)), planner._root.rng.getstate(),
                       planner._pouct._O.rng.getstate(), planner.last_num_sims)
    return out


@pytest.mark.parametrize("name", sorted(CONFIGS))
@pytest.mark.parametrize("deterministic", [False, True], ids=["simulated", "deterministic"])
def test_pomdp_py_loop_grows_the_same_evidence_tree_from_the_same_seed(problem, name, deterministic):
    first, again = (grown_trees(problem, ("pomdp_py",), CONFIGS[name], deterministic)["pomdp_py"] for _ in range(2))
    assert first == again
    text = str(first[1])
    assert "|b" in text and "NULL|b" in text  # the tree holds binned observations
    if name == "default" and not deterministic:
        assert "NOT_FOUND" in text


COMPILED_CONFIGS = {k: CONFIGS[k] for k in ("default", "five_bins", "no_prior")} | {"prior_bonus": dict(prior_bonus=20.0)}


@pytest.mark.parametrize("name", sorted(COMPILED_CONFIGS))
@pytest.mark.parametrize("deterministic", [False, True], ids=["simulated", "deterministic"])
def test_compiled_loop_grows_pomdp_pys_tree_with_the_evidence_model(problem, name, deterministic):
    """The numba loop with the evidence model (binned looks, their posteriors, futile Looks pruned):
    pomdp_py's tree, bit for bit, and the random streams left where pomdp_py leaves them."""
    out = grown_trees(problem, ("pomdp_py", "compiled"), COMPILED_CONFIGS[name], deterministic, num_sims=600)
    assert out["compiled"] == out["pomdp_py"]
    text = str(out["compiled"][1])
    assert "|b" in text and "NULL|b" in text
    if name == "default" and not deterministic:
        assert "NOT_FOUND" in text and "FOUND" in text.replace("NOT_FOUND", "")
    if deterministic:
        assert "NONE" in text


def test_compiled_loop_prunes_futile_looks_as_the_python_policy(problem):
    """A belief with almost no mass in the start views: the Look is futile at the root and in the tree."""
    grid = problem.grid
    prior = np.zeros(grid.n_cells)
    prior[grid.flat(1, 1)] = 1.0  # far behind the robot: its views hold ~1e-5
    prior += 1e-6 * grid.candidate_mask
    out = {}
    for search in ("pomdp_py", "compiled"):
        planner = PouctPlanner(num_sims=300, search=search, planning_model="evidence")
        planner.reset(problem, 1)
        action = planner.plan(Belief(grid, prior / prior.sum()), Pose(5, 5, 0))
        out[search] = (action, tree_signature(searched_tree(planner)))
        assert planner._policy.futile_mass > 0
    assert out["compiled"] == out["pomdp_py"]
    root_actions = [a for a, *_ in out["compiled"][1][1]]
    assert "Look" not in root_actions and any(a.startswith("Move") for a in root_actions)


def test_same_trees_over_an_episode_with_tree_reuse_and_real_confidences(problem):
    """Real looks map to (cell, bin of the real confidence); the reused trees are the same from the same seed."""
    grid = problem.grid
    runs = {}
    for run in ("first", "again"):
        planner = PouctPlanner(num_sims=300, tree_reuse=True, confidence_bins=3)
        planner.reset(problem, 5)
        belief = peaked_belief(grid)
        pose, log = Pose(5, 5, 1), []
        for step in range(6):
            a = planner.plan(belief, pose)
            log.append((str(a), planner.tree_reused, tree_signature(planner._agent.tree, max_depth=3)))
            if isinstance(a, Move):
                pose = grid.move(pose, a.direction)
            seen = Detection(None, 0.1) if step % 2 else Detection((5, 2), 0.9)
            planner.update(a, seen if isinstance(a, Look) else None, belief, pose)
        runs[run] = log
    assert runs["first"] == runs["again"]
    assert any(reused for _, reused, _ in runs["first"]), "the episode never reused a tree"
    assert planner.evidence_look.bin_of(0.05) == 0 and planner.evidence_look.bin_of(0.95) == 2


def test_static_model_is_unchanged_by_the_option(problem):
    """planning_model=static on a noise=evidence problem plans exactly as the static planner without evidence."""
    static_problem = dataclasses.replace(problem, evidence=None)
    out = {}
    for name, prob, kw in (("before", static_problem, {}), ("static", problem, dict(planning_model="static")),
                           ("auto", static_problem, dict(planning_model="auto"))):
        planner = PouctPlanner(num_sims=300, search="pomdp_py", **kw)
        planner.reset(prob, 4)
        assert planner.model == "static"
        out[name] = (planner.plan(peaked_belief(prob.grid), Pose(5, 5, 0)), tree_signature(planner._agent.tree))
    assert out["before"] == out["static"] == out["auto"]


def test_auto_resolves_the_model_and_the_search(problem):
    static_problem = dataclasses.replace(problem, evidence=None)
    planner = PouctPlanner()
    assert planner.search == "compiled"
    planner.reset(problem, 0)
    assert (planner.model, planner.search) == ("evidence", "compiled")
    planner.reset(static_problem, 0)
    assert (planner.model, planner.search) == ("static", "compiled")
    assert PouctPlanner(planning_model="evidence").search == "compiled"
    assert PouctPlanner(planning_model="evidence", leaf="rollout").search == "pomdp_py"


def test_planning_model_errors(problem):
    static_problem = dataclasses.replace(problem, evidence=None)
    with pytest.raises(ValueError, match="planning_model"):
        PouctPlanner(planning_model="dynamic")
    with pytest.raises(ValueError, match="noise=evidence"):
        PouctPlanner(planning_model="evidence").reset(static_problem, 0)
    PouctPlanner(planning_model="evidence", search="compiled").reset(problem, 0)  # the compiled loop runs it
    PouctPlanner(search="compiled").reset(static_problem, 0)
    with pytest.raises(ValueError, match="confidence_bins"):
        PouctPlanner(confidence_bins=0)
    with pytest.raises(ValueError, match="confidence_binning"):
        PouctPlanner(confidence_binning="median")


def test_config_file_has_the_option():
    from lcom.run.config import compose

    cfg = dict(compose(["planner=pouct"]).planner)  # what `python -m lcom planner=pouct` passes
    cfg.pop("name")
    planner = PouctPlanner(**cfg)
    assert (planner.config.planning_model, planner.config.confidence_bins, planner.config.confidence_binning) == ("auto", 3, "info")


def test_episodes_with_noise_evidence_run_and_are_reproducible():
    """End to end: the simulated sensor imitating the hand-made evidence model, noise=evidence, 3 grid tasks."""
    from lcom.model.noise import Calibration, NoiseModel
    from lcom.run.episode import run_episode
    from lcom_plugins.detectors.simulated import SimulatedDetector
    from lcom_plugins.environments.grid import GridEnvironment

    ev = hand_made_evidence()
    cal = Calibration(NoiseParams(0.827, 0.6, 0.918), 1.0, {"sigma": 0.6, "tpr": 0.7}, {"sigma": 1.0, "tpr": 0.5},
                      evidence=ev)
    env = GridEnvironment(width=12, height=12, n_tasks=3)
    det = SimulatedDetector(profile="hand_made")
    det.set_calibration(cal)
    noise = NoiseModel(cal, "evidence")
    results = []
    for _ in range(2):
        planner = PouctPlanner(num_sims=200)
        run = []
        for i, task in enumerate(env.tasks(3, seed=1)):
            problem = SearchProblem(task.grid, FanTable(task.grid, env.fan_params), noise.planning_params,
                                    evidence=noise.evidence)
            res = run_episode(task, env, det, planner, noise, problem, seed=i, trace=False)
            assert planner.model == "evidence"
            run.append((res.success, res.actions))
        results.append(run)
    assert results[0] == results[1]
    assert sum(s for s, _ in results[0]) >= 2


def test_futile_looks_are_pruned_where_the_view_holds_no_mass(problem):
    """No Look where m'(q) · tpr · γ(γ R_look + γ² R_find) < |R_look|: at the root and below; off: offered."""
    grid = problem.grid
    pose = Pose(5, 5, 1)
    view = set(problem.view(pose).tolist())
    prior = np.array([0.0 if c in view else 1.0 for c in range(grid.n_cells)]) * grid.candidate_mask
    far = Belief(grid, prior)  # nothing in the current view
    for prune in (True, False):
        planner = evidence_planner(problem, num_sims=200, prune_futile_looks=prune, search="pomdp_py")
        planner.plan(far, pose)
        policy = planner._policy
        assert np.isclose(policy.futile_mass, 1.0 / (problem.evidence.tpr * 0.9 * (0.9 * -1 + 0.81 * 1000))) or not prune
        root_actions = [str(a) for a in planner._agent.tree.children]
        assert ("Look" in root_actions) != prune
    # a view with mass keeps its Look
    planner = evidence_planner(problem, num_sims=200, search="pomdp_py")
    planner.plan(peaked_belief(grid), Pose(5, 5, 0))
    assert "Look" in [str(a) for a in planner._agent.tree.children]
