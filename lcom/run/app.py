"""``run(cfg)``: a batch of search episodes from one composed config.

Each finished episode is appended to ``episodes.jsonl`` at once (a crash
loses nothing); a rerun in the same output directory skips the episodes
already there (``resume``). The directory remembers the resolved config of
its episodes (``run_config.json``, all but the keys that only choose which
episodes run): a rerun with another config is refused, never mixed, and a
last line a killed job left half-written is cut and its episode run again.
The summary (this invocation's tasks and repeats only) goes to
``summary.csv`` and stdout.
"""

from __future__ import annotations

import csv
import json
import os
import zlib
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from lcom.run.agent import SearchAgent
from lcom.run.episode import Limits, repeats_informative, run_episode
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import GridMap, Pose
from lcom.model.hints import hint_prior
from lcom.run.interfaces import Environment, Frame, Task
from lcom.model.metrics import format_table, summarise
from lcom.model.navigation import geometric_lower_bound
from lcom.model.noise import Calibration, NoiseModel
from lcom.model.observation_model import LCOM
from lcom.run.plugins import PluginError, build, get_plugin_host
from lcom.model.problem import Rewards, SearchProblem
from lcom.run.reference import PERFECT_NOISE, PerfectDetector


class ConfigError(ValueError):
    """A configuration that cannot run, with what to change."""


def _section(cfg: DictConfig, key: str) -> tuple[str, dict]:
    sec = cfg.get(key)
    if sec is None or "name" not in sec:
        raise ConfigError(f"config has no {key}.name; choose one with {key}=<name> (see `python -m lcom plugins`)")
    d = OmegaConf.to_container(sec, resolve=True)
    assert isinstance(d, dict)
    return str(d.pop("name")), d


def episode_seed(seed: int, task_id: str, repeat: int) -> int:
    """Seed of one episode: a function of the run seed, the task and the repeat only."""
    return int(np.random.SeedSequence([seed, zlib.crc32(task_id.encode()), repeat]).generate_state(1)[0])


def read_episodes(path: Path) -> dict[tuple, dict]:
    """The finished episodes of an ``episodes.jsonl`` by (role, task_id, repeat); a torn line is skipped."""
    done: dict[tuple, dict] = {}
    if not path.exists():
        return done
    with path.open(encoding="utf-8") as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                continue  # a line cut by a crash: that episode is run again
            done[(r["role"], r["task_id"], r["repeat"])] = r
    return done


#: config keys that do not change an episode's result: a rerun may differ in them and still resume
#: (``tasks`` and ``repeats`` only choose which episodes run; each is keyed by task and repeat)
_NOT_IN_FINGERPRINT = ("tasks", "repeats", "quiet", "resume", "output_dir", "traces", "record", "viz", "viz_spawn")


def run_fingerprint(cfg: DictConfig) -> dict:
    """The resolved config that decides what each episode of a run is (written to run_config.json)."""
    d = OmegaConf.to_container(cfg, resolve=True)
    assert isinstance(d, dict)
    return {k: v for k, v in d.items() if k not in _NOT_IN_FINGERPRINT and k != "hydra"}


def _check_resume(out: Path, fingerprint: dict, has_episodes: bool) -> None:
    """Refuse to resume a run directory whose episodes came from another config; remember this one."""
    path = out / "run_config.json"
    if path.exists():
        old = json.loads(path.read_text(encoding="utf-8"))
        if old != fingerprint:
            keys = sorted(k for k in set(old) | set(fingerprint) if old.get(k) != fingerprint.get(k))
            raise ConfigError(
                f"{out} holds episodes of another config (differs in {', '.join(keys)}); "
                "pick a new hydra.run.dir, or pass resume=false to start this one afresh"
            )
    elif has_episodes:
        raise ConfigError(
            f"{out} holds episodes but no run_config.json, so their config is unknown; "
            "pick a new hydra.run.dir, or pass resume=false to start afresh"
        )
    path.write_text(json.dumps(fingerprint, indent=1, sort_keys=True), encoding="utf-8")


def _repair_torn_tail(path: Path) -> None:
    """Cut a last line that a killed job left half-written, so the next record starts on its own line."""
    if not path.exists() or path.stat().st_size == 0:
        return
    with path.open("rb+") as f:
        data = f.read()
        if data.endswith(b"\n"):
            return
        cut = data.rfind(b"\n") + 1  # 0 when the only line is torn
        f.truncate(cut)


def noise_model(cfg: DictConfig, det_name: str, det_kw: dict) -> NoiseModel:
    """g_L (or the evidence model) of a run: the detector's calibration and ``cfg.noise``.

    Pops ``calibration`` from ``det_kw`` (the core reads it; the plugin does not get it).
    """
    cal_cfg = det_kw.pop("calibration", None)
    if det_kw.get("profile") is not None:
        # a sensor that imitates another detector (detector=simulated detector.profile=vild) uses that
        # detector's fitted calibration, evidence densities included, for g_L and for its own draws
        from lcom.run.config import detector_calibration

        cal_cfg = detector_calibration(str(det_kw["profile"]))
    if cal_cfg is None:
        raise ConfigError(
            f"detector {det_name!r} has no calibration section; add calibration: {{static: {{sigma, tpr, tnr}}, "
            "threshold, high, low}} to its config (measure it with python -m lcom.stats)"
        )
    calibration = Calibration.from_config(cal_cfg, det_name)
    mode = str(cfg.noise.mode)
    if mode == "auto":  # the evidence model where the detector has fitted densities, else the paper's g_L
        mode = "evidence" if calibration.evidence is not None else "dynamic_both"
    return NoiseModel(calibration, mode, cfg.noise.null_policy, det_name)



def agent_from_config(grid: GridMap, language: str, start: Pose, overrides: list[str] | tuple = (), seed: int = 0,
                      target_cell=None, task_id: str = "robot") -> SearchAgent:
    """A SearchAgent from a map, an expression, a start pose and the usual overrides (``detector=hu``,
    ``planner=pouct``, ``noise=evidence``, ``fan.max_range=3`` ...), composed as ``python -m lcom`` composes them.

    The grid's resolution (e.g. 0.6 m for Spot's steps) is the map's; the fan comes from the config.
    """
    from lcom.run.config import compose

    cfg = compose(["env=grid", *overrides])  # env is unused here: the robot is the environment
    det_name, det_kw = _section(cfg, "detector")
    plan_name, plan_kw = _section(cfg, "planner")
    noise = noise_model(cfg, det_name, det_kw)
    detector = build(get_plugin_host().detectors.get(det_name), det_kw)
    if callable(getattr(detector, "set_calibration", None)):
        detector.set_calibration(noise.calibration)
    planner = build(get_plugin_host().planners.get(plan_name), plan_kw)
    task = Task(str(task_id), grid, Pose(*start), tuple(target_cell) if target_cell is not None else None, language)
    problem = SearchProblem(grid, FanTable(grid, FanParams(**cfg.fan)), noise.planning_params, Rewards(**cfg.rewards),
                            float(cfg.discount), float(cfg.delta), repeats_informative(detector, cfg.repeat_looks),
                            noise.evidence)
    agent = SearchAgent(problem, task, detector, planner, noise, seed=seed)
    agent.names = {"detector": det_name, "planner": plan_name, "noise": noise.mode}
    return agent


def run(cfg: DictConfig, output_dir: str | None = None) -> dict:
    """Run the configured batch; returns the summary dict (also written to summary.csv)."""
    if cfg.tasks is not None and int(cfg.tasks) < 1:
        raise ConfigError(f"tasks={cfg.tasks} runs nothing; give tasks >= 1, or tasks=null for the whole suite")
    if int(cfg.repeats) < 1:
        raise ConfigError(f"repeats={cfg.repeats} runs nothing; give repeats >= 1")
    if cfg.viz not in (None, "rerun"):
        raise ConfigError(f"viz={cfg.viz!r} is not a viewer; use viz=rerun (or viz=null for none)")
    host = get_plugin_host()
    env_name, env_kw = _section(cfg, "env")
    det_name, det_kw = _section(cfg, "detector")
    plan_name, plan_kw = _section(cfg, "planner")
    env_reg, det_reg, plan_reg = (
        host.environments.get(env_name),
        host.detectors.get(det_name),
        host.planners.get(plan_name),
    )
    noise = noise_model(cfg, det_name, det_kw)
    calibration = noise.calibration
    limits = Limits(**OmegaConf.to_container(cfg.limits))
    rewards = Rewards(**OmegaConf.to_container(cfg.rewards))
    fan_params = FanParams(**OmegaConf.to_container(cfg.fan))

    # Checked on the classes, before building anything heavy (weights, renderers).
    if getattr(det_reg.factory, "needs_images", False) and not getattr(env_reg.factory, "renders_images", False):
        raise ConfigError(
            f"detector {det_name!r} needs RGB-D images but env {env_name!r} renders none; "
            "use env=household, or detector=simulated / detector=perfect"
        )
    env = build(env_reg, env_kw)
    detector = build(det_reg, det_kw)
    if callable(getattr(detector, "set_calibration", None)):  # Detector.set_calibration (an extension point)
        detector.set_calibration(calibration)
    planner = build(plan_reg, plan_kw)
    perfect = PerfectDetector() if cfg.spl_reference else None
    perfect_noise = NoiseModel(Calibration(PERFECT_NOISE, 0.0), "static")

    out = Path(output_dir or cfg.get("output_dir") or os.getcwd())
    out.mkdir(parents=True, exist_ok=True)
    jsonl = out / "episodes.jsonl"
    if not cfg.resume:
        for stale in (jsonl, out / "run_config.json"):
            if stale.exists():
                stale.unlink()
    _repair_torn_tail(jsonl)  # its episode is not in `done` and runs again
    done = read_episodes(jsonl)
    _check_resume(out, run_fingerprint(cfg), bool(done))

    tasks = env.tasks(cfg.tasks, cfg.seed)
    fans: dict[Any, FanTable] = {}
    repeats_informative(detector, cfg.repeat_looks)  # validate before the first episode
    # a sensor imitating a detector is labelled with it: simulated:vild (paired reports group by this)
    det_label = f"{det_name}:{det_kw['profile']}" if det_kw.get("profile") is not None else det_name
    meta = {"env": env_name, "detector": det_label, "planner": plan_name, "noise": noise.mode}
    progress = _progress(len(tasks) * cfg.repeats, quiet=cfg.quiet)
    try:
        with jsonl.open("a", encoding="utf-8") as f:
            for repeat in range(cfg.repeats):
                for task in tasks:
                    fan = fans.get(task.grid)
                    if fan is None:
                        fan = fans[task.grid] = FanTable(task.grid, fan_params)
                    seed = episode_seed(cfg.seed, task.task_id, repeat)
                    roles = [("main", detector, noise, noise.planning_params)]
                    if perfect is not None:
                        roles.append(("perfect", perfect, perfect_noise, PERFECT_NOISE))
                    for role, det, nm, plan_noise in roles:
                        key = (role, task.task_id, repeat)
                        if key in done:
                            continue
                        problem = SearchProblem(task.grid, fan, plan_noise, rewards, cfg.discount, cfg.delta,
                                                repeats_informative(det, cfg.repeat_looks), nm.evidence)
                        hints = env.hints(task) if cfg.hint_confidence > 0 else []
                        prior = hint_prior(task.grid, hints, cfg.hint_confidence) if hints else None
                        observers = _observers(cfg, out, task, repeat) if role == "main" else []
                        try:
                            rec = _one(task, env, det, planner, nm, problem, seed, limits, cfg.traces, prior,
                                       observers)
                        finally:
                            for o in observers:
                                o.close()
                        rec["hints"] = [h.text for h in hints]
                        rec.update(meta, role=role, repeat=repeat,
                                   lower_bound=geometric_lower_bound(fan, task.start, task.target_cell))
                        f.write(json.dumps(rec) + "\n")
                        f.flush()
                        os.fsync(f.fileno())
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
    summary.update(meta, config=f"{det_name}/{plan_name}/{noise.mode}")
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
        from lcom.run.recording import Recorder

        obs.append(Recorder(out / "recordings" / f"{task.task_id}_r{repeat}.mcap", config=run_fingerprint(cfg),
                            repeat=repeat))
    if cfg.viz is not None:
        from lcom.run.viz import RerunView

        obs.append(RerunView(None if cfg.viz_spawn else out / "viz" / f"{task.task_id}_r{repeat}.rrd",
                             spawn=bool(cfg.viz_spawn), name=f"lcom {task.task_id} r{repeat}"))
    return obs


def _one(task, env, detector, planner, noise, problem, seed, limits, traces, prior=None, observers=()) -> dict:
    """One episode as a record; a plugin's exception becomes a failed-episode record."""
    if not getattr(detector, "needs_images", True):
        env = _GroundTruthView(env)
    try:
        res = run_episode(task, env, detector, planner, noise, problem, seed, limits, traces, LCOM(problem), prior,
                          observers)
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
