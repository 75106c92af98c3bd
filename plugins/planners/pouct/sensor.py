"""The planning sensor model in array form: one structure for the static and the evidence model.

PO-UCT simulates looks and values nodes with a *planning* sensor model
(docs/planners/pouct.md). Under the paper's static model a look is z; under the
evidence model (``planning_model: evidence``, :mod:`.evidence`) it is (z, b),
b the bin of the detector's confidence. Both are the same equations with
per-bin numbers (docs/design.md §4 and §4b; |V| the fan region's size,
η'N(z | o, σ) the true-positive Gaussian restricted to V):

    p(z, b | o ∈ V) = tp_w[b] · η'N(z | o, σ) + flat_in[b] / |V|     (z ∈ V)
    p(z, b | o ∉ V) = det_out[b] / |V|                               (z ∈ V)
    p(NULL, b | o ∈ V) = null_in[b],   p(NULL, b | o ∉ V) = null_out[b]

The static model is the one-bin case (the ε smoothing δ included):

    tp_w = ε_TPR,  flat_in = (1 − ε_TPR) δ,  det_out = (1 − ε_TNR) + ε_TNR δ,
    null_in = (1 − ε_TPR)(1 − δ),  null_out = ε_TNR (1 − δ).

The view mass m(q) = b(V(q)) of the policy's values is updated by a look
from q as the binary event "o ∈ V(q)" with its own factors ``vm_*``: the
evidence model's P(detected, b | in / out of view), and for the static model
the paper's ε_TPR, 1 − ε_TNR without δ (what :mod:`.values` has always used).

A look is sampled the same way in both (``binned`` adds the bin draw): the
event e ∈ {TP, WP, MISS} for o ∈ V by ``tpr``, ``wp`` (0 in the static
model), or {FP, TN} for o ∉ V by ``fpr``; z from the event (TP: the
Gaussian; WP, FP: uniform over V; MISS, TN: NULL, or with probability δ a
uniform cell); then b ~ P(b | e) (``bin_cdf``).

:func:`static_sensor` and :func:`evidence_sensor` build the structure from
the search tables (:mod:`.tables`) and, for the evidence model, its per-bin
numbers (:class:`.evidence.EvidenceLook`); the compiled search
(:mod:`.compiled`) reads nothing else about the sensor. Each number is
computed with the same floating-point operations as the Python models of
:mod:`.values` and :mod:`.evidence`, so both paths give bit-identical trees.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

#: the events of a look, in lcom.model.evidence.EVENTS order (rows of ``bin_cdf``)
TP, WP, MISS, FP, TN = range(5)


class PlanningSensor(NamedTuple):
    """The planning sensor model of one plan: fan views, the TP Gaussian and the per-bin numbers."""

    width: int  # grid width: flat cell = y · width + x
    indptr: np.ndarray  # int64 (n_poses + 1,): the fan table's CSR row pointers, V(p) = indices[indptr[p]:indptr[p+1]]
    indices: np.ndarray  # int64: the cells of every view, in the fan table's order
    fan_x: np.ndarray  # int64: the x of each of those cells (indices % width), and its y
    fan_y: np.ndarray
    rs_off: np.ndarray  # int64 (n_poses,): where pose p's Gaussian row sums start in rs_pool
    rs_pool: np.ndarray  # float64: Σ_k exp(−d²(V[j], V[k]) / 2σ) for each j of V(p)
    exp_d2: np.ndarray  # float64: exp(−d² / 2σ) by squared cell distance d²
    tpr: float  # P(TP | o ∈ V)
    wp: float  # P(WP | o ∈ V): a detection elsewhere in V (0 in the static model)
    fpr: float  # P(FP | o ∉ V) = 1 − ε_TNR
    delta: float  # δ: a null turned into a uniform cell of V
    binned: bool  # True: a look is (z, b) and draws its bin (the evidence model)
    n_bins: int
    bin_cdf: np.ndarray  # float64 (5, n_bins): cumulative P(b | e), the last column 1
    tp_w: np.ndarray  # float64 (n_bins,) each, the likelihood numbers of the module docstring
    flat_in: np.ndarray
    det_out: np.ndarray
    null_in: np.ndarray
    null_out: np.ndarray
    vm_det_in: np.ndarray  # the view-mass factors: P(detected, b | o ∈ V), P(detected, b | o ∉ V), ...
    vm_det_out: np.ndarray
    vm_null_in: np.ndarray
    vm_null_out: np.ndarray
    futile_mass: float  # no Look where the view mass is below this (0: every Look is offered)


def _f64(values) -> np.ndarray:
    return np.array([float(v) for v in values], dtype=np.float64)


def _fan_arrays(t) -> dict:
    fan = t.problem.fan
    return dict(width=int(t.width), indptr=fan.indptr, indices=fan.indices, fan_x=t.fan_x, fan_y=t.fan_y,
                rs_off=t.rowsum_off, rs_pool=t.rowsum_pool, exp_d2=t.exp_d2)


def static_sensor(t) -> PlanningSensor:
    """The paper's fixed sensor (σ, ε_TPR, ε_TNR, δ) of the search tables ``t`` as the one-bin case."""
    tpr, tnr, d = t.tpr, t.tnr, t.delta
    fp = 1.0 - tnr
    return PlanningSensor(
        **_fan_arrays(t), tpr=tpr, wp=0.0, fpr=1.0 - tnr, delta=d, binned=False, n_bins=1,
        bin_cdf=np.ones((5, 1)), tp_w=_f64([tpr]), flat_in=_f64([(1.0 - tpr) * d]),
        det_out=_f64([(1.0 - tnr) + tnr * d]), null_in=_f64([(1.0 - tpr) * (1.0 - d)]),
        null_out=_f64([tnr * (1.0 - d)]), vm_det_in=_f64([tpr]), vm_det_out=_f64([fp]),
        vm_null_in=_f64([1.0 - tpr]), vm_null_out=_f64([1.0 - fp]), futile_mass=0.0,
    )


def evidence_sensor(t, ev, futile_mass: float = 0.0) -> PlanningSensor:
    """The evidence model with binned confidence (``ev``: an :class:`.evidence.EvidenceLook`) on tables ``t``."""
    return PlanningSensor(
        **_fan_arrays(t), tpr=ev.tpr, wp=ev.wp, fpr=ev.fpr, delta=ev.delta, binned=True, n_bins=int(ev.n_bins),
        bin_cdf=np.array(ev.cdf, dtype=np.float64), tp_w=_f64(ev.tp_w), flat_in=_f64(ev.flat_in),
        det_out=_f64(ev.det_out), null_in=_f64(ev.null_in), null_out=_f64(ev.null_out),
        vm_det_in=_f64(ev.det_in), vm_det_out=_f64(ev.det_out), vm_null_in=_f64(ev.null_in),
        vm_null_out=_f64(ev.null_out), futile_mass=float(futile_mass),
    )
