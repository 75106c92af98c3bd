"""Precomputed, pure-Python tables of one search problem for the PO-UCT simulator.

The simulator runs tens of thousands of steps per second, so nothing on its
hot path touches numpy or builds geometry: every quantity it needs is a list
index or a dict lookup into the tables below, built once per problem.

Pose index as in :class:`lcom.model.fan.FanTable`: ``flat(x, y) * 4 + θ``.
"""

from __future__ import annotations

import numpy as np

from lcom.api import SearchProblem

#: rollout policies of leaf=rollout (the planner validates, the policy runs them)
ROLLOUTS = ("heuristic", "random")


class SearchTables:
    """T, V(·) and the fixed fan-sensor noise of ``problem`` as Python lists.

    * ``next_pose[p * 4 + d]``: the pose index after Move(d) from pose p
      (turn to d, step if the cell ahead is free) — T of docs/design.md §2.
    * ``view(p)``: V(p) as a tuple of flat cells; ``view_pos(p)``: cell → its
      position in that tuple (built lazily: a plan touches few poses).
    * ``gauss_cdf(p, j)``: cumulative p(z | A, o = V(p)[j]) over z ∈ V(p), the
      true-positive Gaussian η'·N(z | o, σI) of docs/design.md §4 (lazy, cached).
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
        self.max_view = int(np.diff(fan.indptr).max(initial=0))  # the largest |V(p)|
        self._indices = fan.indices
        self.fan_x, self.fan_y = fan.indices % grid.width, fan.indices // grid.width  # each view cell's x, y
        self.views_cache: dict[int, tuple[int, ...]] = {}
        self.pos_cache: dict[int, dict[int, int]] = {}
        self.cdf_cache: dict[tuple[int, int], list[float]] = {}
        self._blocks: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        # exp(-d² / 2σ) for every integer squared cell distance d² of the map: the Gaussian's
        # values come from this one table, in the Python paths and in the compiled search alike
        self.exp_d2 = np.exp(-np.arange(grid.width**2 + grid.height**2 + 1) / (2.0 * self.sigma))
        # per-pose normalisers Σ_z exp(-|z - o|² / 2σ) over z ∈ V(p), one per o ∈ V(p), in one
        # flat pool (offset per pose, -1 until built): the compiled search reads them there
        self.rowsum_off = np.full(self.n_poses, -1, dtype=np.int64)
        self.rowsum_pool = np.zeros(1024)
        self._rowsum_used = 0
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
        v = self.views_cache.get(p)
        if v is None:
            v = tuple(self._indices[self._indptr[p] : self._indptr[p + 1]].tolist())
            self.views_cache[p] = v
        return v

    def view_pos(self, p: int) -> dict[int, int]:
        pos = self.pos_cache.get(p)
        if pos is None:
            pos = {c: j for j, c in enumerate(self.view(p))}
            self.pos_cache[p] = pos
        return pos

    def gauss_block(self, p: int) -> tuple[np.ndarray, np.ndarray]:
        """(G, rowsum) of pose p: G[j, k] = exp(-|V[k] − V[j]|² / 2σ) over V(p) × V(p), and G's row sums.

        Row j normalised, G[j] / rowsum[j], is the true-positive Gaussian
        η'·N(z | o = V[j], σI) over z ∈ V(p) of docs/design.md §4. Built once per
        pose from :attr:`exp_d2`; the row sums also go to the flat pool the
        compiled search reads (:meth:`ensure_rowsums`).
        """
        out = self._blocks.get(p)
        if out is None:
            v = np.asarray(self.view(p))
            xs, ys = v % self.width, v // self.width
            g = self.exp_d2[(xs[:, None] - xs[None, :]) ** 2 + (ys[:, None] - ys[None, :]) ** 2]
            rs = g.sum(axis=1)
            out = self._blocks[p] = (g, rs)
            if self.rowsum_off[p] < 0 and v.size:
                self._pool_rowsums(p, rs)
        return out

    def _pool_rowsums(self, p: int, rs: np.ndarray) -> None:
        n, used = rs.size, self._rowsum_used
        if used + n > self.rowsum_pool.size:
            grown = np.zeros(max(2 * self.rowsum_pool.size, used + n))
            grown[:used] = self.rowsum_pool[:used]
            self.rowsum_pool = grown
        self.rowsum_pool[used : used + n] = rs
        self.rowsum_off[p] = used
        self._rowsum_used = used + n

    def ensure_rowsums(self, poses) -> None:
        """Build the Gaussian row sums of every pose in ``poses`` (the compiled search reads the pool)."""
        off, indptr = self.rowsum_off, self._indptr
        for p in poses:
            if off[p] < 0 and indptr[p + 1] > indptr[p]:
                self.gauss_block(p)

    def gauss_cdf(self, p: int, j: int) -> list[float]:
        """Cumulative η'·N(z | μ = V[j], σI) over z ∈ V(p), ending at exactly 1."""
        key = (p, j)
        cdf = self.cdf_cache.get(key)
        if cdf is None:
            g, rs = self.gauss_block(p)
            c = np.cumsum(g[j] / rs[j])
            c[-1] = 1.0
            cdf = c.tolist()
            self.cdf_cache[key] = cdf
        return cdf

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
