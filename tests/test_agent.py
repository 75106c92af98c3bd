"""lcom.agent.SearchAgent: the step protocol, odometry snapping, and that driving it by hand is run_episode."""

import math

import numpy as np
import pytest

# the episode tests' grid task, calibration and simulated sensor (tests/test_episode.py)
from test_episode import CAL, setup  # noqa: E402

from lcom.actions import Find, Look, Move
from lcom.agent import AgentError, SearchAgent, snap_pose
from lcom.episode import run_episode
from lcom.grid import WALL, GridMap, Pose
from lcom.interfaces import Task
from lcom.noise import NoiseModel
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
    from lcom.agent import agent_from_config

    grid = GridMap.from_text("......\n..==..\n......\n......", resolution=0.6)  # Spot-sized cells
    agent = agent_from_config(grid, "the red mug", Pose(0, 0, 1), ["detector=simulated", "planner=greedy",
                                                                    "noise=static", "fan.max_range=3.0"], seed=2,
                              target_cell=(5, 3))
    assert agent.names == {"detector": "simulated", "planner": "greedy", "noise": "static"}
    assert agent.problem.grid.resolution == 0.6 and agent.problem.fan.params.max_range == 3.0
    assert isinstance(agent.act(), (Move, Look, Find))
