"""One search as a step-wise agent: the robot asks for an action, executes it, and reports back.

    agent = SearchAgent(problem, task, detector, planner, noise, seed=0)
    while not agent.done:
        action = agent.act()                       # Move(dir) | Look | Find(x, y), from the planner
        if isinstance(action, Move):
            agent.moved(robot.drive(action))       # the pose the robot reached (snap odometry: snap_pose)
        elif isinstance(action, Look):
            agent.observe(robot.frame())           # h_L → g_L → the belief update (docs/design.md §1)
        else:
            agent.declared(robot.confirms(action))  # a wrong Find zeroes that cell

This is the one implementation of a step: :func:`lcom.run.episode.run_episode`
(simulated searches) is a client of it, and so is a real robot's stack
(docs/robot.md). The agent holds the belief, the pose and the planner; the
robot (or the simulator) drives, renders and judges a Find. Rewards, limits
and traces are the episode loop's bookkeeping, not the agent's.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from lcom.model.actions import Action, Find, Look, Move
from lcom.model.belief import Belief
from lcom.model.grid import GridMap, Pose
from lcom.run.interfaces import Detection, Detector, Frame, Planner, Task
from lcom.model.noise import NoiseModel
from lcom.model.observation_model import LCOM, EvidenceModel
from lcom.model.problem import SearchProblem


class AgentError(ValueError):
    """A call out of order (observe without a Look, act after the end) or a bad report (pose off the map)."""


def episode_seeds(seed: int) -> tuple[int, int]:
    """Independent (detector, planner) seeds from one episode seed."""
    a, b = np.random.SeedSequence(seed).generate_state(2)
    return int(a), int(b)


def snap_pose(grid: GridMap, x: float, y: float, yaw: float) -> Pose:
    """A metric pose (metres in the map frame, yaw in radians, 0 = +x) → the grid pose it lies in.

    The cell holding (x, y) and the nearest of the four headings (0 = north/+y,
    1 = east, ... as :class:`lcom.model.grid.Direction`). A pose outside the map or
    in a wall is an :class:`AgentError` naming it.
    """
    from lcom.model.grid import Direction

    if not all(math.isfinite(v) for v in (x, y, yaw)):
        raise AgentError(f"the robot's pose ({x}, {y}, yaw {yaw}) is not finite")
    cx, cy = int(math.floor(x / grid.resolution)), int(math.floor(y / grid.resolution))
    # the heading whose yaw is nearest (angles compared on the circle)
    best = min(Direction, key=lambda d: abs(math.remainder(yaw - d.yaw, 2 * math.pi)))
    pose = Pose(cx, cy, int(best))
    try:
        return grid.check_pose(pose)
    except ValueError as e:
        raise AgentError(f"the robot reported ({x:.2f} m, {y:.2f} m) = cell {cx, cy}: {e}") from None


class SearchAgent:
    """The belief, the pose and the planner of one search (see the module docstring).

    Args:
        problem: the POMDP (map, fan, planning noise, rewards, γ).
        task: what to find and from where (``target_cell`` may be None on a robot).
        detector: h_L; ``reset(task, seed)`` is called here.
        planner: ``reset(problem, seed)`` is called here.
        noise: g_L (or the evidence model when its mode is ``evidence``).
        seed: the episode seed (the detector and the planner get independent seeds from it).
        lcom: the observation model (built from ``problem`` if None).
        prior: the initial belief over cells (uniform if None).
    """

    def __init__(self, problem: SearchProblem, task: Task, detector: Detector, planner: Planner, noise: NoiseModel,
                 seed: int = 0, lcom: LCOM | None = None, prior: np.ndarray | None = None):
        if not task.language or not task.language.strip():
            raise ValueError(f"task {task.task_id} has an empty language expression; say what to find")
        self.problem, self.task, self.detector, self.planner, self.noise = problem, task, detector, planner, noise
        self.pose = problem.grid.check_pose(task.start)
        self.lcom = lcom or LCOM(problem)
        # noise=evidence: the look is the pair (z, c), explained by p(z, c | o) (docs/design.md §4b)
        self.evidence = EvidenceModel(problem, noise.evidence, self.lcom) if noise.evidence is not None else None
        self.belief = Belief(problem.grid, prior)
        if task.target_cell is not None and not self.belief.grid.candidate_mask[problem.grid.flat(*task.target_cell)]:
            raise ValueError(f"task {task.task_id}: target cell {task.target_cell} cannot hold an object (wall)")
        d_seed, p_seed = episode_seeds(seed)
        detector.reset(task, d_seed)
        planner.reset(problem, p_seed)
        self.pending: Action | None = None  # the action act() returned and the robot has not reported yet
        self.found = False
        self.finds = 0
        self.last_detection: Detection | None = None

    @property
    def done(self) -> bool:
        """True once a Find was confirmed."""
        return self.found

    # ------------------------------------------------------------------ steps
    def act(self) -> Action:
        """The next action, from the planner; report its outcome before asking again."""
        if self.found:
            raise AgentError("the search is over (the target was found); start a new SearchAgent")
        if self.pending is not None:
            raise AgentError(f"report the outcome of {self.pending} (moved / observe / declared) before act()")
        action = self.planner.plan(self.belief, self.pose)
        if not isinstance(action, (Move, Look, Find)):
            raise TypeError(f"planner returned {action!r}; expected lcom.model.actions Move, Look or Find")
        self.pending = action
        return action

    def _expect(self, kind: type) -> Action:
        if not isinstance(self.pending, kind):
            raise AgentError(f"{kind.__name__} was not the pending action (pending: {self.pending})")
        action, self.pending = self.pending, None
        return action

    def moved(self, pose: Pose) -> dict[str, Any]:
        """The robot executed the pending Move and reached ``pose`` (checked against the map)."""
        action = self._expect(Move)
        try:
            self.pose = self.problem.grid.check_pose(pose)
        except ValueError as e:
            raise AgentError(f"the robot reported a pose the map cannot hold: {e}") from None
        self.last_detection = None
        self.planner.update(action, None, self.belief, self.pose)
        return {}

    def observe(self, frame: Frame) -> dict[str, Any]:
        """The robot looked (the pending Look): h_L → (z, c), g_L → noise, the belief update; returns the record."""
        action = self._expect(Look)
        det = self.detector.detect(frame, self.task.language, self.problem)
        c = float(det.confidence)
        params = self.noise(c, is_null=det.cell is None)  # raises ConfidenceError on NaN/inf
        repeat = self.pose in self.belief.looked
        if not repeat or self.problem.repeat_looks_informative:
            if self.evidence is not None:
                self.belief.update(self.evidence.likelihood(self.pose, det.cell, c))
            else:
                self.belief.update(self.lcom.likelihood(self.pose, det.cell, params))
        self.belief.looked[self.pose] = self.belief.looked.get(self.pose, 0) + 1
        self.last_detection = det
        self.planner.update(action, det, self.belief, self.pose)
        return {"z": list(det.cell) if det.cell is not None else None, "c": c, "sigma": params.sigma,
                "tpr": params.tpr, "tnr": params.tnr, "repeat": repeat}

    def declared(self, success: bool) -> dict[str, Any]:
        """The pending Find was judged: ``success`` ends the search, else its cell's belief is zeroed."""
        action = self._expect(Find)
        self.finds += 1
        self.last_detection = None
        if success:
            self.found = True
        else:
            self.belief.zero(action.cell)
            self.planner.update(action, None, self.belief, self.pose)
        return {}


class ScriptedPlanner:
    """A planner that returns the recorded actions in order (replay re-detects; it does not re-plan)."""

    def __init__(self, actions):
        self.actions, self.i = list(actions), 0

    def reset(self, problem, seed) -> None:
        self.i = 0

    def plan(self, belief, pose):
        a = self.actions[self.i]
        self.i += 1
        return a

    def update(self, *args) -> None:
        pass
