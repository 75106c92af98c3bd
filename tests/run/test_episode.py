"""The episode loop: reproducibility, limits, and bad input from plugins."""

import math

import pytest

from lcom.model.fan import FanParams, FanTable
from lcom.model.noise import Calibration, ConfidenceError, NoiseModel, NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection, Detector, Task
from lcom.run.episode import Limits, run_episode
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
            from lcom.model.actions import Find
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


# ---------------------------------------------------------------- mutation testing
from lcom.model.actions import LOOK, Find, Move  # noqa: E402
from lcom.model.grid import GridMap, Pose  # noqa: E402
from lcom.plugin.interfaces import Environment, Frame, Planner  # noqa: E402

ROOM = """
######
#....#
#....#
######
"""


class _Env(Environment):
    def __init__(self, task):
        self.task, self.resets = task, 0

    def tasks(self, n, seed):
        return [self.task]

    def reset(self, task):
        self.resets += 1

    def observe(self, pose):
        return Frame(pose=pose, target_cell=self.task.target_cell)


class _Det(Detector):
    """Reports the target at (3, 1) with confidence 2 from every look."""

    needs_images = False

    def detect(self, frame, language, problem):
        return Detection((3, 1), 2.0)


class _Script(Planner):
    def __init__(self, actions):
        self.actions = actions

    def reset(self, problem, seed):
        self.i = 0

    def plan(self, belief, pose):
        self.i += 1
        return self.actions[self.i - 1]


def _scripted(actions, target=(3, 1), **kw):
    g = GridMap.from_text(ROOM)
    task = Task("t", g, Pose(1, 1, 1), target, "the cup")
    problem = SearchProblem(g, FanTable(g, FanParams(min_range=0.2, max_range=1.0)), NoiseParams(0.5, 0.6, 0.9),
                            discount=0.5)
    cal = Calibration(NoiseParams(0.5, 0.6, 0.9), 1.0, high={"sigma": 0.2}, low={"sigma": 2.0})
    env = _Env(task)
    res = run_episode(task, env, _Det(), _Script(actions), NoiseModel(cal, "dynamic_sigma"), problem, seed=0, **kw)
    return res, env


def test_a_scripted_episode_by_hand():
    res, env = _scripted([Move(1), LOOK, Find(3, 1)])  # step east to (2, 1), look, find
    assert env.resets == 1
    assert (res.success, res.end, res.actions, res.moves, res.looks, res.finds) == (True, "found", 3, 1, 1, 1)
    assert res.reward == -2 - 1 + 1000
    assert res.discounted_return == pytest.approx(-2 + 0.5 * -1 + 0.25 * 1000)
    t = res.trace
    assert [s["t"] for s in t] == [0, 1, 2]
    assert [s["pose"] for s in t] == [[1, 1, 1], [2, 1, 1], [2, 1, 1]]
    assert [s["action"] for s in t] == ["Move(E)", "Look", "Find(3,1)"]
    assert [s["reward"] for s in t] == [-2.0, -1.0, 1000.0]
    look = t[1]
    assert look["z"] == [3, 1] and look["c"] == 2.0 and look["sigma"] == 0.2 and look["repeat"] is False
    assert t[0]["entropy"] > t[1]["entropy"]  # the detection sharpened the belief
    assert res.to_dict()["trace"] == t and res.to_dict()["task_id"] == "t" and res.seconds >= 0


def test_without_a_trace_the_counts_remain():
    res, _ = _scripted([LOOK, Find(3, 1)], trace=False)
    assert res.trace == [] and res.success and res.actions == 2


def test_limits_end_the_episode_with_their_reason():
    res, _ = _scripted([LOOK] * 5, limits=Limits(max_steps=5))
    assert (res.end, res.actions, res.looks, res.success) == ("max_steps", 5, 5, False)
    assert res.trace[-1]["repeat"] is True
    res, _ = _scripted([Find(1, 2), Find(2, 2), LOOK], limits=Limits(max_finds=2))
    assert (res.end, res.finds, res.actions, res.reward) == ("max_finds", 2, 2, -2000.0)
    res, _ = _scripted([LOOK] * 3, limits=Limits(max_seconds=-1.0))
    assert (res.end, res.actions) == ("max_seconds", 0)
    res, _ = _scripted([Find(3, 1)], limits=Limits(max_finds=1))  # the last allowed Find succeeds: found
    assert res.end == "found" and res.success


@pytest.mark.parametrize("kw", [{"max_finds": 0}, {"max_steps": 0}])
def test_limits_must_allow_one_action(kw):
    with pytest.raises(ValueError, match="max_finds >= 1 and max_steps >= 1"):
        Limits(**kw)
    Limits(max_finds=1, max_steps=1)


def test_repeat_look_policies():
    from lcom.run.episode import repeats_informative

    class Sim(Detector):
        independent_repeats = True

        def detect(self, frame, language, problem):
            return Detection(None, 0.0)

    assert repeats_informative(_Det(), "independent") and repeats_informative(Sim(), "independent")
    assert not repeats_informative(_Det(), "skip") and not repeats_informative(Sim(), "skip")
    assert repeats_informative(Sim(), "auto") and not repeats_informative(_Det(), "auto")
    with pytest.raises(ValueError, match="one of auto, independent, skip, got 'sometimes'"):
        repeats_informative(Sim(), "sometimes")


def test_observers_see_the_episode_every_frame_and_every_step():
    seen = []

    class Obs:
        def episode(self, task, problem, seed, belief, prior):
            seen.append(("episode", task.task_id, seed, float(belief.sum())))

        def frame(self, t, frame):
            seen.append(("frame", t, tuple(frame.pose)))

        def step(self, rec, belief, detection):
            seen.append(("step", rec["t"], rec["action"], "reward" in rec, detection))

    res, _ = _scripted([LOOK, Find(3, 1)], trace=False, observers=[Obs()])
    assert seen[0] == ("episode", "t", 0, pytest.approx(1.0))
    assert seen[1] == ("frame", 0, (1, 1, 1))
    assert seen[2] == ("step", 0, "Look", True, Detection((3, 1), 2.0))
    assert seen[3] == ("step", 1, "Find(3,1)", True, None)
    assert res.trace == []
