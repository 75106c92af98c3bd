"""Benchmark of planner=pouct.

1. Speed: simulations per second of planner=pouct and of a MOS-style
   deepcopy baseline (benchmarks/mos_style_baseline.py) on the same problem,
   in the same run, on 16×16 and 64×64 rooms; on 16×16 also two references
   (benchmarks/pomdp_py_references.py): pomdp_py's MOS example itself, and
   stock pomdp_py POUCT with do-nothing models — the fastest any model can
   run through pomdp_py's own loop. The machine is shared, so each
   number is the best of ``--reps`` plans, both per CPU-second of this
   process (steadier) and per wall-second; the ratio is what to read.
2. Quality: env=grid tasks, detector=simulated, noise=dynamic_both; greedy
   and pouct at 500 / 2,000 / 10,000 simulations per step on the same tasks
   and seeds; completion and SPL (the reference is the same planner with the
   perfect sensor, paper definition) ± standard error.
3. Quality at a time budget per action (``--times 0.02 0.1 1``): the
   defaults with ``planning_time`` instead of a simulation count (the paper
   planned 10 s per action); ``--paper-times`` the same for the paper preset.
   Time budgets follow the machine's speed: run them on an idle machine.
4. The paper preset taken apart (``--paper-ablation``): the preset (depth 3,
   c = 10000, heuristic rollouts, no action prior, tree reuse, 10 Finds) at
   2,000 and 10,000 simulations, and with one change at a time — the
   belief-based leaf value instead of rollouts, the action prior, c = 100,
   no tree reuse — to find the smallest change that makes it find objects.

    .venv/bin/python benchmarks/bench_pouct.py --tasks 10 --out benchmarks/results/pouct.json
    .venv/bin/python benchmarks/bench_pouct.py --skip-speed --tasks 10 --budgets --times 0.02 0.1 1 \
        --paper-ablation --key budget_quality
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))

import pomdp_py_references  # noqa: E402
from mos_style_baseline import build_baseline  # noqa: E402
from pouct_cases import peaked_belief  # noqa: E402

from lcom.model.actions import LOOK, MOVES  # noqa: E402
from lcom.model.belief import Belief  # noqa: E402
from lcom.model.fan import FanParams, FanTable  # noqa: E402
from lcom.model.metrics import summarise  # noqa: E402
from lcom.model.navigation import geometric_lower_bound  # noqa: E402
from lcom.model.noise import Calibration, NoiseModel, NoiseParams  # noqa: E402
from lcom.model.problem import SearchProblem  # noqa: E402
from lcom.plugin.reference import PERFECT_NOISE  # noqa: E402
from lcom.run.app import episode_seed  # noqa: E402
from lcom.run.episode import Limits, run_episode  # noqa: E402
from lcom_plugins.detectors.simulated import PerfectDetector, SimulatedDetector  # noqa: E402
from lcom_plugins.environments.grid import GridEnvironment, generate_room  # noqa: E402
from lcom_plugins.planners.greedy import GreedyPlanner  # noqa: E402
from lcom_plugins.planners.pouct import PouctPlanner  # noqa: E402

STATIC = NoiseParams(0.827, 0.6, 0.918)  # plugins/detectors/simulated.yaml's static calibration


def _timed(fn):
    c0, w0 = time.process_time(), time.perf_counter()
    fn()
    return time.process_time() - c0, time.perf_counter() - w0


def speed(size: int, reps: int, sims: int, base_sims: int) -> dict:
    grid = generate_room(size, size, np.random.default_rng(size), furniture=size // 4)
    problem = SearchProblem(grid, FanTable(grid, FanParams()), STATIC)
    belief = Belief(grid)
    pose = next(iter(grid.free_poses()))
    out: dict = {"map": f"{size}x{size}", "cells": grid.n_cells}

    def ours(b=belief, **kw):
        warm = PouctPlanner(num_sims=50, **kw)  # untimed: the compiled loop's first call compiles or loads numba's cache
        warm.reset(problem, 0)
        warm.plan(b, pose)
        best_c = best_w = 0.0
        for r in range(reps):
            pl = PouctPlanner(num_sims=sims, **kw)
            pl.reset(problem, r)
            c, w = _timed(lambda: pl.plan(b, pose))
            best_c, best_w = max(best_c, pl.last_num_sims / c), max(best_w, pl.last_num_sims / w)
        return best_c, best_w

    # The same root actions as pouct's: with a uniform belief no cell passes find_min_prob, so 4 Moves + Look.
    root_actions = list(MOVES) + [LOOK]
    best_c = best_w = 0.0
    for r in range(reps):
        planner, agent = build_baseline(problem, belief, pose, root_actions, base_sims, seed=r)
        c, w = _timed(lambda: planner.plan(agent))
        best_c, best_w = max(best_c, planner.last_num_sims / c), max(best_w, planner.last_num_sims / w)
    out["baseline"] = {"cpu": best_c, "wall": best_w}
    for k, kw in SPEED_VARIANTS.items():
        c, w = ours(**kw)
        out[k] = {"cpu": c, "wall": w, "ratio_cpu": c / out["baseline"]["cpu"], "kwargs": kw}
    # A belief peaked in and around the robot's view: the uniform belief above is the cheap case for node expansion.
    peaked = peaked_belief(problem, pose)
    for k, kw in (("pouct_peaked", {}), ("pouct_pomdp_py_loop_peaked", dict(search="pomdp_py"))):
        c, w = ours(peaked, **kw)
        out[k] = {"cpu": c, "wall": w, "ratio_cpu": c / out["baseline"]["cpu"], "kwargs": kw,
                  "belief": f"peaked, max b(c) = {peaked.probs.max():.3f}"}
    # where a default plan's time goes: its set-up (a 1-simulation plan: set_root's value tables, the
    # root's expansion) and the cost of each further simulation
    setup = []
    for r in range(reps):
        pl = PouctPlanner(num_sims=1)
        pl.reset(problem, r)
        setup.append(_timed(lambda: pl.plan(belief, pose))[0])
    out["pouct"]["setup_ms"] = 1e3 * min(setup)
    out["pouct"]["per_sim_us"] = 1e6 * (sims / out["pouct"]["cpu"] - min(setup)) / (sims - 1)
    return out


#: Speed variants: the defaults (belief-based leaf value + ActionPrior; the compiled search loop), the same
#: through pomdp_py's own POUCT loop (both grow identical trees, tests/planners/test_pouct_search.py), the
#: paper preset
#: (conf/experiment/paper_pouct.yaml: heuristic rollouts 10 steps past the tree, c = 10000),
#: and rollouts cut at the tree bound (pomdp_py's horizon, as the baseline).
PAPER = dict(exploration_const=10000.0, leaf="rollout", prior_visits=0, tree_reuse=True)
SPEED_VARIANTS = {
    "pouct": {},  # search=auto: the compiled loop
    "pouct_pomdp_py_loop": dict(search="pomdp_py"),  # the same search through pomdp_py's own loop
    "pouct_paper": PAPER,
    "pouct_paper_rollout_depth_0": dict(PAPER, rollout_depth=0),
}


#: the paper preset with one change at a time (``--paper-ablation``), each at 2,000 simulations per step
PAPER_ABLATION = {
    "paper-10000": dict(PAPER, num_sims=10000),
    "paper+leaf_value": dict(PAPER, leaf="value"),
    "paper+prior": dict(PAPER, prior_visits=10),
    "paper+c100": dict(PAPER, exploration_const=100.0),
    "paper-no_reuse": dict(PAPER, tree_reuse=False),
    "paper+leaf_value+prior": dict(PAPER, leaf="value", prior_visits=10),
}


def quality(n_tasks: int, budgets: list[int], seed: int = 0, paper_budgets: list[int] = (), times: list[float] = (),
            paper_times: list[float] = (), paper_ablation: bool = False) -> list[dict]:
    cal = Calibration(STATIC, 1.0, {"sigma": 0.6, "tpr": 0.7}, {"sigma": 1.0, "tpr": 0.5})
    env = GridEnvironment(n_tasks=n_tasks)
    det, perfect = SimulatedDetector(), PerfectDetector()
    det.set_calibration(cal)
    noise = NoiseModel(cal, "dynamic_both")
    perfect_noise = NoiseModel(Calibration(PERFECT_NOISE, 0.0), "static")
    tasks = env.tasks(n_tasks, seed)
    fans = {}
    configs = [("greedy", GreedyPlanner)] + [(f"pouct-{n}", lambda n=n: PouctPlanner(num_sims=n)) for n in budgets]
    configs += [(f"pouct-paper-{n}", lambda n=n: PouctPlanner(num_sims=n, **PAPER)) for n in paper_budgets]
    configs += [(f"pouct-{t:g}s", lambda t=t: PouctPlanner(num_sims=None, planning_time=t)) for t in times]
    configs += [(f"pouct-paper-{t:g}s", lambda t=t: PouctPlanner(**dict(PAPER, num_sims=None, planning_time=t)))
                for t in paper_times]
    if paper_ablation:
        configs += [(name, lambda kw=kw: PouctPlanner(**dict({"num_sims": 2000}, **kw)))
                    for name, kw in PAPER_ABLATION.items()]
    rows = []
    for name, make in configs:
        planner = make()
        recs, ref = [], {}
        t0 = time.perf_counter()
        for task in tasks:
            fan = fans.get(task.grid) or fans.setdefault(task.grid, FanTable(task.grid, env.fan_params))
            s = episode_seed(seed, task.task_id, 0)
            for role, d, nm, pn in (("main", det, noise, noise.planning_params), ("perfect", perfect, perfect_noise, PERFECT_NOISE)):
                problem = SearchProblem(task.grid, fan, pn)
                r = run_episode(task, env, d, planner, nm, problem, s, Limits(), trace=False).to_dict()
                r["lower_bound"] = geometric_lower_bound(fan, task.start, task.target_cell)
                r["repeat"] = 0
                if role == "main":
                    recs.append(r)
                else:
                    ref[(task.task_id, 0)] = r
        summ = summarise(recs, ref)
        summ.update(config=name, wall_s=time.perf_counter() - t0,
                    ends={e: sum(r["end"] == e for r in recs) for e in sorted({r["end"] for r in recs})})
        rows.append(summ)
        print(f"  {name:>22}: completion {summ['completion']:.3f}±{summ['completion_se']:.3f}  "
              f"SPL {summ['spl']:.3f}±{summ['spl_se']:.3f}  actions {summ['actions']:.1f}  "
              f"ends {summ['ends']} ({summ['wall_s']:.0f} s)", flush=True)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--tasks", type=int, default=10)
    ap.add_argument("--budgets", type=int, nargs="*", default=[500, 2000, 10000])
    ap.add_argument("--paper-budgets", type=int, nargs="*", default=[], help="also run the paper preset at these budgets")
    ap.add_argument("--times", type=float, nargs="*", default=[], help="the defaults at these seconds per action")
    ap.add_argument("--paper-times", type=float, nargs="*", default=[], help="the paper preset at these seconds per action")
    ap.add_argument("--paper-ablation", action="store_true", help="the paper preset with one change at a time")
    ap.add_argument("--key", default="quality", help="JSON key for the quality rows (e.g. quality_10000 for a run on fewer tasks)")
    ap.add_argument("--skip-speed", action="store_true")
    ap.add_argument("--skip-quality", action="store_true")
    ap.add_argument("--out", default="benchmarks/results/pouct.json")
    args = ap.parse_args()
    result: dict = {}
    if not args.skip_speed:
        result["speed"] = []
        for size, base_sims in ((16, 300), (64, 100)):
            row = speed(size, args.reps, sims=3000, base_sims=base_sims)
            if size == 16:
                row["mos_example"] = {"cpu": pomdp_py_references.mos_example(size, 300, args.reps)}
                row["pomdp_py_floor"] = {"cpu": pomdp_py_references.floor(20000, args.reps)}
                for k in ("mos_example", "pomdp_py_floor"):
                    row[k]["ratio_cpu"] = row[k]["cpu"] / row["baseline"]["cpu"]
                print(f"16x16 references: pomdp_py's MOS example {row['mos_example']['cpu']:.0f} sims/cpu-s; "
                      f"stock POUCT with do-nothing models {row['pomdp_py_floor']['cpu']:.0f} "
                      f"(= {row['pomdp_py_floor']['ratio_cpu']:.1f}x the baseline: the ceiling of pomdp_py's loop)")
            result["speed"].append(row)
            print(f"{row['map']}: baseline {row['baseline']['cpu']:.0f} sims/cpu-s ({row['baseline']['wall']:.0f} wall); "
                  + "; ".join(f"{k} {row[k]['cpu']:.0f} ({row[k]['wall']:.0f} wall) = {row[k]['ratio_cpu']:.1f}x"
                              for k in SPEED_VARIANTS), flush=True)
            print(f"  peaked belief: pouct {row['pouct_peaked']['cpu']:.0f} = {row['pouct_peaked']['ratio_cpu']:.1f}x; "
                  f"pomdp_py's loop {row['pouct_pomdp_py_loop_peaked']['cpu']:.0f} = "
                  f"{row['pouct_pomdp_py_loop_peaked']['ratio_cpu']:.1f}x",
                  flush=True)
            print(f"  pouct plan = {row['pouct']['setup_ms']:.2f} ms set-up + {row['pouct']['per_sim_us']:.2f} us per "
                  "further simulation", flush=True)
    if not args.skip_quality:
        print(f"quality on {args.tasks} env=grid 16x16 tasks (detector=simulated, noise=dynamic_both):", flush=True)
        result[args.key] = quality(args.tasks, args.budgets, paper_budgets=args.paper_budgets, times=args.times,
                                   paper_times=args.paper_times, paper_ablation=args.paper_ablation)
        result[args.key + "_setup"] = {"tasks": args.tasks, "env": "grid 16x16", "detector": "simulated",
                                   "noise": "dynamic_both", "seed": 0, "max_steps": Limits().max_steps}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    if out.exists():
        old = json.loads(out.read_text())
        old.update(result)
        result = old
    out.write_text(json.dumps(result, indent=2, default=float))
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
