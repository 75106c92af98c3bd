"""Scoring a mask detector on looks with known answers, and fitting its calibration from the scores.

The estimation behind ``python -m lcom.stats`` (docs/design.md §4 and §4b), usable as a library:

* :func:`evaluate_detector` runs a detector's ``segment`` on every look and scores it as a
  :class:`Record`: a **hit** is a detection on a positive look within ``hit_radius`` cells of the
  target's cell; TPR = hits / positives; TNR = empty masks / negatives; σ = the hits' per-axis variance
  of the cell error, mean((Δx² + Δy²) / 2), the LCOM's Σ = σ·I₂ in cell units;
* :func:`suggest_calibration` the static values and the two-bin g_L (the threshold with the highest
  mutual information between "high bin" and "the observation is correct");
* :func:`fit_curve` the continuous ``calibration.curve`` for ``noise=calibrated``;
* :func:`fit_evidence` the event rates and densities p(c | e) for ``noise=evidence``.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Iterable

import numpy as np

from lcom.model.evidence import EVENTS, RATE_FLOOR
from lcom.model.projection import mask_to_point

OUTCOMES = ("hit", "miss", "false_positive", "true_negative")


@dataclass
class Record:
    """One sample's outcome."""

    index: int
    positive: bool
    detected: bool
    hit: bool
    confidence: float
    dx: float  # cell error (detected − target), NaN when not detected
    dy: float
    pixels: int
    ms: float
    exact_cell: bool | None = None  # detected in the target's own cell (dx == dy == 0); None → from dx, dy

    def __post_init__(self):
        if self.exact_cell is None:
            self.exact_cell = bool(self.detected and self.dx == 0 and self.dy == 0)

    @property
    def outcome(self) -> str:
        if self.positive:
            return "hit" if self.hit else "miss"
        return "false_positive" if self.detected else "true_negative"

    @property
    def event(self) -> str:
        """The evidence model's event (lcom.model.evidence.EVENTS): tp, wp, miss, fp or tn."""
        if self.positive:
            return "tp" if self.hit else ("wp" if self.detected else "miss")
        return "fp" if self.detected else "tn"

    @property
    def correct(self) -> bool:
        return self.hit if self.positive else not self.detected


def evaluate_detector(detector, samples: Iterable, resolution: float = 0.25, hit_radius: float = 1.5,
             progress: bool = True) -> list[Record]:
    """Run ``detector.segment`` on every sample and score it (see the module docstring)."""
    from tqdm import tqdm  # only when scoring: the fitting needs none of it

    records = []
    for s in tqdm(samples, desc="stats", disable=not progress, mininterval=5):
        t = time.perf_counter()
        mask, c = detector.segment(s.rgb, s.depth, s.expression)
        ms = (time.perf_counter() - t) * 1000
        mask = np.asarray(mask, dtype=bool)
        p = mask_to_point(mask, s.depth, s.camera, resolution) if mask.any() else None
        dx = dy = math.nan
        if p is not None and s.positive:  # a negative has no target (NaN position)
            dx = math.floor(p[0] / resolution) - math.floor(s.target_xyz[0] / resolution)
            dy = math.floor(p[1] / resolution) - math.floor(s.target_xyz[1] / resolution)
        detected = p is not None
        hit = bool(s.positive and detected and math.hypot(dx, dy) <= hit_radius)
        records.append(Record(s.index, bool(s.positive), detected, hit, float(c), float(dx), float(dy),
                              int(mask.sum()), ms))
    return records


def sigma_of(recs: list[Record]) -> float:
    err = [(r.dx**2 + r.dy**2) / 2 for r in recs if r.hit]
    return float(np.mean(err)) if err else math.nan


def rates(recs: list[Record]) -> dict:
    pos = [r for r in recs if r.positive]
    neg = [r for r in recs if not r.positive]
    return {
        "tpr": sum(r.hit for r in pos) / len(pos) if pos else math.nan,
        "tnr": sum(not r.detected for r in neg) / len(neg) if neg else math.nan,
        "sigma": sigma_of(recs),
        "n_pos": len(pos),
        "n_neg": len(neg),
    }


def summarize(records: list[Record]) -> dict:
    """TPR, TNR, σ and the supporting counts and confidence summaries."""
    out = rates(records)
    pos = [r for r in records if r.positive]
    det = [r for r in pos if r.detected]
    out["detection_rate_pos"] = len(det) / len(pos) if pos else math.nan
    out["wrong_place_rate_pos"] = sum(not r.hit for r in det) / len(pos) if pos else math.nan
    all_err = [(r.dx**2 + r.dy**2) / 2 for r in det]
    out["sigma_all_detections"] = float(np.mean(all_err)) if all_err else math.nan
    hits = [r for r in pos if r.hit]
    out["exact_cell_rate_of_hits"] = sum(r.exact_cell for r in hits) / len(hits) if hits else math.nan
    out["ms_per_frame"] = float(np.median([r.ms for r in records])) if records else math.nan
    conf = {}
    for o in OUTCOMES:
        c = np.array([r.confidence for r in records if r.outcome == o])
        conf[o] = {"n": int(c.size)}
        if c.size:
            conf[o].update(mean=float(c.mean()), std=float(c.std()), p10=float(np.percentile(c, 10)),
                           median=float(np.median(c)), p90=float(np.percentile(c, 90)))
    out["confidence"] = conf
    return out


def _entropy(p: float) -> float:
    return 0.0 if p <= 0 or p >= 1 else -(p * math.log2(p) + (1 - p) * math.log2(1 - p))


def _in_high(r: Record, t: float, null_policy: str) -> bool:
    if null_policy == "low_bin" and not r.detected:
        return False
    return r.confidence >= t


def suggest_calibration(records: list[Record], null_policy: str = "reported", min_fraction: float = 0.1,
                        sigma_floor: float = 0.05) -> dict:
    """A ``calibration:`` section: static values, the best two-bin threshold, each bin's values.

    ``null_policy`` as in :mod:`lcom.model.noise`: ``reported`` bins nulls by their
    reported confidence, ``low_bin`` puts every null in the low bin.
    """

    def clean(d: dict, fallback: dict) -> dict:
        o = {}
        for k in ("sigma", "tpr", "tnr"):
            v = d[k]
            o[k] = round(float(fallback[k] if not math.isfinite(v) else v), 3)
        o["sigma"] = max(o["sigma"], sigma_floor)
        return o

    overall = rates(records)
    static = clean(overall, {"sigma": 1.0, "tpr": 0.5, "tnr": 0.5})
    conf = np.array([r.confidence for r in records])
    correct = np.array([r.correct for r in records])
    h0 = _entropy(correct.mean()) if len(correct) else 0.0
    best = None
    for t in np.unique(np.round(np.quantile(conf, np.linspace(0.05, 0.95, 37)), 3)) if len(conf) else []:
        high = np.array([_in_high(r, t, null_policy) for r in records])
        frac = high.mean()
        if frac < min_fraction or frac > 1 - min_fraction:
            continue
        h = frac * _entropy(correct[high].mean()) + (1 - frac) * _entropy(correct[~high].mean())
        gain = h0 - h
        if best is None or gain > best[1]:
            best = (float(t), gain)
    if best is None:
        return {"static": static, "threshold": float(np.median(conf)) if len(conf) else 0.0,
                "high": dict(static), "low": dict(static), "information_gain_bits": 0.0, "null_policy": null_policy}
    t = best[0]
    hi = [r for r in records if _in_high(r, t, null_policy)]
    lo = [r for r in records if not _in_high(r, t, null_policy)]
    return {
        "static": static,
        "threshold": round(t, 3),
        "high": clean(rates(hi), static),
        "low": clean(rates(lo), static),
        "information_gain_bits": round(best[1], 4),
        "null_policy": null_policy,
        "high_fraction": round(len(hi) / len(records), 3),
    }


def fit_curve(records: list[Record], n_bins: int = 5, prior: float = 4.0, sigma_floor: float = 0.05) -> dict:
    """``calibration.curve`` for ``noise=calibrated``: σ, TPR, TNR at confidence knots.

    The looks are split into up to ``n_bins`` bins at confidence quantiles
    (equal confidences share a bin); a knot sits at each bin's median confidence, with the bin's rates shrunk
    towards the overall ones by ``prior`` pseudo-looks (a bin with few
    positives or negatives then stays near the static value instead of
    jumping to 0 or 1).
    """
    overall = rates(records)
    conf = np.array([r.confidence for r in records])
    # quantile edges; equal confidences always share a bin
    edges = np.unique(np.quantile(conf, np.linspace(0, 1, n_bins + 1)[1:-1])) if len(conf) else []
    which = np.searchsorted(edges, conf, side="right")
    chunks = [np.flatnonzero(which == j) for j in range(len(edges) + 1)]
    chunks = [c for c in chunks if len(c)]
    if len(chunks) < 2:
        raise ValueError("a calibration curve needs looks with at least two different confidences")
    knots, sig, tpr, tnr = [], [], [], []

    def shrunk(k: int, n: int, base: float) -> float:
        base = base if math.isfinite(base) else 0.5
        return (k + prior * base) / (n + prior) if n + prior > 0 else base

    for c in chunks:
        b = [records[i] for i in c]
        # knots must increase strictly *as written* (4 decimals): medians of near-equal confidences can round
        # to the same knot, which Calibration.from_config then refuses
        k = round(float(np.median([r.confidence for r in b])), 4)
        if knots and k <= knots[-1]:
            k = round(knots[-1] + 1e-3, 4)
        pos = [r for r in b if r.positive]
        neg = [r for r in b if not r.positive]
        hits = [r for r in pos if r.hit]
        t = shrunk(len(hits), len(pos), overall["tpr"])
        n = shrunk(sum(not r.detected for r in neg), len(neg), overall["tnr"])
        s0 = overall["sigma"] if math.isfinite(overall["sigma"]) else 1.0
        err = sum((r.dx**2 + r.dy**2) / 2 for r in hits)
        sg = (err + prior * s0) / (len(hits) + prior) if len(hits) + prior > 0 else s0
        knots.append(k)
        sig.append(round(max(float(sg), sigma_floor), 4))
        tpr.append(round(float(t), 4))
        tnr.append(round(float(n), 4))
    return {"confidence": knots, "sigma": sig, "tpr": tpr, "tnr": tnr}


def smoothed_density(c: np.ndarray, knots: np.ndarray, bandwidth: float) -> np.ndarray:
    """A smoothed histogram of ``c`` on equally spaced ``knots``: linear binning, then a Gaussian kernel.

    The result integrates to one over the knots (trapezoid rule); equivalent to a
    Gaussian KDE with that bandwidth evaluated at the knots, to within the binning.
    """
    k = np.asarray(knots, float)
    step = k[1] - k[0]
    counts = np.zeros(k.size)
    pos = np.clip((np.asarray(c, float) - k[0]) / step, 0, k.size - 1 - 1e-9)
    i = pos.astype(int)
    w = pos - i
    np.add.at(counts, i, 1.0 - w)
    np.add.at(counts, np.minimum(i + 1, k.size - 1), w)
    h = max(bandwidth / step, 0.5)
    off = np.arange(-int(math.ceil(4 * h)), int(math.ceil(4 * h)) + 1)
    kern = np.exp(-0.5 * (off / h) ** 2)
    half = off.size // 2  # a "full" convolution cut to the knots ("same" grows when the kernel is longer)
    dens = np.convolve(counts, kern / kern.sum(), mode="full")[half:half + k.size]
    return dens / float(np.sum(0.5 * (dens[1:] + dens[:-1]) * np.diff(k)))


def fit_evidence(records: list[Record], n_knots: int = 96, prior: float = 5.0, sigma_floor: float = 0.05) -> dict:
    """``calibration.evidence`` for ``noise=evidence`` (docs/design.md §4b): σ, event rates, p(c | e).

    Events per look (:attr:`Record.event`): TP (a hit), WP (a detection of a
    visible target outside ``hit_radius``), MISS (null, target visible), FP
    (detection, target absent), TN (null, target absent). Rates: TP, WP over
    positives, TN over negatives, each floored at ``lcom.model.evidence.RATE_FLOOR``.
    Each p(c | e) is a smoothed histogram of that event's confidences
    (bandwidth by Silverman's rule), mixed with the pooled density of all
    looks with weight ``prior / (n_e + prior)``: an event seen rarely, or
    never (ViLD never returns NULL), then says little instead of something
    arbitrary; 0.1% uniform mass keeps every density positive. Knots span the confidences seen, padded by two pooled
    bandwidths, over the central 98% of the looks; beyond them the model
    extrapolates flat.
    """
    if not records:
        raise ValueError("fitting evidence densities needs at least one look")
    conf = np.array([r.confidence for r in records], float)
    ev = np.array([r.event for r in records])

    def silverman(x: np.ndarray) -> float:
        if x.size < 2:
            return math.nan
        sd = float(x.std(ddof=1))
        iqr = float(np.subtract(*np.percentile(x, [75, 25]))) / 1.34
        spread = min(sd, iqr) if iqr > 0 else sd
        return 0.9 * spread * x.size ** -0.2

    # knots over the central 98% of the looks (padded): a long tail (a segmenter's very negative
    # scores on empty images) would otherwise spread the knots too thin where the events differ;
    # looks beyond the knots are binned at the ends, and the model extrapolates flat there
    q_lo, q_hi = (float(v) for v in np.percentile(conf, [1, 99]))
    span = (q_hi - q_lo) or 1.0
    h_all = silverman(conf)
    h_all = h_all if math.isfinite(h_all) and h_all > 0 else span / 20
    lo, hi = q_lo - 2 * h_all, q_hi + 2 * h_all
    min_span = (n_knots - 1) * 1e-4  # knots are written with 5 decimals: keep them distinct as written
    if hi - lo < min_span:  # (a detector whose confidence barely varies)
        mid = 0.5 * (lo + hi)
        lo, hi = mid - 0.5 * min_span, mid + 0.5 * min_span
    knots = np.linspace(lo, hi, n_knots)
    floor_h = (hi - lo) / (n_knots - 1)
    pooled = smoothed_density(conf, knots, max(h_all, floor_h))
    dens, counts = {}, {}
    for e in EVENTS:
        x = conf[ev == e]
        counts[e] = int(x.size)
        if x.size == 0:
            dens[e] = pooled
            continue
        h = silverman(x)
        h = h if math.isfinite(h) and h > 0 else h_all
        w = prior / (x.size + prior)
        dens[e] = (1 - w) * smoothed_density(x, knots, max(h, floor_h)) + w * pooled
    # a floor of 0.1% uniform mass: no confidence is impossible under any event (a gap between the
    # fitted looks, e.g. ViLD's scores and its -1 for "no region", must not rule out a cell)
    dens = {e: 0.999 * d + 0.001 / (hi - lo) for e, d in dens.items()}
    n_pos = counts["tp"] + counts["wp"] + counts["miss"]
    n_neg = counts["fp"] + counts["tn"]

    def rate(k: int, n: int) -> float:
        return min(max(k / n if n else 0.5, RATE_FLOOR), 1 - RATE_FLOOR)

    tpr, wp = rate(counts["tp"], n_pos), rate(counts["wp"], n_pos)
    if tpr + wp > 1 - RATE_FLOOR:  # a detector that never misses: keep a floor of MISS
        scale = (1 - RATE_FLOOR) / (tpr + wp)
        tpr, wp = tpr * scale, wp * scale
    sig = sigma_of(records)
    return {
        "sigma": round(max(sig if math.isfinite(sig) else 1.0, sigma_floor), 4),
        "rates": {"tpr": round(tpr, 4), "wrong_place": round(wp, 4), "tnr": round(rate(counts["tn"], n_neg), 4)},
        "counts": counts,
        "confidence": [round(float(v), 5) for v in knots],
        "density": {e: [float(f"{v:.5g}") for v in dens[e]] for e in EVENTS},
    }
