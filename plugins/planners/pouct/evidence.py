"""The evidence planning model (``planning_model: evidence``): simulated looks as (z, confidence bin).

With ``noise=evidence`` the core updates the real belief with the fitted
(z, c) model of :mod:`lcom.model.evidence` (docs/design.md §4b). Planning with the
paper's static sensor model then disagrees with the update (docs/planners/pouct.md,
"Planning with the evidence model"). This module makes the planner simulate
and reason with the same model, the confidence discretised into B bins:

    p(z, b | o, r) = Σ_e P(e | o) · p(z | e, o) · P(b | e),   P(b | e) = ∫_bin p(c | e) dc

    z = NULL, o ∈ V:  miss (1 − δ) P(b | MISS)
    z = NULL, o ∉ V:  tnr  (1 − δ) P(b | TN)
    z ∈ V,    o ∈ V:  tpr P(b | TP) η'N(z | o, σ)  +  (wp P(b | WP) + miss δ P(b | MISS)) / |V|
    z ∈ V,    o ∉ V:  ((1 − tnr) P(b | FP) + tnr δ P(b | TN)) / |V|

* :func:`bin_edges` chooses the B − 1 cuts (``info``: the cuts, among the
  densities' knots, that maximise the information a bin carries about the
  event given whether the look detected, I(E; B | D); ``quantile``: equal
  mass of the pooled confidence);
* :class:`EvidenceObservationModel` samples and scores (z, b) (interned
  :class:`EvidenceObservation` objects: one per (cell, bin), NULL per bin);
* :class:`EvidencePolicyModel` is :class:`.policy.SearchPolicyModel` with
  futile Looks left out; every belief quantity from simulated looks — the
  view mass m'(q) of the leaf value and the Look prior, the Find priors
  b(c | h) — is :mod:`.values`' own, computed with the per-bin likelihoods
  above through the planning sensor model of :mod:`.sensor`
  (:func:`.sensor.evidence_sensor`). A look in the simulated history is a
  (pose, z, b) triple, as under the static model (there b = 0).

The tables (:class:`.tables.SearchTables`) are those of a planning noise
(σ, ε_TPR, ε_TNR) = (evidence σ, tpr, tnr): the TP Gaussian at the evidence
σ, and the leaf's "a look detects the target" probability is the TP rate.
"""

from __future__ import annotations

import bisect
import dataclasses
import itertools
import random

import numpy as np

from lcom.api import EVENTS, EvidenceParams, NoiseParams

from .actions import LOOK
from .observation import FOUND, NONE, NOT_FOUND, NULL, FanObservation, FanObservationModel
from .policy import SearchPolicyModel
from .sensor import evidence_sensor
from .settings import BINNINGS  # the one list, checked by PouctConfig
from .tables import SearchTables, tables_for

TP, WP, MISS, FP, TN = range(5)
assert EVENTS == ("tp", "wp", "miss", "fp", "tn")
#: the reference prior of "the object is in view" for choosing the bins
IN_VIEW_PRIOR = 0.5


# ---------------------------------------------------------------- bins
def _event_prior(params: EvidenceParams, in_view: float = IN_VIEW_PRIOR) -> np.ndarray:
    r = params.event_rates
    return np.concatenate([in_view * r[:3], (1.0 - in_view) * r[3:]])


def _cond_info(bin_probs: np.ndarray, prior: np.ndarray) -> np.ndarray:
    """I(E; B | D) in nats, D = detected (TP, WP, FP) or null (MISS, TN), ignoring δ.

    ``bin_probs``: (5, ..., B) P(b | e); returns the information for each leading combination.
    """
    out = 0.0
    for group in ((TP, WP, FP), (MISS, TN)):
        pe = prior[list(group)]
        pd = pe.sum()
        w = (pe / pd).reshape((-1,) + (1,) * (bin_probs.ndim - 1))
        joint = w * bin_probs[list(group)]  # P(e, b | d)
        pb = joint.sum(axis=0, keepdims=True)
        with np.errstate(divide="ignore", invalid="ignore"):
            term = np.where(joint > 0, joint * np.log(joint / (w * pb)), 0.0)
        out = out + pd * term.sum(axis=(0, -1))
    return out


def information(params: EvidenceParams, edges) -> float:
    """I(E; B | D) (nats) of the bins cut at ``edges``, at the reference prior P(o ∈ V) = 1/2."""
    return float(_cond_info(params.densities.bin_probs(list(edges)), _event_prior(params)))


def bin_edges(params: EvidenceParams, n_bins: int, method: str = "info") -> list[float]:
    """The B − 1 increasing cuts of the confidence axis (B = ``n_bins``).

    ``info``: among the densities' interior knots, the cuts that maximise
    I(E; B | D) at P(o ∈ V) = 1/2 (exhaustive where there are at most 50,000
    combinations, else coordinate ascent from the quantile cuts).
    ``quantile``: equal mass of the pooled density Σ_e P(e) p(c | e) at the same prior.
    """
    if method not in BINNINGS:
        raise ValueError(f"unknown confidence_binning {method!r}; choose one of {', '.join(BINNINGS)}")
    if n_bins <= 1:
        return []
    dens, prior = params.densities, _event_prior(params)
    k = dens.knots
    cum = _cdf(dens, k)  # P(c ≤ knot | e), rows end at 1
    fine = np.linspace(k[0], k[-1], 4001)
    pooled = prior @ _cdf(dens, fine)  # the pooled CDF, exact (piecewise quadratic) on a fine grid
    quant = [float(np.interp(q, pooled, fine)) for q in np.arange(1, n_bins) / n_bins]
    if method == "quantile":
        return quant
    interior = np.arange(1, k.size - 1)
    m = n_bins - 1
    if interior.size < m:
        return quant
    n_comb = 1
    for i in range(m):
        n_comb = n_comb * (interior.size - i) // (i + 1)
    if n_comb <= 50_000:
        combos = np.array(list(itertools.combinations(interior.tolist(), m)), dtype=np.int64)
        at = np.concatenate([np.zeros((len(combos), 1), np.int64), combos,
                             np.full((len(combos), 1), k.size - 1)], axis=1)
        probs = np.diff(cum[:, at], axis=2)  # (5, n_combos, B)
        best = combos[int(np.argmax(_cond_info(probs, prior)))]
        return [float(k[i]) for i in best]
    # coordinate ascent over knot indices, from the knots nearest the quantile cuts
    idx = sorted(set(int(np.clip(np.searchsorted(k, q), 1, k.size - 2)) for q in quant))
    idx = sorted(idx + [int(i) for i in interior if i not in idx][: m - len(idx)])

    def score(ix):
        at = [0] + list(ix) + [k.size - 1]
        return float(_cond_info(np.diff(cum[:, at], axis=1), prior))

    cur = score(idx)
    improved = True
    while improved:
        improved = False
        for i in range(m):
            lo = idx[i - 1] + 1 if i else 1
            hi = idx[i + 1] - 1 if i + 1 < m else k.size - 2
            for cand in range(lo, hi + 1):
                trial = idx[:i] + [cand] + idx[i + 1:]
                s = score(trial)
                if s > cur + 1e-12:
                    idx, cur, improved = trial, s, True
    return [float(k[i]) for i in idx]


def _cdf(dens, x: np.ndarray) -> np.ndarray:
    """(5, len(x)) P(c ≤ x | e) of the piecewise-linear densities (normalised over the knots; x inside them)."""
    k, f = dens.knots, dens.table
    seg = 0.5 * (f[:, 1:] + f[:, :-1]) * np.diff(k)
    cum = np.concatenate([np.zeros((5, 1)), np.cumsum(seg, axis=1)], axis=1)
    j = np.clip(np.searchsorted(k, x, side="right") - 1, 0, k.size - 2)
    t = x - k[j]
    slope = (f[:, j + 1] - f[:, j]) / (k[j + 1] - k[j])
    out = cum[:, j] + f[:, j] * t + 0.5 * slope * t * t
    return out / cum[:, -1:]


class EvidenceLook:
    """The per-bin numbers of the evidence model that the planner's models read (plain floats)."""

    def __init__(self, params: EvidenceParams, delta: float, n_bins: int = 3, binning: str = "info"):
        if isinstance(n_bins, bool) or not isinstance(n_bins, int) or n_bins < 1:
            raise ValueError(f"confidence_bins must be an integer >= 1, got {n_bins!r}")
        self.params = params
        self.edges = bin_edges(params, n_bins, binning)
        self.n_bins = len(self.edges) + 1
        q = params.densities.bin_probs(self.edges)  # (5, B): P(b | e)
        self.q = q
        d = self.delta = float(delta)
        self.tpr, self.wp, self.miss = float(params.tpr), float(params.wrong_place), float(params.miss)
        self.tnr = float(params.tnr)
        self.fpr = 1.0 - self.tnr
        B = range(self.n_bins)
        self.null_in = [self.miss * (1.0 - d) * q[MISS, b] for b in B]
        self.null_out = [self.tnr * (1.0 - d) * q[TN, b] for b in B]
        self.tp_w = [self.tpr * q[TP, b] for b in B]  # × η'N(z | o)
        self.flat_in = [self.wp * q[WP, b] + self.miss * d * q[MISS, b] for b in B]  # / |V|
        self.det_out = [self.fpr * q[FP, b] + self.tnr * d * q[TN, b] for b in B]  # / |V|
        self.det_in = [self.tp_w[b] + self.flat_in[b] for b in B]  # some detection with bin b | o ∈ V
        cdf = np.cumsum(q, axis=1)
        cdf[:, -1] = 1.0
        self.cdf = [row.tolist() for row in cdf]
        self.info = information(params, self.edges) if self.edges else 0.0

    def bin_of(self, c: float) -> int:
        """The bin of a real confidence c."""
        return bisect.bisect_right(self.edges, float(c))


def evidence_tables(problem, params: EvidenceParams) -> SearchTables:
    """The search tables at (σ, ε_TPR, ε_TNR) = the evidence model's (σ, tpr, tnr)."""
    noise = NoiseParams(float(params.sigma), float(params.tpr), float(params.tnr))
    return tables_for(dataclasses.replace(problem, planning_noise=noise))


# ---------------------------------------------------------------- observations
class EvidenceObservation(FanObservation):
    """(z, b): z a flat cell or NULL (or a marker: NONE, NOT_FOUND, FOUND with b = −1)."""

    __slots__ = ("b",)

    def __init__(self, z: int, b: int):
        self.z, self.b = z, b

    def __repr__(self) -> str:
        names = {NULL: "NULL", NONE: "NONE", NOT_FOUND: "NOT_FOUND", FOUND: "FOUND"}
        z = names.get(self.z, f"z={self.z}")
        return z if self.b < 0 else f"{z}|b{self.b}"


class EvidenceObservationSpace:
    """Interned (z, b): one object per (cell, bin) (made on first use), NULL per bin, the markers."""

    def __init__(self, n_cells: int, n_bins: int):
        self.n_cells, self.n_bins = n_cells, n_bins
        self._det: list = [None] * (n_cells * n_bins)
        self.nulls = [EvidenceObservation(NULL, b) for b in range(n_bins)]
        self.none, self.not_found = EvidenceObservation(NONE, -1), EvidenceObservation(NOT_FOUND, -1)
        self.found = EvidenceObservation(FOUND, -1)

    def det(self, z: int, b: int) -> EvidenceObservation:
        i = b * self.n_cells + z
        o = self._det[i]
        if o is None:
            o = self._det[i] = EvidenceObservation(z, b)
        return o

    def of_detection(self, flat: int | None, b: int = 0) -> EvidenceObservation:
        return self.nulls[b] if flat is None else self.det(flat, b)


class EvidenceObservationModel(FanObservationModel):
    """Pr(z, b | s', a) of the evidence model with binned confidence (see the module docstring)."""


    def __init__(self, tables: SearchTables, space: EvidenceObservationSpace, rng: random.Random, ev: EvidenceLook):
        super().__init__(tables, space, rng)
        self.ev = ev

    def sample_look(self, p: int, target: int) -> EvidenceObservation:
        t, ev, rnd, space = self.t, self.ev, self.rng.random, self.space
        view = t.views_cache.get(p)
        if view is None:
            view = t.view(p)
        nv = len(view)
        pos = t.pos_cache.get(p)
        if pos is None:
            pos = t.view_pos(p)
        j = pos.get(target)
        u = rnd()
        z = NULL
        if j is not None:
            if u < ev.tpr:  # TP: Gaussian around o_d restricted to V
                e = TP
                cdf = t.cdf_cache.get((p, j))
                if cdf is None:
                    cdf = t.gauss_cdf(p, j)
                k = bisect.bisect_right(cdf, rnd())
                z = view[k if k < nv else nv - 1]
            elif u < ev.tpr + ev.wp:  # WP: uniform over V
                e = WP
                z = view[int(rnd() * nv)]
            else:
                e = MISS
        else:
            e = FP if u < ev.fpr else TN
            if e == FP and nv:
                z = view[int(rnd() * nv)]
        if z == NULL and nv and (e == MISS or e == TN) and rnd() < ev.delta:  # the nulls' δ smoothing
            z = view[int(rnd() * nv)]
        b = bisect.bisect_right(ev.cdf[e], rnd())
        if b >= ev.n_bins:
            b = ev.n_bins - 1
        return space.nulls[b] if z == NULL else space.det(z, b)

    def probability(self, observation, next_state, action, **kwargs) -> float:
        """Pr(z, b | s', a): Σ_e P(e | o) p(z | e, o) P(b | e)."""
        if action.kind != LOOK or next_state.found or next_state.repeat:
            return 1.0 if observation is self.sample(next_state, action) else 0.0
        z, b = observation.z, observation.b
        if b < 0 or b >= self.ev.n_bins:
            return 0.0
        t, ev, p = self.t, self.ev, next_state.pose
        view, pos = t.view(p), t.view_pos(p)
        nv = len(view)
        j = pos.get(next_state.target)
        if nv == 0:  # nothing in view: NULL, the bin drawn by the out-of-view events
            return (ev.fpr * ev.q[FP, b] + ev.tnr * ev.q[TN, b]) if z == NULL else 0.0
        if z == NULL:
            return ev.null_in[b] if j is not None else ev.null_out[b]
        k = pos.get(z)
        if k is None:
            return 0.0
        if j is not None:
            return ev.tp_w[b] * t.gauss_prob(p, j, k) + ev.flat_in[b] / nv
        return ev.det_out[b] / nv


# ---------------------------------------------------------------- policy
class EvidencePolicyModel(SearchPolicyModel):
    """:class:`SearchPolicyModel` with looks as (pose, z, b) and the evidence likelihoods."""

    def __init__(self, *args, ev: EvidenceLook, prune_futile_looks: bool = True, **kw):
        super().__init__(*args, **kw)
        self.ev = ev
        # a Look is futile where even its best case, the object in view (m') seen (tpr) and found next
        # (γ R_look + γ² R_find), cannot repay its cost: m'(p) · tpr · γ (γ R_look + γ² R_find) < |R_look|
        g = self.gamma
        best = self.t.tpr * g * (g * self.r_look + g * g * self.r_find)
        self.futile_mass = abs(self.r_look) / best if (prune_futile_looks and best > 0) else 0.0
        self._no_futile: dict = {}
        self.set_sensor(evidence_sensor(self.t, ev, self.futile_mass))

    # ------------------------------------------------------------ futile Looks (no Look where m' is ~0)
    def _look_ok(self, p: int, looks) -> bool:
        if self.futile_mass <= 0.0:
            return True
        m = self._mass[p] if self.track_looks else self._view_mass_from(p, looks)
        return m >= self.futile_mass

    def _without_look(self, acts):
        out = self._no_futile.get(acts)
        if out is None:
            out = self._no_futile[acts] = tuple(a for a in acts if a.kind != LOOK)
        return out

    def actions_from(self, state, looks):
        acts = super().actions_from(state, looks)
        return acts if self._look_ok(state.pose, looks) else self._without_look(acts)

    def get_all_actions(self, state=None, history=None):
        acts = super().get_all_actions(state, history)
        if self.futile_mass <= 0.0:
            return acts
        looks = () if history is None or len(history) <= self.root_len else self._replay_looks(history)[0]
        p = state.pose if state is not None else self._node_spent(None, history)[0]
        return acts if self._look_ok(p, looks) else self._without_look(acts)

    def prior_values_from(self, state, looks, failed, root: bool = False) -> list:
        out = super().prior_values_from(state, looks, failed, root)
        if self._look_ok(state.pose, looks):
            return out
        return [(a, q) for a, q in out if a.kind != LOOK]

    def _rollout_rates(self, nv: int) -> tuple:  # nv = 0 (an empty view) only ever sees a NULL
        """The heuristic rollout's look (``leaf: rollout``) under the evidence model's z-likelihood,
        summed over the bins (the rollout keeps no bin)."""
        ev, d = self.ev, self.ev.delta
        return (ev.miss * (1.0 - d), ev.tnr * (1.0 - d), ev.tpr, (ev.wp + ev.miss * d) / max(nv, 1), (ev.fpr + ev.tnr * d) / max(nv, 1))
