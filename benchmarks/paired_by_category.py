"""Paired differences between two household runs, over all tasks and over the smallest categories.

    python benchmarks/paired_by_category.py RUN BASELINE [--suite large] [--small 6]

Pairs the two runs' searches (role "main") by (task, repeat), reads each task's target category from
the suite, and prints the mean paired Δ of actions and completion ± SE for every task and for the
``--small`` categories with the smallest footprint (the objects a correlational prior should help
most: docs/design.md §10). Both runs must be of the same suite and seed.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np


def searches(run: Path) -> dict[tuple[str, int], dict]:
    out = {}
    for line in (run / "episodes.jsonl").read_text().splitlines():
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            continue
        if r.get("role", "main") == "main":
            out.setdefault((r["task_id"], r.get("repeat", 0)), r)
    return out


def main() -> None:
    from lcom_plugins.environments.household import objects as lib
    from lcom_plugins.environments.household.suites import build_suite

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("run", type=Path)
    p.add_argument("baseline", type=Path)
    p.add_argument("--suite", default="large")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--small", type=int, default=6, help="how many of the smallest categories (default 6)")
    a = p.parse_args()
    run, base = searches(a.run), searches(a.baseline)
    category = {t.task_id: t.info["category"] for t in build_suite(a.suite, a.seed)}
    radius = {c: lib.footprint_radius(c, "medium") for c in lib.CATEGORIES}
    small = sorted(radius, key=radius.get)[: a.small]
    print(f"smallest {a.small} categories by footprint: {', '.join(small)}")
    for name, keep in (("all", lambda c: True), ("small", lambda c: c in small)):
        keys = [k for k in run if k in base and keep(category[k[0]])]
        if len(keys) < 2:
            print(f"{name}: {len(keys)} pairs, too few")
            continue
        x = np.array([run[k]["actions"] for k in keys], float)
        y = np.array([base[k]["actions"] for k in keys], float)
        s = np.array([float(run[k]["success"]) - float(base[k]["success"]) for k in keys])
        d = x - y

        def se(v):
            return v.std(ddof=1) / math.sqrt(len(v))

        print(f"{name}: {len(keys)} pairs, actions {x.mean():.2f} vs {y.mean():.2f}: "
              f"Δ actions {d.mean():+.2f} ± {se(d):.2f}, Δ completion {s.mean():+.3f} ± {se(s):.3f}")


if __name__ == "__main__":
    main()
