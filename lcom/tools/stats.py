"""``python -m lcom.stats detector=<name>``: a mask detector's statistics on held-out scenes.

For every sample of a dataset split (``lcom.detect.detection_data`` format) the
detector segments the expression; the core's projection turns the mask into
a world point and a grid cell, compared with the target's cell:

* a **hit** is a detection on a positive sample within ``hit_radius`` cells
  (Euclidean, cell units) of the target's cell;  TPR = hits / positives;
* TNR = empty masks / negatives (the target is absent);
* σ = the hits' per-axis variance of the cell error, mean((Δx² + Δy²) / 2):
  the LCOM's Σ = σ·I₂ (docs/design.md §4), in cell units;
* the exact-cell rate of hits: the fraction of hits with Δx = Δy = 0 (a
  Find(X, Y) must name the target's own cell);
* the confidences of hits, misses (positives: null or wrong place), false
  positives and true negatives: a table and a histogram plot.

From these it suggests the detector's ``calibration:`` section: the static
values, the g_L threshold that best splits the looks into a more- and a
less-reliable bin (the threshold with the highest mutual information between
"high bin" and "the observation is correct"), each bin's σ/TPR/TNR, and a
continuous ``curve`` for ``noise=calibrated`` (:func:`fit_curve`). Works for
any :class:`lcom.detect.mask_detector.MaskDetector`.
"""

from __future__ import annotations

import json
import logging
import math
import os
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Iterable

import numpy as np
from omegaconf import DictConfig, OmegaConf

from lcom.model.projection import mask_to_point

log = logging.getLogger(__name__)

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


def evaluate(detector, samples: Iterable, resolution: float = 0.25, hit_radius: float = 1.5,
             progress: bool = True) -> list[Record]:
    """Run ``detector.segment`` on every sample and score it (see the module docstring)."""
    from tqdm import tqdm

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


def _sigma(recs: list[Record]) -> float:
    err = [(r.dx**2 + r.dy**2) / 2 for r in recs if r.hit]
    return float(np.mean(err)) if err else math.nan


def _rates(recs: list[Record]) -> dict:
    pos = [r for r in recs if r.positive]
    neg = [r for r in recs if not r.positive]
    return {
        "tpr": sum(r.hit for r in pos) / len(pos) if pos else math.nan,
        "tnr": sum(not r.detected for r in neg) / len(neg) if neg else math.nan,
        "sigma": _sigma(recs),
        "n_pos": len(pos),
        "n_neg": len(neg),
    }


def summarize(records: list[Record]) -> dict:
    """TPR, TNR, σ and the supporting counts and confidence summaries."""
    out = _rates(records)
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


#: per-sample labels a dataset may carry (household asset datasets): the rates are reported per value of each
GROUP_KEYS = ("asset_split", "category")


def sample_labels(data: str, split: str, limit: int | None = None) -> dict[str, np.ndarray]:
    """The dataset's :data:`GROUP_KEYS` arrays in sample order (the keys its shards lack are left out)."""
    from lcom.detect.detection_data import load_split, shard_paths

    with np.load(shard_paths(data, split)[0]) as z:
        present = [k for k in GROUP_KEYS if k in z.files]
    return {k: load_split(data, split, keys=(k,), limit=limit)[k] for k in present}


def by_group(records: list[Record], labels: dict[str, np.ndarray]) -> dict:
    """TPR, TNR, σ and the exact-cell share of hits per value of each label ("" = unlabelled, e.g. an absent
    object's negative), records matched to labels by their sample index."""
    out = {}
    for key, values in labels.items():
        groups: dict[str, list[Record]] = {}
        for r in records:
            groups.setdefault(str(values[r.index]), []).append(r)
        out[key] = {}
        for v, rs in sorted(groups.items()):
            hits = [r for r in rs if r.hit]
            out[key][v] = {**_rates(rs), "exact_cell_rate_of_hits":
                           sum(r.exact_cell for r in hits) / len(hits) if hits else math.nan}
    return out


def paraphrase_summary(detector, data: str, cfg, records: list[Record], resolution: float) -> dict:
    """The looks a paraphrase can name (:func:`lcom.detect.paraphrase.eligible`), scored with both phrasings.

    ``canonical``: those looks' records with the dataset's own expressions (a subset
    of ``records``); ``paraphrased``: the same looks, the same detector, each
    expression replaced by its paraphrase (:meth:`~lcom.detect.paraphrase.Paraphrases.phrase`).
    """
    import dataclasses

    from lcom.detect import paraphrase as para
    from lcom.detect.detection_data import iter_samples, load_split, shard_paths

    try:
        from hydra.utils import to_absolute_path

        path = to_absolute_path(str(cfg.paraphrases))
    except Exception:
        path = os.path.abspath(str(cfg.paraphrases))
    table_ = para.load(path)
    keys = ("category", "colour", "objects", "target_id")
    with np.load(shard_paths(data, cfg.split)[0]) as z:
        missing = [k for k in keys if k not in z.files]
    if missing:
        raise para.ParaphraseError(f"the dataset {data!r} lacks {missing}: paraphrases need a household "
                                   "dataset (python -m lcom_plugins.environments.household.dataset)")
    lab = load_split(data, cfg.split, keys=keys, limit=cfg.get("limit"))
    new = {}
    for i in range(len(lab["category"])):
        cat, col = str(lab["category"][i]), str(lab["colour"][i])
        text = table_.phrase(cat, col, i)
        if text and para.eligible(cat, col, int(lab["target_id"][i]), str(lab["objects"][i])):
            new[i] = text
    looks = (dataclasses.replace(s, expression=new[s.index]) for s in iter_samples(data, cfg.split, cfg.get("limit"))
             if s.index in new)
    rewritten = evaluate(detector, looks, resolution, float(cfg.hit_radius), progress=bool(cfg.get("progress", True)))
    canonical = summarize([r for r in records if r.index in new])
    paraphrased = summarize(rewritten)
    ratio = paraphrased["tpr"] / canonical["tpr"] if canonical["tpr"] > 0 else float("nan")
    return {"file": path, "looks": len(new), "canonical": canonical, "paraphrased": paraphrased,
            "tpr_ratio": ratio, "examples": [new[i] for i in sorted(new)[:5]]}


def paraphrase_line(p: dict) -> str:
    c, q = p["canonical"], p["paraphrased"]
    return (f"paraphrases ({p['looks']} looks): TPR {q['tpr']:.3f} vs canonical {c['tpr']:.3f} "
            f"(ratio {p['tpr_ratio']:.2f}), TNR {q['tnr']:.3f} vs {c['tnr']:.3f}")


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

    overall = _rates(records)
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
        "high": clean(_rates(hi), static),
        "low": clean(_rates(lo), static),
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
    overall = _rates(records)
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
    from lcom.model.evidence import EVENTS, RATE_FLOOR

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
    sig = _sigma(records)
    return {
        "sigma": round(max(sig if math.isfinite(sig) else 1.0, sigma_floor), 4),
        "rates": {"tpr": round(tpr, 4), "wrong_place": round(wp, 4), "tnr": round(rate(counts["tn"], n_neg), 4)},
        "counts": counts,
        "confidence": [round(float(v), 5) for v in knots],
        "density": {e: [float(f"{v:.5g}") for v in dens[e]] for e in EVENTS},
    }


def table(summary: dict, calibration: dict, title: str = "") -> str:
    """A Markdown table of the summary and the suggested calibration."""
    f = lambda v: "–" if v is None or (isinstance(v, float) and not math.isfinite(v)) else (  # noqa: E731
        f"{v:.3f}" if isinstance(v, float) else str(v))
    rows = [f"## {title}" if title else "", "", "| metric | value |", "|---|---|"]
    for k in ("n_pos", "n_neg", "tpr", "tnr", "sigma", "detection_rate_pos", "wrong_place_rate_pos",
              "sigma_all_detections", "exact_cell_rate_of_hits", "ms_per_frame"):
        rows.append(f"| {k} | {f(summary[k])} |")
    rows += ["", "| outcome | n | mean c | std | p10 | median | p90 |", "|---|---|---|---|---|---|---|"]
    for o, c in summary["confidence"].items():
        rows.append(f"| {o} | {c['n']} | " + " | ".join(f(c.get(k)) for k in ("mean", "std", "p10", "median", "p90")) + " |")
    for key, groups in summary.get("by", {}).items():
        rows += ["", f"| {key} | n_pos | n_neg | tpr | tnr | exact_cell_rate_of_hits |", "|---|---|---|---|---|---|"]
        rows += [f"| {v or '(none)'} | {g['n_pos']} | {g['n_neg']} | {f(g['tpr'])} | {f(g['tnr'])} | "
                 f"{f(g['exact_cell_rate_of_hits'])} |" for v, g in groups.items()]
    rows += ["", f"suggested calibration (null_policy={calibration['null_policy']}):", "", "```yaml",
             "calibration:",
             f"  static: {json.dumps(calibration['static'])}",
             f"  threshold: {calibration['threshold']}",
             f"  high: {json.dumps(calibration['high'])}",
             f"  low: {json.dumps(calibration['low'])}"]
    if calibration.get("curve"):
        rows += ["  curve:"] + [f"    {k}: {json.dumps(v)}" for k, v in calibration["curve"].items()]
    if calibration.get("evidence"):
        e = calibration["evidence"]
        rows += ["  evidence:   # noise=evidence; the densities are in calibration.yaml",
                 f"    sigma: {e['sigma']}", f"    rates: {json.dumps(e['rates'])}",
                 f"    counts: {json.dumps(e['counts'])}"]
    rows += ["```"]
    return "\n".join(rows).lstrip() + "\n"


def plot(records: list[Record], path: str, title: str = "", threshold: float | None = None) -> None:
    """Histograms of the confidence of each outcome (and the threshold), saved to ``path``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)
    conf = np.array([r.confidence for r in records]) if records else np.zeros(1)
    bins = np.linspace(conf.min(), conf.max() + 1e-6, 40)
    for ax, group, names in ((axes[0], "positives (target visible)", ("hit", "miss")),
                             (axes[1], "negatives (target absent)", ("true_negative", "false_positive"))):
        for o in names:
            c = [r.confidence for r in records if r.outcome == o]
            ax.hist(c, bins=bins, alpha=0.6, label=f"{o} ({len(c)})")
        if threshold is not None:
            ax.axvline(threshold, color="k", ls="--", lw=1, label=f"threshold {threshold:g}")
        ax.set_title(group)
        ax.set_xlabel("confidence c")
        ax.legend(fontsize=8)
    axes[0].set_ylabel("looks")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def evidence_yaml(evidence: dict, indent: int = 2) -> str:
    """The ``evidence:`` section as compact YAML (flow-style lists), to paste under a detector's ``calibration:``."""
    pad = " " * indent
    rows = [f"{pad}evidence:   # noise=evidence (docs/design.md §4b)",
            f"{pad}  sigma: {evidence['sigma']}",
            f"{pad}  rates: {json.dumps(evidence['rates'])}",
            f"{pad}  counts: {json.dumps(evidence['counts'])}",
            f"{pad}  confidence: {json.dumps(evidence['confidence'])}",
            f"{pad}  density:"]
    rows += [f"{pad}    {e}: {json.dumps(v)}" for e, v in evidence["density"].items()]
    return "\n".join(rows) + "\n"


def plot_evidence(evidence: dict, path: str, title: str = "") -> None:
    """The fitted densities p(c | e) of each event, and the likelihood ratios that make c evidence."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    k = np.asarray(evidence["confidence"])
    d = {e: np.asarray(v) for e, v in evidence["density"].items()}
    n = evidence.get("counts", {})
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)
    for e in d:
        axes[0].plot(k, d[e], label=f"{e} ({n.get(e, '?')})")
    axes[0].set_title("p(c | e)")
    axes[0].legend(fontsize=8)
    axes[1].plot(k, np.log(d["tp"] / d["wp"]), label="log TP / WP (a detection: right place?)")
    axes[1].plot(k, np.log(d["tp"] / d["fp"]), label="log TP / FP (a detection: target there?)")
    axes[1].plot(k, np.log(d["miss"] / d["tn"]), label="log MISS / TN (a null: target in view?)")
    axes[1].axhline(0, color="k", lw=0.5)
    axes[1].set_title("log likelihood ratios")
    axes[1].legend(fontsize=8)
    for ax in axes:
        ax.set_xlabel("confidence c")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def load_records(path: str) -> list[Record]:
    """The records.jsonl that :func:`run` writes, read back (to refit without running the detector)."""
    with open(path, encoding="utf-8") as f:
        return [Record(**json.loads(line)) for line in f if line.strip()]


def build_detector(det_cfg):
    """The detector of a ``detector:`` config section (name and calibration removed)."""
    from lcom.detect.mask_detector import MaskDetector
    from lcom.run.plugins import build, get_plugin_host

    d = OmegaConf.to_container(det_cfg, resolve=True) if isinstance(det_cfg, DictConfig) else dict(det_cfg)
    name = d.pop("name")
    d.pop("calibration", None)
    det = build(get_plugin_host().detectors.get(name), d)
    if not isinstance(det, MaskDetector):
        raise TypeError(f"lcom.tools.stats needs a mask detector (a lcom.detect.mask_detector.MaskDetector); {name!r} is not")
    return det


def run(cfg: DictConfig, out_dir: str | None = None, detector=None) -> dict:
    """Evaluate, write stats.json / stats.md / calibration.yaml / confidence.png into ``out_dir``."""
    from lcom.detect.detection_data import iter_samples, manifest

    if out_dir is None:
        if cfg.get("out"):
            out_dir = cfg.out
        else:
            from hydra.core.hydra_config import HydraConfig

            out_dir = HydraConfig.get().runtime.output_dir
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = cfg.data
    try:
        from hydra.utils import to_absolute_path

        data = to_absolute_path(str(data))
    except Exception:
        data = os.path.abspath(str(data))
    res = cfg.get("resolution") or manifest(data).get("resolution") or 0.25
    detector = detector or build_detector(cfg.detector)
    name = cfg.detector.name
    records = evaluate(detector, iter_samples(data, cfg.split, cfg.get("limit")), float(res),
                       float(cfg.hit_radius), progress=bool(cfg.get("progress", True)))
    summary = summarize(records)
    labels = sample_labels(data, cfg.split, cfg.get("limit"))
    if labels:
        summary["by"] = by_group(records, labels)
    if cfg.get("paraphrases"):
        summary["paraphrase"] = paraphrase_summary(detector, data, cfg, records, float(res))
    cal = suggest_calibration(records, cfg.get("null_policy", "reported"))
    cal["curve"] = fit_curve(records, int(cfg.get("curve_bins", 5)))
    cal["evidence"] = fit_evidence(records, int(cfg.get("evidence_knots", 96)))
    title = f"{name} on {os.path.basename(data.rstrip('/'))}/{cfg.split}"
    result = {"detector": OmegaConf.to_container(cfg.detector, resolve=True), "data": data, "split": cfg.split,
              "resolution": float(res), "hit_radius": float(cfg.hit_radius), "summary": summary,
              "calibration": cal}
    (out / "stats.json").write_text(json.dumps(result, indent=1))
    (out / "records.jsonl").write_text("".join(json.dumps(asdict(r)) + "\n" for r in records))
    (out / "stats.md").write_text(table(summary, cal, title))
    (out / "calibration.yaml").write_text(OmegaConf.to_yaml(OmegaConf.create(
        {"calibration": {k: cal[k] for k in ("static", "threshold", "high", "low", "curve", "evidence")}})))
    plot(records, str(out / "confidence.png"), title, cal["threshold"])
    plot_evidence(cal["evidence"], str(out / "evidence.png"), title)
    print(table(summary, cal, title))
    if "paraphrase" in summary:
        print(paraphrase_line(summary["paraphrase"]))
    print(f"wrote {out}/stats.json, stats.md, calibration.yaml, confidence.png")
    return result


def main(argv: list[str] | None = None) -> int:
    from lcom.run.cli import hydra_main

    return hydra_main(run, "stats", argv, prog="python -m lcom.stats")


if __name__ == "__main__":
    import sys

    sys.exit(main())
