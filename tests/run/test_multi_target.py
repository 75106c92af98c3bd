"""Several targets at once (docs/design.md §9): the sentence split, the factored belief against a brute-force
joint belief, Find's target, the episode's ends and rewards, grid's tasks, the sequential baseline, metrics."""

import numpy as np
import pytest

from lcom.model.actions import Find, Look, Move
from lcom.model.belief import Belief
from lcom.model.expressions import ExpressionError, join_expressions, split_expressions
from lcom.model.factored import FactoredBelief
from lcom.model.grid import Pose
from lcom.model.metrics import summarise
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.observation_model import LCOM
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Environment, Frame, Planner, Task
from lcom.plugin.testing import small_problem
from lcom.run.episode import Limits, run_episode, tasks_with_targets
from lcom_plugins.detectors.simulated import PerfectDetector, SimulatedDetector
from lcom_plugins.environments.grid import GridEnvironment
from lcom_plugins.planners.greedy import GreedyPlanner

CAL = Calibration.from_config({"static": {"sigma": 0.827, "tpr": 0.6, "tnr": 0.918}, "threshold": 1.0,
                               "high": {"sigma": 0.6, "tpr": 0.7}, "low": {"sigma": 1.0, "tpr": 0.5}})
PERFECT = NoiseParams(0.05, 1.0, 1.0)


# ------------------------------------------------------------------ the sentence
@pytest.mark.parametrize("sentence, n, expected", [
    ("the red mug and the blue book", 2, ["the red mug", "the blue book"]),
    ("the red mug, the blue book and the green bowl", 3, ["the red mug", "the blue book", "the green bowl"]),
    ("the red mug, the blue book, and the green bowl", 3, ["the red mug", "the blue book", "the green bowl"]),
    # "and" and a comma inside an expression: the pieces without a determiner continue the one before
    ("the black and white vase and the red mug", 2, ["the black and white vase", "the red mug"]),
    ("the mug left of the salt and pepper, and a book", 2, ["the mug left of the salt and pepper", "a book"]),
    ("the big, heavy box and the lamp", 2, ["the big, heavy box", "the lamp"]),
    # no determiner anywhere: every separator splits
    ("red mug and green mug", 2, ["red mug", "green mug"]),
    ("salt, pepper and vinegar", 3, ["salt", "pepper", "vinegar"]),
    # one target: the sentence is its expression, "and" included
    ("the salt and pepper shaker", 1, ["the salt and pepper shaker"]),
    ("The Red Mug AND the blue  book", 2, ["The Red Mug", "the blue book"]),
])
def test_split_hand_written_sentences(sentence, n, expected):
    assert split_expressions(sentence, n) == expected


def test_split_refuses_a_count_it_cannot_make_and_join_inverts_split():
    with pytest.raises(ExpressionError, match="names 2 target"):
        split_expressions("the red mug and the blue book", 3)
    with pytest.raises(ExpressionError, match="empty"):
        split_expressions("the mug and , the book")
    for ex in (["red mug"], ["the red mug", "the blue book"], ["a cup", "the black and white vase", "my keys"]):
        assert split_expressions(join_expressions(ex), len(ex)) == ex
    assert join_expressions(["a", "b", "c"]) == "a, b and c"


# ------------------------------------------------------- factored vs brute force
def _joint_marginals(joint):
    return joint.sum(axis=1), joint.sum(axis=0)


def test_factored_belief_equals_the_marginals_of_the_brute_force_joint():
    problem = small_problem()
    grid, lcom = problem.grid, LCOM(problem)
    rng = np.random.default_rng(3)
    mask = grid.candidate_mask
    priors = [rng.random(grid.n_cells) * mask for _ in range(2)]
    fb = FactoredBelief([Belief(grid, p) for p in priors])
    # the joint over (o_1, o_2): the product prior, each observation a likelihood in its own target's cell
    joint = np.outer(priors[0] / priors[0].sum(), priors[1] / priors[1].sum())
    free = [Pose(int(x), int(y), d) for y, x in np.argwhere(grid.cells == 0) for d in range(4)]
    noise = NoiseParams(0.9, 0.7, 0.8)
    for _ in range(6):
        pose = free[int(rng.integers(len(free)))]
        view = problem.view(pose)
        zs = [None if rng.random() < 0.4 or not view.size else grid.unflat(int(view[int(rng.integers(view.size))]))
              for _ in range(2)]
        l1, l2 = (lcom.likelihood(pose, z, noise) for z in zs)
        fb.update(0, l1)
        fb.update(1, l2)
        joint = joint * np.outer(l1, l2)
        joint /= joint.sum()
    # a wrong Find declared for target 0 at its MAP cell: o_1 ≠ X
    x = fb.beliefs[0].map_cell()
    fb.zero(0, x)
    joint[grid.flat(*x), :] = 0
    joint /= joint.sum()
    m1, m2 = _joint_marginals(joint)
    np.testing.assert_allclose(fb.beliefs[0].probs, m1, atol=1e-12)
    np.testing.assert_allclose(fb.beliefs[1].probs, m2, atol=1e-12)
    # target 0 found at Y; targets hold distinct cells: the joint conditioned on o_1 = Y, o_2 ≠ Y
    y = fb.beliefs[0].map_cell()
    fb.mark_found(0, y)
    cond = joint[grid.flat(*y), :].copy()
    cond[grid.flat(*y)] = 0
    np.testing.assert_allclose(fb.beliefs[1].probs, cond / cond.sum(), atol=1e-12)
    assert fb.unfound() == [1] and not fb.done


def test_find_goes_to_the_unfound_target_most_likely_at_its_cell():
    problem = small_problem()
    grid = problem.grid
    cells = [grid.unflat(int(i)) for i in np.flatnonzero(grid.candidate_mask)[:3]]
    a, b, c = (grid.flat(*x) for x in cells)
    p1 = np.zeros(grid.n_cells)
    p1[[a, b, c]] = [0.5, 0.3, 0.2]
    p2 = np.zeros(grid.n_cells)
    p2[[a, b, c]] = [0.2, 0.7, 0.1]
    fb = FactoredBelief([Belief(grid, p1), Belief(grid, p2)])
    assert fb.owner(cells[0]) == 0 and fb.owner(cells[1]) == 1
    assert fb.best() == (1, cells[1], pytest.approx(0.7))
    np.testing.assert_allclose(fb.mass()[[a, b, c]], [0.7, 1.0, 0.3])
    assert fb.entropy() == pytest.approx(fb.beliefs[0].entropy() + fb.beliefs[1].entropy())
    fb.mark_found(1, cells[1])  # target 1 found at b: target 0 is not there
    assert fb.owner(cells[1]) == 0 and fb.beliefs[0].prob(cells[1]) == 0.0
    assert fb.best() == (0, cells[0], pytest.approx(0.5 / 0.7))


# ------------------------------------------------------------------ grid's tasks
def test_grid_draws_distinct_visible_targets_and_keeps_the_one_target_task():
    env = GridEnvironment(n_tasks=6)
    one, two, four = env.tasks(6, 4), env.tasks(6, 4, targets=2), env.tasks(6, 4, targets=4)
    for t1, t2, t4 in zip(one, two, four):
        assert not t1.targets and t1.pairs == ((t1.language, t1.target_cell),)
        for t, n in ((t2, 2), (t4, 4)):
            assert len(t.pairs) == n and t.pairs[0] == (t1.language, t1.target_cell)
            assert t.start == t1.start and (t.grid.cells == t1.grid.cells).all()
            cells = [c for _, c in t.pairs]
            assert len(set(cells)) == n and all(t.grid.candidate_mask[t.grid.flat(*c)] for c in cells)
            names = [e for e, _ in t.pairs]
            assert len(set(names)) == n and split_expressions(t.language, n) == names
    with pytest.raises(ValueError, match="targets"):
        env.tasks(1, 0, targets=7)


class _SceneEnv(Environment):
    """One-target tasks, three per scene (scenes are the map objects), to be grouped."""

    def __init__(self):
        self.problem = small_problem()

    def tasks(self, n, seed):
        g, out = self.problem.grid, []
        cells = [g.unflat(int(i)) for i in np.flatnonzero(g.candidate_mask)]
        for s in range(3):
            scene = object()
            for k in range(3):
                out.append(Task(f"s{s}-t{k}", g, Pose(1, 1, 0), cells[3 * s + k + 20], f"the thing {k}", scene=scene))
        return out if n is None else out[:n]

    def reset(self, task):
        pass

    def observe(self, pose):
        return Frame(pose)


def test_one_target_tasks_are_grouped_per_scene():
    env = _SceneEnv()
    two = tasks_with_targets(env, 2, 0, targets=2)
    assert [t.task_id for t in two] == ["s0-t0-n2", "s1-t0-n2"]  # s0-t2 has no partner in its scene
    assert [e for e, _ in two[1].pairs] == ["the thing 0", "the thing 1"]
    assert two[1].language == "the thing 0 and the thing 1"
    assert len(tasks_with_targets(env, None, 0, targets=3)) == 3
    assert [t.task_id for t in tasks_with_targets(env, 2, 0, targets=1)] == ["s0-t0", "s0-t1"]


# -------------------------------------------------------------------- episodes
def _grid_task(n, i=0, seed=0):
    env = GridEnvironment(n_tasks=8)
    task = env.tasks(8, seed, targets=n)[i]
    return env, task, SearchProblem(task.grid, small_problem(task.grid).fan, PERFECT)


def test_perfect_sensor_finds_every_target_with_one_find_each():
    for n in (2, 3):
        for i in range(3):
            env, task, problem = _grid_task(n, i)
            noise = NoiseModel(Calibration(PERFECT, 0.0), "static")
            res = run_episode(task, env, PerfectDetector(), GreedyPlanner(), noise, problem, seed=0,
                              limits=Limits(max_steps=300))
            assert res.success and res.end == "found" and res.finds == n and res.found == [True] * n
            assert res.reward == pytest.approx(-2 * res.moves - res.looks + 1000 * n)
            finds = [s for s in res.trace if s["action"].startswith("Find")]
            assert sorted(s["target"] for s in finds) == list(range(n))
            d = res.to_dict()
            assert d["targets"] == n and d["found"] == [True] * n


class _Scripted(Planner):
    max_targets = 4

    def __init__(self, actions):
        self.actions = list(actions)

    def plan(self, belief, pose):
        return self.actions.pop(0)


class _CountingDetector(PerfectDetector):
    def reset(self, task, seed):
        self.calls = []

    def detect(self, frame, language, problem):
        self.calls.append((language, frame.target_cell))
        return super().detect(frame, language, problem)


def test_n_wrong_finds_end_the_episode_and_each_costs_the_find_failure():
    env, task, problem = _grid_task(2)
    wrong = [c for c in (task.grid.unflat(int(i)) for i in np.flatnonzero(task.grid.candidate_mask))
             if c not in {c for _, c in task.pairs}][:2]
    noise = NoiseModel(Calibration(PERFECT, 0.0), "static")
    res = run_episode(task, env, PerfectDetector(), _Scripted([Find(*wrong[0]), Find(*wrong[1]), Look()]), noise,
                      problem, seed=0)
    assert res.end == "wrong_finds" and res.finds == 2 and not res.success and res.found == [False, False]
    assert res.reward == -2000
    # one right Find and then a wrong one: the episode goes on (1 wrong Find < 2 targets)
    (_, c0), (_, c1) = task.pairs
    res = run_episode(task, env, PerfectDetector(), _Scripted([Find(*c0), Find(*wrong[0]), Find(*c1)]), noise,
                      problem, seed=0)
    assert res.success and res.found == [True, True] and res.reward == 1000 and res.end == "found"
    assert [s["target"] for s in res.trace] == [0, 1, 1]  # once target 0 is found, every Find is target 1's
    # equal beliefs: a Find is declared for the lowest-numbered target, and judged for it
    res = run_episode(task, env, PerfectDetector(), _Scripted([Find(*c1), Find(*c0), Find(*wrong[0])]), noise,
                      problem, seed=0)
    assert [s["target"] for s in res.trace] == [0, 0, 1] and res.found == [True, False]
    assert res.end == "wrong_finds" and res.reward == -1000


def test_joint_looks_for_every_unfound_target_and_sequential_for_one():
    env, task, problem = _grid_task(2)
    noise = NoiseModel(Calibration(PERFECT, 0.0), "static")
    (e0, c0), (e1, c1) = task.pairs
    for multi, calls in (("joint", [(e0, c0), (e1, c1)]), ("sequential", [(e0, c0)])):
        det = _CountingDetector()
        run_episode(task, env, det, _Scripted([Look(), Find(*c0), Look(), Find(*c1)]), noise, problem, seed=0,
                    multi=multi)
        # after target 0 is found only target 1 is looked for, in both modes
        assert det.calls == calls + [(e1, c1)]


def test_a_one_target_planner_is_driven_target_after_target():
    class OneTarget(GreedyPlanner):
        max_targets = 1
        seen = []

        def plan(self, belief, pose):
            assert isinstance(belief, Belief)  # never the factored belief
            OneTarget.seen.append(belief)
            return super().plan(belief, pose)

    env, task, problem = _grid_task(2, 1)
    noise = NoiseModel(Calibration(PERFECT, 0.0), "static")
    res = run_episode(task, env, PerfectDetector(), OneTarget(), noise, problem, seed=0, limits=Limits(max_steps=300))
    assert res.success and [s["target"] for s in res.trace if s["action"].startswith("Find")] == [0, 1]
    assert len({id(b) for b in OneTarget.seen}) == 2


def test_joint_search_is_reproducible_and_uses_each_targets_own_truth():
    env, task, problem = _grid_task(2, 2)
    noise = NoiseModel(CAL, "dynamic_both")
    det = SimulatedDetector()
    det.set_calibration(CAL)
    problem = SearchProblem(task.grid, problem.fan, CAL.static)
    runs = [run_episode(task, env, det, GreedyPlanner(), noise, problem, seed=s) for s in (3, 3, 4)]
    assert runs[0].trace == runs[1].trace and runs[0].trace != runs[2].trace
    looks = [s for s in runs[0].trace if s["action"] == "Look"]
    assert looks and all(len(s["z"]) == len(s["targets"]) for s in looks)


def test_summary_reports_all_targets_and_per_target_completion():
    recs = [{"task_id": "a", "success": True, "actions": 10, "seconds": 1.0, "targets": 2, "found": [True, True],
             "lower_bound": 5},
            {"task_id": "b", "success": False, "actions": 30, "seconds": 1.0, "targets": 2, "found": [True, False]},
            {"task_id": "c", "success": False, "actions": 30, "seconds": 1.0, "targets": 2, "found": [False, False]}]
    s = summarise(recs)
    assert s["completion"] == pytest.approx(1 / 3) and s["targets_found"] == pytest.approx(0.5)
    assert "targets_found" not in summarise([{"task_id": "a", "success": True, "actions": 3, "seconds": 0.1,
                                                "lower_bound": 3}])


def test_targets_and_multi_are_checked_at_compose_time():
    from lcom.run.config import check_values, compose

    for bad, key in (("targets=5", "targets"), ("targets=0", "targets"), ("multi=parallel", "multi")):
        with pytest.raises(ValueError, match=key):
            check_values(compose(["env=grid", "detector=simulated", "planner=greedy", bad]))


def test_a_run_of_two_targets_reports_them_and_refuses_one_target_viewers(tmp_path):
    import json

    from lcom.run.app import run
    from lcom.run.config import compose
    from lcom.run.factory import ConfigError

    base = ["env=grid", "detector=simulated", "planner=greedy", "tasks=2", "quiet=true", "targets=2"]
    s = run(compose(base), output_dir=str(tmp_path / "joint"))
    recs = [json.loads(line) for line in (tmp_path / "joint" / "episodes.jsonl").open()]
    assert {r["role"] for r in recs} == {"main", "perfect"} and all(len(r["found"]) == 2 for r in recs)
    assert all(r["success"] == all(r["found"]) for r in recs)
    main = [r for r in recs if r["role"] == "main"]
    assert s["targets_found"] == pytest.approx(sum(sum(r["found"]) / 2 for r in main) / len(main))
    assert json.loads((tmp_path / "joint" / "run_config.json").read_text())["targets"] == 2
    with pytest.raises(ConfigError, match="record and viz"):
        run(compose([*base, "record=true"]), output_dir=str(tmp_path / "rec"))


def test_zero_keeps_a_tiny_rest_and_a_contradicted_belief_starts_afresh():
    problem = small_problem()
    grid = problem.grid
    cells = [grid.unflat(int(i)) for i in np.flatnonzero(grid.candidate_mask)[:2]]
    p = np.zeros(grid.n_cells)
    p[grid.flat(*cells[0])], p[grid.flat(*cells[1])] = 1.0, 1e-20  # b(X) rounds to 1.0; the rest is not zero
    b = Belief(grid, p)
    assert b.prob(cells[0]) == 1.0
    b.zero(cells[0])
    assert b.prob(cells[1]) == pytest.approx(1.0) and b.prob(cells[0]) == 0.0
    only = np.zeros(grid.n_cells)
    only[grid.flat(*cells[0])] = 1.0
    fb = FactoredBelief([Belief(grid), Belief(grid, only)])
    fb.mark_found(0, cells[0])  # target 1's belief held all its mass where target 0 is
    expect = grid.candidate_mask.astype(float)
    expect[grid.flat(*cells[0])] = 0
    np.testing.assert_allclose(fb.beliefs[1].probs, expect / expect.sum())


def test_a_robots_agent_takes_one_sentence_naming_every_target():
    from lcom.model.actions import Move
    from lcom.run.app import agent_from_config

    grid = small_problem().grid
    agent = agent_from_config(grid, "the red mug and the black and white vase", (1, 1, 0),
                              ["detector=simulated", "planner=greedy", "targets=2"], target_cell=[(8, 8), (3, 3)])
    assert agent.expressions == ["the red mug", "the black and white vase"] and agent.n_targets == 2
    action = agent.act()
    assert isinstance(action, (Move, Look))
    with pytest.raises(ExpressionError, match="names 1 target"):
        agent_from_config(grid, "the red mug", (1, 1, 0), ["detector=simulated", "planner=greedy", "targets=2"])


def test_greedy_finds_the_largest_single_belief_and_walks_by_the_summed_mass():
    problem = small_problem()
    grid = problem.grid
    cand = np.flatnonzero(grid.candidate_mask)
    x, y = (grid.unflat(int(cand[k])) for k in (5, 30))
    planner = GreedyPlanner()
    planner.reset(problem, 0)
    pose = Pose(1, 1, 1)

    def belief(masses):  # b(cell) = m for the cells given, the rest spread evenly
        p = grid.candidate_mask.astype(float)
        for cell in masses:
            p[grid.flat(*cell)] = 0
        p *= (1 - sum(masses.values())) / p.sum()
        for cell, m in masses.items():
            p[grid.flat(*cell)] = m
        return Belief(grid, p)

    # 0.45 + 0.45 at x: no single target reaches the threshold, so no Find (the summed mass would)
    fb = FactoredBelief([belief({x: 0.45}), belief({x: 0.45})])
    assert fb.mass()[grid.flat(*x)] == pytest.approx(0.9) and not isinstance(planner.plan(fb, pose), Find)
    # target 1 at y reaches it: Find(y), whatever target 0 says
    fb = FactoredBelief([belief({x: 0.3}), belief({y: 0.55})])
    assert planner.plan(fb, pose) == Find(*y)
    # below the threshold the moves are those of one belief proportional to Σ b_i: from (1, 1) facing
    # north, b_0 alone (0.4 at (5, 1)) says Move(E), b_1 alone (0.4 at (5, 6)) Move(N), their sum Look
    here, a, c = Pose(1, 1, 0), (5, 1), (5, 6)
    fb = FactoredBelief([belief({a: 0.4}), belief({c: 0.4})])
    assert planner.plan(fb, here) == planner.plan(Belief(grid, fb.mass()), here) == Look()
    assert planner.plan(fb.beliefs[0], here) == Move(1) and planner.plan(fb.beliefs[1], here) == Move(0)
    fb.mark_found(1, c)  # found: only target 0's belief counts
    assert planner.plan(fb, here) == Move(1)
