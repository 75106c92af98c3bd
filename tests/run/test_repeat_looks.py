"""A second look from the same pose: independent (the paper), or skipped for deterministic detectors."""

import numpy as np
import pytest

from lcom.model.actions import LOOK
from lcom.model.fan import FanTable
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection, Detector, Planner
from lcom.run.episode import Limits, repeats_informative, run_episode
from lcom_plugins.detectors.simulated import SimulatedDetector
from lcom_plugins.environments.grid import GridEnvironment


class FixedFalsePositive(Detector):
    """Deterministic: always reports the same cell of V, as a trained net on a static scene would."""

    needs_images = False

    def detect(self, frame, language, problem):
        return Detection(problem.grid.unflat(int(problem.view(frame.pose)[0])), 0.5)


class AlwaysLook(Planner):
    def plan(self, belief, pose):
        self.seen.append(belief.probs.copy())
        return LOOK

    def reset(self, problem, seed):
        self.problem, self.seen = problem, []


def run(informative):
    env = GridEnvironment(n_tasks=1)
    task = env.tasks(1, 0)[0]
    problem = SearchProblem(task.grid, FanTable(task.grid), NoiseParams(0.8, 0.6, 0.9),
                            repeat_looks_informative=informative)
    planner = AlwaysLook()
    noise = NoiseModel(Calibration(NoiseParams(0.8, 0.6, 0.9), 0.0), "static")
    res = run_episode(task, env, FixedFalsePositive(), planner, noise, problem, 0, Limits(max_steps=4))
    return res, planner.seen


def test_skip_mode_counts_one_view_once():
    res, seen = run(informative=False)
    assert not np.allclose(seen[0], seen[1])  # the first look updates
    assert np.allclose(seen[1], seen[2]) and np.allclose(seen[2], seen[3])  # repeats do not
    assert [s["repeat"] for s in res.trace] == [False, True, True, True]


def test_independent_mode_compounds_repeated_views():
    _, seen = run(informative=True)
    z_peak = [s.max() for s in seen]
    assert z_peak[1] < z_peak[2] < z_peak[3]  # the paper's model: every look counts again


def test_auto_policy_follows_the_detector():
    sim = SimulatedDetector()
    assert repeats_informative(sim, "auto") is True  # fresh samples
    assert repeats_informative(FixedFalsePositive(), "auto") is False
    assert repeats_informative(FixedFalsePositive(), "independent") is True
    with pytest.raises(ValueError, match="repeat_looks must be one of"):
        repeats_informative(sim, "sometimes")
