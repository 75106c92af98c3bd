"""Belief update and fan-table build: lcom's vectorised core vs pomdp_py's update_histogram_belief.

    python benchmarks/bench_core.py

Prints ms per update for both on 16×16 and 64×64 open rooms (null look and a
detection), the speed-up ratio measured in this run, and fan-table build time.
Targets: ≥ 30× faster than pomdp_py and < 0.1 ms per update at 64×64.
"""

from __future__ import annotations

import time

import numpy as np
import pomdp_py

from lcom.model.belief import Belief
from lcom.model.fan import FanParams, FanTable
from lcom.model.grid import WALL, GridMap, Pose
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import LCOM
from lcom.model.problem import SearchProblem


class S(pomdp_py.State):
    __slots__ = ("c",)

    def __init__(self, c):
        self.c = c

    def __hash__(self):
        return self.c

    def __eq__(self, o):
        return o.c == self.c


class Z(pomdp_py.Observation):
    def __init__(self, z):
        self.z = z

    def __hash__(self):
        return hash(self.z)

    def __eq__(self, o):
        return o.z == self.z


def room(n: int) -> GridMap:
    c = np.zeros((n, n), dtype=np.int8)
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = WALL
    return GridMap(c)


def timeit(fn, min_time=0.3):
    n, t = 0, 0.0
    t0 = time.perf_counter()
    while t < min_time:
        fn()
        n += 1
        t = time.perf_counter() - t0
    return t / n


def bench(n: int) -> None:
    g = room(n)
    t0 = time.perf_counter()
    fan = FanTable(g, FanParams())
    build = time.perf_counter() - t0
    problem = SearchProblem(g, fan, NoiseParams(0.827, 0.6, 0.9))
    m = LCOM(problem)
    pose = Pose(n // 2, n // 2, 1)
    noise = NoiseParams(0.827, 0.6, 0.9)
    z_cell = g.unflat(int(fan.cells(pose)[len(fan.cells(pose)) // 2]))
    for label, z in (("null", None), ("detection", z_cell)):
        b = Belief(g)

        def ours():
            b.update(m.likelihood(pose, z, noise))

        # pomdp_py's reference: per-state Python callbacks over a Histogram
        lik = m.likelihood(pose, z, noise)

        class OM(pomdp_py.ObservationModel):
            def probability(self, observation, next_state, action):
                return lik[next_state.c]

        class TM(pomdp_py.TransitionModel):
            def probability(self, next_state, state, action):
                return 1.0

        hist = pomdp_py.Histogram({S(int(i)): 1.0 for i in np.flatnonzero(g.candidate_mask)})
        a = pomdp_py.SimpleAction("look")

        def theirs():
            pomdp_py.update_histogram_belief(hist, a, Z(z), OM(), TM(), static_transition=True)

        m._cache.clear()
        t_ours, t_theirs = timeit(ours), timeit(theirs)
        print(f"{n}x{n} {label:<9}  lcom {t_ours * 1e3:8.4f} ms   pomdp_py {t_theirs * 1e3:8.3f} ms"
              f"   speed-up {t_theirs / t_ours:7.1f}x")
    print(f"{n}x{n} fan table: {build * 1e3:.1f} ms to build ({fan.indices.size} (pose, cell) entries, "
          f"mean |V| {fan.indices.size / max(1, (g.free_mask.sum() * 4)):.1f})")


if __name__ == "__main__":
    for n in (16, 64):
        bench(n)
