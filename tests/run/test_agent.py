"""lcom.run.agent.SearchAgent: the step protocol, odometry snapping, and that driving it by hand is run_episode."""

import math

import numpy as np
import pytest

# the episode tests' grid task, calibration and simulated sensor (tests/run/test_episode.py)
from test_episode import CAL, setup  # noqa: E402

from lcom.model.actions import Find, Look, Move
from lcom.model.correlation import CorrelatedObject, CorrelationKernel
from lcom.model.grid import WALL, GridMap, Pose
from lcom.model.noise import NoiseModel
from lcom.plugin.interfaces import Detection, Frame, Task
from lcom.plugin.testing import small_problem
from lcom.run.agent import AgentError, ScriptedPlanner, SearchAgent, episode_seeds, snap_pose
from lcom.run.episode import run_episode
from lcom_plugins.planners.greedy import GreedyPlanner


def test_driving_the_agent_by_hand_is_run_episode():
    env, task, problem, det = setup()
    noise = NoiseModel(CAL, "dynamic_both")
    ref = run_episode(task, env, det, GreedyPlanner(), noise, problem, seed=7)
    env.reset(task)
    agent = SearchAgent(problem, task, det, GreedyPlanner(), noise, seed=7)
    actions = []
    while not agent.done and len(actions) < 100:
        a = agent.act()
        actions.append(str(a))
        if isinstance(a, Move):
            agent.moved(env.move(task, agent.pose, a.direction))
        elif isinstance(a, Look):
            agent.observe(env.observe(agent.pose))
        else:
            agent.declared(a.cell == tuple(task.target_cell))
            if agent.finds >= 10:
                break
    assert actions == [s["action"] for s in ref.trace] and agent.done == ref.success


def test_the_step_protocol_is_enforced():
    env, task, problem, det = setup()
    env.reset(task)
    agent = SearchAgent(problem, task, det, GreedyPlanner(), NoiseModel(CAL, "dynamic_both"), seed=1)
    a = agent.act()
    with pytest.raises(AgentError, match="report the outcome"):
        agent.act()
    wrong = agent.observe if not isinstance(a, Look) else (lambda *_: agent.moved(agent.pose))
    with pytest.raises(AgentError, match="was not the pending action"):
        wrong(env.observe(agent.pose))
    # report it properly, then a Find that succeeds ends the search
    if isinstance(a, Move):
        agent.moved(env.move(task, agent.pose, a.direction))
    elif isinstance(a, Look):
        agent.observe(env.observe(agent.pose))
    else:
        agent.declared(False)
    agent.pending = Find(*task.target_cell)
    agent.declared(True)
    assert agent.done
    with pytest.raises(AgentError, match="search is over"):
        agent.act()


def test_a_pose_off_the_map_is_refused_and_a_wrong_find_zeroes_its_cell():
    env, task, problem, det = setup()
    env.reset(task)
    agent = SearchAgent(problem, task, det, GreedyPlanner(), NoiseModel(CAL, "dynamic_both"), seed=1)
    agent.pending = Move(0)
    with pytest.raises(AgentError, match="cannot hold"):
        agent.moved(Pose(-1, 0, 0))
    cell = next(c for c in agent.belief.top_k(2) if c != tuple(task.target_cell))
    agent.pending = Find(*cell)
    before = agent.belief.prob(cell)
    agent.declared(False)
    assert agent.finds == 1 and not agent.done
    assert before > 0 and agent.belief.prob(cell) == 0.0


def test_snap_pose_by_hand():
    cells = np.zeros((6, 8), np.int8)
    cells[2, 3] = WALL
    grid = GridMap(cells, 0.25)
    # (1.10 m, 0.30 m) lies in cell (4, 1); yaw 80° is nearest north (90°), −170° nearest west (180°)
    assert snap_pose(grid, 1.10, 0.30, math.radians(80)) == Pose(4, 1, 0)
    assert snap_pose(grid, 1.10, 0.30, math.radians(-170)) == Pose(4, 1, 3)
    assert snap_pose(grid, 0.01, 1.49, 0.1) == Pose(0, 5, 1)  # east
    with pytest.raises(AgentError, match="outside"):
        snap_pose(grid, 2.1, 0.3, 0.0)  # x = 2.1 m is column 8 of an 8-wide map
    with pytest.raises(AgentError, match="wall"):
        snap_pose(grid, 0.80, 0.55, 0.0)  # cell (3, 2)
    with pytest.raises(AgentError, match="not finite"):
        snap_pose(grid, float("nan"), 0.3, 0.0)


def test_an_empty_expression_is_refused():
    env, task, problem, det = setup()
    bad = Task(task.task_id, task.grid, task.start, task.target_cell, "  ")
    with pytest.raises(ValueError, match="empty language"):
        SearchAgent(problem, bad, det, GreedyPlanner(), NoiseModel(CAL, "dynamic_both"))


def test_an_agent_is_built_from_a_map_an_expression_and_the_usual_overrides():
    from lcom.run.app import agent_from_config

    grid = GridMap.from_text("......\n..==..\n......\n......", resolution=0.6)  # Spot-sized cells
    agent = agent_from_config(grid, "the red mug", Pose(0, 0, 1), ["detector=simulated", "planner=greedy",
                                                                    "noise=static", "fan.max_range=3.0"], seed=2,
                              target_cell=(5, 3))
    assert agent.names == {"detector": "simulated", "planner": "greedy", "noise": "static"}
    assert agent.problem.grid.resolution == 0.6 and agent.problem.fan.params.max_range == 3.0
    assert isinstance(agent.act(), (Move, Look, Find))


# ---------------------------------------------------------------- mutation testing
class _Rec(GreedyPlanner):
    """Greedy, recording every update it is given."""

    def reset(self, problem, seed):
        super().reset(problem, seed)
        self.updates = []

    def update(self, action, detection, belief, pose):
        self.updates.append((action, detection, pose))


def test_each_report_updates_the_belief_and_tells_the_planner():
    from lcom.model.belief import Belief
    from lcom.model.observation_model import LCOM
    from lcom.plugin.interfaces import Detection, Frame

    env, task, problem, det = setup()
    noise = NoiseModel(CAL, "dynamic_both", "low_bin")
    planner = _Rec()
    agent = SearchAgent(problem, task, det, planner, noise, seed=3)
    ref = Belief(problem.grid)
    agent.pending = Look()

    class Fixed:
        def __init__(self, d):
            self.d = d

        def detect(self, frame, language, problem):
            return self.d

    agent.detector = Fixed(Detection(None, 5.0))  # a NULL with a high confidence: low_bin → the low bin
    rec = agent.observe(Frame(pose=agent.pose, target_cell=task.target_cell))
    low = noise(0.0)
    assert rec == {"z": None, "c": 5.0, "sigma": low.sigma, "tpr": low.tpr, "tnr": low.tnr, "repeat": False}
    ref.update(LCOM(problem).likelihood(agent.pose, None, low))
    assert np.allclose(agent.belief.probs, ref.probs)
    assert agent.belief.looked == {agent.pose: 1} and agent.last_detection == Detection(None, 5.0)
    assert planner.updates[-1] == (Look(), Detection(None, 5.0), agent.pose)
    agent.pending = Look()
    assert agent.observe(Frame(pose=agent.pose, target_cell=task.target_cell))["repeat"] is True
    assert agent.belief.looked == {agent.pose: 2}
    agent.pending = Move(1)
    agent.moved(agent.pose)
    assert agent.last_detection is None and planner.updates[-1] == (Move(1), None, agent.pose)
    cell = next(c for c in problem.grid.candidate_cells() if c != tuple(task.target_cell))
    agent.pending = Find(*cell)
    agent.declared(False)
    assert agent.finds == 1 and agent.belief.prob(cell) == 0.0 and planner.updates[-1][0] == Find(*cell)


def test_a_repeat_look_is_skipped_when_repeats_carry_nothing():
    from dataclasses import replace

    from lcom.plugin.interfaces import Detection, Frame

    env, task, problem, det = setup()
    problem = replace(problem, repeat_looks_informative=False)
    agent = SearchAgent(problem, task, det, GreedyPlanner(), NoiseModel(CAL, "static"), seed=0)
    agent.detector = type("D", (), {"detect": lambda self, f, lang, p: Detection(None, 0.0)})()
    agent.pending = Look()
    agent.observe(Frame(pose=agent.pose))
    once = agent.belief.probs.copy()
    agent.pending = Look()
    assert agent.observe(Frame(pose=agent.pose))["repeat"] is True
    assert np.array_equal(agent.belief.probs, once)  # the second look changed nothing


def test_evidence_mode_updates_with_the_evidence_model():
    from lcom.model.belief import Belief
    from lcom.model.evidence import ConfidenceDensities, EvidenceParams
    from lcom.model.noise import Calibration
    from lcom.model.observation_model import EvidenceModel
    from lcom.plugin.interfaces import Detection, Frame

    env, task, problem, det = setup()
    ev = EvidenceParams(0.8, 0.6, 0.1, 0.85, ConfidenceDensities([0.0, 1.0], np.array([[1, 3], [2, 2], [3, 1],
                                                                                       [2, 1], [1, 2]], float)))
    noise = NoiseModel(Calibration(CAL.static, 1.0, evidence=ev), "evidence")
    agent = SearchAgent(problem, task, det, GreedyPlanner(), noise, seed=0)
    assert agent.evidence is not None and agent.evidence.lcom is agent.lcom
    agent.detector = type("D", (), {"detect": lambda self, f, lang, p: Detection(None, 0.3)})()
    agent.pending = Look()
    rec = agent.observe(Frame(pose=agent.pose))
    ref = Belief(problem.grid)
    ref.update(EvidenceModel(problem, ev).likelihood(agent.pose, None, 0.3))
    assert np.allclose(agent.belief.probs, ref.probs)
    assert (rec["sigma"], rec["tpr"], rec["tnr"]) == (CAL.static.sigma, CAL.static.tpr, CAL.static.tnr)


def test_a_target_in_a_wall_is_refused():
    env, task, problem, det = setup()
    wall = next((x, y) for y in range(task.grid.height) for x in range(task.grid.width)
                if task.grid.cells[y, x] == WALL)
    bad = Task(task.task_id, task.grid, task.start, wall, task.language)
    with pytest.raises(ValueError, match="cannot hold an object \\(wall\\)"):
        SearchAgent(problem, bad, det, GreedyPlanner(), NoiseModel(CAL, "static"))


def test_agent_from_config_passes_the_config_to_the_problem():
    from lcom.run.app import agent_from_config

    grid = GridMap.from_text("......\n......\n......")
    agent = agent_from_config(grid, "a cup", Pose(0, 0, 1), ["detector=simulated", "planner=greedy",
                                                           "noise=static", "discount=0.8", "delta=0.01",
                                                           "rewards.move=-3", "repeat_looks=skip"])
    p = agent.problem
    assert (p.discount, p.delta, p.rewards.move, p.rewards.look, p.repeat_looks_informative) == (0.8, 0.01, -3.0,
                                                                                                -1.0, False)
    assert p.planning_noise == agent.noise.planning_params and p.evidence is None
    assert agent.detector._true_noise.calibration is agent.noise.calibration  # set_calibration was called
    assert agent.task.target_cell is None and agent.task.task_id == "robot" and agent.task.language == "a cup"


# ------------------------------------------------------------ construction, seeds, the correlated path
class _Recorder:
    """A detector and planner in one that records its resets and calls, and answers with fixed detections."""

    def __init__(self, needs_images=False, max_targets=None, many_returns=None):
        self.needs_images, self.resets, self.calls = needs_images, [], []
        self.many_returns = many_returns
        if max_targets is not None:
            self.max_targets = max_targets

    def reset(self, arg, seed):
        self.resets.append((arg, seed))

    def plan(self, belief, pose):
        return Look()

    def update(self, *args):
        pass

    def detect(self, frame, language, problem):
        self.calls.append((language, frame.target_cell))
        return Detection(None, 0.25)

    def detect_many(self, frame, expressions, problem):
        self.calls.append(list(expressions))
        n = len(expressions) if self.many_returns is None else self.many_returns
        return [Detection(None, 0.25)] * n


def _two_cells(problem):
    cand = np.flatnonzero(problem.grid.candidate_mask)
    return tuple(problem.grid.unflat(int(cand[3]))), tuple(problem.grid.unflat(int(cand[-4])))


def _two_target_task(problem, cells=None):
    a, b = cells or _two_cells(problem)
    return Task("two", problem.grid, Pose(1, 1, 1), a, "the red mug and the blue book",
                targets=(("the red mug", a), ("the blue book", b)))


def test_priors_become_each_targets_belief_and_bad_counts_or_shared_cells_are_refused():
    problem = small_problem()
    noise = NoiseModel(CAL, "static")
    n = problem.grid.n_cells
    p1 = np.arange(n, dtype=float) * problem.grid.candidate_mask
    p2 = np.ones(n) * problem.grid.candidate_mask
    one = Task("one", problem.grid, Pose(1, 1, 1), _two_cells(problem)[0], "the red mug")
    agent = SearchAgent(problem, one, _Recorder(), _Recorder(), noise, prior=p1)
    np.testing.assert_allclose(agent.belief.probs, p1 / p1.sum())
    task = _two_target_task(problem)
    agent = SearchAgent(problem, task, _Recorder(), _Recorder(), noise, prior=[p1, p2])
    np.testing.assert_allclose(agent.beliefs.beliefs[0].probs, p1 / p1.sum())
    np.testing.assert_allclose(agent.beliefs.beliefs[1].probs, p2 / p2.sum())
    shared = SearchAgent(problem, task, _Recorder(), _Recorder(), noise, prior=p1)  # one array for every target
    for b in shared.beliefs.beliefs:
        np.testing.assert_allclose(b.probs, p1 / p1.sum())
    with pytest.raises(ValueError, match="task two has 2 targets but 3 priors"):
        SearchAgent(problem, task, _Recorder(), _Recorder(), noise, prior=[p1, p2, p2])
    a, _ = _two_cells(problem)
    with pytest.raises(ValueError, match=r"two targets share a cell"):
        SearchAgent(problem, _two_target_task(problem, (a, a)), _Recorder(), _Recorder(), noise)
    with pytest.raises(ValueError, match="multi must be one of joint, sequential, got 'both'"):
        SearchAgent(problem, task, _Recorder(), _Recorder(), noise, multi="both")
    with pytest.raises(ValueError, match="2 targets; a correlated object goes with one"):
        SearchAgent(problem, task, _Recorder(), _Recorder(), noise, correlated=object())


@pytest.mark.parametrize("n_targets, multi, max_targets, joint", [
    (2, "joint", 2, True), (2, "joint", 4, True), (2, "sequential", 4, False), (2, "joint", None, False),
    (2, "joint", 1, False), (1, "joint", 4, False),
])
def test_a_planner_plans_over_every_target_only_when_it_takes_that_many(n_targets, multi, max_targets, joint):
    problem = small_problem()
    task = (_two_target_task(problem) if n_targets == 2 else
            Task("one", problem.grid, Pose(1, 1, 1), _two_cells(problem)[0], "the red mug"))
    agent = SearchAgent(problem, task, _Recorder(), _Recorder(max_targets=max_targets), NoiseModel(CAL, "static"),
                        multi=multi)
    assert agent.joint_planner is joint


def test_the_detector_and_the_planner_get_the_episodes_two_seeds():
    problem = small_problem()
    task = Task("one", problem.grid, Pose(1, 1, 1), _two_cells(problem)[0], "the red mug")
    det, planner = _Recorder(), _Recorder()
    agent = SearchAgent(problem, task, det, planner, NoiseModel(CAL, "static"), seed=11)
    d_seed, p_seed = episode_seeds(11)
    assert d_seed != p_seed
    assert det.resets == [(task, d_seed)] and planner.resets == [(problem, p_seed)]
    assert agent.found is False and agent.last_detection is None and agent.finds == 0


def test_a_simulated_sensor_is_asked_for_the_correlated_object_at_its_own_cell():
    problem = small_problem()
    t_cell, c_cell = _two_cells(problem)
    task = Task("one", problem.grid, Pose(1, 1, 1), t_cell, "the soap")
    kernel = CorrelationKernel(0.8, np.array([0.5, 0.3, 0.2]))
    det = _Recorder(needs_images=False)
    agent = SearchAgent(problem, task, det, _Recorder(), NoiseModel(CAL, "static"),
                        correlated=CorrelatedObject("box", "the box", kernel, c_cell))
    agent.act()
    rec = agent.observe(Frame(pose=agent.pose, target_cell=t_cell))
    # one detect per object, the correlated one with its own true cell in the frame (a simulated sensor)
    assert det.calls == [("the soap", t_cell), ("the box", c_cell)]
    assert rec["correlated"] == {"category": "box", "z": None, "c": 0.25}
    nowhere = SearchAgent(problem, task, _Recorder(), _Recorder(), NoiseModel(CAL, "static"),
                          correlated=CorrelatedObject("box", "the box", kernel, None))
    nowhere.act()
    assert nowhere.observe(Frame(pose=nowhere.pose, target_cell=t_cell))["correlated"] is None


def test_detect_many_must_answer_every_expression():
    problem = small_problem()
    t_cell, c_cell = _two_cells(problem)
    kernel = CorrelationKernel(0.8, np.array([0.5, 0.3, 0.2]))
    one = Task("one", problem.grid, Pose(1, 1, 1), t_cell, "the soap")
    agent = SearchAgent(problem, one, _Recorder(needs_images=True, many_returns=1), _Recorder(),
                        NoiseModel(CAL, "static"), correlated=CorrelatedObject("box", "the box", kernel, c_cell))
    agent.act()
    with pytest.raises(TypeError, match="_Recorder.detect_many returned 1 detections for 2 expressions"):
        agent.observe(Frame(pose=agent.pose))
    agent = SearchAgent(problem, _two_target_task(problem), _Recorder(needs_images=True, many_returns=3),
                        _Recorder(), NoiseModel(CAL, "static"))
    agent.act()
    with pytest.raises(TypeError, match="returned 3 detections for 2 expressions"):
        agent.observe(Frame(pose=agent.pose))


def test_the_scripted_planner_replays_its_actions_from_the_start_after_a_reset():
    actions = [Move(0), Look(), Find(2, 3)]
    planner = ScriptedPlanner(actions)
    assert [planner.plan(None, None) for _ in range(3)] == actions
    planner.reset(None, 0)
    assert planner.plan(None, None) == Move(0)


def test_a_correlated_objects_looks_use_its_own_fitted_densities():
    from lcom.model.belief import Belief
    from lcom.model.correlation import CorrelatedEvidence
    from lcom.model.evidence import ConfidenceDensities, EvidenceParams
    from lcom.model.noise import Calibration
    from lcom.model.observation_model import EvidenceModel

    problem = small_problem()
    t_cell, c_cell = _two_cells(problem)
    task = Task("one", problem.grid, Pose(1, 1, 1), t_cell, "the soap")
    kernel = CorrelationKernel(0.8, np.array([0.5, 0.3, 0.2]))
    dens = ConfidenceDensities([0.0, 1.0], np.array([[1, 3], [2, 2], [3, 1], [2, 1], [1, 2]], float))
    target_ev = EvidenceParams(0.8, 0.6, 0.1, 0.85, dens)
    c_ev = EvidenceParams(0.5, 0.3, 0.4, 0.3, dens)  # C's looks: an answer even where no C is (TNR 0.3)
    co = CorrelatedObject("box", "the box", kernel, c_cell)
    beliefs = {}
    for name, cal in (("own", Calibration(CAL.static, 1.0, evidence=target_ev, correlated_evidence=c_ev)),
                      ("shared", Calibration(CAL.static, 1.0, evidence=target_ev))):
        agent = SearchAgent(problem, task, _Recorder(), _Recorder(), NoiseModel(cal, "evidence"), correlated=co)
        assert (agent.c_evidence.params is c_ev) == (name == "own")
        assert name == "own" or agent.c_evidence is agent.evidence
        agent.act()
        agent.observe(Frame(pose=agent.pose, target_cell=t_cell))
        beliefs[name] = agent.belief.probs.copy()
        # the reference: b ∝ b₀ · M₁ (C's likelihood through the kernel) · p(z_T, c_T | x)
        model = EvidenceModel(problem, c_ev if name == "own" else target_ev)
        ell = model.likelihood(agent.pose, None, 0.25)
        outside = np.ones(ell.size, bool)
        outside[problem.view(agent.pose)] = False
        ref = Belief(problem.grid)
        g = problem.grid
        ref.update(CorrelatedEvidence(kernel, g.candidate_mask, g.width, g.height).update(
            ell, float(ell[np.argmax(outside)])))
        ref.update(EvidenceModel(problem, target_ev).likelihood(agent.pose, None, 0.25))
        assert np.allclose(agent.belief.probs, ref.probs)
    assert not np.allclose(beliefs["own"], beliefs["shared"])
