"""Exact histogram belief b(o) over the target's cell (docs/design.md §2, §4).

The object is static, so T is the identity on o_d and a Look updates

    b'(o) = p(z | o, r, c) · b(o) / Σ_o' p(z | o', r, c) · b(o')

for every cell at once. A failed Find(X, Y) is perfect information:
b(X, Y) ← 0, renormalise. Non-candidate cells (walls) hold zero mass.

The belief also records the poses looked from (``looked``): with a
deterministic detector in a static scene, a second look from the same pose
returns the same observation and carries no new information (the paper's
model would count it again, as if independent; see ``repeat_looks`` in
:mod:`lcom.run.episode`). Planners read ``looked`` to avoid such views.
"""

from __future__ import annotations

import math

import numpy as np

from lcom.model.grid import GridMap

Cell = tuple[int, int]


class BeliefError(ValueError):
    """The belief cannot be updated (all mass would vanish)."""


class Belief:
    """b(o) as a flat probability vector over the map's cells."""

    def __init__(self, grid: GridMap, prior: np.ndarray | None = None):
        self.grid = grid
        mask = grid.candidate_mask
        if prior is None:
            p = mask.astype(np.float64)
        else:
            p = np.asarray(prior, dtype=np.float64).ravel().copy()
            if p.shape != mask.shape or (p < 0).any() or not np.isfinite(p).all():
                raise BeliefError(f"prior must be {mask.size} finite non-negative values (one per cell)")
            p[~mask] = 0.0
        s = p.sum()
        if s <= 0:
            raise BeliefError("the prior puts no mass on any cell that can hold the object")
        self._p = p / s
        self._cdf: np.ndarray | None = None
        self.looked: dict = {}  # Pose → number of looks taken from it

    # ------------------------------------------------------------- updates
    def update(self, likelihood: np.ndarray) -> None:
        """Bayes' rule with a per-cell likelihood p(z | o)."""
        post = np.multiply(self._p, likelihood)
        s = float(post.sum())
        if not (s > 0 and math.isfinite(s)):
            raise BeliefError(
                "the observation has zero probability under every cell the belief allows; "
                "check the detector's noise parameters (ε_TPR = 1 or ε_TNR = 1 forbid some observations)"
            )
        post *= 1.0 / s
        self._p = post
        self._cdf = None

    def zero(self, cell: Cell) -> None:
        """A failed Find at ``cell``: remove its mass and renormalise."""
        i = self.grid.flat(*cell)
        held = self._p[i]
        self._p[i] = 0.0
        # the mass left is summed, not taken as 1 − b(X, Y): a cell holding 1 − 1e-17 rounds to 1.0
        rest = float(self._p.sum())
        if not rest > 0:
            self._p[i] = held
            raise BeliefError(f"Find at {cell} failed but the belief held all its mass there")
        self._p /= rest
        self._cdf = None

    # ------------------------------------------------------------- queries
    @property
    def probs(self) -> np.ndarray:
        """Flat probabilities (read-only view)."""
        v = self._p.view()
        v.setflags(write=False)
        return v

    def prob(self, cell: Cell) -> float:
        return float(self._p[self.grid.flat(*cell)])

    def map_cell(self) -> Cell:
        """The most probable cell (lowest flat index on ties)."""
        return self.grid.unflat(int(np.argmax(self._p)))

    def entropy(self) -> float:
        """Shannon entropy in nats."""
        p = self._p[self._p > 0]
        return float(-(p * np.log(p)).sum())

    def top_k(self, k: int) -> list[Cell]:
        """The k most probable cells, most probable first."""
        k = min(k, int((self._p > 0).sum()))
        idx = np.argpartition(-self._p, k - 1)[:k]
        idx = idx[np.argsort(-self._p[idx], kind="stable")]
        return [self.grid.unflat(i) for i in idx]

    def sample(self, rng: np.random.Generator, size: int | None = None):
        """Draw cells from b: O(log n) per draw via a cached CDF (rebuilt after each update)."""
        if self._cdf is None:
            self._cdf = np.cumsum(self._p)
        u = rng.random(size) * self._cdf[-1]
        idx = np.searchsorted(self._cdf, u, side="right")
        idx = np.minimum(idx, self._p.size - 1)
        if size is None:
            return self.grid.unflat(int(idx))
        return [self.grid.unflat(int(i)) for i in idx]

    def copy(self) -> Belief:
        b = Belief.__new__(Belief)
        b.grid, b._p, b._cdf, b.looked = self.grid, self._p.copy(), None, dict(self.looked)
        return b
