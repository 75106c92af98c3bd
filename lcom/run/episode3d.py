"""The search in 3D (docs/design.md §11): one step's agent, the episode loop, and a run's 3D episodes.

The loop of :mod:`lcom.run.episode` over voxels and 3D poses r = (x, y, θ, pitch, height)::

    agent = SearchAgent3D(problem, task, detector, planner, noise, seed)
    action = agent.act()          # Move(dir) | Tilt(up|down) | Crouch | Stand | Look | Find(X, Y, Z)
    Move:         agent.moved(env.move(task, pose, dir))   the 2D Move; pitch and height kept
    Tilt, height: agent.moved(problem.step(pose, action))  the camera's own joints
    Look:         agent.observe(env.observe(pose))         z a voxel of V(r) or NULL, c → g_L → Bayes over voxels
    Find:         agent.declared(voxel == the target's)    a wrong Find zeroes that voxel

The 2D modules are not touched by it: a run with ``env.dims=3`` (env=grid) calls :func:`episode_record`
for each episode instead of :func:`lcom.run.episode.run_episode`. Rewards are
:class:`lcom.model.problem3d.Rewards3` (Move and Tilt −1, Crouch/Stand −2) with the run's Look and Find
rewards; the Find limit and step cap are the run's ``limits``.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from lcom.model.actions import Look, Move
from lcom.model.fan import FanParams
from lcom.model.frustum import FrustumTable, Pose3
from lcom.model.noise import NoiseModel
from lcom.model.problem3d import Find3, Height, Rewards3, SearchProblem3D, Tilt, frustum_params
from lcom.model.voxel_belief import VoxelBelief
from lcom.model.voxel_observation import VoxelEvidenceModel
from lcom.plugin.host import PluginError
from lcom.plugin.interfaces import Detection, Detector, Environment, Planner, Task
from lcom.run.agent import AgentError, episode_seeds
from lcom.run.episode import EpisodeResult, Limits, repeats_informative
from lcom.run.factory import ConfigError, Search

#: what runs in 3D, for the refusal of a combination that does not
WORKS_3D = "env.dims=3 runs with detector=simulated or detector=perfect and planner=greedy"


class SearchAgent3D:
    """The voxel belief, the 3D pose and the planner of one search (:class:`lcom.run.agent.SearchAgent` in 3D)."""

    def __init__(self, problem: SearchProblem3D, task: Task, detector: Detector, planner: Planner,
                 noise: NoiseModel, seed: int = 0, prior: np.ndarray | None = None):
        if not task.language or not task.language.strip():
            raise ValueError(f"task {task.task_id} has an empty language expression; say what to find")
        self.problem, self.task, self.detector, self.planner, self.noise = problem, task, detector, planner, noise
        # noise=evidence: the look is the pair (z, c) over voxels (docs/design.md §4b, §11)
        self.evidence = (VoxelEvidenceModel(problem.lcom, noise.evidence) if noise.evidence is not None else None)
        self.pose = problem.table.check_pose(task.info.get("start3") or problem.start_pose(task.start))
        voxel = task.info.get("target_voxel")
        self.target_voxel = tuple(int(v) for v in voxel) if voxel is not None else None
        if self.target_voxel is not None and not problem.vmap.holdable[self.target_voxel[2], self.target_voxel[1],
                                                                       self.target_voxel[0]]:
            raise ValueError(f"task {task.task_id}: target voxel {self.target_voxel} cannot hold an object")
        self.belief = VoxelBelief(problem.vmap, prior)
        d_seed, p_seed = episode_seeds(seed)
        detector.reset(task, d_seed)
        planner.reset(problem, p_seed)
        self.pending = None
        self.found = False
        self.last_detection: Detection | None = None

    def act(self):
        """The next action, from the planner; report its outcome before asking again."""
        if self.found:
            raise AgentError("the search is over (the target was found); start a new SearchAgent3D")
        if self.pending is not None:
            raise AgentError(f"report the outcome of {self.pending} before act()")
        action = self.planner.plan(self.belief, self.pose)
        if not isinstance(action, (Move, Tilt, Height, Look, Find3)):
            raise TypeError(f"planner returned {action!r} in a search in 3D; expected Move, Tilt, Height, Look or "
                            "Find3 (lcom.model.problem3d)")
        self.pending = action
        return action

    def _expect(self, kinds: tuple[type, ...]):
        if not isinstance(self.pending, kinds):
            raise AgentError(f"{' / '.join(k.__name__ for k in kinds)} was not the pending action "
                             f"(pending: {self.pending})")
        action, self.pending = self.pending, None
        return action

    def moved(self, pose: Pose3) -> None:
        """The pending Move, Tilt or Height was executed and reached ``pose``."""
        action = self._expect((Move, Tilt, Height))
        self.pose = self.problem.table.check_pose(pose)
        self.last_detection = None
        self.planner.update(action, None, self.belief, self.pose)

    def observe(self, frame) -> dict[str, Any]:
        """The pending Look: h_L → (z, c), g_L → noise, Bayes over voxels; returns the record."""
        action = self._expect((Look,))
        det = self.detector.detect(frame, self.task.language, self.problem)
        c = float(det.confidence)
        params = self.noise(c, is_null=det.cell is None)
        repeat = self.pose in self.belief.looked
        if not repeat or self.problem.repeat_looks_informative:
            z = tuple(int(v) for v in det.cell) if det.cell is not None else None
            self.belief.update(self.evidence.likelihood(self.pose, z, c) if self.evidence is not None
                               else self.problem.lcom.likelihood(self.pose, z, params))
        self.belief.looked[self.pose] = self.belief.looked.get(self.pose, 0) + 1
        self.last_detection = det
        self.planner.update(action, det, self.belief, self.pose)
        return {"z": list(det.cell) if det.cell is not None else None, "c": c, "sigma": params.sigma,
                "tpr": params.tpr, "tnr": params.tnr, "repeat": repeat}

    def declared(self, success: bool) -> None:
        """The pending Find was judged: a right one ends the search, a wrong one zeroes its voxel."""
        action = self._expect((Find3,))
        self.last_detection = None
        if success:
            self.found = True
            return
        self.belief.zero(action.voxel)
        self.planner.update(action, None, self.belief, self.pose)


def run_episode3d(task: Task, env: Environment, detector: Detector, planner: Planner, noise: NoiseModel,
                  problem: SearchProblem3D, seed: int, limits: Limits | None = None, trace: bool = True,
                  prior: np.ndarray | None = None) -> EpisodeResult:
    """One search in 3D; the record's trace has each step's pose (x, y, θ, pitch index, height index), its
    pitch (degrees) and camera height (metres), the action, z (a voxel or null) and c."""
    limits = limits or Limits()
    env.reset(task)
    agent = SearchAgent3D(problem, task, detector, planner, noise, seed, prior)
    r, params = problem.rewards, problem.table.params
    res = EpisodeResult(task.task_id, seed, False, 0)
    tilts = heights = 0
    t0 = time.perf_counter()
    disc = 1.0
    for step in range(limits.max_steps):
        if limits.max_seconds is not None and time.perf_counter() - t0 > limits.max_seconds:
            res.end = "max_seconds"
            break
        pose = agent.pose
        action = agent.act()
        rec: dict[str, Any] = {"t": step, "pose": list(pose), "pitch": params.pitches_deg[pose.pitch],
                               "height": params.heights[pose.height], "action": str(action)}
        if isinstance(action, Move):
            p2 = env.move(task, pose.pose2d, action.direction)
            agent.moved(Pose3(p2.x, p2.y, p2.theta, pose.pitch, pose.height))
            reward = r.move
            res.moves += 1
        elif isinstance(action, (Tilt, Height)):
            agent.moved(problem.step(pose, action))
            reward = r.tilt if isinstance(action, Tilt) else r.height
            tilts += isinstance(action, Tilt)
            heights += isinstance(action, Height)
        elif isinstance(action, Look):
            rec.update(agent.observe(env.observe(pose)))
            reward = r.look
            res.looks += 1
        else:
            correct = agent.target_voxel is not None and action.voxel == agent.target_voxel
            agent.declared(correct)
            reward = r.find_success if correct else r.find_failure
            res.finds += 1
            res.success = correct
        res.actions += 1
        res.reward += reward
        res.discounted_return += disc * reward
        disc *= problem.discount
        if trace:
            rec.update(reward=reward, entropy=round(agent.belief.entropy(), 6))
            res.trace.append(rec)
        if res.success:
            res.end = "found"
            break
        if res.finds >= limits.max_finds:
            res.end = "max_finds"
            break
    else:
        res.end = "max_steps"
    res.seconds = time.perf_counter() - t0
    res.extra = {"tilts": tilts, "height_changes": heights}
    return res


# ---------------------------------------------------------------- a run's 3D episodes (lcom.run.app)
def check_search3d(cfg, search: Search) -> None:
    """Refuse, in one line, a run with ``env.dims=3`` that the 3D search cannot do (naming what works)."""
    parts = [("detector", search.detector_name, search.detector_class), ("planner", search.planner_name,
                                                                         type(search.planner))]
    for key, name, cls in parts:
        if 3 not in tuple(getattr(cls, "dims", (2,))):
            raise ConfigError(f"{key}={name} has no search in 3D; {WORKS_3D}")
    checks = [(int(cfg.get("targets", 1)) != 1, "targets=1"), (float(cfg.hint_confidence) > 0, "hint_confidence=0"),
              (str(cfg.get("correlated", "none")) != "none", "correlated=none"),
              (bool(cfg.record) or cfg.viz is not None, "record=false viz=null")]
    for bad, fix in checks:
        if bad:
            raise ConfigError(f"env.dims=3 searches for one target with no hints, correlated object, recording or "
                              f"live view; use {fix}")
    frustum_params(search_fan(cfg))  # the 3D camera of cfg.fan, refused here if it cannot be one


def search_fan(cfg):
    """The run's ``fan`` section as :class:`lcom.model.fan.FanParams`."""
    from omegaconf import OmegaConf

    return FanParams(**OmegaConf.to_container(cfg.fan, resolve=True))


def problem3d(search: Search, task: Task, detector, noise: NoiseModel) -> SearchProblem3D:
    """The 3D POMDP of ``task`` under the run's config: V from the task's own table when it is the run's camera
    (the environment chose the target with it), R = Rewards3 with the run's Look and Find rewards."""
    cfg = search.cfg
    params = frustum_params(search_fan(cfg))
    table = task.info.get("frustum")
    if not (isinstance(table, FrustumTable) and table.params == params and table.vmap == task.scene):
        key = ("frustum", task.scene, params)
        table = search._fans.get(key)
        if table is None:
            table = search._fans[key] = FrustumTable(task.scene, params)
    rw = cfg.rewards
    rewards = Rewards3(look=float(rw.look), find_success=float(rw.find_success), find_failure=float(rw.find_failure))
    return SearchProblem3D(table, noise.planning_params, rewards, float(cfg.discount), float(cfg.delta),
                           repeats_informative(detector, str(cfg.repeat_looks)))


def episode_record(search: Search, task: Task, detector, noise: NoiseModel, seed: int) -> dict:
    """One 3D episode as an episodes.jsonl record (``dims``, ``target_voxel``, SPL_geo's 3D ``lower_bound``);
    a plugin's exception becomes a failed-episode record, as in 2D."""
    problem = problem3d(search, task, detector, noise)
    voxel = task.info.get("target_voxel")
    extra = {"dims": 3, "target_voxel": list(voxel) if voxel is not None else None,
             "lower_bound": problem.lower_bound(problem.start_pose(task.start), tuple(voxel)) if voxel else -1}
    try:
        res = run_episode3d(task, search.env, detector, search.planner, noise, problem, seed, search.limits,
                            bool(search.cfg.traces))
        rec = res.to_dict()
    except (PluginError, ConfigError):
        raise
    except Exception as e:  # keep the other episodes: record this one as failed, with the reason
        rec = {"task_id": task.task_id, "seed": seed, "success": False, "actions": 0, "seconds": 0.0,
               "end": "error", "error": f"{type(e).__name__}: {e}", "trace": []}
    rec.update(extra, hints=[])
    return rec
