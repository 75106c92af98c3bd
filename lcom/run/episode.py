"""The episode loop of docs/design.md §1: plan → act → (look: h_L → g_L → Bayes) → repeat.

One call of :func:`run_episode` is one search in an :class:`Environment`: a
client of :class:`lcom.run.agent.SearchAgent` (the one implementation of a step)
that drives the simulated robot, judges Finds, and keeps rewards and limits. It returns an
:class:`EpisodeResult` with a per-step trace (pose, action, z, c, the noise
g_L chose, belief entropy, reward) that is identical for identical seeds.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from lcom.model.actions import Look, Move
from lcom.model.noise import NoiseModel
from lcom.model.observation_model import LCOM
from lcom.model.problem import SearchProblem
from lcom.plugin.interfaces import Detector, Environment, Planner, Task, group_tasks
from lcom.run.agent import SearchAgent
from lcom.run.rundir import read_episodes


@dataclass(frozen=True)
class Limits:
    """Episode limits: the paper's 10 Finds (and 5 minutes), plus a step cap for determinism."""

    max_finds: int = 10
    max_steps: int = 100
    max_seconds: float | None = None

    def __post_init__(self) -> None:
        if self.max_finds < 1 or self.max_steps < 1:
            raise ValueError(f"limits need max_finds >= 1 and max_steps >= 1, got {self}")


@dataclass
class EpisodeResult:
    """One result record (a JSONL line)."""

    task_id: str
    seed: int
    success: bool
    actions: int
    moves: int = 0
    looks: int = 0
    finds: int = 0
    reward: float = 0.0
    discounted_return: float = 0.0
    seconds: float = 0.0
    end: str = ""  # found | max_finds | wrong_finds | max_steps | max_seconds | error
    error: str | None = None
    trace: list = field(default_factory=list)
    extra: dict = field(default_factory=dict)
    targets: int = 1  # targets in the task; success means every one was found
    found: list = field(default_factory=list)  # per target: found (tasks with several targets)

    def to_dict(self) -> dict:
        d = asdict(self)
        if self.targets == 1:  # a one-target record keeps the one-target fields only
            del d["targets"], d["found"]
        return d


def run_task(env: Environment, seed: int, task_id: str, episodes, targets: int = 1) -> Task | None:
    """Task ``task_id`` as ``env`` makes it from a run's ``seed``, or None; ``episodes`` the run's episodes.jsonl.

    A run's config does not hold ``tasks`` (a run may be resumed with more), so the suite's default count is
    tried first, then as many tasks as the run finished (a run takes the suite's tasks in order).
    """
    tasks = tasks_with_targets(env, None, seed, targets)
    task = next((t for t in tasks if t.task_id == task_id), None)
    if task is None:
        n = len({tid for (role, tid, _) in read_episodes(Path(episodes)) if role == "main"})
        if n > len(tasks):
            task = next((t for t in tasks_with_targets(env, n, seed, targets) if t.task_id == task_id), None)
    return task


def tasks_with_targets(env: Environment, n: int | None, seed: int, targets: int = 1) -> list[Task]:
    """The first ``n`` tasks of ``env``'s suite with ``targets`` objects each (docs/design.md §9).

    One target: ``env.tasks(n, seed)`` as it is. Several: an environment whose ``tasks`` takes
    ``targets`` draws them; any other's one-target tasks are grouped by :func:`group_tasks`
    (``n`` None: every group the whole suite makes).
    """
    import inspect

    if targets == 1:
        return list(env.tasks(n, seed))
    if "targets" in inspect.signature(env.tasks).parameters:
        return list(env.tasks(n, seed, targets=targets))
    want = None if n is None else n * targets
    while True:
        singles = list(env.tasks(want, seed))
        out = group_tasks(singles, targets)
        if want is None or len(out) >= n or len(singles) < want:
            return out if n is None else out[:n]
        want *= 2  # scenes with fewer objects than targets were dropped: ask for more


REPEAT_POLICIES = ("auto", "independent", "skip")


def repeats_informative(detector: Detector, policy: str) -> bool:
    """Whether a second look from the same pose updates the belief.

    ``independent``: always (the paper's model); ``skip``: never; ``auto``:
    only for detectors that declare ``independent_repeats`` (simulated sensors).
    """
    if policy not in REPEAT_POLICIES:
        raise ValueError(f"repeat_looks must be one of {', '.join(REPEAT_POLICIES)}, got {policy!r}")
    return policy == "independent" or (policy == "auto" and bool(getattr(detector, "independent_repeats", False)))


def run_episode(
    task: Task,
    env: Environment,
    detector: Detector,
    planner: Planner,
    noise: NoiseModel,
    problem: SearchProblem,
    seed: int,
    limits: Limits = Limits(),
    trace: bool = True,
    lcom: LCOM | None = None,
    prior: np.ndarray | None = None,
    observers: Sequence[Any] = (),
    multi: str = "joint",
    correlated: Any = None,
) -> EpisodeResult:
    """Run one search; exceptions from plugins propagate (the batch runner records them).

    ``prior`` is the initial belief (e.g. from :func:`lcom.model.hints.hint_prior`); uniform if None.
    A task with N ≥ 2 targets (docs/design.md §9) ends when every target is found, after N wrong
    Finds, after ``limits.max_finds`` Finds or at the step/time limit; each Find is judged for the
    target it was declared for (``multi``: how the targets are searched, see :mod:`lcom.run.agent`).
    ``observers`` see the episode as it goes: ``episode(task, problem, seed,
    belief, prior)`` once, ``frame(t, frame)`` at each Look, ``step(record,
    belief, detection)`` after each action (:class:`lcom.run.recording.Recorder`
    writes an MCAP log, :class:`lcom.run.viz.RerunView` a live view).
    """
    if not task.language or not task.language.strip():
        raise ValueError(f"task {task.task_id} has an empty language expression; say what to find")
    env.reset(task)
    agent = SearchAgent(problem, task, detector, planner, noise, seed, lcom, prior, multi=multi, correlated=correlated)
    for o in observers:
        o.episode(task, problem, seed, agent.belief.probs, prior)
    r = problem.rewards
    n = agent.n_targets
    res = EpisodeResult(task.task_id, seed, False, 0, targets=n, found=[False] * n if n > 1 else [])
    wrong = 0
    t0 = time.perf_counter()
    disc = 1.0
    for step in range(limits.max_steps):
        if limits.max_seconds is not None and time.perf_counter() - t0 > limits.max_seconds:
            res.end = "max_seconds"
            break
        pose = agent.pose
        action = agent.act()
        rec: dict[str, Any] = {"t": step, "pose": list(pose), "action": str(action)}
        if isinstance(action, Move):
            agent.moved(env.move(task, pose, action.direction))
            reward = r.move
            res.moves += 1
        elif isinstance(action, Look):
            frame = env.observe(pose)
            for o in observers:
                o.frame(step, frame)
            rec.update(agent.observe(frame))
            reward = r.look
            res.looks += 1
        else:  # Find (the agent refuses anything else)
            i = agent.pending_target
            correct = action.cell == tuple(agent.target_cells[i])
            agent.declared(correct)
            reward = r.find_success if correct else r.find_failure
            res.finds += 1
            if n == 1:
                res.success = correct
            else:
                rec["target"] = i
                res.found[i] = res.found[i] or correct
                wrong += not correct
                res.success = all(res.found)
        res.actions += 1
        res.reward += reward
        res.discounted_return += disc * reward
        disc *= problem.discount
        if trace or observers:
            rec.update(reward=reward, entropy=round(agent.belief.entropy(), 6))
        if trace:
            res.trace.append(rec)
        for o in observers:
            o.step(rec, agent.belief.probs, agent.last_detection)
        if res.success:
            res.end = "found"
            break
        if res.finds >= limits.max_finds:
            res.end = "max_finds"
            break
        if n > 1 and wrong >= n:
            res.end = "wrong_finds"
            break
    else:
        res.end = "max_steps"
    res.seconds = time.perf_counter() - t0
    return res
