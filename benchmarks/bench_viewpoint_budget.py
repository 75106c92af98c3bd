"""Planning quality of ``planner=viewpoint`` against its time budget per action, paired on the same tasks and seeds.

    python benchmarks/bench_viewpoint_budget.py [--tasks 10] [--budgets 0.02,1.0] [overrides ...]

Runs ``python -m lcom``'s batch (default: env=grid detector=simulated detector.profile=hu noise=evidence) once
per budget (``planner.planning_time=<s>``, ``planner.num_sims=null``: wall-clock budgets, so not bit-for-bit
reproducible) and once with the default fixed budget (``planner.num_sims`` of ViewpointConfig), and prints
completion, mean actions, SPL_geo and the mean simulations and plan time per action; then each budget's paired
difference (mean ± SE over tasks) against the largest budget measured in the same run. The target: quality at
20 ms per action equal to that at 1 s (every paired Δ within 2 SE of zero).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np


def run(overrides: list[str], tasks: int, seed: int, tag: str) -> dict:
    from lcom.run import app
    from lcom.run.config import compose

    cfg = compose(["planner=viewpoint", f"tasks={tasks}", f"seed={seed}", "spl_reference=false", "quiet=true",
                   "resume=false", *overrides])
    sims: list[int] = []
    plan_ms: list[float] = []
    run_episode = app.run_episode

    def instrumented(task, env, det, planner, *rest, **kw):
        plan = planner.plan

        def timed(belief, pose):
            t = time.perf_counter()
            a = plan(belief, pose)
            plan_ms.append((time.perf_counter() - t) * 1000)
            sims.append(planner.last_num_sims)
            return a

        planner.plan = timed
        try:
            return run_episode(task, env, det, planner, *rest, **kw)
        finally:
            planner.__dict__.pop("plan", None)

    app.run_episode = instrumented
    out = os.path.join("/tmp", f"lcom_bench_viewpoint_budget_{tag}_{os.getpid()}")
    try:
        app.run(cfg, output_dir=out)
    finally:
        app.run_episode = run_episode
    recs = {}
    with open(os.path.join(out, "episodes.jsonl"), encoding="utf-8") as f:
        for line in f:
            r = json.loads(line)
            if r.get("role", "main") == "main":
                lb = r.get("lower_bound", -1)
                r["spl_geo"] = (lb / max(r["actions"], lb)) if r["success"] and lb > 0 else 0.0
                recs[r["task_id"]] = r
    return {"recs": recs, "sims": float(np.mean(sims)), "plan_ms": float(np.mean(plan_ms)),
            "plan_p95": float(np.percentile(plan_ms, 95))}


def paired(a: dict, b: dict, key: str) -> tuple[float, float]:
    ids = sorted(set(a) & set(b))
    d = np.array([float(a[i][key]) - float(b[i][key]) for i in ids])
    return float(d.mean()), float(d.std(ddof=1) / np.sqrt(d.size)) if d.size > 1 else float("nan")


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--tasks", type=int, default=10)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--budgets", default="0.02,1.0", help="seconds per action, comma-separated")
    p.add_argument("overrides", nargs="*", help="key=value overrides for python -m lcom")
    a = p.parse_args()
    base = a.overrides or ["env=grid", "detector=simulated", "detector.profile=hu", "noise=evidence"]
    budgets = [float(x) for x in a.budgets.split(",")]
    rows = {f"{b:g} s": run([*base, f"planner.planning_time={b}", "planner.num_sims=null"], a.tasks, a.seed,
                            f"t{b:g}") for b in budgets}
    rows["default num_sims"] = run(base, a.tasks, a.seed, "default")
    ref_name = f"{max(budgets):g} s"
    ref = rows[ref_name]["recs"]
    print(f"planner=viewpoint, {' '.join(base)}, {a.tasks} tasks, paired against {ref_name} per action")
    print(f"{'budget':<17} {'completion':>10} {'actions':>8} {'SPL_geo':>8} {'sims':>7} {'plan ms':>8} {'p95 ms':>7}"
          f" {'Δ actions':>14} {'Δ SPL_geo':>16}")
    for name, r in rows.items():
        recs = list(r["recs"].values())
        comp = np.mean([x["success"] for x in recs])
        act = np.mean([x["actions"] for x in recs])
        spl = np.mean([x["spl_geo"] for x in recs])
        da, sa = paired(r["recs"], ref, "actions")
        ds, ss = paired(r["recs"], ref, "spl_geo")
        print(f"{name:<17} {comp:10.3f} {act:8.2f} {spl:8.3f} {r['sims']:7.0f} {r['plan_ms']:8.1f} {r['plan_p95']:7.1f}"
              f" {da:+7.2f} ± {sa:4.2f} {ds:+8.3f} ± {ss:5.3f}")


if __name__ == "__main__":
    main()
