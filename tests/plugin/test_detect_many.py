"""Detector.detect_many (docs/design.md §9): the default loops over detect; a Look of several targets asks an
image detector once for every unfound target's expression, a simulated sensor once per target with its own truth."""

import numpy as np
import pytest

from lcom.model.actions import Find, Look
from lcom.model.belief import Belief
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.observation_model import LCOM
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection, Detector, Frame
from lcom.plugin.reference import PerfectDetector
from lcom.plugin.testing import small_problem
from lcom.run.agent import ScriptedPlanner, SearchAgent
from lcom_plugins.environments.grid import GridEnvironment

PERFECT = NoiseParams(0.05, 1.0, 1.0)
CAL = Calibration.from_config({"static": {"sigma": 0.827, "tpr": 0.6, "tnr": 0.918}, "threshold": 1.0,
                               "high": {"sigma": 0.6, "tpr": 0.7}, "low": {"sigma": 1.0, "tpr": 0.5}})


class ByExpression(Detector):
    """An image detector that answers each expression with a fixed (cell, c); it records every call."""

    def __init__(self, answers):
        self.answers, self.single, self.many = answers, [], []

    def detect(self, frame, language, problem):
        self.single.append((language, frame))
        return Detection(*self.answers[language])


class Batched(ByExpression):
    def detect_many(self, frame, expressions, problem):
        self.many.append((list(expressions), frame))
        return [Detection(*self.answers[e]) for e in expressions]


def _task(n=2):
    task = GridEnvironment(n_tasks=8).tasks(8, 0, targets=n)[0]
    return task, SearchProblem(task.grid, small_problem(task.grid).fan, CAL.static)


def test_the_default_detect_many_is_one_detect_call_per_expression_in_order():
    det = ByExpression({"a": ((1, 2), 0.5), "b": (None, 0.25), "c": ((3, 3), 0.9)})
    frame = Frame(pose=(1, 1, 0))
    out = det.detect_many(frame, ["c", "a", "b"], None)
    assert [(d.cell, d.confidence) for d in out] == [((3, 3), 0.9), ((1, 2), 0.5), (None, 0.25)]
    assert [(x, f) for x, f in det.single] == [("c", frame), ("a", frame), ("b", frame)]
    assert det.detect_many(frame, [], None) == []


def test_a_look_of_two_targets_asks_an_image_detector_once_and_updates_each_belief_by_its_own_detection():
    task, problem = _task()
    (e0, c0), (e1, c1) = task.pairs
    view = [problem.grid.unflat(int(k)) for k in problem.view(task.start)]
    z1 = view[0]
    det = Batched({e0: (None, 0.4), e1: (z1, 1.6)})
    noise = NoiseModel(CAL, "dynamic_both")
    agent = SearchAgent(problem, task, det, ScriptedPlanner([Look(), Find(*c0), Look()]), noise, seed=0)
    agent.act()
    frame = Frame(pose=agent.pose, target_cell=c0)
    rec = agent.observe(frame)
    assert det.many == [([e0, e1], frame)] and det.single == []  # one call, the frame as the robot gave it
    assert rec["targets"] == [0, 1] and rec["z"] == [None, list(z1)] and rec["c"] == [0.4, 1.6]
    lcom = LCOM(problem)
    for i, (z, c) in enumerate(((None, 0.4), (z1, 1.6))):
        b = Belief(problem.grid)
        b.update(lcom.likelihood(agent.pose, z, noise(c, is_null=z is None)))
        np.testing.assert_array_equal(agent.beliefs.beliefs[i].probs, b.probs)
    # once target 0 is found, one target is looked for: detect, not detect_many
    agent.act()
    agent.declared(True)
    agent.act()
    agent.observe(frame)
    assert len(det.many) == 1 and [x for x, _ in det.single] == [e1]


def test_a_detect_many_of_the_wrong_length_is_refused_naming_the_detector():
    task, problem = _task()
    det = Batched({})
    det.detect_many = lambda frame, expressions, problem: [Detection(None, 0.5)]
    agent = SearchAgent(problem, task, det, ScriptedPlanner([Look()]), NoiseModel(CAL, "dynamic_both"), seed=0)
    agent.act()
    with pytest.raises(TypeError, match="Batched.detect_many returned 1 detections for 2 expressions"):
        agent.observe(Frame(pose=agent.pose))


def test_a_simulated_sensor_is_asked_once_per_target_with_that_targets_cell():
    class Counting(PerfectDetector):
        calls = []

        def detect(self, frame, language, problem):
            Counting.calls.append((language, frame.target_cell))
            return super().detect(frame, language, problem)

        def detect_many(self, frame, expressions, problem):  # pragma: no cover - must not be called
            raise AssertionError("a sensor that reads the truth gets one frame per target")

    task, problem = _task(3)
    agent = SearchAgent(problem, task, Counting(), ScriptedPlanner([Look()]), NoiseModel(Calibration(PERFECT, 0.0),
                                                                                         "static"), seed=0)
    agent.act()
    agent.observe(Frame(pose=agent.pose, target_cell=task.pairs[0][1]))
    assert Counting.calls == [(e, tuple(c)) for e, c in task.pairs]
