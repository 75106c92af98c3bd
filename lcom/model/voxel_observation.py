"""The LCOM p(z | o, r, c) of docs/design.md §4 over voxels: o a voxel that can hold the object, z a voxel
of the visible volume V(r) (:mod:`lcom.model.frustum`) or NULL.

The form is the 2D one, with cells replaced by voxels::

    if o ∈ V:  (α, β, γ) = (ε_TPR, 0, 1 − ε_TPR)
    else:      (α, β, γ) = (0, 1 − ε_TNR, ε_TNR)

    p(z | A) = η'(o) · exp(−‖z − o‖² / 2σ)   for z ∈ V   (η' normalises over the voxels of V)
    p(z | B) = 1 / |V|                         for z ∈ V
    p(z | C) = 1 − δ  for z = NULL,   δ / |V| for z ∈ V
    p(z | o, r, c) = α p(z|A) + β p(z|B) + γ p(z|C)

‖z − o‖ is measured in cell units in all three axes: (Δx, Δy, Δk · h_ℓ / res), so σ is the same
variance as in 2D (the paper's "covariance 0.827") and a level of h_ℓ = res is one unit. Per case::

    z = NULL, o ∈ V:  (1 − ε_TPR)(1 − δ)
    z = NULL, o ∉ V:  ε_TNR (1 − δ)
    z ∈ V,    o ∈ V:  ε_TPR · exp(−‖z−o‖²/2σ) / Σ_{z'∈V} exp(−‖z'−o‖²/2σ)  +  (1 − ε_TPR) δ/|V|
    z ∈ V,    o ∉ V:  (1 − ε_TNR)/|V|  +  ε_TNR δ/|V|

For every o the probabilities over z ∈ V ∪ {NULL} sum to one. With one level and the 2D fan's V
(:mod:`lcom.model.frustum` says when they coincide) this is :class:`lcom.model.observation_model.LCOM`.
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from lcom.model.frustum import FrustumTable, Pose3
from lcom.model.noise import NoiseParams
from lcom.model.observation_model import ObservationError
from lcom.model.problem import DELTA

Voxel = tuple[int, int, int]


class VoxelLCOM:
    """p(z | o, r, c) over every voxel at once, for one frustum table; the Gaussian's normalisers η' cached."""

    def __init__(self, table: FrustumTable, delta: float = DELTA, cache_size: int = 4096):
        self.table, self.vmap, self.delta = table, table.vmap, float(delta)
        self._scale = np.array([1.0, 1.0, self.vmap.level_height / self.vmap.grid.resolution])
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = cache_size

    def points(self, indices: np.ndarray) -> np.ndarray:
        """float [n, 3]: voxels in cell units (x, y, k · h_ℓ / res), the space ‖z − o‖ is measured in."""
        return self.vmap.coords(indices) * self._scale

    def normalisers(self, pose: Pose3, sigma: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(V, P, η') with P the points of V and η'_j = 1 / Σ_i exp(−‖V_i − V_j‖² / 2σ): O(|V|²) once per
        (pose, σ), then O(|V|) per look (only the normalisers are kept, not the |V|×|V| table)."""
        key = (self.table.pose_index(pose), float(sigma))
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        view = self.table.voxels(pose)
        pts = self.points(view)
        d2 = ((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
        eta = 1.0 / np.exp(-d2 / (2.0 * sigma)).sum(axis=0)
        out = (view, pts, eta)
        self._cache[key] = out
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)
        return out

    def position(self, pose: Pose3, z: Voxel) -> tuple[np.ndarray, int]:
        """(V(pose), j) with V[j] the flat index of detection z; ObservationError if z is not in V."""
        view = self.table.voxels(pose)
        zi = self.vmap.flat(*z) if self.vmap.in_bounds(*z) else -1
        j = int(np.searchsorted(view, zi))
        if j >= view.size or view[j] != zi:
            raise ObservationError(f"observation z={tuple(z)} is not in the visible volume V of pose {tuple(pose)} "
                                   f"(|V|={view.size}); snap detections into V first")
        return view, j

    def likelihood(self, pose: Pose3, z: Voxel | None, noise: NoiseParams) -> np.ndarray:
        """p(z | o, r, c) for every voxel o (flat over the voxel map; voxels that hold nothing included)."""
        d = self.delta
        if z is None:
            out = np.full(self.vmap.n_voxels, noise.tnr * (1.0 - d))
            out[self.table.voxels(pose)] = (1.0 - noise.tpr) * (1.0 - d)
            return out
        view, j = self.position(pose, z)
        nv = view.size
        _, pts, eta = self.normalisers(pose, noise.sigma)
        out = np.full(self.vmap.n_voxels, ((1.0 - noise.tnr) + noise.tnr * d) / nv)
        gauss = np.exp(-((pts - pts[j]) ** 2).sum(axis=1) / (2.0 * noise.sigma))
        out[view] = noise.tpr * gauss * eta + (1.0 - noise.tpr) * d / nv
        return out

    def sample(self, pose: Pose3, target: Voxel, noise: NoiseParams, rng: np.random.Generator) -> Voxel | None:
        """Draw z ~ p(· | o = target, r) (the simulated sensor)."""
        view = self.table.voxels(pose)
        if view.size == 0:
            return None
        ti = self.vmap.flat(*target)
        j = int(np.searchsorted(view, ti))
        in_view = j < view.size and view[j] == ti
        u = rng.random()
        if in_view and u < noise.tpr:  # event A: the Gaussian around the target, restricted to V
            _, pts, eta = self.normalisers(pose, noise.sigma)
            g = np.exp(-((pts - pts[j]) ** 2).sum(axis=1) / (2.0 * noise.sigma)) * eta[j]
            return self.vmap.unflat(view[int(rng.choice(view.size, p=g / g.sum()))])
        if not in_view and u < 1.0 - noise.tnr:  # event B: uniform over V
            return self.vmap.unflat(view[int(rng.integers(view.size))])
        if rng.random() < self.delta:  # event C: null, or with probability δ a uniform voxel of V
            return self.vmap.unflat(view[int(rng.integers(view.size))])
        return None
