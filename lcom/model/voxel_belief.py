"""Exact histogram belief b(o) over the target's voxel (the 3D search; docs/design.md §2, §4 with voxels).

The object is static, so a Look from the 3D pose r updates

    b'(o) = p(z | o, r, c) · b(o) / Σ_o' p(z | o', r, c) · b(o')

for every voxel at once (p from :class:`lcom.model.voxel_observation.VoxelLCOM`). Only voxels that can
hold the object (``VoxelMap.holdable``) carry mass. A failed Find at a voxel zeroes it and renormalises.
The 2D marginal, for pictures and for planners that move over cells,

    b(x, y) = Σ_k b(x, y, k)

is the flat vector over the grid's cells that :class:`lcom.model.belief.Belief` holds.
"""

from __future__ import annotations

import math

import numpy as np

from lcom.model.belief import BeliefError
from lcom.model.voxels import VoxelMap

Voxel = tuple[int, int, int]


class VoxelBelief:
    """b(o) as a flat probability vector over the voxel map (index k · n_cells + y · width + x)."""

    def __init__(self, vmap: VoxelMap, prior: np.ndarray | None = None):
        self.vmap = vmap
        mask = vmap.holdable_mask
        if prior is None:
            p = mask.astype(np.float64)
        else:
            p = np.asarray(prior, dtype=np.float64).ravel().copy()
            if p.shape != mask.shape or (p < 0).any() or not np.isfinite(p).all():
                raise BeliefError(f"prior must be {mask.size} finite non-negative values (one per voxel)")
            p[~mask] = 0.0
        s = p.sum()
        if s <= 0:
            raise BeliefError("the prior puts no mass on any voxel that can hold the object")
        self._p = p / s
        self.looked: dict = {}  # Pose3 → number of looks taken from it (as lcom.model.belief.Belief's)

    def update(self, likelihood: np.ndarray) -> None:
        """Bayes' rule with a per-voxel likelihood p(z | o)."""
        post = np.multiply(self._p, likelihood)
        s = float(post.sum())
        if not (s > 0 and math.isfinite(s)):
            raise BeliefError("the observation has zero probability under every voxel the belief allows; "
                              "check the detector's noise parameters (ε_TPR = 1 or ε_TNR = 1 forbid some observations)")
        post *= 1.0 / s
        self._p = post

    def zero(self, voxel: Voxel) -> None:
        """A failed Find at ``voxel``: remove its mass and renormalise."""
        i = self.vmap.flat(*voxel)
        held = self._p[i]
        self._p[i] = 0.0
        rest = float(self._p.sum())  # summed, not 1 − b(v): a voxel holding 1 − 1e-17 rounds to 1.0
        if not rest > 0:
            self._p[i] = held
            raise BeliefError(f"Find at {voxel} failed but the belief held all its mass there")
        self._p /= rest

    @property
    def probs(self) -> np.ndarray:
        """Flat probabilities over voxels (read-only view)."""
        v = self._p.view()
        v.setflags(write=False)
        return v

    def prob(self, voxel: Voxel) -> float:
        return float(self._p[self.vmap.flat(*voxel)])

    def mass(self, indices: np.ndarray) -> float:
        """b(S) for a set of flat voxel indices, e.g. a view V(r)."""
        return float(self._p[np.asarray(indices, dtype=np.int64)].sum())

    def marginal(self) -> np.ndarray:
        """b(x, y) = Σ_k b(x, y, k), flat over the grid's cells (lcom.model.belief.Belief's layout)."""
        return self.vmap.marginal(self._p)

    def map_voxel(self) -> Voxel:
        """The most probable voxel (lowest flat index on ties)."""
        return self.vmap.unflat(int(np.argmax(self._p)))

    def entropy(self) -> float:
        """Shannon entropy in nats."""
        p = self._p[self._p > 0]
        return float(-(p * np.log(p)).sum())

    def sample(self, rng: np.random.Generator) -> Voxel:
        """Draw one voxel from b."""
        cdf = np.cumsum(self._p)
        return self.vmap.unflat(int(min(np.searchsorted(cdf, rng.random() * cdf[-1], side="right"), cdf.size - 1)))

    def copy(self) -> VoxelBelief:
        b = VoxelBelief.__new__(VoxelBelief)
        b.vmap, b._p, b.looked = self.vmap, self._p.copy(), dict(self.looked)
        return b
