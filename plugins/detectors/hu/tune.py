"""Choose the Hu detector's mask threshold on validation scenes.

    python -m lcom_plugins.detectors.hu.tune --data data/household --split val \\
        --checkpoint runs/hu_negatives/model.pt [--target-tnr 0.9] [--write]

The network's raw scores are computed once per sample; each candidate
threshold τ then gives masks {s > τ} (strongest component, min size), whose
TPR / TNR / σ are scored exactly as ``python -m lcom.stats`` does. The chosen
τ is the lowest one whose TNR reaches ``--target-tnr`` (the most positives
kept at that false-positive rate). ``--write`` stores it in the checkpoint's
``meta.threshold``, which ``detector.threshold: null`` uses. Tune on ``val``,
report on ``test``: the test split must not choose anything.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np


def sweep(det, samples, thresholds, resolution: float = 0.25, hit_radius: float = 1.5) -> list[dict]:
    """TPR / TNR / σ of ``det`` at each mask threshold (scores computed once per sample)."""
    from lcom.projection import mask_to_point

    cached = [(det.scores(s.rgb, s.expression), s) for s in samples]
    rows = []
    keep = det.threshold
    try:
        for t in thresholds:
            det.threshold = float(t)
            hits = pos = tn = neg = 0
            err = []
            for sc, s in cached:
                mask, _ = det.mask_from_scores(sc)
                p = mask_to_point(mask, s.depth, s.camera) if mask.any() else None
                if s.positive:
                    pos += 1
                    if p is not None:
                        dx = math.floor(p[0] / resolution) - math.floor(s.target_xyz[0] / resolution)
                        dy = math.floor(p[1] / resolution) - math.floor(s.target_xyz[1] / resolution)
                        if math.hypot(dx, dy) <= hit_radius:
                            hits += 1
                            err.append((dx * dx + dy * dy) / 2)
                else:
                    neg += 1
                    tn += p is None
            rows.append({"threshold": float(t), "tpr": hits / max(pos, 1), "tnr": tn / max(neg, 1),
                         "sigma": float(np.mean(err)) if err else math.nan, "n_pos": pos, "n_neg": neg})
    finally:
        det.threshold = keep
    return rows


def choose(rows: list[dict], target_tnr: float) -> dict:
    """The lowest threshold reaching ``target_tnr`` (else the one with the highest TNR)."""
    ok = [r for r in rows if r["tnr"] >= target_tnr]
    return min(ok, key=lambda r: r["threshold"]) if ok else max(rows, key=lambda r: (r["tnr"], r["tpr"]))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom_plugins.detectors.hu.tune", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True)
    p.add_argument("--split", default="val")
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--target-tnr", type=float, default=0.9)
    p.add_argument("--thresholds", default="-1,-0.5,0,0.5,1,1.5,2,2.5,3,3.5,4,5,6")
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--threads", type=int, default=1)
    p.add_argument("--component", default="total", choices=("total", "peak", "all"))
    p.add_argument("--write", action="store_true", help="store the chosen threshold in the checkpoint")
    a = p.parse_args(argv)

    import torch

    from lcom.detection_data import iter_samples

    from . import checkpoint as ck
    from .detector import HuDetector

    torch.set_num_threads(a.threads)
    det = HuDetector(checkpoint=a.checkpoint, threshold=0.0, component=a.component)
    rows = sweep(det, iter_samples(a.data, a.split, a.limit), [float(x) for x in a.thresholds.split(",")])
    print(f"{'threshold':>9} {'TPR':>6} {'TNR':>6} {'sigma':>6}")
    for r in rows:
        print(f"{r['threshold']:9.2f} {r['tpr']:6.3f} {r['tnr']:6.3f} {r['sigma']:6.3f}")
    best = choose(rows, a.target_tnr)
    print("chosen:", json.dumps(best))
    if a.write:
        raw = ck.load_raw(det.path)
        raw["meta"]["threshold"] = best["threshold"]
        raw["meta"]["threshold_tuning"] = {"split": a.split, "target_tnr": a.target_tnr, **best}
        torch.save(raw, det.path)
        print(f"wrote meta.threshold = {best['threshold']} into {det.path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
