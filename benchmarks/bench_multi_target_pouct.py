"""planner=pouct with several targets: simulations per CPU-second with 1 and with 3 targets, beside pomdp_py's MOS.

    nice -n 10 .venv/bin/python benchmarks/bench_multi_target_pouct.py [--size 16] [--sims 2000] [--reps 5]
                                                                      [--targets 1 3] [--out FILE]

One grid problem: a ``--size``² room of lcom's grid environment
(``generate_room``, a fixed seed), the fan of ``FanParams()`` (90°, 0.5–4 m
at 0.25 m cells), the static planning noise of the simulated detector. On
it, in the same process and interleaved (the machine is shared):

* **ours**: ``planner=pouct`` with its defaults (compiled loop, depth 3,
  ``--sims`` simulations a plan) planning the first step of a search for
  1 and for 3 targets, from a uniform belief per target (the first plan of
  a task) and from peaked beliefs (a plan in mid-search: most of each
  target's mass on a few cells of a different view). The ratio
  3-target / 1-target is the figure the target asks for (≥ 0.5).
* **pomdp_py's MOS**: ``pomdp_py.problems.multi_object_search`` itself (its
  OO-POMDP, histogram beliefs, laser sensor, stock POUCT with its random
  rollout) on the same map (walls and furniture as its obstacles), the same
  number of objects at the same cells, the same start cell, a laser of the
  same field of view and range, the same depth, γ, exploration constant and
  number of simulations; uniform prior.

Each figure is the best of ``--reps`` plans of simulations per CPU-second
of this process (numba's compile or cache load is untimed). Only MOS's
pygame visualisation needs pygame; a stub module stands in for it.
"""

from __future__ import annotations

import argparse
import gc
import json
import random
import sys
import time
import types

import numpy as np

from lcom.model.belief import Belief
from lcom.model.factored import FactoredBelief
from lcom.model.fan import FanParams, FanTable
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem
from lcom_plugins.environments.grid import generate_room
from lcom_plugins.planners.pouct import PouctPlanner
from lcom_plugins.planners.pouct.settings import PouctConfig

STATIC = NoiseParams(0.827, 0.6, 0.918)  # plugins/detectors/simulated.yaml's static calibration
DEFAULTS = PouctConfig()


def setup(size: int, n_max: int):
    """The map, the problem, the start pose and ``n_max`` distinct target cells (free floor, MOS can hold them)."""
    grid = generate_room(size, size, np.random.default_rng(size), furniture=size // 4)
    problem = SearchProblem(grid, FanTable(grid, FanParams()), STATIC)
    pose = next(iter(grid.free_poses()))
    rng = np.random.default_rng(0)
    free = [c for c in grid.candidate_cells() if grid.is_free(*c) and c != (pose.x, pose.y)]
    cells = [free[i] for i in rng.choice(len(free), n_max, replace=False)]
    return grid, problem, pose, cells


def peaked_beliefs(grid, problem, n: int) -> list[Belief]:
    """n beliefs, each with 80 % of its mass on every fifth cell of a different view and 20 % spread."""
    fan = problem.fan
    poses = list(grid.free_poses())
    out = []
    for k in range(n):
        q = poses[(k + 1) * len(poses) // (n + 2)]
        p = grid.flat(q.x, q.y) * 4 + q.theta
        view = fan.indices[fan.indptr[p]: fan.indptr[p + 1]]
        prior = np.full(grid.n_cells, 0.2 / grid.candidate_mask.sum()) * grid.candidate_mask
        prior[view[::5]] += 0.8 / view[::5].size
        out.append(Belief(grid, prior / prior.sum()))
    return out


def ours(problem, pose, belief, sims: int, seed: int) -> float:
    pl = PouctPlanner(num_sims=sims)
    pl.reset(problem, seed)
    c0 = time.process_time()
    pl.plan(belief, pose)
    return pl.last_num_sims / (time.process_time() - c0)


def mos_problem(grid, pose, cells):
    """pomdp_py's MosOOPOMDP on ``grid``: walls and furniture are its obstacles, 'T' the targets, 'r' the robot."""
    sys.modules.setdefault("pygame", types.ModuleType("pygame"))
    from pomdp_py.problems.multi_object_search.env.env import make_laser_sensor
    from pomdp_py.problems.multi_object_search.problem import MosOOPOMDP

    rows = []
    for y in range(grid.height):
        row = ["." if grid.is_free(x, y) else "x" for x in range(grid.width)]
        rows.append(row)
    for x, y in cells:
        rows[y][x] = "T"
    rows[pose.y][pose.x] = "r"
    world = "\n".join("".join(r) for r in rows)
    fp = FanParams()
    laser = make_laser_sensor(fp.fov_deg, (fp.min_range / grid.resolution, fp.max_range / grid.resolution), 0.5,
                              False)
    return MosOOPOMDP("r", sigma=0.05, epsilon=0.95, grid_map=world, sensors={"r": laser}, prior="uniform",
                      agent_has_map=True)


def mos(grid, pose, cells, sims: int, seed: int) -> float:
    import pomdp_py

    random.seed(seed)
    problem = mos_problem(grid, pose, cells)
    planner = pomdp_py.POUCT(max_depth=DEFAULTS.max_depth, discount_factor=0.9, num_sims=sims, planning_time=-1.0,
                             exploration_const=DEFAULTS.exploration_const,
                             rollout_policy=problem.agent.policy_model)
    was = gc.isenabled()
    gc.disable()  # as planner=pouct does during a plan
    try:
        c0 = time.process_time()
        planner.plan(problem.agent)
        return planner.last_num_sims / (time.process_time() - c0)
    finally:
        if was:
            gc.enable()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--size", type=int, default=16)
    ap.add_argument("--sims", type=int, default=DEFAULTS.num_sims)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--targets", type=int, nargs="*", default=[1, 3])
    ap.add_argument("--no-mos", action="store_true", help="skip pomdp_py's multi_object_search")
    ap.add_argument("--out", help="write the figures as JSON here")
    a = ap.parse_args()
    ns = sorted(set(a.targets))
    grid, problem, pose, cells = setup(a.size, max(ns))
    peaked = peaked_beliefs(grid, problem, max(ns))

    def belief(kind: str, n: int):
        bs = [Belief(grid) for _ in range(n)] if kind == "uniform" else [b.copy() for b in peaked[:n]]
        return bs[0] if n == 1 else FactoredBelief(bs)

    runs = {(who, kind, n): None for n in ns for who, kind in (("ours", "uniform"), ("ours", "peaked"), ("mos", "uniform"))
            if who == "ours" or not a.no_mos}
    for who, kind, n in runs:  # untimed warm-up: numba's compile or cache load, first imports
        if who == "ours":
            ours(problem, pose, belief(kind, n), 50, 0)
        else:
            mos(grid, pose, cells[:n], 20, 0)
    best = {k: 0.0 for k in runs}
    for r in range(a.reps):  # interleaved, so that load on the shared machine hits every figure alike
        for who, kind, n in runs:
            v = ours(problem, pose, belief(kind, n), a.sims, r) if who == "ours" else mos(grid, pose, cells[:n], a.sims, r)
            best[(who, kind, n)] = max(best[(who, kind, n)], v)
    print(f"{a.size}x{a.size} grid room, {a.sims} simulations a plan, depth {DEFAULTS.max_depth}, "
          f"c = {DEFAULTS.exploration_const:g}, best of {a.reps} (sims per CPU-second)")
    out: dict = {"size": a.size, "sims": a.sims, "reps": a.reps, "rows": []}
    for kind in ("uniform", "peaked"):
        base = best[("ours", kind, ns[0])]
        for n in ns:
            v = best[("ours", kind, n)]
            line = f"  ours {kind:>7}, {n} target{'s' if n > 1 else ' '}: {v:9,.0f}/s  ({v / base:.2f}x of {ns[0]} target)"
            row = {"who": "ours", "belief": kind, "targets": n, "sims_per_cpu_s": v, "ratio_to_first": v / base}
            m = best.get(("mos", kind, n))
            if m is not None:
                line += f"   pomdp_py MOS {m:9,.0f}/s  (ours {v / m:.1f}x)"
                row["mos_sims_per_cpu_s"] = m
            print(line, flush=True)
            out["rows"].append(row)
    if a.out:
        with open(a.out, "w", encoding="utf-8") as f:
            json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
