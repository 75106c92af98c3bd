"""Sweep throughput: episodes per minute of one multirun with 1 and with 2 local workers.

    python benchmarks/bench_sweep.py [--launcher joblib|ray] [--tasks 8] [--jobs 4] [overrides ...]
    python benchmarks/bench_sweep.py --launcher ray --experiment paper    # a whole experiment's sweep

Runs ``python -m lcom -m`` over ``--jobs`` seeds (one job each, ``--tasks``
tasks per job, SPL's references included) twice in this run: with one
worker, then with two (joblib's ``n_jobs``, or Ray with ``num_cpus``), and
prints episodes per minute of each and their ratio. ``--experiment NAME`` times
``python -m lcom -m +experiment=NAME`` instead (its own jobs; ``--tasks`` and
``--jobs`` unused). Each job is a separate
process with its own seeds and no shared state, so the ratio is what a
second core buys; the machine must otherwise be idle (the target:
≥ 1.7× with 2 workers). Default sweep: the household rooms with vild and
PO-UCT, ``python -m lcom``'s embedded default.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def sweep(workers: int, launcher: str, tasks: int, jobs: int, extra: list[str], experiment: str | None = None
          ) -> tuple[float, int]:
    out = Path(tempfile.mkdtemp(prefix=f"lcom_sweep_{workers}_"))
    seeds = ",".join(str(s) for s in range(jobs))
    if launcher == "joblib":
        launch = ["hydra/launcher=joblib", f"hydra.launcher.n_jobs={workers}"]
    else:
        launch = ["hydra/launcher=ray", f"+hydra.launcher.ray.init.num_cpus={workers}"]
    what = [f"+experiment={experiment}"] if experiment else [f"seed={seeds}", f"tasks={tasks}"]
    cmd = [sys.executable, "-m", "lcom", "-m", *what, "quiet=true", f"hydra.sweep.dir={out}", *launch, *extra]
    t = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env={**os.environ, "RAY_USAGE_STATS_ENABLED": "0"})
    seconds = time.perf_counter() - t
    episodes = sum(1 for f in out.rglob("episodes.jsonl") for line in f.open() if json.loads(line)["role"] == "main")
    return seconds, episodes


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--launcher", default="joblib", choices=("joblib", "ray"))
    p.add_argument("--tasks", type=int, default=8)
    p.add_argument("--jobs", type=int, default=4)
    p.add_argument("--experiment", help="time this experiment's whole sweep (e.g. paper) instead of seeds x tasks")
    p.add_argument("overrides", nargs="*", help="extra overrides of python -m lcom (e.g. env=grid detector=simulated)")
    a = p.parse_args()
    res = {w: sweep(w, a.launcher, a.tasks, a.jobs, a.overrides, a.experiment) for w in (1, 2)}
    rate = {w: e / s * 60 for w, (s, e) in res.items()}
    for w, (s, e) in res.items():
        print(f"{a.launcher}, {w} worker(s): {e} episodes in {s:.1f} s = {rate[w]:.1f} episodes/min")
    what = f"+experiment={a.experiment}" if a.experiment else f"{a.jobs} jobs x {a.tasks} tasks"
    print(f"2 workers / 1 worker = {rate[2] / rate[1]:.2f}x (target >= 1.7x)  sweep: {what} {' '.join(a.overrides)}")


if __name__ == "__main__":
    main()
