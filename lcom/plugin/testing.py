"""Conformance checkers that plugin authors run on their plugins (and our tests run on ours).

    from lcom.plugin.testing import check_detector, check_planner, check_environment
    check_detector(MyDetector(), env=my_env)      # raises ConformanceError naming what broke

Each checker exercises the contract of :mod:`lcom.plugin.interfaces` on a small
problem and raises :class:`ConformanceError` with what to fix.
"""

from __future__ import annotations

import math

import numpy as np

from lcom.model.actions import Find, Look, Move
from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.navigation import bfs, poses_seeing
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.host import build, get_plugin_host
from lcom.plugin.interfaces import Detection, Detector, Environment, Planner, Task

_ROOM = """
##########
#........#
#..==....#
#........#
#....#...#
#....#...#
#........#
#.=......#
#........#
##########
"""


class ConformanceError(AssertionError):
    """A plugin breaks the lcom contract."""


def _fail(what: str) -> None:
    raise ConformanceError(what)


def small_problem(grid: GridMap | None = None, fan: FanParams | None = None) -> SearchProblem:
    """A 10×10 walled room with furniture and an interior wall (or ``grid``)."""
    grid = grid or GridMap.from_text(_ROOM)
    return SearchProblem(grid, FanTable(grid, fan or FanParams()), NoiseParams(0.827, 0.6, 0.9))


def check_environment(env: Environment, n: int = 2, seed: int = 0) -> list[Task]:
    """tasks() is seeded and valid; observe() returns a Frame for the start pose."""
    a, b = list(env.tasks(n, seed)), list(env.tasks(n, seed))
    if not a:
        _fail("tasks(n, seed) returned no task")
    if [(t.task_id, t.start, t.target_cell, t.language) for t in a] != [
        (t.task_id, t.start, t.target_cell, t.language) for t in b
    ]:
        _fail("tasks(n, seed) is not reproducible: the same seed gave different tasks")
    for t in a:
        t.grid.check_pose(t.start)
        if not t.grid.candidate_mask[t.grid.flat(*t.target_cell)]:
            _fail(f"task {t.task_id}: target {t.target_cell} is on a wall")
        if not t.language.strip():
            _fail(f"task {t.task_id}: empty language")
        env.reset(t)
        fr = env.observe(t.start)
        if tuple(fr.pose) != tuple(t.start):
            _fail(f"observe(pose) returned a frame for {fr.pose}, not {t.start}")
        if env.renders_images and (fr.rgb is None or fr.depth is None or fr.camera is None):
            _fail("renders_images is True but the frame lacks rgb, depth or camera")
    return a


def check_detector(
    detector: Detector, env: Environment | None = None, looks: int = 6, seed: int = 0,
    require_detection: bool = True,
) -> list[Detection]:
    """Detections are well-formed (z ∈ V or None, finite confidence) and reproducible per seed.

    The looks are the start pose's four headings and poses whose fan region
    holds the target (nearest first, by BFS from the start), so the check
    sees detections and not only NULLs; with ``require_detection`` a detector
    that reports NULL on every one of them fails (it would never find anything).
    """
    if env is None:
        if detector.needs_images:
            _fail("this detector needs images: pass an image environment, e.g. check_detector(det, env=HouseholdEnv())")
        env = build(get_plugin_host().environments.get("grid"), {"n_tasks": 1})  # through the registry
    if detector.needs_images and not env.renders_images:
        _fail("detector.needs_images is True but the environment renders no images")
    task = list(env.tasks(1, seed))[0]
    problem = SearchProblem(task.grid, FanTable(task.grid), NoiseParams(0.827, 0.6, 0.9))
    heading = [Pose(task.start.x, task.start.y, t) for t in range(4)]
    dist, _ = bfs(task.grid, task.start)
    seeing = [int(i) for i in poses_seeing(problem.fan, task.target_cell) if dist[int(i)] >= 0]
    seeing.sort(key=lambda i: (int(dist[i]), i))
    viewing = [problem.fan.pose_of(i) for i in seeing[: max(1, looks - len(heading))]]
    poses = list(dict.fromkeys(heading + viewing))

    def run_once() -> list[Detection]:
        env.reset(task)
        detector.reset(task, seed)
        return [detector.detect(env.observe(p), task.language, problem) for p in poses]

    first, second = run_once(), run_once()
    for p, d in zip(poses, first):
        if not isinstance(d, Detection):
            _fail(f"detect() must return lcom.plugin.interfaces.Detection, got {type(d).__name__}")
        if not isinstance(d.confidence, (float, int)) or not math.isfinite(d.confidence):
            _fail(f"confidence must be a finite number for every look (nulls included), got {d.confidence!r}")
        if d.cell is not None:
            if not problem.fan.contains(p, tuple(d.cell)):
                _fail(f"z = {d.cell} is not in V of pose {tuple(p)}: snap it with lcom.model.projection.snap_to_view")
    for d1, d2 in zip(first, second):
        if (d1.cell, round(float(d1.confidence), 9)) != (d2.cell, round(float(d2.confidence), 9)):
            _fail("detections are not reproducible: reset(task, seed) with the same seed gave different results")
    if require_detection and all(d.cell is None for d in first):
        n_in = sum(problem.fan.contains(p, task.target_cell) for p in poses)
        _fail(f"every look returned NULL, {n_in} of them from poses whose view holds the target "
              f"{task.target_cell}: the check exercised no detection (pass require_detection=False for a "
              "detector that may legitimately see nothing here)")
    return first


def check_planner(planner: Planner, problem: SearchProblem | None = None, seed: int = 0, steps: int = 30) -> None:
    """Actions are valid and reproducible; a point-mass belief on a visible cell gets Found."""
    problem = problem or small_problem()
    grid = problem.grid
    start = next(iter(grid.free_poses()))

    def rollout(belief: Belief) -> list:
        planner.reset(problem, seed)
        pose, acts = start, []
        for _ in range(steps):
            a = planner.plan(belief, pose)
            acts.append(a)
            if isinstance(a, Move):
                if a.direction not in (0, 1, 2, 3):
                    _fail(f"Move direction {a.direction} is not N/E/S/W")
                pose = grid.move(pose, a.direction)
            elif isinstance(a, Find):
                if not grid.in_bounds(a.x, a.y) or not grid.candidate_mask[grid.flat(a.x, a.y)]:
                    _fail(f"Find({a.x},{a.y}) is not a candidate cell")
                return acts
            elif not isinstance(a, Look):
                _fail(f"plan() returned {a!r}; return lcom.model.actions Move, Look or Find")
            planner.update(a, None, belief, pose)
        return acts

    uniform = rollout(Belief(grid))
    if uniform != rollout(Belief(grid)):
        _fail("plan() is not reproducible: the same seed gave different actions")
    target = grid.unflat(int(np.flatnonzero(problem.fan.view_counts() > 0)[-1]))
    prior = np.zeros(grid.n_cells)
    prior[grid.flat(*target)] = 1.0
    acts = rollout(Belief(grid, prior))
    if not acts or acts[-1] != Find(*target):
        _fail(f"with all belief on {target} the planner did not Find it within {steps} steps: {[str(a) for a in acts]}")
