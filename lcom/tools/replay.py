"""``python -m lcom.replay LOG [LOG ...] [detector=... noise=... key=value ...]``: recorded searches, re-detected.

Each log (an ``.mcap`` file of ``record=true``, or a folder of them) is
replayed through the detector, g_L and observation model the overrides
compose (default: the log's own detector and noise), without the simulator:
the recorded actions are executed again in order by a
:class:`lcom.run.agent.SearchAgent` (the same step as a live search), every
recorded Look's frame goes through the chosen detector, and a wrong Find
zeroes its cell as it did. Printed per log: the steps, the looks, and the
belief's mass on the true cell after the last step, recorded vs replayed,
and the largest difference between the two belief traces (0 when the
detector and noise are the log's own). ``--out FILE`` writes per-step masses
as JSON lines. The question it answers: how would this search's belief have
evolved with another detector or g_L?
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from lcom.model.actions import Find, Look, Move
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import Direction, GridMap, Pose
from lcom.plugin.interfaces import Task
from lcom.run.agent import ScriptedPlanner, SearchAgent
from lcom.run.cli import check_overrides, fail, user_errors
from lcom.run.config import compose
from lcom.run.factory import build_search, search_problem
from lcom.run.recording import LogError, log_paths, read_log
from lcom.tools.rosbag import BagTopics, read_frames, replay_frames


def parse_action(text: str):
    """``Move(N)`` / ``Look`` / ``Find(x,y)`` (as traces print them) → the action."""
    if text == "Look":
        return Look()
    if text.startswith("Move(") and text.endswith(")"):
        return Move(int(Direction[text[5:-1]]))
    if text.startswith("Find(") and text.endswith(")"):
        x, y = (int(v) for v in text[5:-1].split(","))
        return Find(x, y)
    raise ValueError(f"unknown action {text!r} in the log")


def replay(log, detector, noise, cfg) -> dict:
    """Re-run ``log``'s actions with ``detector`` and ``noise``; per-step masses on the true cell and the diff."""
    grid = log.grid()
    # the recording's own fan: its looks saw these cells, whatever cfg.fan says now
    problem = search_problem(cfg, grid, noise, detector, FanTable(grid, FanParams(**log.meta["fan"])))
    target = tuple(log.meta["target_cell"]) if log.meta.get("target_cell") is not None else None
    task = Task(log.meta["task_id"], grid, Pose(*log.meta["start"]), target, log.meta["language"])
    actions = [parse_action(s["action"]) for s in log.steps]
    agent = SearchAgent(problem, task, detector, ScriptedPlanner(actions), noise, seed=int(log.meta["seed"]),
                        prior=log.prior)
    flat_target = grid.flat(*target) if target is not None else None
    rows, max_diff = [], 0.0
    for i, step in enumerate(log.steps):
        action = agent.act()
        if isinstance(action, Move):
            agent.moved(Pose(*log.steps[i + 1]["pose"]) if i + 1 < len(log.steps) else
                        grid.move(agent.pose, action.direction))
        elif isinstance(action, Look):
            if int(step["t"]) not in log.frames:
                raise ValueError(f"{log.path}: step {step['t']} is a Look without its frame (a truncated log?)")
            out = agent.observe(log.frame(int(step["t"]), target))
            step_z = out["z"]
        else:
            agent.declared(target is not None and action.cell == target)
        b = np.asarray(agent.belief.probs)
        rec = log.belief(i)
        max_diff = max(max_diff, float(np.abs(b - rec).max()))
        row = {"t": int(step["t"]), "action": step["action"],
               "mass_recorded": float(rec[flat_target]) if flat_target is not None else None,
               "mass_replayed": float(b[flat_target]) if flat_target is not None else None}
        if isinstance(action, Look):
            row.update(z_recorded=step.get("z"), z_replayed=step_z)
        rows.append(row)
        if agent.done:
            break
    return {"log": str(log.path), "task_id": log.meta["task_id"], "steps": len(rows),
            "looks": sum(1 for r in rows if r["action"] == "Look"), "truncated": log.truncated,
            "final_mass_recorded": rows[-1]["mass_recorded"] if rows else None,
            "final_mass_replayed": rows[-1]["mass_replayed"] if rows else None,
            "max_belief_diff": max_diff, "rows": rows}


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    p = argparse.ArgumentParser(prog="python -m lcom.replay", description=__doc__.split("\n\n")[0])
    p.add_argument("logs", nargs="*", help="recordings (.mcap) or folders of them, then key=value overrides")
    p.add_argument("--out", help="write per-step masses (JSON lines) here")
    b = p.add_argument_group("a ROS 2 bag of RGB-D images and camera poses (lcom.tools.rosbag) instead of lcom logs")
    b.add_argument("--bag", help="the bag folder")
    b.add_argument("--map", help="the occupancy grid (text map: '.' free, '=' furniture, '#' wall; north at the top)")
    b.add_argument("--resolution", type=float, default=0.25, help="metres per map cell")
    b.add_argument("--language", help="the expression the search was for")
    b.add_argument("--target", help="the true object's cell x,y (optional: then the mass on it is reported)")
    from dataclasses import fields

    for f in fields(BagTopics):
        b.add_argument(f"--{f.name.replace('_', '-')}-topic", default=f.default)
    a = p.parse_args(argv)
    logs = [x for x in a.logs if "=" not in x]
    overrides = [x for x in a.logs if "=" in x]
    if a.bag:
        return _replay_bag(a, overrides)
    if not logs:
        p.error("name recordings to replay, or a ROS 2 bag with --bag")
    try:
        paths = log_paths(logs)
        if not paths:
            raise LogError(f"no .mcap recording in {logs}; record one with `python -m lcom record=true`")
        results = []
        for path in paths:
            log = read_log(path)
            base = log.meta.get("config") or {}
            # the log's own detector and noise unless overridden
            own = [f"detector={base['detector']['name']}"] if base.get("detector") else []
            own += [f"noise={base['noise']['mode']}"] if base.get("noise", {}).get("mode") not in (None, "auto") else []
            names = {o.split("=")[0] for o in overrides}
            chosen = [o for o in own if o.split("=")[0] not in names] + overrides
            check_overrides(chosen)
            s = build_search(compose(chosen), planner=False)  # the recorded actions are the planner
            det_name, noise = s.detector_name, s.noise
            r = replay(log, s.detector, noise, s.cfg)
            r.update(detector=det_name, noise=noise.mode)
            results.append(r)
            fmt = lambda v: "–" if v is None else f"{v:.3f}"  # noqa: E731
            print(f"{path.name}: {r['steps']} steps, {r['looks']} looks, {det_name}/{noise.mode}: mass on the target "
                  f"{fmt(r['final_mass_recorded'])} recorded → {fmt(r['final_mass_replayed'])} replayed; "
                  f"max belief difference {r['max_belief_diff']:.2e}{' (log truncated)' if r['truncated'] else ''}")
        if a.out:
            with Path(a.out).open("w", encoding="utf-8") as f:
                for r in results:
                    f.write(json.dumps(r) + "\n")
    except user_errors() as e:
        fail(e)
    return 0


def _replay_bag(a, overrides: list[str]) -> int:
    try:
        if not a.map or not a.language:
            raise ValueError("--bag needs --map FILE (the occupancy grid) and --language TEXT (what was searched for)")
        target = tuple(int(v) for v in a.target.split(",")) if a.target else None
        grid = GridMap.from_file(a.map, a.resolution)
        topics = BagTopics(a.rgb_topic, a.rgb_info_topic, a.depth_topic, a.depth_info_topic, a.pose_topic,
                           a.depth_pose_topic)
        chosen = ["detector=vild", *overrides] if not any(o.startswith("detector=") for o in overrides) else overrides
        check_overrides(chosen)
        s = build_search(compose(chosen), planner=False)  # each frame is a Look from its camera's pose
        name, noise = s.detector_name, s.noise
        frames = read_frames(a.bag, topics)
        r = replay_frames(frames, grid, a.language, s.detector, noise, s.cfg, target)
        mass = "" if r["final_mass"] is None else f"; mass on the target after the last look {r['final_mass']:.3f}"
        print(f"{a.bag}: {r['looks']} looks through {name}/{noise.mode}; MAP cell {tuple(r['map_cell'])}{mass}")
        if a.out:
            Path(a.out).write_text(json.dumps(r) + "\n", encoding="utf-8")
    except user_errors() as e:
        fail(e)
    return 0


if __name__ == "__main__":
    sys.exit(main())
