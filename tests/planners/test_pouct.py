"""planner=pouct: behaviour on hand-built beliefs, reproducibility, errors, the plugin contract."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lcom.model.actions import LOOK, Find, Look, Move
from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection
from lcom.plugin.testing import check_planner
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
    return SearchProblem(grid, FanTable(grid, FanParams(max_range=2.0)), NoiseParams(0.827, 0.8, 0.9))


def point_mass(grid: GridMap, cells, weights=None) -> Belief:
    prior = np.zeros(grid.n_cells)
    for i, c in enumerate(cells):
        prior[grid.flat(*c)] = 1.0 if weights is None else weights[i]
    return Belief(grid, prior)


def test_point_mass_is_found(problem):
    planner = PouctPlanner(num_sims=300)
    for seed, cell in enumerate([(2, 2), (9, 8), (4, 7)]):  # (4, 7) sits on furniture-free floor far away
        planner.reset(problem, seed)
        assert planner.plan(point_mass(problem.grid, [cell]), Pose(5, 5, 0)) == Find(*cell)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_concentrated_out_of_view_moves_toward_it_then_looks(problem, seed):
    # With the paper's exploration constant (10000 against rewards of ±1000)
    # the tree policy is near uniform and root values stay noisy at a test's
    # budget (docs/planners/pouct.md); 1000 lets 1500 simulations separate the actions.
    grid, fan = problem.grid, problem.fan
    cell = (7, 2)  # behind the robot, which faces north
    prior = np.full(grid.n_cells, 0.6 / grid.candidate_mask.sum())
    prior[grid.flat(*cell)] += 0.4
    belief = Belief(grid, prior)
    pose = Pose(7, 6, 0)
    assert not fan.contains(pose, cell)
    planner = PouctPlanner(num_sims=1500, exploration_const=1000.0)
    planner.reset(problem, seed)
    for _ in range(8):
        a = planner.plan(belief, pose)
        assert not isinstance(a, Find), f"{a} before any look, with 0.4 of the mass on one cell"
        if isinstance(a, Look):
            break
        pose = grid.move(pose, a.direction)
        planner.update(a, None, belief, pose)
    else:
        pytest.fail("the planner never looked")
    assert fan.contains(pose, cell), f"looked from {pose}, which does not see {cell}"


def test_detection_then_find(problem):
    """After a look that detects the object, with the belief peaked there, the planner Finds it."""
    grid = problem.grid
    cells = [(6, 3), (7, 3), (6, 2), (8, 8), (2, 9)]
    belief = point_mass(grid, cells, [0.85, 0.05, 0.05, 0.025, 0.025])
    planner = PouctPlanner(num_sims=500)
    planner.reset(problem, 0)
    assert planner.plan(belief, Pose(7, 5, 2)) == Find(6, 3)


def _episode_actions(problem, seed, steps=6, **kw):
    planner = PouctPlanner(num_sims=200, **kw)
    planner.reset(problem, seed)
    belief = Belief(problem.grid)
    pose, out = Pose(5, 5, 1), []
    for _ in range(steps):
        a = planner.plan(belief, pose)
        out.append(str(a))
        if isinstance(a, Move):
            pose = problem.grid.move(pose, a.direction)
        planner.update(a, Detection(None, 0.0) if a == LOOK else None, belief, pose)
    return out


def test_same_seed_same_actions(problem):
    assert _episode_actions(problem, 11) == _episode_actions(problem, 11)
    assert _episode_actions(problem, 11, rollout="random") == _episode_actions(problem, 11, rollout="random")
    paper = dict(exploration_const=10000.0, leaf="rollout", prior_visits=0, tree_reuse=True)
    assert _episode_actions(problem, 11, **paper) == _episode_actions(problem, 11, **paper)


def test_conformance_checker_passes():
    check_planner(PouctPlanner(num_sims=200))
    check_planner(PouctPlanner(num_sims=200, rollout="random", tree_reuse=False))


@pytest.mark.parametrize(
    "kw, msg",
    [
        (dict(max_depth=0), "max_depth"),
        (dict(max_depth=2.5), "max_depth"),
        (dict(num_sims=0), "num_sims"),
        (dict(num_sims=None, planning_time=None), "budget"),
        (dict(num_sims=None, planning_time=0.0), "planning_time"),
        (dict(exploration_const=-1.0), "exploration_const"),
        (dict(discount=1.5), "discount"),
        (dict(find_top_k=0), "find_top_k"),
        (dict(rollout="smart"), "rollout"),
        (dict(rollout_epsilon=2.0), "rollout_epsilon"),
        (dict(leaf="oracle"), "leaf"),
        (dict(leaf_scale=0.0), "leaf_scale"),
        (dict(prior_visits=-1), "prior_visits"),
        (dict(prior_bonus=-5.0), "prior_bonus"),
        (dict(max_look_repeats=0), "max_look_repeats"),
    ],
)
def test_bad_parameters_are_refused(kw, msg):
    with pytest.raises(ValueError, match=msg):
        PouctPlanner(**kw)


def test_plan_before_reset_is_an_error(problem):
    with pytest.raises(RuntimeError, match="reset"):
        PouctPlanner().plan(Belief(problem.grid), Pose(5, 5, 0))


def test_tree_is_reused_after_a_simulated_step_and_dropped_after_a_surprise(problem):
    grid = problem.grid
    planner = PouctPlanner(num_sims=400, tree_reuse=True)
    planner.reset(problem, 0)
    belief, pose = Belief(grid), Pose(5, 5, 1)
    a = planner.plan(belief, pose)
    assert not planner.tree_reused
    nxt = grid.move(pose, a.direction) if isinstance(a, Move) else pose
    planner.update(a, Detection(None, 0.0) if a == LOOK else None, belief, nxt)
    planner.plan(belief, nxt)
    assert planner.tree_reused
    root_visits = planner._agent.tree.num_visits
    assert root_visits > 400  # the reused subtree's visits plus this plan's simulations
    # the robot ends up somewhere the model did not predict (a real robot slipped): fresh tree
    planner.update(Move(0), None, belief, Pose(9, 9, 3))
    planner.plan(belief, Pose(9, 9, 3))
    assert not planner.tree_reused


def test_find_candidates_follow_simulated_detections(problem):
    planner = PouctPlanner(num_sims=50, find_top_k=2)
    planner.reset(problem, 0)
    grid = problem.grid
    belief = point_mass(grid, [(2, 2), (3, 2), (4, 2)], [0.5, 0.3, 0.2])
    planner.plan(belief, Pose(5, 5, 0))
    policy, obs, acts = planner._policy, planner._obs, planner._actions
    root = policy.get_all_actions(None, ())
    cores = {str(a) for a in root}
    assert cores == {"Move(N)", "Move(E)", "Move(S)", "Move(W)", "Look", "Find(2,2)", "Find(3,2)"}
    z = grid.flat(8, 8)
    deeper = policy.get_all_actions(None, ((acts.look, obs.cells[z]),))
    assert acts.find(z) in deeper and len(deeper) == len(root) + 1


def test_transition_table_is_the_grid_move(problem):
    from lcom_plugins.planners.pouct.tables import SearchTables

    t = SearchTables(problem)
    for pose in problem.grid.free_poses():
        for d in range(4):
            assert t.pose_of(t.next_pose[t.pose_index(pose) * 4 + d]) == tuple(problem.grid.move(pose, d))


def test_planning_observation_model_is_the_lcom_at_static_noise(problem):
    """probability() equals LCOM.likelihood at the planning noise; sampling follows it."""
    import random

    from lcom.model.observation_model import LCOM
    from lcom_plugins.planners.pouct.actions import ActionSpace
    from lcom_plugins.planners.pouct.observation import FanObservationModel, ObservationSpace
    from lcom_plugins.planners.pouct.state import SearchState
    from lcom_plugins.planners.pouct.tables import SearchTables

    grid, t = problem.grid, SearchTables(problem)
    space, look = ObservationSpace(grid.n_cells), ActionSpace(grid.width).look
    model = FanObservationModel(t, space, random.Random(0))
    lcom = LCOM(problem)
    pose = Pose(5, 5, 1)
    view = problem.view(pose)
    p = t.pose_index(pose)
    for target in (int(view[len(view) // 2]), grid.flat(2, 9)):  # in view, out of view
        s = SearchState(p, target)
        exact = [lcom.likelihood(pose, grid.unflat(z), problem.planning_noise)[target] for z in view]
        exact_null = lcom.likelihood(pose, None, problem.planning_noise)[target]
        ours = [model.probability(space.cells[z], s, look) for z in view]
        assert np.allclose(ours, exact) and np.isclose(model.probability(space.null, s, look), exact_null)
        assert np.isclose(sum(ours) + exact_null, 1.0)
        n = 40000
        counts: dict[int, int] = {}
        for _ in range(n):
            z = model.sample(s, look).z
            counts[z] = counts.get(z, 0) + 1
        freq = np.array([counts.get(int(z), 0) for z in view] + [counts.get(-1, 0)]) / n
        expect = np.array(exact + [exact_null])
        assert np.abs(freq - expect).max() < 0.01
        assert set(counts) <= set(view.tolist()) | {-1}


def test_registered_and_listing_does_not_import_pomdp_py():
    from lcom.plugin.host import get_plugin_host

    assert get_plugin_host().planners.get("pouct").factory is PouctPlanner
    code = ("import sys, lcom_plugins.planners.pouct; "
            "bad = [m for m in ('pomdp_py', 'numba') if m in sys.modules]; assert not bad, f'imported {bad}'")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_config_file_builds_the_planner():
    from omegaconf import OmegaConf

    from lcom_plugins.planners.pouct.settings import PouctConfig

    cfg = OmegaConf.to_container(OmegaConf.structured(PouctConfig))  # the registered structured config
    assert cfg.pop("name") == "pouct"
    planner = PouctPlanner(**cfg)
    assert (planner.config.max_depth, planner.config.exploration_const, planner.config.num_sims) == (3, 100.0, 2000)
    assert (planner.config.leaf, planner.config.prior_visits, planner.config.tree_reuse) == ("value", 10, False)


def test_paper_preset_builds_the_papers_planner():
    from omegaconf import OmegaConf

    root = Path(__file__).parents[2] / "conf"
    from lcom_plugins.planners.pouct.settings import PouctConfig

    cfg = OmegaConf.merge(OmegaConf.structured(PouctConfig), OmegaConf.load(root / "experiment" / "paper_pouct.yaml").planner)
    cfg = OmegaConf.to_container(cfg)
    cfg.pop("name")
    planner = PouctPlanner(**cfg)
    assert (planner.config.max_depth, planner.config.exploration_const, planner.config.leaf,
            planner.config.prior_visits) == (3, 10000.0, "rollout", 0)


def test_episodes_with_simulated_sensor_match_greedy():
    """End to end through the core runner (env=grid 12×12, detector=simulated, dynamic noise), 5 tasks.

    PO-UCT at a small budget completes at least as many searches as
    planner=greedy on the same tasks and seeds, in at most 1.5× its actions
    (measured: greedy 5/5 in 127 actions, pouct 5/5 in 140). Seeded, so deterministic.
    """
    from lcom.model.noise import Calibration, NoiseModel
    from lcom.run.episode import run_episode
    from lcom_plugins.detectors.simulated import SimulatedDetector
    from lcom_plugins.environments.grid import GridEnvironment
    from lcom_plugins.planners.greedy import GreedyPlanner

    cal = Calibration(NoiseParams(0.827, 0.6, 0.918), 1.0, {"sigma": 0.6, "tpr": 0.7}, {"sigma": 1.0, "tpr": 0.5})
    env = GridEnvironment(width=12, height=12, n_tasks=5)
    det = SimulatedDetector()
    det.set_calibration(cal)
    noise = NoiseModel(cal, "dynamic_both")
    tasks = env.tasks(5, seed=1)
    totals = {}
    for name, planner in (("greedy", GreedyPlanner()), ("pouct", PouctPlanner(num_sims=200))):
        wins = actions = 0
        for i, task in enumerate(tasks):
            problem = SearchProblem(task.grid, FanTable(task.grid, env.fan_params), noise.planning_params)
            res = run_episode(task, env, det, planner, noise, problem, seed=i, trace=False)
            wins += res.success
            actions += res.actions
        totals[name] = (wins, actions)
    (gw, ga), (pw, pa) = totals["greedy"], totals["pouct"]
    assert pw >= gw, f"pouct completed {pw}/5, greedy {gw}/5"
    assert pa <= 1.5 * ga, f"pouct took {pa} actions, greedy {ga}"


def test_find_prior_is_the_exact_posterior_of_the_simulated_looks(problem):
    """HeuristicPrior starts Find(c) at b(c | h) R_find + (1 − b) R_fail, with b(c | h) the
    planning model's exact posterior: checked against the core Belief updated by the LCOM."""
    from lcom.model.observation_model import LCOM

    grid, lcom = problem.grid, LCOM(problem)
    planner = PouctPlanner(num_sims=20)
    planner.reset(problem, 0)
    prior = np.random.default_rng(3).random(grid.n_cells)
    root = Belief(grid, prior)
    pose = Pose(5, 5, 1)
    planner.plan(root, pose)
    policy, obs, acts = planner._policy, planner._obs, planner._actions
    view = problem.view(pose)
    z1, z2 = int(view[len(view) // 2]), int(view[len(view) // 2 - 1])
    exact = root.copy()
    history = ()
    for z in (z1, None, z2):  # detection, null, detection, all from the same pose
        exact.update(lcom.likelihood(pose, None if z is None else grid.unflat(z), problem.planning_noise))
        history = history + ((acts.look, obs.null if z is None else obs.cells[z]),)
        for c in (z1, z2, grid.flat(2, 9), int(view[0])):
            assert np.isclose(policy.find_prob(c, history), exact.probs[c], rtol=1e-6, atol=1e-12)
    # a failed Find in the simulated history: that cell is known empty
    assert policy.find_prob(z1, history + ((acts.find(z1), obs.not_found),)) == 0.0
    exact.zero(grid.unflat(z1))
    after = history + ((acts.find(z1), obs.not_found),)
    assert np.isclose(policy.find_prob(z2, after), exact.probs[z2], rtol=1e-6)
    # the prior hands those values to pomdp_py, with prior_visits pseudo-visits each
    from lcom_plugins.planners.pouct.state import SearchState

    prefs = {a: (n, v) for a, n, v in planner._prior.get_preferred_actions(SearchState(planner._tables.pose_index(pose), z1), history)}
    n, v = prefs[acts.find(z2)]
    assert n == planner.config.prior_visits and np.isclose(v, 1000 * (2 * policy.find_prob(z2, history) - 1), rtol=1e-5)


def test_options_have_one_source_the_structured_config():
    # every constructor default is the dataclass's; a value check runs however the planner is built
    import dataclasses

    from lcom.run.config import compose
    from lcom_plugins.planners.pouct.settings import PouctConfig

    p = PouctPlanner()
    assert p.config == PouctConfig()  # the planner reads its options from the config, copies none
    copied = ({f.name for f in dataclasses.fields(PouctConfig)} - {"search"}) & set(vars(p))
    assert not copied, copied
    assert p.search == "compiled"  # "auto" resolved to a loop
    assert dict(compose(["planner=pouct"]).planner) == dataclasses.asdict(PouctConfig())
    with pytest.raises(TypeError, match=r"no option\(s\) \['num_simz'\]"):
        PouctPlanner(num_simz=5)
    with pytest.raises(ValueError, match="rollout_epsilon must be a probability"):
        PouctPlanner(rollout_epsilon=1.5)


def test_a_wrong_type_fails_at_compose_time_naming_the_key():
    from omegaconf.errors import ValidationError

    from lcom.run.config import compose

    with pytest.raises(Exception) as e:
        compose(["planner=pouct", "planner.max_depth=deep"])
    assert "planner.max_depth" in str(e.value) + str(e.value.__cause__)
    assert isinstance(e.value.__cause__, ValidationError) or isinstance(e.value, ValidationError)
