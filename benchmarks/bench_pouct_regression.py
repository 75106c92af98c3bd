"""planner=pouct with one target: this checkout's compiled search against another revision's, in the same run.

    nice -n 10 .venv/bin/python benchmarks/bench_pouct_regression.py --against 7943a0b~1 \
        [--pairs 5] [--reps 5] [--sims 3000] [--sizes 16 64] [--beliefs uniform peaked]

``--against`` is a git revision (its ``lcom/``, ``plugins/`` and ``conf/``
are extracted with ``git archive`` into a temporary folder) or a folder that
holds such a tree (a ``git worktree``, say). The two trees run alternately in
fresh subprocesses, ``--pairs`` times (old then new, then new then old, and
so on), so a change in the machine's load falls on both. Each subprocess imports its own tree (the
packages ``lcom``, ``lcom_plugins`` and ``lcom_conf`` from that tree, ahead of
the installed ones), builds the problems of benchmarks/bench_pouct.py's speed
rows (a ``size``² room of ``generate_room`` with a fixed seed, ``FanParams()``,
the simulated detector's static noise; the first free pose; a uniform belief
and one peaked in the robot's view), plans once per problem untimed (numba's
compile or cache load, the first allocations), then times ``--reps`` plans of
``--sims`` simulations with the same planner seed, in CPU seconds of the
process (``time.process_time``).

Printed per problem: the median simulations per CPU-second of each tree
over all its plans, the new / old ratio of those medians and the median of
the ratios pair by pair, the plan's set-up (a 1-simulation plan) and the
cost of a further simulation. Each plan's tree is hashed (every node's
visits and value, every edge's observation): the two trees must grow the
same search tree for the same seed, and the run says whether they did.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
PACKAGES = {"lcom": "lcom", "lcom_plugins": "plugins", "lcom_conf": "conf"}  # import name → folder of the tree


# ---------------------------------------------------------------- in the subprocess: one tree
def _problems(sizes: list[int], beliefs: list[str]):
    import numpy as np
    from pouct_cases import peaked_belief  # benchmarks/, beside this script

    from lcom.model.belief import Belief
    from lcom.model.fan import FanParams, FanTable
    from lcom.model.noise import NoiseParams
    from lcom.model.problem import SearchProblem
    from lcom_plugins.environments.grid import generate_room

    static = NoiseParams(0.827, 0.6, 0.918)  # plugins/detectors/simulated.yaml's static calibration
    for size in sizes:
        grid = generate_room(size, size, np.random.default_rng(size), furniture=size // 4)
        problem = SearchProblem(grid, FanTable(grid, FanParams()), static)
        pose = next(iter(grid.free_poses()))
        for kind in beliefs:
            if kind == "uniform":
                belief = Belief(grid)
            else:  # Finds on offer, detections, multi-look posteriors
                belief = peaked_belief(problem, pose)
            yield f"{size}x{size} {kind}", problem, belief, pose


def _tree_digest(planner) -> str:
    import numpy as np

    tree = planner._pouct._ctree
    nv, nq = (int(x) for x in tree.counts)
    h = hashlib.sha1()
    for a in (tree.v_visits[:nv], tree.v_obs[:nv], tree.v_next[:nv], tree.v_firstq[:nv], tree.v_nq[:nv],
              tree.q_kind[:nq], tree.q_arg[:nq], tree.q_n[:nq], tree.q_child[:nq]):
        h.update(np.ascontiguousarray(a, dtype=np.int64).tobytes())
    h.update(np.ascontiguousarray(tree.q_val[:nq], dtype=np.float64).tobytes())
    return h.hexdigest()[:16]


def worker(root: str, sizes: list[int], beliefs: list[str], sims: int, reps: int, seed: int) -> None:
    sys.path.insert(0, root)
    import gc

    from lcom_plugins.planners.pouct import PouctPlanner

    loaded = sys.modules["lcom_plugins.planners.pouct"].__file__
    if not loaded.startswith(root):
        raise RuntimeError(f"imported {loaded}, not the tree under {root}")
    out = {}
    for name, problem, belief, pose in _problems(sizes, beliefs):
        warm = PouctPlanner(num_sims=sims)  # untimed: numba's compile or cache load, the first allocations
        warm.reset(problem, seed)
        warm.plan(belief, pose)
        rates, setups, digests, actions = [], [], set(), set()
        for _ in range(reps):
            gc.collect()
            one = PouctPlanner(num_sims=1)
            one.reset(problem, seed)
            c0 = time.process_time()
            one.plan(belief, pose)
            setups.append(time.process_time() - c0)
            pl = PouctPlanner(num_sims=sims)
            pl.reset(problem, seed)
            c0 = time.process_time()
            action = pl.plan(belief, pose)
            c = time.process_time() - c0
            rates.append(pl.last_num_sims / c)
            digests.add(_tree_digest(pl))
            actions.add(repr(action))
        out[name] = {"rates": rates, "setup_s": setups, "digests": sorted(digests), "actions": sorted(actions)}
    print("RESULT " + json.dumps(out))


# ---------------------------------------------------------------- the driver
def _tree_root(against: str, tmp: Path) -> Path:
    """A folder holding the other revision's packages under their import names (symlinks)."""
    src = Path(against)
    if not src.is_dir():
        src = tmp / "tree"
        src.mkdir()
        rev = subprocess.run(["git", "rev-parse", "--verify", against + "^{commit}"], cwd=HERE.parent, check=True,
                             capture_output=True, text=True).stdout.strip()
        archive = subprocess.run(["git", "archive", rev, *PACKAGES.values()], cwd=HERE.parent, check=True,
                                 capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(src)], input=archive, check=True)
    return _shim(src.resolve(), tmp / "old")


def _shim(src: Path, dest: Path) -> Path:
    dest.mkdir()
    for name, folder in PACKAGES.items():
        if not (src / folder).is_dir():
            raise SystemExit(f"{src} has no {folder}/: not a checkout of this project")
        (dest / name).symlink_to(src / folder, target_is_directory=True)
    return dest


def _run(root: Path, args) -> dict:
    cmd = [sys.executable, str(Path(__file__).resolve()), "--worker", str(root), "--sims", str(args.sims),
           "--reps", str(args.reps), "--seed", str(args.seed), "--sizes", *map(str, args.sizes),
           "--beliefs", *args.beliefs]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise SystemExit(f"the worker for {root} failed:\n{proc.stderr[-4000:]}")
    line = next(x for x in proc.stdout.splitlines() if x.startswith("RESULT "))
    return json.loads(line[len("RESULT "):])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--against", default="7943a0b~1", help="a git revision, or a folder holding its tree")
    ap.add_argument("--pairs", type=int, default=5, help="old, new subprocesses run alternately this many times")
    ap.add_argument("--reps", type=int, default=5, help="timed plans per subprocess and problem")
    ap.add_argument("--sims", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--sizes", type=int, nargs="+", default=[16, 64])
    ap.add_argument("--beliefs", nargs="+", choices=("uniform", "peaked"), default=["uniform", "peaked"])
    ap.add_argument("--worker", metavar="ROOT", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.worker:
        worker(args.worker, args.sizes, args.beliefs, args.sims, args.reps, args.seed)
        return
    with tempfile.TemporaryDirectory(prefix="bench_pouct_regression_") as tmp:
        tmp = Path(tmp)
        roots = {"old": _tree_root(args.against, tmp), "new": _shim(HERE.parent, tmp / "new")}
        runs: dict[str, list[dict]] = {"old": [], "new": []}
        for i in range(args.pairs):
            for which in ("old", "new") if i % 2 == 0 else ("new", "old"):  # ABBA: a drift in load hits both
                runs[which].append(_run(roots[which], args))
            print(f"pair {i + 1}/{args.pairs} done", flush=True)
    print(f"{args.against} (old) against this checkout (new): {args.sims} simulations a plan, seed {args.seed}, "
          f"{args.pairs} pairs x {args.reps} plans, sims per CPU-second (median)")
    for name in runs["old"][0]:
        old = [r for run in runs["old"] for r in run[name]["rates"]]
        new = [r for run in runs["new"] for r in run[name]["rates"]]
        pair = [statistics.median(n[name]["rates"]) / statistics.median(o[name]["rates"])
                for o, n in zip(runs["old"], runs["new"])]
        digests = {w: {d for run in runs[w] for d in run[name]["digests"]} for w in runs}
        same = digests["old"] == digests["new"] and len(digests["new"]) == 1
        setup = {w: 1e3 * statistics.median(s for run in runs[w] for s in run[name]["setup_s"]) for w in runs}
        per_sim = {w: 1e6 * (args.sims / statistics.median(r for run in runs[w] for r in run[name]["rates"])
                             - setup[w] / 1e3) / (args.sims - 1) for w in runs}
        print(f"  {name:>14}: old {statistics.median(old):8.0f}  new {statistics.median(new):8.0f}  "
              f"new/old {statistics.median(new) / statistics.median(old):.3f} (pairs: median "
              f"{statistics.median(pair):.3f}, {min(pair):.3f}-{max(pair):.3f})  set-up ms old {setup['old']:.2f} "
              f"new {setup['new']:.2f}; us per further sim old {per_sim['old']:.2f} new {per_sim['new']:.2f}; "
              f"same tree: {'yes' if same else 'NO ' + str(digests)}", flush=True)


if __name__ == "__main__":
    main()
