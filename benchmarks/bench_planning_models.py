"""Plan time of planner=pouct for each planning model (static, evidence) in each search loop (pomdp_py, compiled).

    python benchmarks/bench_planning_models.py [--sims 2000] [--reps 3] [--size 16]

One plan of ``--sims`` simulations from a uniform belief on a generated room
(the evidence model: tests/planners/test_pouct_evidence.py's hand-made
densities, three bins), best of ``--reps`` CPU times after a warm-up plan
(numba's compile or cache load is not timed). Prints ms per plan,
simulations per CPU-second, and the compiled loop's speed-up over pomdp_py's
loop measured in the same run. Both loops grow the same tree
(tests/planners/test_pouct_evidence.py).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "planners"))

from test_pouct_evidence import hand_made_evidence  # noqa: E402

from lcom.model.belief import Belief  # noqa: E402
from lcom.model.fan import FanParams, FanTable  # noqa: E402
from lcom.model.noise import NoiseParams  # noqa: E402
from lcom.model.problem import SearchProblem  # noqa: E402
from lcom_plugins.environments.grid import generate_room  # noqa: E402
from lcom_plugins.planners.pouct import PouctPlanner  # noqa: E402


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sims", type=int, default=2000)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--size", type=int, default=16)
    args = ap.parse_args()
    grid = generate_room(args.size, args.size, np.random.default_rng(args.size), furniture=args.size // 4)
    problem = SearchProblem(grid, FanTable(grid, FanParams()), NoiseParams(0.827, 0.6, 0.918), delta=0.02,
                            evidence=hand_made_evidence())
    pose = next(iter(grid.free_poses()))
    print(f"{args.size}x{args.size} room, {args.sims} simulations per plan, best of {args.reps} (CPU time)")
    for model in ("static", "evidence"):
        best = {}
        for search in ("pomdp_py", "compiled"):
            times = []
            for r in range(args.reps):
                planner = PouctPlanner(num_sims=args.sims, search=search, planning_model=model)
                planner.reset(problem, r)
                belief = Belief(grid)
                planner.plan(belief, pose)  # warm-up: numba's compile / cache load, the tables
                t = time.process_time()
                planner.plan(belief, pose)
                times.append(time.process_time() - t)
            best[search] = min(times)
            print(f"  {model:>8} {search:>8}: {best[search] * 1e3:7.1f} ms per plan, "
                  f"{args.sims / best[search]:9.0f} sims/cpu-s")
        print(f"  {model:>8} compiled / pomdp_py: {best['pomdp_py'] / best['compiled']:.1f}x")


if __name__ == "__main__":
    main()
