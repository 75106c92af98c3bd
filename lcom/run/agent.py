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

A task with N ≥ 2 targets (``task.targets``, docs/design.md §9) keeps one
belief per target (:class:`lcom.model.factored.FactoredBelief`); a Look asks
an image detector once for every unfound target's expression on the same frame
(``Detector.detect_many``), a simulated sensor once per target (its frame
carries that target's true cell). A Find
is declared for the target ``pending_target`` names (the unfound target most
likely at its cell); the robot judges it for that target. ``multi``:
``joint`` updates every unfound target at each Look and gives a planner of
N targets the factored belief (a planner of one target is driven one target
after another, every belief still updated); ``sequential`` searches one
target after another, looking for that target only.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import numpy as np

from lcom.model.actions import Action, Find, Look, Move
from lcom.model.belief import Belief
from lcom.model.correlation import CorrelatedEvidence
from lcom.model.factored import FactoredBelief
from lcom.model.grid import Direction, GridMap, Pose
from lcom.model.noise import NoiseModel
from lcom.model.observation_model import LCOM, EvidenceModel
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detection, Detector, Frame, Planner, Task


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


MULTI_MODES = ("joint", "sequential")


class SearchAgent:
    """The belief, the pose and the planner of one search (see the module docstring).

    Args:
        problem: the POMDP (map, fan, planning noise, rewards, γ).
        task: what to find and from where (``target_cell`` may be None on a robot).
        detector: h_L; ``reset(task, seed)`` is called here.
        planner: ``reset(problem, seed)`` is called here (and again when a search of one target hands over
            to the next).
        noise: g_L (or the evidence model when its mode is ``evidence``).
        seed: the episode seed (the detector and the planner get independent seeds from it).
        lcom: the observation model (built from ``problem`` if None).
        prior: the initial belief over cells (uniform if None); with several targets, one array for all
            or a list of one per target.
        multi: ``joint`` or ``sequential``, for tasks with several targets (see the module docstring).
        correlated: a correlated object (:class:`lcom.model.correlation.CorrelatedObject`) looked for beside
            the one target on every Look; its detection updates the target's belief (docs/design.md §10).
    """

    def __init__(self, problem: SearchProblem, task: Task, detector: Detector, planner: Planner, noise: NoiseModel,
                 seed: int = 0, lcom: LCOM | None = None, prior: np.ndarray | None = None, multi: str = "joint",
                 correlated: Any = None):
        pairs = task.pairs
        for expr, _ in pairs:
            if not expr or not str(expr).strip():
                raise ValueError(f"task {task.task_id} has an empty language expression; say what to find")
        if multi not in MULTI_MODES:
            raise ValueError(f"multi must be one of {', '.join(MULTI_MODES)}, got {multi!r}")
        self.problem, self.task, self.detector, self.planner, self.noise = problem, task, detector, planner, noise
        self.expressions = [str(e) for e, _ in pairs]
        self.target_cells = [tuple(c) if c is not None else None for _, c in pairs]
        self.n_targets, self.multi = len(pairs), multi
        if correlated is not None and self.n_targets != 1:
            raise ValueError(f"task {task.task_id} has {self.n_targets} targets; a correlated object goes with one")
        self.correlated = correlated
        self._c_evidence = None  # every look at the correlated object so far (CorrelatedEvidence)
        self.pose = problem.grid.check_pose(task.start)
        self.lcom = lcom or LCOM(problem)
        # noise=evidence: the look is the pair (z, c), explained by p(z, c | o) (docs/design.md §4b)
        self.evidence = EvidenceModel(problem, noise.evidence, self.lcom) if noise.evidence is not None else None
        # a correlated object's looks: its own fitted densities where the detector's calibration has them
        corr = getattr(noise, "correlated_evidence", None)
        self.c_evidence = (self.evidence if corr is None or corr is noise.evidence
                           else EvidenceModel(problem, corr, self.lcom))
        if self.n_targets == 1:
            self.belief: Belief | FactoredBelief = Belief(problem.grid, prior)
            self.beliefs: FactoredBelief | None = None
        else:
            priors = list(prior) if isinstance(prior, (list, tuple)) else [prior] * self.n_targets
            if len(priors) != self.n_targets:
                raise ValueError(f"task {task.task_id} has {self.n_targets} targets but {len(priors)} priors")
            self.beliefs = FactoredBelief([Belief(problem.grid, p) for p in priors])
            self.belief = self.beliefs
        for cell in self.target_cells:
            if cell is not None and not problem.grid.candidate_mask[problem.grid.flat(*cell)]:
                raise ValueError(f"task {task.task_id}: target cell {cell} cannot hold an object (wall)")
        known = [c for c in self.target_cells if c is not None]
        if len(set(known)) != len(known):
            raise ValueError(f"task {task.task_id}: two targets share a cell ({known}); targets need distinct cells")
        # a planner of N targets plans over the factored belief; any other searches one target at a time
        self.joint_planner = (self.n_targets > 1 and multi == "joint"
                              and int(getattr(planner, "max_targets", 1)) >= self.n_targets)
        self.current = 0  # the target a one-target-at-a-time search is after
        d_seed, self._planner_seed = episode_seeds(seed)
        detector.reset(task, d_seed)
        planner.reset(problem, self._planner_seed)
        self.pending: Action | None = None  # the action act() returned and the robot has not reported yet
        self.pending_target = 0  # the target the pending Find is declared for
        self.found = False  # every target found
        self.finds = 0
        self.last_detection: Detection | None = None

    @property
    def done(self) -> bool:
        """True once a Find was confirmed for every target."""
        return self.found

    def planner_belief(self) -> Belief | FactoredBelief:
        """What the planner plans with: the factored belief, or the belief of the target searched for now."""
        if self.beliefs is None or self.joint_planner:
            return self.belief
        return self.beliefs.beliefs[self.current]

    # ------------------------------------------------------------------ steps
    def act(self) -> Action:
        """The next action, from the planner; report its outcome before asking again."""
        if self.found:
            raise AgentError("the search is over (every target was found); start a new SearchAgent")
        if self.pending is not None:
            raise AgentError(f"report the outcome of {self.pending} (moved / observe / declared) before act()")
        action = self.planner.plan(self.planner_belief(), self.pose)
        if not isinstance(action, (Move, Look, Find)):
            raise TypeError(f"planner returned {action!r}; expected lcom.model.actions Move, Look or Find")
        if isinstance(action, Find) and self.beliefs is not None:
            # Find(X, Y) declares the cell for the unfound target most likely there (docs/design.md §9)
            self.pending_target = self.beliefs.owner(action.cell) if self.joint_planner else self.current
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
        self.planner.update(action, None, self.planner_belief(), self.pose)
        return {}

    def observe(self, frame: Frame) -> dict[str, Any]:
        """The robot looked (the pending Look): h_L → (z, c), g_L → noise, the belief update; returns the record.

        With several targets: one detection per target looked for, on the same frame; the record's
        z, c, sigma, tpr, tnr and repeat are lists over ``targets`` (the indices looked for).
        """
        action = self._expect(Look)
        if self.beliefs is None:
            if self.correlated is not None:
                rec, det = self._look_correlated(frame)
            else:
                rec, det = self._look(frame, self.task.language, self.belief)
            self.last_detection = det
            self.planner.update(action, det, self.belief, self.pose)
            return rec
        wanted = self.beliefs.unfound() if self.multi == "joint" else [self.current]
        many = getattr(self.detector, "detect_many", None)  # Detector's; a duck-typed detector may lack it
        if len(wanted) > 1 and getattr(self.detector, "needs_images", True) and callable(many):
            # an image detector reads no truth from the frame: one call for every expression (detect_many)
            found = many(frame, [self.expressions[i] for i in wanted], self.problem)
            if len(found) != len(wanted):
                raise TypeError(f"{type(self.detector).__name__}.detect_many returned {len(found)} detections for "
                                f"{len(wanted)} expressions; it must return one per expression, in order")
            dets = dict(zip(wanted, found))
        else:
            # a simulated sensor reads the truth from the frame: each target's own cell
            dets = {i: self.detector.detect(frame if frame.target_cell is None or self.target_cells[i] is None else
                                            replace(frame, target_cell=self.target_cells[i]),
                                            self.expressions[i], self.problem) for i in wanted}
        recs = [self._apply(dets[i], self.beliefs.beliefs[i]) for i in wanted]
        self.beliefs.looked[self.pose] = self.beliefs.looked.get(self.pose, 0) + 1
        self.last_detection = dets[wanted[0]]
        self.planner.update(action, None if self.joint_planner else dets.get(self.current), self.planner_belief(),
                            self.pose)
        out: dict[str, Any] = {k: [r[k] for r in recs] for k in ("z", "c", "sigma", "tpr", "tnr", "repeat")}
        out["targets"] = list(wanted)
        return out

    def _look(self, frame: Frame, language: str, belief: Belief) -> tuple[dict[str, Any], Detection]:
        """One detection of ``language`` and its update of ``belief`` (§4, §4b)."""
        det = self.detector.detect(frame, language, self.problem)
        return self._apply(det, belief), det

    def _look_correlated(self, frame: Frame) -> tuple[dict[str, Any], Detection]:
        """The target's and the correlated object's detections on one frame, and both updates of the belief.

        C's detection (z_C, c_C) goes through the same observation model as the target's (with noise=evidence,
        the densities fitted on C's own looks where the calibration has them), ℓ(y) =
        Pr(z_C, c_C | x_C = y), and multiplies b by L(x) = Σ_y ℓ(y) Pr(x_C = y | x_T = x) (COS-POMDP,
        :func:`lcom.model.correlation.correlated_likelihood`) at C's first look; later looks condition on
        all of C's looks at once (C is static: :class:`lcom.model.correlation.CorrelatedEvidence`). A
        simulated sensor reads C's true cell from
        the frame; where the room has no C it cannot simulate a look for it, and C is not looked for.
        """
        co, belief = self.correlated, self.belief
        many = getattr(self.detector, "detect_many", None)
        if getattr(self.detector, "needs_images", True) and callable(many):
            found = many(frame, [self.task.language, co.expression], self.problem)
            if len(found) != 2:
                raise TypeError(f"{type(self.detector).__name__}.detect_many returned {len(found)} detections for "
                                "2 expressions; it must return one per expression, in order")
            det, det_c = found
        else:
            det = self.detector.detect(frame, self.task.language, self.problem)
            det_c = (self.detector.detect(replace(frame, target_cell=co.cell), co.expression, self.problem)
                     if co.cell is not None else None)
        rec_c = None
        if det_c is not None:
            c = float(det_c.confidence)
            params = self.noise(c, is_null=det_c.cell is None)
            if self.pose not in belief.looked or self.problem.repeat_looks_informative:
                ell = (self.c_evidence.likelihood(self.pose, det_c.cell, c) if self.c_evidence is not None
                       else self.lcom.likelihood(self.pose, det_c.cell, params))
                outside = np.ones(ell.size, dtype=bool)
                outside[self.problem.view(self.pose)] = False
                if not outside.any():
                    raise ValueError("the view holds every cell of the map; a correlated object's absence has no "
                                     "likelihood there")
                if self._c_evidence is None:
                    grid = self.problem.grid
                    self._c_evidence = CorrelatedEvidence(co.kernel, grid.candidate_mask, grid.width, grid.height)
                belief.update(self._c_evidence.update(ell, float(ell[np.argmax(outside)])))
            rec_c = {"category": co.category, "z": list(det_c.cell) if det_c.cell is not None else None, "c": c}
        rec = self._apply(det, belief)
        rec["correlated"] = rec_c
        return rec, det

    def _apply(self, det: Detection, belief: Belief) -> dict[str, Any]:
        """The update of ``belief`` by one detection (§4, §4b); its record."""
        c = float(det.confidence)
        params = self.noise(c, is_null=det.cell is None)  # raises ConfidenceError on NaN/inf
        repeat = self.pose in belief.looked
        if not repeat or self.problem.repeat_looks_informative:
            if self.evidence is not None:
                belief.update(self.evidence.likelihood(self.pose, det.cell, c))
            else:
                belief.update(self.lcom.likelihood(self.pose, det.cell, params))
        belief.looked[self.pose] = belief.looked.get(self.pose, 0) + 1
        return {"z": list(det.cell) if det.cell is not None else None, "c": c, "sigma": params.sigma,
                "tpr": params.tpr, "tnr": params.tnr, "repeat": repeat}

    def declared(self, success: bool) -> dict[str, Any]:
        """The pending Find was judged (for ``pending_target``): a right one ends that target's search (the
        whole search once every target is found), a wrong one zeroes its cell in that target's belief."""
        action = self._expect(Find)
        self.finds += 1
        self.last_detection = None
        if self.beliefs is None:
            if success:
                self.found = True
            else:
                self.belief.zero(action.cell)
                self.planner.update(action, None, self.belief, self.pose)
            return {}
        i = self.pending_target
        if not success:
            self.beliefs.zero(i, action.cell)
            self.planner.update(action, None, self.planner_belief(), self.pose)
            return {}
        self.beliefs.mark_found(i, action.cell)
        self.found = self.beliefs.done
        if self.found:
            return {}
        if self.joint_planner:
            self.planner.update(action, None, self.planner_belief(), self.pose)
        else:  # the next target's search starts here, with a fresh planner (its own seed)
            self.current = self.beliefs.unfound()[0]
            seed = int(np.random.SeedSequence([self._planner_seed, self.current]).generate_state(1)[0])
            self.planner.reset(self.problem, seed)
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
