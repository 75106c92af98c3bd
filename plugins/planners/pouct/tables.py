"""Precomputed, pure-Python tables of one search problem for the PO-UCT simulator.

The simulator runs tens of thousands of steps per second, so nothing on its
hot path touches numpy or builds geometry: every quantity it needs is a list
index or a dict lookup into the tables below, built once per problem.

Pose index as in :class:`lcom.fan.FanTable`: ``flat(x, y) * 4 + θ``.
"""

from __future__ import annotations

import numpy as np

from lcom.problem import SearchProblem


class SearchTables:
    """T, V(·) and the fixed fan-sensor noise of ``problem`` as Python lists.

    * ``next_pose[p * 4 + d]``: the pose index after Move(d) from pose p
      (turn to d, step if the cell ahead is free) — T of DESIGN.md §2.
    * ``view(p)``: V(p) as a tuple of flat cells; ``view_pos(p)``: cell → its
      position in that tuple (built lazily: a plan touches few poses).
    * ``gauss_cdf(p, j)``: cumulative p(z | A, o = V(p)[j]) over z ∈ V(p), the
      true-positive Gaussian η'·N(z | o, σI) of DESIGN.md §4 (lazy, cached).
    """

    def __init__(self, problem: SearchProblem):
        self.problem = problem
        grid, fan = problem.grid, problem.fan
        self.width = grid.width
        self.n_cells = grid.n_cells
        self.n_poses = grid.n_cells * 4
        noise = problem.planning_noise
        self.sigma, self.tpr, self.tnr = float(noise.sigma), float(noise.tpr), float(noise.tnr)
        self.delta = float(problem.delta)
        self._indptr = fan.indptr.tolist()
        self._indices = fan.indices
        self._views: dict[int, tuple[int, ...]] = {}
        self._pos: dict[int, dict[int, int]] = {}
        self._cdf: dict[tuple[int, int], list[float]] = {}
        self._lik: dict[tuple[int, int], list[float]] = {}
        self.next_pose = self._build_next_pose(grid)
        self.next_pose_array = np.asarray(self.next_pose, dtype=np.int64).reshape(-1, 4)
        self._preds: list[list[tuple[int, int]]] | None = None

    @staticmethod
    def _build_next_pose(grid) -> list[int]:
        w, h = grid.width, grid.height
        p = np.arange(grid.n_cells * 4)
        flat, x, y = p // 4, (p // 4) % w, (p // 4) // w
        free = grid.free_mask
        out = np.empty((p.size, 4), dtype=np.int64)
        for d, (dx, dy) in enumerate(((0, 1), (1, 0), (0, -1), (-1, 0))):  # N, E, S, W
            nx, ny = x + dx, y + dy
            inside = (nx >= 0) & (nx < w) & (ny >= 0) & (ny < h)
            ok = inside & free[np.clip(ny, 0, h - 1) * w + np.clip(nx, 0, w - 1)]
            out[:, d] = np.where(ok, (ny * w + nx) * 4 + d, flat * 4 + d)
        return out.ravel().tolist()

    @property
    def predecessors(self) -> list[list[tuple[int, int]]]:
        """``predecessors[q]``: the (pose p, direction d) with Move(d) taking p to q (for reverse BFS)."""
        if self._preds is None:
            preds: list[list[tuple[int, int]]] = [[] for _ in range(self.n_poses)]
            nxt = self.next_pose
            for flat in np.flatnonzero(self.problem.grid.free_mask).tolist():
                for p in range(flat * 4, flat * 4 + 4):
                    for d in range(4):
                        preds[nxt[p * 4 + d]].append((p, d))
            self._preds = preds
        return self._preds

    # ------------------------------------------------------------ fan region
    def view(self, p: int) -> tuple[int, ...]:
        v = self._views.get(p)
        if v is None:
            v = tuple(self._indices[self._indptr[p] : self._indptr[p + 1]].tolist())
            self._views[p] = v
        return v

    def view_pos(self, p: int) -> dict[int, int]:
        pos = self._pos.get(p)
        if pos is None:
            pos = {c: j for j, c in enumerate(self.view(p))}
            self._pos[p] = pos
        return pos

    def gauss_cdf(self, p: int, j: int) -> list[float]:
        """Cumulative η'·N(z | μ = V[j], σI) over z ∈ V(p), ending at exactly 1."""
        key = (p, j)
        cdf = self._cdf.get(key)
        if cdf is None:
            v = np.asarray(self.view(p))
            xs, ys = v % self.width, v // self.width
            d2 = (xs - xs[j]) ** 2 + (ys - ys[j]) ** 2
            g = np.exp(-d2 / (2.0 * self.sigma))
            c = np.cumsum(g / g.sum())
            c[-1] = 1.0
            cdf = c.tolist()
            self._cdf[key] = cdf
        return cdf

    def det_lik(self, p: int, k: int) -> list[float]:
        """p(z = V(p)[k] | o = V(p)[j], r = p) for every j (list over V(p)): ε_TPR η'N + (1 − ε_TPR) δ/|V|.

        The LCOM likelihood of a detection at V[k] for each cell of V, at the
        planning noise (cached per (p, k); used for the Find priors).
        """
        key = (p, k)
        lik = self._lik.get(key)
        if lik is None:
            v = np.asarray(self.view(p))
            xs, ys = v % self.width, v // self.width
            g = np.exp(-((xs[:, None] - xs[None, :]) ** 2 + (ys[:, None] - ys[None, :]) ** 2) / (2.0 * self.sigma))
            g /= g.sum(axis=1, keepdims=True)  # row j: p(z | A, o = V[j]) over z
            sm = (1.0 - self.tpr) * self.delta / len(v)
            for kk in range(len(v)):
                self._lik[(p, kk)] = (self.tpr * g[:, kk] + sm).tolist()
            lik = self._lik[key]
        return lik

    def gauss_prob(self, p: int, j: int, k: int) -> float:
        """p(z = V[k] | A, o = V[j]) (for probability queries, not the hot path)."""
        cdf = self.gauss_cdf(p, j)
        return cdf[k] - (cdf[k - 1] if k > 0 else 0.0)

    # ------------------------------------------------------------ geometry
    def pose_index(self, pose) -> int:
        return (int(pose[1]) * self.width + int(pose[0])) * 4 + int(pose[2])

    def pose_of(self, p: int) -> tuple[int, int, int]:
        flat = p // 4
        return (flat % self.width, flat // self.width, p % 4)

    def cell_of(self, flat: int) -> tuple[int, int]:
        return (flat % self.width, flat // self.width)


_CACHE: dict = {}


def tables_for(problem: SearchProblem) -> SearchTables:
    """Tables for ``problem``, shared by every episode on the same fan table and planning noise.

    The runner builds a new SearchProblem per episode but reuses the map's
    FanTable, so the key is the fan table (held, so its id stays unique)
    plus the noise and δ the Gaussian tables depend on.
    """
    n = problem.planning_noise
    key = (id(problem.fan), float(n.sigma), float(n.tpr), float(n.tnr), float(problem.delta))
    hit = _CACHE.get(key)
    if hit is not None and hit[0] is problem.fan and hit[1].problem.grid is problem.grid:
        return hit[1]
    t = SearchTables(problem)
    if len(_CACHE) >= 16:
        _CACHE.pop(next(iter(_CACHE)))
    _CACHE[key] = (problem.fan, t)
    return t


__all__ = ["SearchTables", "tables_for"]
