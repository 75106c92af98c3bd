"""Choose the Hu detector's operating point on validation scenes.

    python -m lcom_plugins.detectors.hu.tune --data data/household [data/other ...] --split val \\
        --checkpoint runs/hu_negatives/model.pt [--target-tnr 0.9] [--write]

The operating point is (τ, min_pixels, min_confidence): the mask is the
strongest component of {s > τ}, and it is NULL when it has fewer than
min_pixels pixels or its mean raw score (the detector's confidence) is below
min_confidence. The network's raw scores are computed once per sample; every
combination of the three lists is then scored exactly as
``python -m lcom.stats`` does (TPR: projected cell within 1.5 cells of the
target's; TNR: NULL on negatives). The chosen point has the highest TPR
among those whose TNR reaches ``--target-tnr`` (ties: the lowest τ, then the
smallest filters). ``--write`` stores it in the checkpoint's meta
(``threshold``, ``min_pixels``, ``min_confidence``), which the detector's
``null`` settings use. Tune on ``val``, report on ``test``: the test split
must not choose anything. Several ``--data`` folders pool their ``--split``
samples: the more validation scenes, the less the chosen point's TNR is
inflated by being the best of many on one small sample.

``--head-data LOOKS`` adds a fourth coordinate, the trained confidence's NULL
filter: at each (τ, min_pixels, min_confidence) a confidence head
(``confidence.py``) is fitted on the search looks of LOOKS's ``--head-split``
(training scenes), and a mask whose P(hit) is below ``min_hit_probability``
is NULL. The head reads what the mask score cannot (the auxiliary heads'
category, colour and size under the mask against the words of the
expression), so it can refuse a confident mask on the wrong object: a
loose mask threshold plus this filter can reach the target TNR with more
hits than the threshold alone. ``--write`` then also stores the head fitted
at the chosen point (``meta.confidence_head``) and ``min_hit_probability``::

    python -m lcom_plugins.detectors.hu.tune --data data/household_large --split val --checkpoint CKPT \
        --head-data data/household_looks_train --thresholds 0,0.25,0.45,0.75 --min-pixels 2 \
        --min-confidence none,0.5 --target-tnr 0.91 --write

Each point costs one pass of feature extraction over both datasets (the
network runs once per sample for all points), so keep this grid small.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np


def sweep(det, samples, thresholds, resolution: float = 0.25, hit_radius: float = 1.5,
          min_pixels=(None,), min_confidence=(None,)) -> list[dict]:
    """TPR / TNR / σ of ``det`` at each (threshold, min_pixels, min_confidence) (scores computed once per sample).

    ``None`` in the filter lists means the detector's own setting.
    """
    from lcom.api import mask_to_point

    cached = [(det.scores(s.rgb, s.expression), s) for s in samples]
    rows = []
    keep = det.threshold, det.min_pixels, det.min_confidence
    try:
        det.min_pixels, det.min_confidence = 1, -math.inf  # filters applied below, per combination
        for t in thresholds:
            det.threshold = float(t)
            # per sample: (positive, mask size, confidence, hit, squared error / 2) of the unfiltered mask
            per = []
            for sc, s in cached:
                mask, conf = det.mask_from_scores(sc)
                n = int(mask.sum())
                p = mask_to_point(mask, s.depth, s.camera, resolution) if n else None
                hit, e = False, 0.0
                if s.positive and p is not None:
                    dx = math.floor(p[0] / resolution) - math.floor(s.target_xyz[0] / resolution)
                    dy = math.floor(p[1] / resolution) - math.floor(s.target_xyz[1] / resolution)
                    hit, e = math.hypot(dx, dy) <= hit_radius, (dx * dx + dy * dy) / 2
                per.append((bool(s.positive), n if p is not None else 0, conf, hit, e))
            pos_mask = np.array([x[0] for x in per])
            size = np.array([x[1] for x in per])
            conf = np.array([x[2] for x in per])
            hit = np.array([x[3] for x in per])
            err = np.array([x[4] for x in per])
            for mp in min_pixels:
                mp_v = keep[1] if mp is None else int(mp)
                for mc in min_confidence:
                    mc_v = keep[2] if mc is None else float(mc)
                    reported = (size >= max(1, mp_v)) & (conf >= mc_v)
                    hits = reported & hit & pos_mask
                    npos, nneg = int(pos_mask.sum()), int((~pos_mask).sum())
                    rows.append({
                        "threshold": float(t), "min_pixels": int(mp_v), "min_confidence": float(mc_v),
                        "tpr": int(hits.sum()) / max(npos, 1),
                        "tnr": int((~reported & ~pos_mask).sum()) / max(nneg, 1),
                        "sigma": float(err[hits].mean()) if hits.any() else math.nan,
                        "n_pos": npos, "n_neg": nneg,
                    })
    finally:
        det.threshold, det.min_pixels, det.min_confidence = keep
    return rows


def gated_sweep(det, head_samples, samples, points, hit_probabilities, resolution: float = 0.25,
                hit_radius: float = 1.5, verify: bool = False, language: bool = True,
                quadratic: bool = True) -> tuple[list[dict], dict]:
    """TPR / TNR at each (τ, min_pixels, min_confidence) × ``min_hit_probability``, and the head rows.

    At each point of ``points`` a confidence head's P(hit) is fitted on ``head_samples`` (search looks of
    training scenes, ``confidence.collect_at``'s rows there); on ``samples`` a mask whose P(hit) is
    below the filter value is NULL (``confidence.filter_sweep``). Returns (rows, {point: head_samples' rows}):
    ``confidence.fit(those rows, verify, min_hit_probability, language, quadratic)`` is the head to ship with a chosen row (its
    NULL regression is fitted on what that filter reports as NULL).
    """
    from .confidence import collect_at, filter_sweep, fit

    points = [tuple(pt) for pt in points]
    train = collect_at(det, head_samples, points, resolution, hit_radius, verify, language)
    val = collect_at(det, samples, points, resolution, hit_radius, verify, language)
    rows = []
    for pt in points:
        head = fit(train[pt], verify, 0.0, language, quadratic)  # P(hit) does not depend on the filter; the NULL regression is not used here
        npos = sum(1 for r in val[pt] if r[3])
        for r in filter_sweep(head, val[pt], hit_probabilities):
            rows.append({"threshold": float(pt[0]), "min_pixels": int(pt[1]), "min_confidence": float(pt[2]),
                         "min_hit_probability": r["min_hit_probability"], "tpr": r["tpr"], "tnr": r["tnr"],
                         "sigma": math.nan, "n_pos": npos, "n_neg": len(val[pt]) - npos})
    return rows, train


def choose(rows: list[dict], target_tnr: float) -> dict:
    """The highest TPR among the rows reaching ``target_tnr`` (ties: lowest threshold, then the smallest
    filters); else the row with the highest TNR."""
    ok = [r for r in rows if r["tnr"] >= target_tnr]
    if not ok:
        return max(rows, key=lambda r: (r["tnr"], r["tpr"]))
    return min(ok, key=lambda r: (-r["tpr"], r["threshold"], r.get("min_pixels", 0), r.get("min_confidence", -math.inf),
                                  r.get("min_hit_probability", 0.0)))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom_plugins.detectors.hu.tune", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, nargs="+", help="dataset folder(s); their --split samples are pooled")
    p.add_argument("--split", default="val")
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--target-tnr", type=float, default=0.9)
    p.add_argument("--thresholds", default="-1,-0.5,0,0.5,1,1.5,2,2.5,3,3.5,4,5,6")
    p.add_argument("--min-pixels", default="", help="comma list of min mask sizes to try (default: the detector's)")
    p.add_argument("--min-confidence", default="",
                   help="comma list of min mean raw scores to try; 'none' = no filter (default: the detector's)")
    p.add_argument("--limit", type=int, default=None, help="at most this many samples of each --data folder")
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--component", default="total", choices=("total", "peak", "all"))
    p.add_argument("--head-data", default=None, nargs="+",
                   help="--looks search dataset(s): fit a confidence head at each point on their pooled --head-split "
                        "and tune its min_hit_probability filter too")
    p.add_argument("--quadratic", choices=("yes", "no"), default="yes",
                   help="with --head-data: the heads' P(hit) reads the features' pairwise products too (head.Logistic)")
    p.add_argument("--head-split", default="train")
    p.add_argument("--hit-probabilities", default="",
                   help="comma list of min_hit_probability values to try with --head-data (default 0, 0.01 … 0.95)")
    p.add_argument("--write", action="store_true", help="store the chosen operating point in the checkpoint")
    a = p.parse_args(argv)

    import torch

    from lcom.api import iter_pooled

    from . import checkpoint as ck
    from .detector import HuDetector

    torch.set_num_threads(a.threads)
    det = HuDetector(checkpoint=a.checkpoint, threshold=0.0, component=a.component, min_hit_probability=0.0)

    def floats(text):
        return [(-math.inf if x.strip().lower() == "none" else float(x)) for x in text.split(",") if x.strip()]

    mps = [int(x) for x in floats(a.min_pixels)] or [None]
    mcs = floats(a.min_confidence) or [None]
    import itertools

    samples = iter_pooled(a.data, a.split, a.limit)
    head_rows = None  # with --head-data: {point: the head looks' rows there}
    if a.head_data:
        verify = len(det.model.aux) > 0  # the checkpoint's auxiliary heads verify masks (confidence.py)
        language = True  # new heads read the expression too (confidence.py)
        quadratic = a.quadratic == "yes"
        mps_v = [det.min_pixels if m is None else m for m in mps]
        mcs_v = [det.min_confidence if m is None else m for m in mcs]
        points = list(itertools.product(floats(a.thresholds), mps_v, mcs_v))
        ps = floats(a.hit_probabilities) or [round(x, 3) for x in np.arange(0.0, 0.951, 0.01)]
        head_samples = iter_pooled(a.head_data, a.head_split, a.limit)
        rows, head_rows = gated_sweep(det, head_samples, samples, points, ps, verify=verify, language=language,
                                      quadratic=quadratic)
    else:
        rows = sweep(det, samples, floats(a.thresholds), min_pixels=mps, min_confidence=mcs)
    gated = head_rows is not None
    print(f"{'threshold':>9} {'min_px':>6} {'min_conf':>8}" + (f" {'min_P':>5}" if gated else "")
          + f" {'TPR':>6} {'TNR':>6} {'sigma':>6}")
    for r in rows:
        print(f"{r['threshold']:9.2f} {r['min_pixels']:6d} {r['min_confidence']:8.3f}"
              + (f" {r['min_hit_probability']:5.2f}" if gated else "")
              + f" {r['tpr']:6.3f} {r['tnr']:6.3f} {r['sigma']:6.3f}")
    best = choose(rows, a.target_tnr)
    print("chosen:", json.dumps(best))
    if a.write:
        raw = ck.load_raw(det.path)
        raw["meta"]["threshold"] = best["threshold"]
        raw["meta"]["min_pixels"] = best["min_pixels"]
        if math.isfinite(best["min_confidence"]):
            raw["meta"]["min_confidence"] = best["min_confidence"]
        else:
            raw["meta"].pop("min_confidence", None)
        # a filter tuned for another point is stale: the written point carries its own (or none)
        raw["meta"].pop("min_hit_probability", None)
        raw["meta"].pop("filter_tuning", None)
        tuning = {"data": list(a.data), "split": a.split, "target_tnr": a.target_tnr, **best}
        if gated:
            point = (best["threshold"], best["min_pixels"], best["min_confidence"])
            raw["meta"]["min_hit_probability"] = best["min_hit_probability"]
            from .confidence import fit

            head = fit(head_rows[point], verify, best["min_hit_probability"], language, quadratic)
            raw["meta"]["confidence_head"] = {**head.to_dict(), "fitted_on": {
                "data": list(a.head_data), "split": a.head_split, "n_looks": len(head_rows[point]), "by": "tune",
                "operating_point": list(point)}}
            tuning["head_data"], tuning["head_split"] = list(a.head_data), a.head_split
        raw["meta"]["threshold_tuning"] = tuning
        torch.save(raw, det.path)
        print(f"wrote threshold = {best['threshold']}, min_pixels = {best['min_pixels']}, "
              f"min_confidence = {best['min_confidence']}"
              + (f", min_hit_probability = {best['min_hit_probability']} and its confidence head" if gated else "")
              + f" into {det.path}")
    return 0


if __name__ == "__main__":
    from lcom.api import one_line_errors

    raise SystemExit(one_line_errors(main)())  # a missing folder or a bad checkpoint: one line, exit 2
