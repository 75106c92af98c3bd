"""``run(cfg)``: a batch of search episodes from one composed config.

Each finished episode is appended to ``episodes.jsonl`` at once (a crash
loses nothing); a rerun in the same output directory skips the episodes
already there (``resume``). The directory remembers the resolved config of
its episodes (``run_config.json``, all but the keys that only choose which
episodes run): a rerun with another config is refused, never mixed. One run
at a time writes a directory, and a line a killed job left unreadable is moved
to ``episodes.corrupt.jsonl`` and its episode run again (lcom.run.rundir).
The summary (this invocation's tasks and repeats only) goes to
``summary.csv`` and stdout.
"""

from __future__ import annotations

import csv
import json
import os
import zlib
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from lcom.model.expressions import join_expressions, split_expressions
from lcom.model.grid import GridMap, Pose
from lcom.model.metrics import format_table, summarise
from lcom.model.navigation import geometric_lower_bound
from lcom.model.observation_model import LCOM
from lcom.plugin.host import PluginError
from lcom.plugin.interfaces import Environment, Frame, Task
from lcom.run.agent import SearchAgent
from lcom.run.config import check_values, compose
from lcom.run.episode import repeats_informative, run_episode, tasks_with_targets
from lcom.run.episode3d import check_search3d, episode_record
from lcom.run.extras import check_run
from lcom.run.factory import ConfigError, build_search, perfect_reference
from lcom.run.recording import Recorder
from lcom.run.rundir import RunLock, prepare, resume_note, say
from lcom.run.viz import RerunView

if TYPE_CHECKING:
    from omegaconf import DictConfig


def episode_seed(seed: int, task_id: str, repeat: int) -> int:
    """Seed of one episode: a function of the run seed, the task and the repeat only."""
    return int(np.random.SeedSequence([seed, zlib.crc32(task_id.encode()), repeat]).generate_state(1)[0])


#: config keys that do not change an episode's result: a rerun may differ in them and still resume
#: (``tasks`` and ``repeats`` only choose which episodes run; each is keyed by task and repeat)
_NOT_IN_FINGERPRINT = ("tasks", "repeats", "quiet", "resume", "output_dir", "traces", "record", "viz", "viz_spawn")


def run_fingerprint(cfg: DictConfig) -> dict:
    """The resolved config that decides what each episode of a run is (written to run_config.json)."""
    from omegaconf import OmegaConf

    d = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(d, dict)
    if d.get("targets", 1) == 1:  # one target: multi has no say, and the run's record is the one-target one
        d.pop("targets", None)
        d.pop("multi", None)
    return {k: v for k, v in d.items() if k not in _NOT_IN_FINGERPRINT and k != "hydra"}


def agent_from_config(grid: GridMap, language: str | list[str], start: Pose, overrides: list[str] | tuple = (),
                      seed: int = 0, target_cell=None, task_id: str = "robot") -> SearchAgent:
    """A SearchAgent from a map, an expression, a start pose and the usual overrides (``detector=hu``,
    ``planner=pouct``, ``noise=evidence``, ``fan.max_range=3`` ...), composed as ``python -m lcom`` composes them.

    The grid's resolution (e.g. 0.6 m for Spot's steps) is the map's; the fan comes from the config.
    With ``targets=N`` among the overrides, ``language`` names N objects ("the red mug and the blue
    book", split by :func:`lcom.model.expressions.split_expressions`) and ``target_cell``, if given,
    is a list of their N cells. ``language`` may also be a list of expressions, one per target
    (``targets`` is then their number).
    """
    exprs = None if isinstance(language, str) else [str(e) for e in language]
    if exprs is not None and not any(str(o).lstrip("+").split("=", 1)[0] == "targets" for o in overrides):
        overrides = [*overrides, f"targets={len(exprs)}"]
    cfg = compose(["env=grid", *overrides])  # env is unused here: the robot is the environment
    n = int(cfg.get("targets", 1))
    if exprs is not None:
        if len(exprs) != n:
            raise ValueError(f"{len(exprs)} expressions but targets={n}; send {n} expressions or drop targets=")
        language = exprs[0] if n == 1 else join_expressions(exprs)
    s = build_search(cfg)
    if n == 1:
        task = Task(str(task_id), grid, Pose(*start), tuple(target_cell) if target_cell is not None else None,
                    language)
    else:
        exprs = exprs or split_expressions(language, n)
        cells = [tuple(c) for c in target_cell] if target_cell is not None else [None] * n
        if len(cells) != n:
            raise ValueError(f"targets={n} needs {n} target cells, got {len(cells)}")
        task = Task(str(task_id), grid, Pose(*start), cells[0], language, targets=tuple(zip(exprs, cells)))
    agent = SearchAgent(s.problem(grid), task, s.detector, s.planner, s.noise, seed=seed,
                        multi=str(cfg.get("multi", "joint")))
    agent.names = {"detector": s.detector_name, "planner": s.planner_name, "noise": s.noise.mode}
    return agent


def run(cfg: DictConfig, output_dir: str | None = None) -> dict:
    """Run the configured batch; returns the summary dict (also written to summary.csv).

    Before any work: every value against its range (lcom.run.config.RANGES) and the extras it needs
    (lcom.run.extras); then the run directory is locked for this run alone and readied
    (lcom.run.rundir: resume=wait waits for another writer, resume=false moves the earlier run aside).
    """
    check_values(cfg)
    check_run(cfg)
    if cfg.viz not in (None, "rerun"):
        raise ConfigError(f"viz={cfg.viz!r} is not a viewer; use viz=rerun (or viz=null for none)")
    out = Path(output_dir or cfg.get("output_dir") or os.getcwd())
    with RunLock(out, wait=cfg.resume == "wait"):
        done = prepare(out, run_fingerprint(cfg), cfg.resume)
        return _run_locked(cfg, out, done)


def _run_locked(cfg: DictConfig, out: Path, done: dict) -> dict:
    """:func:`run` in its locked run directory ``out``, whose finished episodes are ``done``."""
    search = build_search(cfg, env=True)
    env, detector, planner, noise, limits = search.env, search.detector, search.planner, search.noise, search.limits
    dims = int(getattr(env, "dims", 2))  # 3: the search over voxels of lcom.run.episode3d (docs/design.md §11)
    if dims == 3:
        check_search3d(cfg, search)
    elif 2 not in tuple(getattr(planner, "dims", (2,))):  # e.g. planner=greedy planner.sweep=true
        raise ConfigError(getattr(planner, "why_3d", f"planner={search.planner_name} searches only in 3D; "
                                                     "use env.dims=3"))
    perfect, perfect_noise = perfect_reference() if cfg.spl_reference else (None, None)

    jsonl = out / "episodes.jsonl"
    n_targets = int(cfg.get("targets", 1))
    if n_targets > 1 and cfg.hint_confidence > 0:
        raise ConfigError(f"hint_confidence={cfg.hint_confidence} gives one target's hints; use targets=1 with hints, "
                          f"or hint_confidence=0 with targets={n_targets}")
    if n_targets > 1 and (cfg.record or cfg.viz is not None):
        raise ConfigError(f"record and viz show one target's search; use targets=1 with them, or record=false "
                          f"viz=null with targets={n_targets}")
    tasks = tasks_with_targets(env, cfg.tasks, cfg.seed, n_targets)
    if not tasks:
        raise ConfigError(f"env={search.env_name} has no task with {n_targets} targets; use fewer targets")
    roles_run = ("main", "perfect") if perfect is not None else ("main",)
    note = resume_note(done, [(r, t.task_id, rp) for rp in range(cfg.repeats) for t in tasks for r in roles_run])
    if note:  # "resuming: 4 of 4 episodes already done (same config)"
        say(note)
    repeats_informative(detector, cfg.repeat_looks)  # validate before the first episode
    meta = {"env": search.env_name, "detector": search.detector_label, "planner": search.planner_name,
            "noise": noise.mode}
    progress = _progress(len(tasks) * cfg.repeats, quiet=cfg.quiet)
    try:
        with jsonl.open("a", encoding="utf-8") as f:
            for repeat in range(cfg.repeats):
                for task in tasks:
                    fan = search.fan(task.grid) if dims == 2 else None
                    seed = episode_seed(cfg.seed, task.task_id, repeat)
                    roles = [("main", detector, noise)]
                    if perfect is not None:
                        roles.append(("perfect", perfect, perfect_noise))
                    for role, det, nm in roles:
                        key = (role, task.task_id, repeat)
                        if key in done:
                            continue
                        if dims == 3:
                            rec = episode_record(search, task, det, nm, seed)
                            rec.update(meta, role=role, repeat=repeat)
                            _write(f, rec)
                            done[key] = rec
                            continue
                        problem = search.problem(task.grid, fan, detector=det, noise=nm)
                        hints, prior = search.hints(task)
                        observers = _observers(cfg, out, task, repeat) if role == "main" else []
                        try:
                            rec = _one(task, env, det, planner, nm, problem, seed, limits, cfg.traces, prior,
                                       observers, multi=str(cfg.get("multi", "joint")),
                                       correlated=search.correlated(task) if role == "main" else None)
                        finally:
                            for o in observers:
                                o.close()
                        rec["hints"] = [h.text for h in hints]
                        rec.update(meta, role=role, repeat=repeat, lower_bound=_lower_bound(fan, task))
                        _write(f, rec)
                        done[key] = rec
                    progress.update(1)
    finally:
        progress.close()
        env.close()

    # only this invocation's episodes (a resume with fewer tasks or repeats reports those only)
    wanted = {(t.task_id, rp) for rp in range(cfg.repeats) for t in tasks}
    main_recs = [r for (role, t, rp), r in done.items() if role == "main" and (t, rp) in wanted]
    ref = ({(t, rp): r for (role, t, rp), r in done.items() if role == "perfect" and (t, rp) in wanted}
           if cfg.spl_reference else None)
    summary = summarise(main_recs, ref)
    summary.update(meta, config=f"{search.detector_name}/{search.planner_name}/{noise.mode}")
    with (out / "summary.csv").open("w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=list(summary))
        w.writeheader()
        w.writerow(summary)
    if not cfg.quiet:
        print(format_table([summary]))
        errs = [r for r in main_recs if r.get("error")]
        for r in errs[:5]:
            print(f"episode {r['task_id']} (repeat {r['repeat']}) failed: {r['error']}")
        print(f"episodes: {jsonl}\nsummary:  {out / 'summary.csv'}")
    return summary


def _write(f, rec: dict) -> None:
    """One episode's line, on disk before the next episode starts."""
    f.write(json.dumps(rec) + "\n")
    f.flush()
    os.fsync(f.fileno())


class _GroundTruthView(Environment):
    """An environment seen by a detector that needs no images: frames carry only the truth.

    Spares the renderer for the simulated and perfect sensors (e.g. SPL's
    reference runs on env=household); moves still go through the real env.
    """

    def __init__(self, env: Environment):
        self.env, self._task = env, None

    def tasks(self, n, seed):
        return self.env.tasks(n, seed)

    def reset(self, task) -> None:
        self._task = task

    def observe(self, pose) -> Frame:
        return Frame(pose=pose, target_cell=self._task.target_cell)

    def move(self, task, pose, direction):
        return self.env.move(task, pose, direction)

    def hints(self, task):
        return self.env.hints(task)


def _observers(cfg: DictConfig, out: Path, task, repeat: int) -> list:
    """The episode's observers: the MCAP recorder (record=true) and the live view (viz=rerun)."""
    obs = []
    if cfg.record:
        obs.append(Recorder(out / "recordings" / f"{task.task_id}_r{repeat}.mcap", config=run_fingerprint(cfg),
                            repeat=repeat))
    if cfg.viz is not None:
        obs.append(RerunView(None if cfg.viz_spawn else out / "viz" / f"{task.task_id}_r{repeat}.rrd",
                             spawn=bool(cfg.viz_spawn), name=f"lcom {task.task_id} r{repeat}"))
    return obs


def _lower_bound(fan, task) -> int:
    """SPL_geo's l_i: one target's geometric bound; several: the largest one's, plus a Find for each other
    target (every target needs its own Find; one Look may see them all)."""
    bounds = [geometric_lower_bound(fan, task.start, cell) for _, cell in task.pairs]
    if any(b <= 0 for b in bounds):
        return min(bounds)
    return max(bounds) + len(bounds) - 1


def _one(task, env, detector, planner, noise, problem, seed, limits, traces, prior=None, observers=(),
         multi: str = "joint", correlated=None) -> dict:
    """One episode as a record; a plugin's exception becomes a failed-episode record."""
    if not getattr(detector, "needs_images", True):
        env = _GroundTruthView(env)
    try:
        res = run_episode(task, env, detector, planner, noise, problem, seed, limits, traces, LCOM(problem), prior,
                          observers, multi=multi, correlated=correlated)
        return res.to_dict()
    except (PluginError, ConfigError):
        raise
    except Exception as e:  # keep the other episodes: record this one as failed, with the reason
        return {
            "task_id": task.task_id, "seed": seed, "success": False, "actions": 0, "seconds": 0.0,
            "end": "error", "error": f"{type(e).__name__}: {e}", "trace": [],
        }


class _NoProgress:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def _progress(total: int, quiet: bool):
    if quiet:
        return _NoProgress()
    from tqdm import tqdm

    # leave=True ends the bar with a newline: the results table then starts on its own line
    return tqdm(total=total, desc="episodes", unit="task", leave=True)
