"""Where to look from: shortest paths over poses and viewpoints sampled from the belief.

Poses are indexed as in :class:`lcom.model.fan.FanTable` (``flat(x, y) * 4 + θ``);
T for Move(d) is ``GridMap.move`` (turn, then step if free), tabulated once per
problem as ``next_pose[p, d]``. Distances are fewest Moves under T (the graph is
directed: a step back needs a turn), computed by breadth-first search in
scipy's C code from the sources a plan asks for and cached for the episode.

Viewpoint sampling (docs/planners/viewpoint.md, "planner=viewpoint"): with m(q) = b(V(q)) the
belief mass in pose q's fan and d(r, q) the path cost from the robot's pose r,

    pick q₁ = argmax m(q) / (d(r, q) + 1),   then  q_k = argmax m_k(q) / (d(r, q) + 1)

where m_k counts only the cells no earlier pick sees (coverage deduplication:
two poses with the same view are one viewpoint); then ``num_far`` more by
uncovered mass alone among the poses farther than the median distance
(exploration: the mass a rate score discounts away).
"""

from __future__ import annotations

import numpy as np


class PoseGraph:
    """next_pose[p, d] and cached fewest-Move distances between poses, for one map."""

    def __init__(self, grid):
        self.grid = grid
        n = grid.n_cells * 4
        nxt = np.tile(np.arange(n)[:, None], (1, 4))
        free = np.zeros(n, dtype=bool)
        for pose in grid.free_poses():
            p = (pose.y * grid.width + pose.x) * 4 + pose.theta
            free[p] = True
            for d in range(4):
                q = grid.move(pose, d)
                nxt[p, d] = (q.y * grid.width + q.x) * 4 + q.theta
        self.next_pose, self.free = nxt, free
        src = np.repeat(np.arange(n), 4)
        dst = nxt.ravel()
        keep = free[src] & (src != dst)
        from scipy.sparse import csr_matrix  # here, not at import: listing plugins and --help stay fast

        self._graph = csr_matrix((np.ones(int(keep.sum())), (src[keep], dst[keep])), shape=(n, n))
        self._rows: dict[int, np.ndarray] = {}

    def dist_from(self, sources) -> None:
        """Compute and cache the distance rows of ``sources`` (one C call for all missing ones)."""
        missing = sorted({int(s) for s in sources} - self._rows.keys())
        if missing:
            from scipy.sparse.csgraph import shortest_path

            d = shortest_path(self._graph, directed=True, unweighted=True, indices=missing)
            d = np.where(np.isfinite(d), d, -1).astype(np.int32)
            for s, row in zip(missing, d):
                row.setflags(write=False)
                self._rows[s] = row

    def dist(self, source: int) -> np.ndarray:
        """Fewest Moves from ``source`` to every pose (−1: unreachable)."""
        row = self._rows.get(int(source))
        if row is None:
            self.dist_from([source])
            row = self._rows[int(source)]
        return row

    def first_moves(self, source: int, targets: np.ndarray) -> np.ndarray:
        """For each target pose, the first Move (0..3, N E S W order on ties) of a shortest path; −1 if none or here."""
        nxt = self.next_pose[source]
        self.dist_from(nxt)
        here = self.dist(source)[targets]
        via = np.stack([np.where(nxt[d] != source, self.dist(nxt[d])[targets], -1) for d in range(4)])
        ok = (via >= 0) & (via == here[None, :] - 1)
        first = np.where(ok.any(axis=0), np.argmax(ok, axis=0), -1)
        first[here <= 0] = -1
        return first


def view_mass(fan, probs: np.ndarray) -> np.ndarray:
    """m(q) = b(V(q)) for every pose q at once (cumulative sums over the fan table's CSR rows)."""
    cs = np.concatenate([[0.0], np.cumsum(probs[fan.indices])])
    return cs[fan.indptr[1:]] - cs[fan.indptr[:-1]]


def view_matrix(fan, poses, n_cells: int) -> np.ndarray:
    """(len(poses), n_cells) 0/1 matrix: row k marks V(poses[k])."""
    m = np.zeros((len(poses), n_cells))
    for k, q in enumerate(poses):
        m[k, fan.indices[fan.indptr[q]:fan.indptr[q + 1]]] = 1.0
    return m


def sample_viewpoints(fan, probs: np.ndarray, dist: np.ndarray, k_near: int, k_far: int,
                      exclude=(), pool: int = 64) -> list[int]:
    """Up to ``k_near + k_far`` distinct poses: by uncovered mass per path cost, then far ones by mass (see above).

    ``dist``: fewest Moves from the robot to every pose (−1 unreachable); ``exclude``: poses not to offer (spent
    views of a deterministic detector). Poses whose view holds no uncovered mass are not offered.
    """
    mass = view_mass(fan, probs)
    ok = (dist >= 0) & (mass > 0)
    if exclude:
        ok[np.fromiter(exclude, dtype=np.int64)] = False
    cand = np.flatnonzero(ok)
    if cand.size == 0:
        return []
    rate = mass[cand] / (dist[cand] + 1.0)
    # a pool of the best candidates by rate, and of the far ones by mass: coverage is recomputed on the pool only
    near = cand[np.argsort(-rate, kind="stable")[:pool]]
    far_ok = cand[dist[cand] > np.median(dist[cand])]
    far = far_ok[np.argsort(-mass[far_ok], kind="stable")[:pool]] if k_far else far_ok[:0]
    pool_poses = np.unique(np.concatenate([near, far]))
    cover = view_matrix(fan, pool_poses, probs.size)
    cost = dist[pool_poses] + 1.0
    is_far = np.isin(pool_poses, far_ok)
    left = probs.copy()
    chosen: list[int] = []
    taken = np.zeros(pool_poses.size, dtype=bool)
    for k in range(k_near + k_far):
        m = cover @ left
        score = m / cost if k < k_near else np.where(is_far, m, 0.0)
        score[taken] = 0.0
        j = int(np.argmax(score))
        if score[j] <= 0:
            if k < k_near:
                continue
            break
        taken[j] = True
        chosen.append(int(pool_poses[j]))
        left = left * (1.0 - cover[j])
    return chosen
