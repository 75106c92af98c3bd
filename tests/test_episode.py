"""The episode loop: reproducibility, limits, and bad input from plugins."""

import math

import pytest

from lcom.episode import Limits, run_episode
from lcom.fan import FanParams, FanTable
from lcom.interfaces import Detection, Detector, Task
from lcom.noise import Calibration, ConfidenceError, NoiseModel, NoiseParams
from lcom.problem import SearchProblem
from lcom_plugins.detectors.simulated import PerfectDetector, SimulatedDetector
from lcom_plugins.environments.grid import GridEnvironment
from lcom_plugins.planners.greedy import GreedyPlanner

CAL = Calibration.from_config({"static": {"sigma": 0.827, "tpr": 0.6, "tnr": 0.918}, "threshold": 1.0,
                               "high": {"sigma": 0.6, "tpr": 0.7}, "low": {"sigma": 1.0, "tpr": 0.5}})


def setup(seed=0):
    env = GridEnvironment(n_tasks=3)
    task = env.tasks(3, seed)[1]
    problem = SearchProblem(task.grid, FanTable(task.grid, FanParams()), CAL.static)
    det = SimulatedDetector()
    det.set_calibration(CAL)
    return env, task, problem, det


def test_same_seed_same_trace_different_seed_different_trace():
    env, task, problem, det = setup()
    noise = NoiseModel(CAL, "dynamic_both")
    runs = [run_episode(task, env, det, GreedyPlanner(), noise, problem, seed=s) for s in (5, 5, 6)]
    assert runs[0].trace == runs[1].trace
    assert runs[0].trace != runs[2].trace
    t = runs[0].trace
    assert all(k in t[0] for k in ("pose", "action", "reward", "entropy"))
    looks = [s for s in t if s["action"] == "Look"]
    assert looks and all({"z", "c", "sigma", "tpr", "tnr"} <= set(s) for s in looks)


def test_perfect_sensor_finds_and_rewards_add_up():
    env, task, problem, _ = setup()
    noise = NoiseModel(Calibration(NoiseParams(0.05, 1.0, 1.0), 0.0), "static")
    perfect_problem = SearchProblem(task.grid, problem.fan, NoiseParams(0.05, 1.0, 1.0))
    res = run_episode(task, env, PerfectDetector(), GreedyPlanner(), noise, perfect_problem, seed=0)
    assert res.success and res.end == "found" and res.finds == 1
    assert res.reward == pytest.approx(-2 * res.moves - res.looks + 1000)
    assert res.actions == res.moves + res.looks + res.finds


def test_max_steps_and_max_finds_limits():
    env, task, problem, det = setup()
    noise = NoiseModel(CAL, "static")
    res = run_episode(task, env, det, GreedyPlanner(), noise, problem, seed=1, limits=Limits(max_steps=3))
    assert res.actions == 3 and res.end == "max_steps" and not res.success

    class WrongFinder(GreedyPlanner):
        def plan(self, belief, pose):
            from lcom.actions import Find
            x, y = task.target_cell
            return Find(*[c for c in belief.grid.candidate_cells() if c != (x, y)][0])

    res = run_episode(task, env, det, WrongFinder(), noise, problem, seed=1, limits=Limits(max_finds=2))
    assert res.finds == 2 and res.end == "max_finds" and res.reward == -2000


class NanDetector(Detector):
    needs_images = False

    def detect(self, frame, language, problem):
        return Detection(None, math.nan)


def test_nan_confidence_is_a_clear_error():
    env, task, problem, _ = setup()
    with pytest.raises(ConfidenceError, match="finite"):
        run_episode(task, env, NanDetector(), GreedyPlanner(), NoiseModel(CAL, "static"), problem, seed=0)


def test_empty_language_is_refused():
    env, task, problem, det = setup()
    bad = Task(task.task_id, task.grid, task.start, task.target_cell, "  ")
    with pytest.raises(ValueError, match="empty language"):
        run_episode(bad, env, det, GreedyPlanner(), NoiseModel(CAL, "static"), problem, seed=0)
