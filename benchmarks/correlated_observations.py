"""Correlated observations on vs off, paired, on the household suite's smallest categories (docs/design.md §10).

    nice -n 19 python benchmarks/correlated_observations.py [--tasks 60] [--suite large] [--small 6]
        [--correlated auto] [override ...]

Takes the suite's targets of the ``--small`` categories with the smallest footprint (as
benchmarks/paired_by_category.py does), the first ``--tasks`` of them, and runs each twice with the same
episode seed: ``correlated=none`` and ``correlated=<--correlated>``, every other key from the overrides
(default: ``detector=vild noise=evidence planner=greedy``). Prints the paired Δ actions and Δ completion
± SE (on − off), over all the tasks and per category, and how often C was in the target's room.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tasks", type=int, default=60)
    p.add_argument("--suite", default="large")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--small", type=int, default=6)
    p.add_argument("--correlated", default="auto")
    p.add_argument("overrides", nargs="*", default=["detector=vild", "noise=evidence", "planner=greedy"])
    a = p.parse_args()

    from lcom.model.observation_model import LCOM
    from lcom.run.app import episode_seed
    from lcom.run.config import check_values, compose
    from lcom.run.episode import run_episode
    from lcom.run.factory import build_search
    from lcom_plugins.environments.household import objects as lib

    base = ["env=household", f"env.suite={a.suite}", f"seed={a.seed}", *a.overrides]
    cfg = compose(base + [f"correlated={a.correlated}"])
    check_values(cfg)
    search = build_search(cfg, env=True)
    radius = {c: lib.footprint_radius(c, "medium") for c in lib.CATEGORIES}
    small = sorted(radius, key=radius.get)[: a.small]
    tasks = [t for t in search.env.tasks(None, a.seed) if t.info.get("category") in small][: a.tasks]
    print(f"{len(tasks)} tasks of {', '.join(small)}; {' '.join(base)}; correlated={a.correlated} vs none")
    rows, looks = [], []
    t0 = time.perf_counter()
    for task in tasks:
        seed = episode_seed(a.seed, task.task_id, 0)
        co = search.correlated(task)
        hints, prior = search.hints(task)
        out = {}
        for name, corr in (("off", None), ("on", co)):
            problem = search.problem(task.grid, search.fan(task.grid))
            res = run_episode(task, search.env, search.detector, search.planner, search.noise, problem, seed,
                              search.limits, corr is not None, LCOM(problem), prior, correlated=corr)
            out[name] = res
        if co is not None:  # how well the detector answers C's expression: hits where a C is in view
            target = task.scene.objects[task.info["target_index"]]
            cs = [tuple(o.cell) for o in task.scene.objects if o.category == co.category and o.room == target.room]
            for s in out["on"].trace:
                c = s.get("correlated")
                if s["action"] != "Look" or c is None:
                    continue
                view = set(problem.view(tuple(s["pose"])).tolist())
                seen = [xy for xy in cs if task.grid.flat(*xy) in view]
                hit = c["z"] is not None and any(max(abs(c["z"][0] - x), abs(c["z"][1] - y)) <= 1 for x, y in seen)
                looks.append((bool(cs), bool(seen), hit, c["z"] is not None, c["c"]))
        rows.append((task.info["category"], co.category if co else None, co is not None and co.cell is not None,
                     out["off"].actions, out["on"].actions, float(out["off"].success), float(out["on"].success)))
    search.env.close()
    print(f"{time.perf_counter() - t0:.0f} s for {2 * len(rows)} episodes")

    def report(label, rs):
        if len(rs) < 2:
            print(f"{label}: {len(rs)} pairs, too few")
            return
        off, on = np.array([r[3] for r in rs], float), np.array([r[4] for r in rs], float)
        s_off, s_on = np.array([r[5] for r in rs]), np.array([r[6] for r in rs])
        d, ds = on - off, s_on - s_off
        se = lambda v: v.std(ddof=1) / math.sqrt(len(v))  # noqa: E731
        with_c = sum(r[2] for r in rs)
        print(f"{label}: {len(rs)} pairs (C in the room {with_c}), actions off {off.mean():.2f} -> on {on.mean():.2f}: "
              f"Δ {d.mean():+.2f} ± {se(d):.2f}; completion {s_off.mean():.3f} -> {s_on.mean():.3f}: "
              f"Δ {ds.mean():+.3f} ± {se(ds):.3f}")

    lk = np.array(looks, dtype=float).reshape(-1, 5)
    for label, m in (("a C in view", lk[:, 1] == 1), ("C in the room, none in view", (lk[:, 0] == 1) & (lk[:, 1] == 0)),
                     ("no C in the room", lk[:, 0] == 0)):
        if m.any():
            print(f"C's looks, {label}: {int(m.sum())}, detected {lk[m, 3].mean():.2f}, within 1 cell of a C "
                  f"{lk[m, 2].mean():.2f}, mean confidence {lk[m, 4].mean():.3f}")
    report("all", rows)
    for c in small:
        cs = [r for r in rows if r[0] == c]
        if cs:
            report(f"  {c} (C = {cs[0][1]})", cs)


if __name__ == "__main__":
    main()
