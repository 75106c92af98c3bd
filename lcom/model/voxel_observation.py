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

:class:`VoxelEvidenceModel` is the evidence model of docs/design.md §4b over voxels, the look the pair
(z, c): p(z, c | o, r) = Σ_e P(e | o) p(z | e, o) p(c | e), with the event rates and confidence densities
of :class:`lcom.model.evidence.EvidenceParams` and the true positive's Gaussian the one above::

    z = NULL, o ∈ V:  miss (1 − δ) q_miss(c)
    z = NULL, o ∉ V:  ε_TNR (1 − δ) q_tn(c)
    z ∈ V,    o ∈ V:  tpr q_tp(c) η'(o) exp(−‖z−o‖²/2σ)  +  (wrong_place q_wp(c) + miss δ q_miss(c)) / |V|
    z ∈ V,    o ∉ V:  ((1 − ε_TNR) q_fp(c) + ε_TNR δ q_tn(c)) / |V|
"""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

from lcom.model.evidence import ConfidenceError, EvidenceParams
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


class VoxelEvidenceModel:
    """p(z, c | o, r) over every voxel at once (module docstring): the 2D evidence model's events over voxels,
    sharing a :class:`VoxelLCOM`'s Gaussian normalisers."""

    def __init__(self, lcom: VoxelLCOM, params: EvidenceParams):
        self.lcom, self.params, self.delta = lcom, params, lcom.delta

    def likelihood(self, pose: Pose3, z: Voxel | None, c: float) -> np.ndarray:
        """p(z, c | o, r) for every voxel o (flat over the voxel map), up to one common factor."""
        c = float(c)
        if not np.isfinite(c):
            raise ConfidenceError(f"detector confidence must be a finite number, got {c!r}; fix the detector's scoring")
        ev, d, vm = self.params, self.delta, self.lcom.vmap
        q_tp, q_wp, q_miss, q_fp, q_tn = ev.densities.at(c)
        view = self.lcom.table.voxels(pose)
        if z is None:
            out = np.full(vm.n_voxels, ev.tnr * (1.0 - d) * q_tn)
            out[view] = ev.miss * (1.0 - d) * q_miss
            return out
        view, j = self.lcom.position(pose, z)
        nv = view.size
        _, pts, eta = self.lcom.normalisers(pose, ev.sigma)
        gauss = np.exp(-((pts - pts[j]) ** 2).sum(axis=1) / (2.0 * ev.sigma))
        out = np.full(vm.n_voxels, ((1.0 - ev.tnr) * q_fp + ev.tnr * d * q_tn) / nv)
        out[view] = ev.tpr * q_tp * gauss * eta + (ev.wrong_place * q_wp + ev.miss * d * q_miss) / nv
        return out

    def sample(self, pose: Pose3, target: Voxel, rng: np.random.Generator) -> tuple[Voxel | None, float, str]:
        """Draw (z, c, event) ~ p(z, c | o = target, r): the event by its rate, then c and z given it."""
        ev, vm = self.params, self.lcom.vmap
        view = self.lcom.table.voxels(pose)
        ti = vm.flat(*target)
        j = int(np.searchsorted(view, ti)) if view.size else 0
        in_view = view.size > 0 and j < view.size and view[j] == ti
        event = ev.draw_event(in_view, rng)
        c = ev.densities.sample(event, rng)
        z = None
        if view.size:
            if event == "tp":
                _, pts, eta = self.lcom.normalisers(pose, ev.sigma)
                g = np.exp(-((pts - pts[j]) ** 2).sum(axis=1) / (2.0 * ev.sigma)) * eta[j]
                z = vm.unflat(view[int(rng.choice(view.size, p=g / g.sum()))])
            elif event in ("wp", "fp") or rng.random() < self.delta:  # the null events' δ smoothing
                z = vm.unflat(view[int(rng.integers(view.size))])
        return z, c, event
