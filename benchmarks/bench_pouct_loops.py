"""planner=pouct's search loops side by side: simulations per CPU-second and plan quality, per loop.

    .venv/bin/python benchmarks/bench_pouct_loops.py [--reps 3] [--sims 2000] [--tasks 6] [--out FILE]

Speed: one plan from a uniform and from a peaked belief on a 16×16 and a
32×32 room, for the default configuration (belief-based leaf value, action
prior) and the paper preset (heuristic rollouts 10 steps past the tree,
c = 10000, no prior), through every loop that runs it
(``plugins/planners/pouct/settings.py``'s ``LOOPS``; ``compiled`` runs the
default configuration only). Each figure is the best of ``--reps`` plans per
CPU-second of this process (the machine is shared; CPU time is steadier than
wall time), and the ratio to pomdp_py's own loop in the same run.

Quality: ``--tasks`` env=grid tasks, detector=simulated, noise=dynamic_both,
``--sims`` simulations per step, SPL against the perfect sensor, for each
loop: completion, SPL, mean actions, and whether every episode's actions
equal those of pomdp_py's loop (the loops grow the same trees).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from pouct_cases import peaked_belief  # benchmarks/, beside this script

from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.metrics import summarise
from lcom.model.navigation import geometric_lower_bound
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.problem import SearchProblem
from lcom.plugin.reference import PERFECT_NOISE
from lcom.run.app import episode_seed
from lcom.run.episode import Limits, run_episode
from lcom_plugins.detectors.simulated import PerfectDetector, SimulatedDetector
from lcom_plugins.environments.grid import GridEnvironment, generate_room
from lcom_plugins.planners.pouct import PouctPlanner
from lcom_plugins.planners.pouct.settings import LOOPS

STATIC = NoiseParams(0.827, 0.6, 0.918)  # plugins/detectors/simulated.yaml's static calibration
PAPER = dict(exploration_const=10000.0, leaf="rollout", prior_visits=0)  # conf/experiment/paper_pouct.yaml's search
CONFIGS = {"default": {}, "paper": PAPER}


def loops_for(kw: dict) -> list[str]:
    return [s for s in LOOPS if s != "compiled" or kw.get("leaf", "value") == "value"]


def speed(size: int, reps: int, sims: int) -> dict:
    grid = generate_room(size, size, np.random.default_rng(size), furniture=size // 4)
    problem = SearchProblem(grid, FanTable(grid, FanParams()), STATIC)
    pose = next(iter(grid.free_poses()))
    beliefs = {"uniform": Belief(grid), "peaked": peaked_belief(problem, pose)}
    out: dict = {}
    for cname, kw in CONFIGS.items():
        for bname, belief in beliefs.items():
            row = {}
            for search in loops_for(kw):
                warm = PouctPlanner(num_sims=50, search=search, **kw)  # numba's compile or cache load: untimed
                warm.reset(problem, 0)
                warm.plan(belief, pose)
                best = 0.0
                for r in range(reps):
                    pl = PouctPlanner(num_sims=sims, search=search, **kw)
                    pl.reset(problem, r)
                    c0 = time.process_time()
                    pl.plan(belief, pose)
                    best = max(best, pl.last_num_sims / (time.process_time() - c0))
                row[search] = best
            row = {k: {"sims_per_cpu_s": v, "x_pomdp_py": v / row["pomdp_py"]} for k, v in row.items()}
            out[f"{size}x{size} {cname} {bname}"] = row
            print(f"  {size}x{size} {cname:>7} {bname:>7}: " + "  ".join(
                f"{k} {v['sims_per_cpu_s']:9,.0f}/s ({v['x_pomdp_py']:.2f}x)" for k, v in row.items()), flush=True)
    return out


def quality(n_tasks: int, sims: int, seed: int = 0) -> dict:
    cal = Calibration(STATIC, 1.0, {"sigma": 0.6, "tpr": 0.7}, {"sigma": 1.0, "tpr": 0.5})
    env = GridEnvironment(n_tasks=n_tasks)
    det, perfect = SimulatedDetector(), PerfectDetector()
    det.set_calibration(cal)
    noise = NoiseModel(cal, "dynamic_both")
    perfect_noise = NoiseModel(Calibration(PERFECT_NOISE, 0.0), "static")
    tasks = env.tasks(n_tasks, seed)
    out, actions = {}, {}
    for search in loops_for({}):
        planner = PouctPlanner(num_sims=sims, search=search)
        recs, ref, acts = [], {}, []
        c0 = time.process_time()
        for task in tasks:
            fan = FanTable(task.grid, env.fan_params)
            s = episode_seed(seed, task.task_id, 0)
            for role, d, nm in (("main", det, noise), ("perfect", perfect, perfect_noise)):
                problem = SearchProblem(task.grid, fan, nm.planning_params)
                res = run_episode(task, env, d, planner, nm, problem, s, Limits(), trace=True)
                r = res.to_dict()
                r.update(lower_bound=geometric_lower_bound(fan, task.start, task.target_cell), repeat=0)
                if role == "main":
                    recs.append(r)
                    acts.append([step["action"] for step in r["trace"]])
                else:
                    ref[(task.task_id, 0)] = r
        summ = summarise(recs, ref)
        actions[search] = acts
        out[search] = {"completion": summ["completion"], "completion_se": summ["completion_se"], "spl": summ["spl"],
                       "spl_se": summ["spl_se"], "actions": summ["actions"], "cpu_s": time.process_time() - c0}
    for search, row in out.items():
        row["same_actions_as_pomdp_py"] = actions[search] == actions["pomdp_py"]
        print(f"  {search:>9}: completion {row['completion']:.3f}±{row['completion_se']:.3f}  SPL {row['spl']:.3f}"
              f"±{row['spl_se']:.3f}  actions {row['actions']:.1f}  {row['cpu_s']:.0f} CPU-s  same actions as "
              f"pomdp_py's loop: {row['same_actions_as_pomdp_py']}", flush=True)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--sims", type=int, default=2000)
    ap.add_argument("--tasks", type=int, default=6)
    ap.add_argument("--sizes", type=int, nargs="*", default=[16, 32])
    ap.add_argument("--out", help="write the figures as JSON here")
    a = ap.parse_args()
    print(f"speed ({a.sims} simulations a plan, best of {a.reps}; loops: {', '.join(LOOPS)})")
    res = {"speed": {k: v for size in a.sizes for k, v in speed(size, a.reps, a.sims).items()}}
    if a.tasks:
        print(f"quality ({a.tasks} env=grid tasks, {a.sims} simulations a step, the default configuration)")
        res["quality"] = quality(a.tasks, a.sims)
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
