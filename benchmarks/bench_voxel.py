"""The voxel model's costs: frustum-table build time and memory, and the belief update per Look, each
against the 2D fan table and 2D belief update on the same room measured in the same run.

    python benchmarks/bench_voxel.py [--sizes 32x8 128x16]

Rooms: ``lcom.model.voxels.random_room`` (border walls, an inner wall, boxes and shelves) of n×n cells
(0.25 m) and K levels reaching 2.0 m (0.25 m levels at K = 8, 0.125 m at K = 16). Camera: the default
``FrustumParams``: 4 headings × 4 pitches (+30°, 0°, −20°, −45°) × 2 heights (0.6 m, 1.1 m), 90° × 60°
field of view, 0.5–4 m. 2D baseline: ``FanTable`` with 90°, 0.5–4 m on the room's grid.
A Look is the likelihood plus the Bayes update: a NULL, a detection with the Gaussian's normalisers
cached for its pose (warm) and one from a pose not looked from before (cold: the O(|V|²) normalisers).
Targets: a Look ≤ 1 ms at 32×32×8 and ≤ 10 ms at 128×128×16; tables ≤ 1 GB at 128×128×16.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.frustum import FrustumParams, FrustumTable
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import LCOM
from lcom.model.problem import SearchProblem
from lcom.model.voxel_belief import VoxelBelief
from lcom.model.voxel_observation import VoxelLCOM
from lcom.model.voxels import random_room

NOISE = NoiseParams(0.827, 0.6, 0.9)
TARGET_MS = {32: 1.0, 128: 10.0}


def timeit(fn, min_time=0.3) -> float:
    """Mean seconds per call over at least ``min_time`` seconds."""
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < min_time:
        fn()
        n += 1
    return (time.perf_counter() - t0) / n


def built(make):
    t0 = time.perf_counter()
    out = make()
    return out, time.perf_counter() - t0


def bench(n: int, levels: int) -> None:
    vmap = random_room(1, width=n, height=n, levels=levels, level_height=2.0 / levels, furniture=n * n // 60,
                       shelves=n * n // 200)
    grid = vmap.grid
    table, t3 = built(lambda: FrustumTable(vmap, FrustumParams()))
    fan, t2 = built(lambda: FanTable(grid, FanParams(max_range=4.0)))
    sizes3, sizes2 = np.diff(table.indptr), np.diff(fan.indptr)
    fan_bytes = fan.indptr.nbytes + fan.indices.nbytes
    print(f"\n{n}x{n}x{levels} ({vmap.holdable_mask.sum()} holdable voxels, {int((grid.cells == 0).sum())} free cells)")
    print(f"  table build   3D {t3:8.2f} s   2D {t2:8.3f} s   ratio {t3 / t2:7.1f}x")
    print(f"  CSR memory    3D {table.nbytes / 2**20:8.1f} MiB 2D {fan_bytes / 2**20:8.2f} MiB ratio "
          f"{table.nbytes / fan_bytes:7.1f}x   ({table.n_poses} 3D poses, mean |V| {sizes3[sizes3 > 0].mean():.0f} "
          f"voxels, max {sizes3.max()}; 2D mean |V| {sizes2[sizes2 > 0].mean():.0f} cells)")
    rng = np.random.default_rng(0)
    poses3 = [table.pose_of(i) for i in rng.permutation(np.flatnonzero(sizes3 >= 8))[:400]]
    poses2 = [fan.pose_of(i) for i in rng.permutation(np.flatnonzero(sizes2 >= 8))[:400]]
    model3, model2 = VoxelLCOM(table), LCOM(SearchProblem(grid, fan, NOISE))
    b3, b2 = VoxelBelief(vmap), Belief(grid)
    z3 = [vmap.unflat(int(table.voxels(p)[0])) for p in poses3]
    z2 = [grid.unflat(int(fan.cells(p)[0])) for p in poses2]
    it = iter(range(10**9))

    def look3(z=True):
        i = next(it) % len(poses3)
        b3.update(model3.likelihood(poses3[i], z3[i] if z else None, NOISE))

    def look2(z=True):
        i = next(it) % len(poses2)
        b2.update(model2.likelihood(poses2[i], z2[i] if z else None, NOISE))

    for p, z in zip(poses3, z3):  # warm the caches
        model3.likelihood(p, z, NOISE)
    for p, z in zip(poses2, z2):
        model2.likelihood(p, z, NOISE)
    rows = [("null", timeit(lambda: look3(False)), timeit(lambda: look2(False))),
            ("detection, warm", timeit(look3), timeit(look2))]
    cold3 = VoxelLCOM(table, cache_size=1)
    cold2 = LCOM(SearchProblem(grid, fan, NOISE), cache_size=1)
    rows.append(("detection, cold",
                 timeit(lambda: b3.update(cold3.likelihood(poses3[(i := next(it) % len(poses3))], z3[i], NOISE))),
                 timeit(lambda: b2.update(cold2.likelihood(poses2[(i := next(it) % len(poses2))], z2[i], NOISE)))))
    target = TARGET_MS.get(n)
    for label, s3, s2 in rows:
        ok = "" if target is None else f"  target ≤ {target:g} ms: {'met' if s3 * 1e3 <= target else 'MISSED'}"
        print(f"  Look {label:16s} 3D {s3 * 1e3:7.3f} ms   2D {s2 * 1e3:7.3f} ms   ratio {s3 / s2:6.1f}x{ok}")
    if n == 128:
        print(f"  table memory target ≤ 1 GB: {'met' if table.nbytes <= 1e9 else 'MISSED'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", nargs="+", default=["32x8", "128x16"], help="n×K: n×n cells, K levels")
    args = ap.parse_args()
    for s in args.sizes:
        n, levels = (int(v) for v in s.split("x"))
        bench(n, levels)


if __name__ == "__main__":
    main()
