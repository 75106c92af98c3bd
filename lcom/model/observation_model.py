"""The observation models, vectorised over o: the LCOM p(z | o, r, c) of docs/design.md §4, and
the evidence model p(z, c | o, r) of §4b (:class:`EvidenceModel`, at the end).

Given a look from pose r whose confidence c gave g_L(c) = (σ, ε_TPR, ε_TNR),
three exclusive events explain the observation z ∈ V(r) ∪ {NULL}:
A true positive, B false positive, C null::

    if o ∈ V:  (α, β, γ) = (ε_TPR, 0, 1 − ε_TPR)
    else:      (α, β, γ) = (0, 1 − ε_TNR, ε_TNR)

    p(z | A) = η'(o) · N(z | μ = o, Σ = σ·I₂)   for z ∈ V   (η' normalises over the cells of V)
    p(z | B) = 1 / |V|                           for z ∈ V
    p(z | C) = 1 − δ  for z = NULL,   δ / |V| for z ∈ V
    p(z | o, r, c) = α p(z|A) + β p(z|B) + γ p(z|C)

σ is a variance in cell units. Written out per case (what the code computes):

    z = NULL, o ∈ V:  (1 − ε_TPR)(1 − δ)
    z = NULL, o ∉ V:  ε_TNR (1 − δ)
    z ∈ V,    o ∈ V:  ε_TPR · exp(−‖z−o‖²/2σ) / Σ_{z'∈V} exp(−‖z'−o‖²/2σ)  +  (1 − ε_TPR) δ/|V|
    z ∈ V,    o ∉ V:  (1 − ε_TNR)/|V|  +  ε_TNR δ/|V|

For every o the probabilities over z ∈ V ∪ {NULL} sum to one.
"""

from __future__ import annotations

import math
from collections import OrderedDict

import numpy as np

from lcom.model.evidence import ConfidenceError, EvidenceParams
from lcom.model.grid import Pose
from lcom.model.noise import NoiseParams
from lcom.model.problem import SearchProblem

Cell = tuple[int, int]


class ObservationError(ValueError):
    """An observation z that the model cannot explain (e.g. outside V)."""


def view_position(problem: SearchProblem, pose: Pose, z: Cell) -> tuple[np.ndarray, int]:
    """(V(pose), j) with V[j] the flat index of detection z; ObservationError if z is not in V."""
    grid = problem.grid
    view = problem.view(pose)
    nv = view.size
    zi = grid.flat(*z) if grid.in_bounds(*z) else -1
    j = int(np.searchsorted(view, zi)) if nv else 0
    if nv == 0 or j >= nv or view[j] != zi:
        raise ObservationError(
            f"observation z={tuple(z)} is not in the fan region V of pose {tuple(pose)} (|V|={nv}); "
            "snap detections into V with lcom.model.projection.snap_to_view"
        )
    return view, j


class LCOM:
    """p(z | o, r, c) for one search problem, with cached Gaussian normalisers."""

    def __init__(self, problem: SearchProblem, cache_size: int = 4096):
        self.problem = problem
        self.delta = float(problem.delta)
        w = problem.grid.width
        idx = np.arange(problem.grid.n_cells)
        self._xy = np.stack([idx % w, idx // w], axis=1).astype(np.float64)
        self._cache: OrderedDict = OrderedDict()
        self._cache_size = cache_size

    def gauss(self, pose: Pose, sigma: float) -> tuple[np.ndarray, np.ndarray]:
        """(V, G) with G[i, j] = N(V_i | μ = V_j, σ) / Σ_i' N(V_i' | V_j): column j is η'·N for o = V_j."""
        key = (self.problem.fan.pose_index(pose), float(sigma))
        hit = self._cache.get(key)
        if hit is not None:
            self._cache.move_to_end(key)
            return hit
        view = self.problem.view(pose)
        xy = self._xy[view]
        d2 = ((xy[:, None, :] - xy[None, :, :]) ** 2).sum(axis=2)
        g = np.exp(-d2 / (2.0 * sigma))
        g /= g.sum(axis=0, keepdims=True)
        self._remember(key, (view, g))
        return view, g

    def _remember(self, key, value) -> None:
        self._cache[key] = value
        if len(self._cache) > self._cache_size:
            self._cache.popitem(last=False)

    def likelihood(self, pose: Pose, z: Cell | None, noise: NoiseParams) -> np.ndarray:
        """p(z | o, r, c) for every cell o (flat array over the map; non-candidates included).

        The returned array may be cached and is read-only.
        """
        grid, d = self.problem.grid, self.delta
        if z is None:
            # Nulls are the common look; their likelihood depends on (pose, ε) only: cache it.
            key = ("null", self.problem.fan.pose_index(pose), noise.tpr, noise.tnr)
            out = self._cache.get(key)
            if out is None:
                out = np.full(grid.n_cells, noise.tnr * (1.0 - d))
                out[self.problem.view(pose)] = (1.0 - noise.tpr) * (1.0 - d)
                out.setflags(write=False)
                self._remember(key, out)
            return out
        view, j = view_position(self.problem, pose, z)
        nv = view.size
        out = np.full(grid.n_cells, ((1.0 - noise.tnr) + noise.tnr * d) / nv)
        _, g = self.gauss(pose, noise.sigma)
        out[view] = noise.tpr * g[j, :] + (1.0 - noise.tpr) * d / nv
        return out

    def sample(self, pose: Pose, target: Cell, noise: NoiseParams, rng: np.random.Generator) -> Cell | None:
        """Draw z ~ p(· | o = target, r) (the simulated sensor)."""
        grid, d = self.problem.grid, self.delta
        view = self.problem.view(pose)
        if view.size == 0:
            return None
        ti = grid.flat(*target)
        j = int(np.searchsorted(view, ti))
        in_view = j < view.size and view[j] == ti
        u = rng.random()
        if in_view and u < noise.tpr:  # event A: Gaussian around the target, restricted to V
            _, g = self.gauss(pose, noise.sigma)
            k = int(rng.choice(view.size, p=g[:, j]))
            return grid.unflat(view[k])
        if not in_view and u < 1.0 - noise.tnr:  # event B: uniform over V
            return grid.unflat(view[int(rng.integers(view.size))])
        # event C: null, or with probability δ a uniform cell of V
        if rng.random() < d:
            return grid.unflat(view[int(rng.integers(view.size))])
        return None


class EvidenceModel:
    """The evidence model of docs/design.md §4b: p(z, c | o, r) over every cell o at once, for one search problem.

    p(z, c | o, r) = Σ_e P(e | o) p(z | e, o) p(c | e) with the events and the
    fitted densities of :class:`lcom.model.evidence.EvidenceParams`; shares the
    Gaussian tables of :class:`LCOM` (the same η'·N for the true-positive event).
    """

    def __init__(self, problem, params: EvidenceParams, lcom=None):
        self.problem, self.params = problem, params
        self.lcom = lcom if lcom is not None else LCOM(problem)
        self.delta = float(problem.delta)

    def likelihood(self, pose, z, c: float) -> np.ndarray:
        """p(z, c | o, r) for every cell o (flat over the map), up to one common factor."""
        if not math.isfinite(float(c)):
            raise ConfidenceError(f"detector confidence must be a finite number, got {c!r}; fix the detector's scoring")
        ev, d, grid = self.params, self.delta, self.problem.grid
        q_tp, q_wp, q_miss, q_fp, q_tn = self.params.densities.at(float(c))
        if z is None:
            out = np.full(grid.n_cells, ev.tnr * (1.0 - d) * q_tn)
            out[self.problem.view(pose)] = ev.miss * (1.0 - d) * q_miss
            return out
        view, j = view_position(self.problem, pose, z)
        nv = view.size
        out = np.full(grid.n_cells, ((1.0 - ev.tnr) * q_fp + ev.tnr * d * q_tn) / nv)
        _, g = self.lcom.gauss(pose, ev.sigma)
        out[view] = ev.tpr * q_tp * g[j, :] + (ev.wrong_place * q_wp + ev.miss * d * q_miss) / nv
        return out

    def sample(self, pose, target, rng: np.random.Generator) -> tuple[tuple[int, int] | None, float, str]:
        """Draw (z, c, event) ~ p(z, c | o = target, r): the event by its rate, z and c given it."""
        ev, grid = self.params, self.problem.grid
        view = self.problem.view(pose)
        ti = grid.flat(*target)
        j = int(np.searchsorted(view, ti)) if view.size else 0
        in_view = view.size > 0 and j < view.size and view[j] == ti
        event = ev.draw_event(in_view, rng)
        c = ev.densities.sample(event, rng)
        z = None
        if view.size:
            if event == "tp":
                _, g = self.lcom.gauss(pose, ev.sigma)
                z = grid.unflat(view[int(rng.choice(view.size, p=g[:, j]))])
            elif event in ("wp", "fp") or rng.random() < self.delta:  # the null events' δ smoothing
                z = grid.unflat(view[int(rng.integers(view.size))])
        return z, c, event
