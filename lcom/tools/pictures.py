"""``python -m lcom.pictures RUN_DIR [--task ID] [--repeat R]``: one episode's belief, step by step.

The belief is not stored in ``episodes.jsonl``; it is *recomputed* from the
episode's trace, which is exact: the trace holds every look's z and c (and
whether it repeated a view), the run directory's ``run_config.json`` holds the
config, so the observation model of the run (the LCOM at the noise g_L chose,
or the evidence model) replays each Bayes update and each failed Find. A
check that the replay is right: its entropy after every step equals the one
the run logged (``--check`` fails otherwise; the test asserts it).

Writes ``<task>-r<repeat>.png`` (a strip of up to ``--frames`` steps: every
detection, the first and the last step, evenly spread otherwise) and
``<task>-r<repeat>.gif`` (every step): the belief as a heatmap over the
top-down map (walls black, furniture hatched), the robot and its fan V, the
detection z (a cross) and the true object (a star). A search in 3D (``env.dims=3``) is drawn as its voxel
belief's 2D marginal with the pitch and height in each title (:mod:`lcom.tools.pictures3d`).

An episode of N targets (``targets=N``, docs/design.md §9) is drawn one
panel per target: each target's own belief b_i, its detection z_i, its true
cell, and whether it is found yet (a green star and "found", else a white
star and "unfound"); the PNG strip has a row per target, the GIF the N
panels side by side. Its replay runs the factored belief of the run: each
Look updates the targets it looked for, a wrong Find zeroes the cell in its
target's belief, a right one marks the target found (and zeroes the cell in
the others').
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

import numpy as np

from lcom.model.belief import Belief
from lcom.model.factored import FactoredBelief
from lcom.model.grid import FURNITURE, WALL
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import LCOM, EvidenceModel
from lcom.run.episode import run_task
from lcom.run.factory import build_search
from lcom.run.rundir import CONFIG, EPISODES, read_episodes
from lcom.tools.pictures3d import replay3d


class PictureError(ValueError):
    """A run directory or episode that cannot be pictured."""


def _load(run_dir: Path, task_id: str | None, repeat: int):
    from omegaconf import OmegaConf

    if not run_dir.is_dir():
        raise PictureError(f"{run_dir} is not a folder; pass the run directory of a `python -m lcom` run")
    cfg_path = run_dir / CONFIG
    if not cfg_path.exists():
        runs = sorted(str(p.parent.relative_to(run_dir)) for p in run_dir.glob(f"*/{CONFIG}"))
        hint = (f"; its subfolders {', '.join(runs[:4])}{' ...' if len(runs) > 4 else ''} are run directories: "
                "pass one of them" if runs else
                f" (a run writes {CONFIG} beside its {EPISODES}): pass the folder a run wrote, its hydra.run.dir")
        raise PictureError(f"{run_dir} is not a run directory of `python -m lcom`: it has no {CONFIG}{hint}")
    bad: list[int] = []
    eps = {k: r for k, r in read_episodes(run_dir / EPISODES, bad).items() if k[0] == "main"}
    if bad:  # said, not skipped silently
        print(f"warning: {run_dir / EPISODES}: {len(bad)} unreadable line{'s' * (len(bad) > 1)} (line "
              f"{', '.join(map(str, bad[:5]))}{' ...' if len(bad) > 5 else ''}) left out", file=sys.stderr)
    if not eps:
        raise PictureError(f"{run_dir} holds no finished episode")
    if task_id is None:
        task_id = next(iter(eps))[1]
    rec = eps.get(("main", task_id, repeat))
    if rec is None:
        ids = sorted({k[1] for k in eps})
        raise PictureError(f"no episode {task_id!r} (repeat {repeat}) in {run_dir}; it has {', '.join(ids[:8])}"
                           + (" ..." if len(ids) > 8 else ""))
    if not rec.get("trace"):
        raise PictureError(f"episode {task_id!r} has no trace (run with traces=true)")
    return OmegaConf.create(json.loads(cfg_path.read_text(encoding="utf-8"))), rec


def replay(run_dir: str | Path, task_id: str | None = None, repeat: int = 0) -> dict:
    """The episode's task, fan and the belief after every step (recomputed from its trace)."""
    run_dir = Path(run_dir)
    cfg, rec = _load(run_dir, task_id, repeat)
    if int(rec.get("dims", 2)) == 3:  # a search in 3D: the voxel belief's 2D marginal (pictures3d.py)
        return replay3d(cfg, rec, run_dir, PictureError)
    n = int(rec.get("targets", 1))
    # the trace holds every detection: no detector or planner is built, only the tasks' environment
    search = build_search(cfg, env=True, detector=False, planner=False)
    noise = search.noise
    try:
        task = run_task(search.env, int(cfg.seed), rec["task_id"], run_dir / EPISODES, n)
        hints, prior = search.hints(task) if task is not None else ([], None)
    finally:
        search.env.close()
    if task is None:
        raise PictureError(f"the environment no longer makes task {rec['task_id']!r} from seed {cfg.seed}")
    problem = search.problem(task.grid)  # the detector's class: repeats_informative reads a class attribute
    fan = problem.fan
    lcom = LCOM(problem)
    ev = EvidenceModel(problem, noise.evidence, lcom) if noise.evidence is not None else None
    if n > 1:
        return _replay_targets(task, fan, rec, prior, lcom, ev, problem.repeat_looks_informative)
    belief = Belief(task.grid, prior)
    informative = problem.repeat_looks_informative
    frames = [belief.probs.copy()]
    logged, ours = [], []
    for step in rec["trace"]:
        a = step["action"]
        if a == "Look":
            z = tuple(step["z"]) if step.get("z") is not None else None
            if not step.get("repeat") or informative:
                if ev is not None:
                    belief.update(ev.likelihood(tuple(step["pose"]), z, float(step["c"])))
                else:
                    noise_here = NoiseParams(step["sigma"], step["tpr"], step["tnr"])
                    belief.update(lcom.likelihood(tuple(step["pose"]), z, noise_here))
        elif a.startswith("Find(") and step.get("reward", 0) < 0:
            x, y = (int(v) for v in a[5:-1].split(","))
            belief.zero((x, y))
        frames.append(belief.probs.copy())
        logged.append(step.get("entropy"))
        ours.append(round(belief.entropy(), 6))
    return {"task": task, "fan": fan, "record": rec, "beliefs": frames, "entropy_logged": logged,
            "entropy_replayed": ours}


def _replay_targets(task, fan, rec, prior, lcom, ev, informative: bool) -> dict:
    """:func:`replay` of an episode of N targets: the factored belief of docs/design.md §9, step by step.

    ``beliefs[t]`` is an [N, cells] array (b_i after step t), ``found[t]`` which targets were found by then.
    """
    pairs = task.pairs
    fb = FactoredBelief([Belief(task.grid, prior) for _ in pairs])
    frames, found = [np.stack([b.probs for b in fb.beliefs])], [list(fb.found)]
    logged, ours = [], []
    for step in rec["trace"]:
        a = step["action"]
        if a == "Look":
            for k, i in enumerate(step["targets"]):  # the targets this Look was for, each its own (z, c)
                z = tuple(step["z"][k]) if step["z"][k] is not None else None
                if not step["repeat"][k] or informative:
                    if ev is not None:
                        fb.update(i, ev.likelihood(tuple(step["pose"]), z, float(step["c"][k])))
                    else:
                        noise_here = NoiseParams(step["sigma"][k], step["tpr"][k], step["tnr"][k])
                        fb.update(i, lcom.likelihood(tuple(step["pose"]), z, noise_here))
        elif a.startswith("Find(") and step.get("reward", 0) != 0:
            x, y = (int(v) for v in a[5:-1].split(","))
            if step["reward"] < 0:
                fb.zero(int(step["target"]), (x, y))
            else:
                fb.mark_found(int(step["target"]), (x, y))
        frames.append(np.stack([b.probs for b in fb.beliefs]))
        found.append(list(fb.found))
        logged.append(step.get("entropy"))
        ours.append(round(fb.entropy(), 6))
    return {"task": task, "fan": fan, "record": rec, "beliefs": frames, "entropy_logged": logged,
            "entropy_replayed": ours, "targets": [(str(e), tuple(c)) for e, c in pairs], "found": found}


def _looked(step: dict | None, k: int | None):
    """(z, c) of target ``k`` at a Look step (``k`` None: the one target's), or None if it was not looked for."""
    if step is None or step["action"] != "Look":
        return None
    if k is None:
        return step.get("z"), step.get("c")
    if k not in step["targets"]:
        return None
    j = step["targets"].index(k)
    return step["z"][j], step["c"][j]


def _detected(step: dict) -> bool:
    """Whether a step is a Look with a detection (of any target)."""
    if step["action"] != "Look":
        return False
    if "targets" in step:
        return any(z is not None for z in step["z"])
    return step.get("z") is not None


def _draw(ax, rep: dict, i: int, k: int | None = None) -> None:
    """Step i (0 = the initial belief) on one axis; of target ``k`` in an episode of several targets."""
    import matplotlib.patches as mpatches

    task, fan, trace = rep["task"], rep["fan"], rep["record"]["trace"]
    g = task.grid
    several = "targets" in rep
    if several and k is None:
        raise ValueError("an episode of several targets is drawn one target a panel: pass k")
    b = (rep["beliefs"][i][k] if several else rep["beliefs"][i]).reshape(g.height, g.width)
    shown = np.ma.masked_where(g.cells == WALL, b)
    ax.imshow(shown, origin="lower", cmap="magma", vmin=0, vmax=max(float(b.max()), 1e-12), interpolation="nearest")
    ax.imshow(np.ma.masked_where(g.cells != WALL, np.ones_like(b)), origin="lower", cmap="gray", vmin=0, vmax=2,
              interpolation="nearest")
    fy, fx = np.nonzero(g.cells == FURNITURE)
    ax.scatter(fx, fy, marker="s", s=14, facecolors="none", edgecolors="#6a9", linewidths=0.6)
    step = trace[i - 1] if i > 0 else None  # the step that led to frame i
    # the pose after that step is the next step's pose (the last Move's end is not logged: its start is shown)
    pose = tuple(trace[min(i, len(trace) - 1)]["pose"])
    view = fan.cells(pose)
    vx, vy = view % g.width, view // g.width
    ax.scatter(vx, vy, marker="s", s=14, facecolors="none", edgecolors="#4cf", linewidths=0.5)
    dx, dy = ((0, 1), (1, 0), (0, -1), (-1, 0))[pose[2]]
    ax.add_patch(mpatches.FancyArrow(pose[0] - 0.35 * dx, pose[1] - 0.35 * dy, 0.7 * dx, 0.7 * dy, width=0.25,
                                     head_width=0.6, head_length=0.35, color="#4cf", length_includes_head=True))
    look = _looked(step, k)
    if look is not None and look[0] is not None:
        ax.scatter([look[0][0]], [look[0][1]], marker="x", s=60, c="#0f0", linewidths=2)
    tx, ty = rep["targets"][k][1] if several else task.target_cell
    found = several and rep["found"][i][k]
    ax.scatter([tx], [ty], marker="*", s=120, c="#2e2" if found else "white", edgecolors="k", linewidths=0.7)
    what = "start" if step is None else step["action"] + (f"  c={look[1]:.2f}" if look is not None else "")
    if rep.get("dims") == 3 and step is not None:  # where the camera points: Σ_k b shown, pitch and height named
        what += f"  {step['pitch']:+.0f}° {step['height']:.1f} m"
    ax.set_title(f"t={i}: {what}", fontsize=7)
    if several:  # which target this panel is, and whether it is found
        ax.set_ylabel(rep["targets"][k][0], fontsize=6)
        ax.text(0.03, 0.97, "found" if found else "unfound", transform=ax.transAxes, fontsize=6, va="top",
                color="#2e2" if found else "white", bbox={"facecolor": "black", "alpha": 0.5, "pad": 1})
    ax.set_xticks([])
    ax.set_yticks([])


def strip_steps(rep: dict, frames: int) -> list[int]:
    """Up to ``frames`` steps: the first, the last, every detection, then evenly spread ones."""
    n = len(rep["beliefs"])
    trace = rep["record"]["trace"]
    must = [0, n - 1] + [i + 1 for i, s in enumerate(trace) if _detected(s)]
    chosen = list(dict.fromkeys(must))[:frames]
    for i in np.linspace(0, n - 1, frames).round().astype(int).tolist():
        if len(chosen) >= frames:
            break
        if i not in chosen:
            chosen.append(i)
    return sorted(chosen)


def write(rep: dict, out_dir: str | Path, frames: int = 8, gif: bool = True) -> list[Path]:
    """The PNG strip (and GIF) of a replayed episode; returns the paths written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rec = rep["record"]
    stem = f"{rec['task_id']}-r{int(rec.get('repeat', 0))}"
    steps = strip_steps(rep, frames)
    rows = [None] if "targets" not in rep else list(range(len(rep["targets"])))  # a row per target
    fig, axes = plt.subplots(len(rows), len(steps), figsize=(1.9 * len(steps), 2.3 * len(rows)), squeeze=False)
    for row, k in zip(axes, rows):
        for ax, i in zip(row, steps):
            _draw(ax, rep, i, k)
    outcome = "found" if rec["success"] else rec["end"]
    if len(rows) > 1:
        outcome = f"{sum(rec.get('found') or [])} of {len(rows)} found" + ("" if rec["success"] else f", {rec['end']},")
    title = (f"{rec['task_id']}: \"{rep['task'].language}\" — {outcome} "
             f"in {rec['actions']} actions ({rec.get('detector')}, {rec.get('noise')})")
    if len(rows) > 1:  # the sentence naming every target can be wider than the strip: wrapped (~30 characters a panel)
        import textwrap

        title = textwrap.fill(title, max(40, 30 * len(steps)))
    fig.suptitle(title, fontsize=8)
    fig.tight_layout()
    paths = [out / f"{stem}.png"]
    fig.savefig(paths[0], dpi=110)
    plt.close(fig)
    if gif:
        from matplotlib.animation import FuncAnimation, PillowWriter

        fig, axs = plt.subplots(1, len(rows), figsize=(3.2 * len(rows), 3.4), squeeze=False)

        def frame(i):
            for ax, k in zip(axs[0], rows):
                ax.clear()
                _draw(ax, rep, i, k)

        anim = FuncAnimation(fig, frame, frames=len(rep["beliefs"]), interval=400)
        paths.append(out / f"{stem}.gif")
        anim.save(paths[1], writer=PillowWriter(fps=3), dpi=80)
        plt.close(fig)
    return paths


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom.pictures", description=__doc__.split("\n\n")[0])
    p.add_argument("run_dir", help="a run directory of `python -m lcom`")
    p.add_argument("--task", help="task id (default: the first episode of the run)")
    p.add_argument("--repeat", type=int, default=0)
    p.add_argument("--out", help="output folder (default: RUN_DIR/pictures)")
    p.add_argument("--frames", type=int, default=8, help="steps in the PNG strip")
    p.add_argument("--no-gif", action="store_true")
    a = p.parse_args(argv)
    try:
        if a.frames < 1:
            raise PictureError(f"--frames {a.frames}: give at least 1")
        rep = replay(a.run_dir, a.task, a.repeat)
        bad = [i for i, (x, y) in enumerate(zip(rep["entropy_logged"], rep["entropy_replayed"]))
               if x is not None and not math.isclose(x, y, abs_tol=1e-5)]
        if bad:
            raise PictureError(f"the replayed belief differs from the run's from step {bad[0]} (entropy "
                               f"{rep['entropy_replayed'][bad[0]]} vs {rep['entropy_logged'][bad[0]]}); "
                               "was the run made by another version of lcom?")
        for path in write(rep, a.out or Path(a.run_dir) / "pictures", a.frames, not a.no_gif):
            print(path)
    except (PictureError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
