"""Confidence as evidence: the observation model p(z, c | o, r) of docs/design.md §4b.

The LCOM of §4 uses the detector's confidence c only to *choose* the noise
(σ, ε_TPR, ε_TNR). Here the observation is the pair (z, c), explained by five
exclusive events e whose rates and confidence densities p(c | e) are fitted
from a detector's validation looks (``python -m lcom.stats``)::

    p(z, c | o, r) = Σ_e P(e | o) · p(z | e, o) · p(c | e)

    o ∈ V(r):  TP    ε_TPR               z ~ η'·N(z | o, σ·I₂) over V
               WP    ε_WP                z ~ uniform over V       (detected, wrong place)
               MISS  1 − ε_TPR − ε_WP    z = NULL                  (δ-smoothed: U(V) w.p. δ)
    o ∉ V(r):  FP    1 − ε_TNR           z ~ uniform over V
               TN    ε_TNR               z = NULL                  (δ-smoothed as MISS)

Written out per case, with q_e = p(c | e) and |V| the number of cells in V::

    z = NULL, o ∈ V:  (1 − ε_TPR − ε_WP)(1 − δ) q_MISS
    z = NULL, o ∉ V:  ε_TNR (1 − δ) q_TN
    z ∈ V,    o ∈ V:  ε_TPR q_TP η'N(z | o)  +  ε_WP q_WP / |V|  +  (1 − ε_TPR − ε_WP) δ q_MISS / |V|
    z ∈ V,    o ∉ V:  (1 − ε_TNR) q_FP / |V|  +  ε_TNR δ q_TN / |V|

When every q_e is equal and ε_WP = 0 this is exactly the LCOM of §4 at
(σ, ε_TPR, ε_TNR) times a constant (tested), so the belief update is the
same; with ε_WP > 0 it is the LCOM with the wrong-place event made explicit.

The densities are tables on shared confidence knots: linear interpolation
inside, flat extrapolation outside (a confidence beyond every fitted look
is as likely as the most extreme fitted one). A look's likelihood only needs
q_e up to a common factor, so the tables need not integrate to one exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np


class ConfidenceError(ValueError):
    """A detector reported a confidence that is not a finite number (raised by g_L and the evidence model)."""


EVENTS = ("tp", "wp", "miss", "fp", "tn")
IN_VIEW_EVENTS = ("tp", "wp", "miss")
#: no event rate is fitted below this: a look must never have zero likelihood
RATE_FLOOR = 0.005
#: the command that fits the evidence section (named in every error about a missing one)
FIT_COMMAND = "python -m lcom.stats detector=<name> split=val"


class EvidenceError(ValueError):
    """An evidence calibration that cannot be used (missing, malformed)."""


@dataclass(frozen=True, eq=False)
class ConfidenceDensities:
    """p(c | e) for the five events, tabulated on increasing knots."""

    knots: np.ndarray  # (K,) increasing
    table: np.ndarray  # (5, K) non-negative, row e = p(c | EVENTS[e]) at the knots

    def __post_init__(self) -> None:
        k, t = np.asarray(self.knots, float), np.asarray(self.table, float)
        if k.ndim != 1 or k.size < 2 or np.any(np.diff(k) <= 0):
            raise EvidenceError("evidence.confidence needs at least two strictly increasing knots")
        if t.shape != (len(EVENTS), k.size):
            raise EvidenceError(f"evidence.density needs {len(EVENTS)} rows ({', '.join(EVENTS)}) of {k.size} values")
        if not np.isfinite(t).all() or (t < 0).any() or (t.max(axis=1) <= 0).any():
            raise EvidenceError("evidence.density values must be finite, non-negative and not all zero per event")
        object.__setattr__(self, "knots", k)
        object.__setattr__(self, "table", t)

    def at(self, c: float) -> np.ndarray:
        """(q_TP, q_WP, q_MISS, q_FP, q_TN) at confidence c (flat outside the knots)."""
        k, t = self.knots, self.table
        if c <= k[0]:
            return t[:, 0].copy()
        if c >= k[-1]:
            return t[:, -1].copy()
        i = int(np.searchsorted(k, c, side="right")) - 1
        w = (c - k[i]) / (k[i + 1] - k[i])
        return t[:, i] * (1.0 - w) + t[:, i + 1] * w

    def pdf(self, event: str, c: float) -> float:
        return float(self.at(c)[EVENTS.index(event)])

    def sample(self, event: str, rng: np.random.Generator) -> float:
        """Draw c ~ p(c | event): inverse CDF of the piecewise-linear density over the knots."""
        k, f = self.knots, self.table[EVENTS.index(event)]
        seg = 0.5 * (f[:-1] + f[1:]) * np.diff(k)  # mass of each knot interval (trapezoid)
        i = int(np.searchsorted(np.cumsum(seg), rng.random() * seg.sum(), side="right"))
        i = min(i, seg.size - 1)
        # within the interval, the density is linear from f[i] to f[i+1]: invert its CDF exactly
        a, b, u = f[i], f[i + 1], rng.random()
        if abs(b - a) < 1e-12 * max(a, b, 1e-300):
            t = u
        else:
            t = (-a + math.sqrt(a * a + u * (b * b - a * a))) / (b - a)
        return float(k[i] + t * (k[i + 1] - k[i]))

    def bin_probs(self, edges: Sequence[float]) -> np.ndarray:
        """P(c in bin | e) for the bins cut at ``edges`` (len(edges) + 1 bins): (5, B), rows sum to 1.

        Used by planners that simulate a discretised confidence.
        """
        lo, hi = float(self.knots[0]), float(self.knots[-1])
        cuts = [lo] + [min(max(float(e), lo), hi) for e in edges] + [hi]
        grid = np.unique(np.concatenate([self.knots, cuts]))
        f = np.stack([np.interp(grid, self.knots, row) for row in self.table])
        cum = np.concatenate([np.zeros((len(EVENTS), 1)),
                              np.cumsum(0.5 * (f[:, 1:] + f[:, :-1]) * np.diff(grid), axis=1)], axis=1)
        at = np.stack([np.interp(cuts, grid, row) for row in cum])
        p = np.diff(at, axis=1)
        return p / p.sum(axis=1, keepdims=True)


@dataclass(frozen=True, eq=False)
class EvidenceParams:
    """The fitted evidence model of one detector: σ, the event rates and p(c | e)."""

    sigma: float
    tpr: float  # P(TP | o ∈ V)
    wrong_place: float  # P(WP | o ∈ V)
    tnr: float  # P(TN | o ∉ V)
    densities: ConfidenceDensities

    def __post_init__(self) -> None:
        if not (self.sigma > 0 and math.isfinite(self.sigma)):
            raise EvidenceError(f"evidence.sigma must be a positive variance in cell units, got {self.sigma}")
        for name in ("tpr", "wrong_place", "tnr"):
            v = getattr(self, name)
            if not 0.0 <= v <= 1.0:
                raise EvidenceError(f"evidence rate {name}={v} must be a probability in [0, 1]")
        # a NULL look must stay possible wherever the target is (z ∈ V always is, through the δ smoothing)
        if self.tnr < RATE_FLOOR / 2:
            raise EvidenceError(f"evidence rate tnr={self.tnr} is below {RATE_FLOOR / 2}: a NULL look would rule "
                                "out every cell outside the view; refit, or floor it")
        if self.miss < RATE_FLOOR / 2:
            raise EvidenceError(f"evidence rates tpr + wrong_place = {self.tpr + self.wrong_place} leave no room "
                                f"for a miss (below {RATE_FLOOR / 2}): a NULL look would rule out every cell in view")

    @property
    def miss(self) -> float:
        return 1.0 - self.tpr - self.wrong_place

    def draw_event(self, in_view: bool, rng: np.random.Generator) -> str:
        """One look's event e ~ P(e | o): tp / wp / miss with the target in V, fp / tn without (one uniform draw)."""
        u = rng.random()
        if in_view:
            return "tp" if u < self.tpr else ("wp" if u < self.tpr + self.wrong_place else "miss")
        return "fp" if u < 1.0 - self.tnr else "tn"

    @property
    def event_rates(self) -> np.ndarray:
        """P(e | o ∈ V) for TP, WP, MISS and P(e | o ∉ V) for FP, TN, in EVENTS order."""
        return np.array([self.tpr, self.wrong_place, self.miss, 1.0 - self.tnr, self.tnr])

    @classmethod
    def from_config(cls, cfg: Mapping | None, detector: str = "<name>") -> EvidenceParams:
        if cfg is None:
            raise EvidenceError(
                f"noise=evidence needs fitted confidence densities (calibration.evidence) for detector {detector!r}; "
                f"fit them with `{FIT_COMMAND.replace('<name>', detector)}` and paste its calibration.yaml"
            )
        try:
            rates = dict(cfg["rates"])
            dens = dict(cfg["density"])
            table = [[float(v) for v in dens[e]] for e in EVENTS]
            return cls(float(cfg["sigma"]), float(rates["tpr"]), float(rates["wrong_place"]), float(rates["tnr"]),
                       ConfidenceDensities(np.asarray([float(v) for v in cfg["confidence"]]), np.asarray(table)))
        except KeyError as e:
            raise EvidenceError(
                f"calibration.evidence of detector {detector!r} lacks {e.args[0]!r}; it needs sigma, "
                f"rates: {{tpr, wrong_place, tnr}}, confidence: [knots], density: {{{', '.join(EVENTS)}}}; "
                f"refit with `{FIT_COMMAND.replace('<name>', detector)}`"
            ) from None
        except (TypeError, ValueError) as e:
            if isinstance(e, EvidenceError):
                raise
            raise EvidenceError(f"calibration.evidence of detector {detector!r} is malformed: {e}") from None
