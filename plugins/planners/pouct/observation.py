"""The fixed fan-sensor observation model the planner simulates with (docs/design.md §1, §4).

Planning uses the problem's static noise (σ, ε_TPR, ε_TNR), as the paper
does; the LCOM with the detector's per-look noise is applied by the core to
the real belief. The model is the §4 model at that fixed noise::

    o ∈ V(r):  z ~ ε_TPR · η'N(z | o, σI)  +  (1 − ε_TPR) · [(1 − δ) NULL + δ U(V)]
    o ∉ V(r):  z ~ (1 − ε_TNR) · U(V)      +  ε_TNR · [(1 − δ) NULL + δ U(V)]

sampled with precomputed tables (:mod:`.tables`) and the model's own RNG.

Observations are interned :class:`FanObservation` objects (one per episode,
compared by identity): ``z`` ≥ 0 a
detection at flat cell z, or one of NULL (a Look saw nothing), NONE (the
observation of a Move), NOT_FOUND / FOUND (the outcome of a Find; a failed
Find is perfect information, docs/design.md §2).

A Look that repeats an earlier look from the same pose under a deterministic
detector (a state flagged ``repeat`` by :mod:`.transition`) observes NONE:
no information, as the core then skips the belief update.
"""

from __future__ import annotations

import bisect
import random

import pomdp_py

from .actions import FIND, LOOK
from .tables import SearchTables

NULL, NONE, NOT_FOUND, FOUND = -1, -2, -3, -4


class FanObservation(pomdp_py.Observation):
    """One interned observation; identity equality and hashing at C speed (see :mod:`.actions`)."""

    __slots__ = ("z",)
    b = 0  # the confidence bin: one bin under the static model (EvidenceObservation has its own)

    __hash__ = object.__hash__
    __eq__ = object.__eq__
    __ne__ = object.__ne__

    def __init__(self, z: int):
        self.z = z

    def __repr__(self) -> str:
        names = {NULL: "NULL", NONE: "NONE", NOT_FOUND: "NOT_FOUND", FOUND: "FOUND"}
        return names.get(self.z, f"z={self.z}")


class ObservationSpace:
    """Interned observations: one object per cell plus the four markers."""

    def __init__(self, n_cells: int):
        self.cells = [FanObservation(i) for i in range(n_cells)]
        self.null, self.none = FanObservation(NULL), FanObservation(NONE)
        self.not_found, self.found = FanObservation(NOT_FOUND), FanObservation(FOUND)

    def of_detection(self, flat: int | None) -> FanObservation:
        return self.null if flat is None else self.cells[flat]


class FanObservationModel(pomdp_py.ObservationModel):
    """Pr(z | s', a) for the fixed fan sensor."""

    def __init__(self, tables: SearchTables, space: ObservationSpace, rng: random.Random):
        self.t, self.space, self.rng = tables, space, rng

    def sample(self, next_state, action, **kwargs):
        kind = action.kind
        if kind == LOOK:
            if next_state.found or next_state.repeat:
                return self.space.none
            return self.sample_look(next_state.pose, next_state.target)
        if kind == FIND:
            return self.space.found if next_state.found else self.space.not_found
        return self.space.none

    def sample_look(self, p: int, target: int) -> FanObservation:
        t, rnd = self.t, self.rng.random
        # the tables' caches read directly (the hot path: one call per simulated Look)
        view = t.views_cache.get(p)
        if view is None:
            view = t.view(p)
        nv = len(view)
        if nv == 0:
            return self.space.null
        pos = t.pos_cache.get(p)
        if pos is None:
            pos = t.view_pos(p)
        j = pos.get(target)
        u = rnd()
        if j is not None:
            if u < t.tpr:  # event A: true positive, Gaussian around o_d restricted to V
                cdf = t.cdf_cache.get((p, j))
                if cdf is None:
                    cdf = t.gauss_cdf(p, j)
                k = bisect.bisect_right(cdf, rnd())
                return self.space.cells[view[k if k < nv else nv - 1]]
        elif u < 1.0 - t.tnr:  # event B: false positive, uniform over V
            return self.space.cells[view[int(rnd() * nv)]]
        if rnd() < t.delta:  # event C with the δ smoothing: a uniform cell of V
            return self.space.cells[view[int(rnd() * nv)]]
        return self.space.null

    def probability(self, observation, next_state, action, **kwargs) -> float:
        """Pr(z | s', a), the closed form of docs/design.md §4 at the planning noise."""
        z = observation.z
        if action.kind != LOOK or next_state.found or next_state.repeat:
            return 1.0 if observation is self.sample(next_state, action) else 0.0
        t, p = self.t, next_state.pose
        view, pos = t.view(p), t.view_pos(p)
        nv, d = len(view), t.delta
        j = pos.get(next_state.target)
        if z == NULL:
            if nv == 0:
                return 1.0
            return (1.0 - t.tpr) * (1.0 - d) if j is not None else t.tnr * (1.0 - d)
        k = pos.get(z)
        if k is None:
            return 0.0
        if j is not None:
            return t.tpr * t.gauss_prob(p, j, k) + (1.0 - t.tpr) * d / nv
        return ((1.0 - t.tnr) + t.tnr * d) / nv
