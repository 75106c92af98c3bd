"""Shortest paths over poses under T (Move: turn, then step if free).

Used by the greedy planner and by the geometric SPL lower bound
(fewest moves to a pose that sees the target, + Look + Find).
Pose index as in :class:`lcom.model.fan.FanTable`: ``flat(x, y) * 4 + θ``.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from lcom.model.fan import FanTable
from lcom.model.grid import GridMap, Pose


def bfs(grid: GridMap, start: Pose) -> tuple[np.ndarray, np.ndarray]:
    """(dist, first): fewest Moves from ``start`` to every pose (−1 unreachable) and the
    direction of the first Move on one shortest path to it (−1 for start/unreachable).

    Neighbours are expanded in direction order N, E, S, W, so ties are deterministic.
    """
    w = grid.width
    dist = np.full(grid.n_cells * 4, -1, dtype=np.int64)
    first = np.full(grid.n_cells * 4, -1, dtype=np.int64)
    s = (start.y * w + start.x) * 4 + start.theta
    dist[s] = 0
    q = deque([(start, -1)])
    while q:
        p, f = q.popleft()
        d = dist[(p.y * w + p.x) * 4 + p.theta] + 1
        for direction in range(4):
            n = grid.move(p, direction)
            i = (n.y * w + n.x) * 4 + n.theta
            if dist[i] < 0:
                dist[i] = d
                first[i] = direction if f < 0 else f
                q.append((n, first[i]))
    return dist, first


def poses_seeing(fan: FanTable, cell: tuple[int, int]) -> np.ndarray:
    """Pose indices whose V contains ``cell``."""
    hits = np.flatnonzero(fan.indices == fan.grid.flat(*cell))
    return np.searchsorted(fan.indptr, hits, side="right") - 1


def geometric_lower_bound(fan: FanTable, start: Pose, target: tuple[int, int]) -> int:
    """Fewest actions of any search: Moves to the nearest pose whose V holds the target, + Look + Find.

    −1 if no reachable pose sees the target.
    """
    dist, _ = bfs(fan.grid, start)
    d = dist[poses_seeing(fan, target)]
    d = d[d >= 0]
    return int(d.min()) + 2 if d.size else -1
