"""lcom.run.agent.SearchAgent: the step protocol, odometry snapping, and that driving it by hand is run_episode."""

import math

import numpy as np
import pytest

# the episode tests' grid task, calibration and simulated sensor (tests/run/test_episode.py)
from test_episode import CAL, setup  # noqa: E402

from lcom.model.actions import Find, Look, Move
from lcom.model.grid import WALL, GridMap, Pose
from lcom.model.noise import NoiseModel
from lcom.plugin.interfaces import Task
from lcom.run.agent import AgentError, SearchAgent, snap_pose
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
