"""Quick quality sweep of planner configurations on env=grid 16×16 tasks (no SPL references: completion and actions).

    .venv/bin/python benchmarks/sweep_pouct.py 10 "greedy:greedy" "c100:num_sims=2000" "c30:num_sims=2000, exploration_const=30"

Each argument is LABEL:KWARGS, KWARGS being PouctPlanner keyword arguments
(or the word greedy). detector=simulated, noise=dynamic_both, seed 0: the
tasks and episode seeds of benchmarks/bench_pouct.py. Used for the
"Why these defaults" table of docs/planners/pouct.md.
"""
import sys
import time

import numpy as np

from lcom.model.fan import FanTable
from lcom.model.noise import Calibration, NoiseModel, NoiseParams
from lcom.model.problem import SearchProblem
from lcom.run.app import episode_seed
from lcom.run.episode import Limits, run_episode
from lcom_plugins.detectors.simulated import SimulatedDetector
from lcom_plugins.environments.grid import GridEnvironment
from lcom_plugins.planners.greedy import GreedyPlanner
from lcom_plugins.planners.pouct import PouctPlanner

STATIC = NoiseParams(0.827, 0.6, 0.918)
cal = Calibration(STATIC, 1.0, {"sigma": 0.6, "tpr": 0.7}, {"sigma": 1.0, "tpr": 0.5})
n = int(sys.argv[1])
env = GridEnvironment(n_tasks=n)
det = SimulatedDetector()
det.set_calibration(cal)
noise = NoiseModel(cal, "dynamic_both")
tasks = env.tasks(n, 0)
for spec in sys.argv[2:]:
    label, kw = spec.split(":", 1)
    pl = GreedyPlanner() if kw == "greedy" else PouctPlanner(**eval(f"dict({kw})"))
    t0 = time.perf_counter()
    res = []
    for task in tasks:
        fan = FanTable(task.grid, env.fan_params)
        r = run_episode(task, env, det, pl, noise, SearchProblem(task.grid, fan, noise.planning_params), episode_seed(0, task.task_id, 0), Limits(), trace=False)
        res.append((r.success, r.actions, r.finds))
    s = np.array(res)
    print(f"{label:>24}: completion {s[:,0].mean():.2f}  actions {s[:,1].mean():5.1f}  finds {s[:,2].mean():.1f}  per-task {list(s[:,1])}  ({time.perf_counter()-t0:.0f}s)", flush=True)
