"""A trained confidence for the Hu segmenter: c ≈ P(the look's answer is right).

The paper's confidence is the mean raw score over the mask; its future work
asks to "train the detector's output confidence scores to represent its
detection accuracy". This head does that with two logistic regressions on
a few statistics of the score map ``s`` and the mask (``features``):

* a **detection** (non-empty mask): c = P(hit) = σ(w_d · f_d + b_d), a hit
  being a projected cell within ``hit_radius`` cells of the target's, with
  f_d = [mean s on the mask, max s on the mask, log(1 + area),
  rival = max s outside the mask dilated by 9 px, log median depth of the
  mask (m)]: far, small or contested masks land in the wrong cell more often;
  and the **verification** features (checkpoints with auxiliary heads): for
  each of the segmenter's auxiliary heads a ∈ {category, colour, size}, the
  class k_a the expression names (a whole word of the training vocabulary,
  ``meta.classes``; none named: both features 0) and
  [log q_a(k_a | mask), 1], where q_a(· | mask) is the head's softmax averaged
  over the mask (the category's over the object classes). The mask score asks
  "is this the expression's object?"; the auxiliary heads answer "which
  category, colour and size is this?" from the same pixel features, so a mask
  on a mug for "the cup", or on the red mug for "the blue mug", reads lower;
  and (``--language yes``, the default) the **expression** feature:
  whether the expression picks its object by a spatial relation ("on the
  desk", "on your left", "behind you"; ``head.RELATION``). The segmenter
  confuses same-looking objects that only a relation tells apart, and no
  statistic of one mask can see that: the relation's flag lowers P(hit) where
  such mistakes happen;
* a **NULL** (empty mask): c = P(target in view | NULL) = σ(w_n · f_n + b_n),
  f_n = [max s, mean of the 16 highest s]: a near miss reads higher than a
  clear null.

P(hit) reads the features and (``--quadratic yes``, the default) their
pairwise products (``head.Logistic``): what one feature says
about a hit depends on the others, which a sum of one-feature terms cannot
express; on the validation looks the quadratic P(hit) ranks the shipped weights' masks
better (AUROC 0.83 against 0.80, docs/hu.md).

Fitted on search looks of scenes the detector's operating point was not
chosen on (``--looks search`` datasets, the POMDP's event "target in the
fan region"; several ``--data`` folders pool), by Newton's method with a
small L2 penalty on standardised features::

    python -m lcom_plugins.detectors.hu.confidence --data data/household_looks_train data/household_looks_head \\
        --split train --checkpoint runs/hu/model.pt --write

``--write`` stores the head in the checkpoint's meta (``confidence_head``);
the detector then reports it as its confidence (``detector.confidence=raw``
keeps the paper's mean raw score).

The head also makes a better NULL rule than a threshold on the raw score:
``--tune-filter`` (on the *validation* split of a detector dataset) picks
the ``min_hit_probability`` with the highest TPR among those whose TNR
reaches ``--target-tnr``, and ``--write`` stores it (``meta.min_hit_probability``)::

    python -m lcom_plugins.detectors.hu.confidence --data data/household_large --split val \
        --checkpoint runs/hu/model.pt --tune-filter --target-tnr 0.92 --write

``tune --head-data`` chooses the mask's operating point and this filter together, with a head fitted at
each point. Validation and test looks only report:
AUROC among detections (hit vs not), AUROC over all looks (in view vs not),
and a reliability table (``--report``; ``--plot PNG`` draws it).
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np

from .head import DETECTION_FEATURES, NULL_FEATURES, ConfidenceHead, Logistic, features  # noqa: F401 (the head)


def auroc(score, label) -> float:
    """Area under the ROC curve (Mann–Whitney U, ties counted half); NaN with one class."""
    score, label = np.asarray(score, float), np.asarray(label, bool)
    pos, neg = score[label], score[~label]
    if len(pos) == 0 or len(neg) == 0:
        return math.nan
    order = np.argsort(np.concatenate([pos, neg]), kind="mergesort")
    allv = np.concatenate([pos, neg])[order]
    ranks = np.empty(len(allv))
    i = 0
    while i < len(allv):  # average ranks over ties
        j = i
        while j + 1 < len(allv) and allv[j + 1] == allv[i]:
            j += 1
        ranks[i: j + 1] = (i + j) / 2 + 1
        i = j + 1
    r = np.empty(len(allv))
    r[order] = ranks
    return float((r[: len(pos)].sum() - len(pos) * (len(pos) + 1) / 2) / (len(pos) * len(neg)))


def reliability(p, y, bins: int = 10) -> list[dict]:
    """Per equal-width bin of predicted p: count, mean predicted, observed rate."""
    p, y = np.asarray(p, float), np.asarray(y, float)
    out = []
    for k in range(bins):
        lo, hi = k / bins, (k + 1) / bins
        m = (p >= lo) & ((p < hi) if k < bins - 1 else (p <= hi))
        if m.any():
            out.append({"bin": f"{lo:.1f}–{hi:.1f}", "n": int(m.sum()), "predicted": float(p[m].mean()),
                        "observed": float(y[m].mean())})
    return out


def collect(det, samples, resolution: float = 0.25, hit_radius: float = 1.5, verify: bool = False,
            language: bool = False):
    """Per look: (features, detected, hit, in view, NULL features) with the detector's operating point.

    The last element is f_n of the image (a detection that ``min_hit_probability`` turns into a NULL is
    reported with the NULL regression on it).

    ``verify``: a detection's features include the VERIFICATION_FEATURES (the auxiliary heads' classes
    under the mask against the classes the expression names); ``language``: the EXPRESSION_FEATURES.
    """
    point = (det.threshold, det.min_pixels, det.min_confidence)
    return collect_at(det, samples, [point], resolution, hit_radius, verify, language)[point]


def collect_at(det, samples, points, resolution: float = 0.25, hit_radius: float = 1.5, verify: bool = False,
               language: bool = False):
    """``collect``'s rows at each operating point (τ, min_pixels, min_confidence): {point: rows}.

    One forward pass per sample serves every operating point (``tune --head-data`` fits a head at each); the
    detector's own point is restored afterwards.
    """
    from lcom.api import mask_to_point

    points = [tuple(pt) for pt in points]
    out = {pt: [] for pt in points}
    keep = det.threshold, det.min_pixels, det.min_confidence
    try:
        for s in samples:
            sc, aux = det.score_maps(s.rgb, s.expression, aux=verify)
            named = det.named_classes(s.expression) if verify else None
            f_null = features(sc, np.zeros(sc.shape, bool), None)
            for pt in points:
                det.threshold, det.min_pixels, det.min_confidence = pt
                mask, _ = det.mask_from_scores(sc)
                p = mask_to_point(mask, s.depth, s.camera, resolution) if mask.any() else None
                if p is None:
                    mask = np.zeros_like(mask)
                hit = False
                if p is not None and s.positive:
                    dx = math.floor(p[0] / resolution) - math.floor(s.target_xyz[0] / resolution)
                    dy = math.floor(p[1] / resolution) - math.floor(s.target_xyz[1] / resolution)
                    hit = math.hypot(dx, dy) <= hit_radius
                f = features(sc, mask, s.depth, aux, named, s.expression if language else None) \
                    if p is not None else f_null
                out[pt].append((f, p is not None, bool(hit), bool(s.positive), f_null))
    finally:
        det.threshold, det.min_pixels, det.min_confidence = keep
    return out


def fit(rows, verify: bool = False, min_hit_probability: float = 0.0, language: bool = False,
        quadratic: bool = False) -> ConfidenceHead:
    """The two regressions, fitted on ``collect``'s rows (with ``verify`` and ``language`` as they were collected).

    P(hit) is fitted on every mask, with ``quadratic`` on the features and their pairwise products
    (``head.Logistic``); P(target in view | NULL) on the looks that the detector reports as NULL: an empty
    mask, or (``min_hit_probability``) a mask the fitted P(hit) refuses.
    """
    det = [r for r in rows if r[1]]
    detection = Logistic.fit(np.stack([r[0] for r in det]), np.array([r[2] for r in det]), quadratic=quadratic)
    nul = [r for r in rows if not _reported(detection, r, min_hit_probability)]
    return ConfidenceHead(detection, Logistic.fit(np.stack([_null_features(r) for r in nul]),
                                                  np.array([r[3] for r in nul])), verify, language)


def _reported(detection, row, min_hit_probability: float) -> bool:
    """Whether the detector reports this look's mask: there is one and its P(hit) reaches the filter."""
    return bool(row[1]) and (min_hit_probability <= 0 or float(detection(row[0])) >= min_hit_probability)


def _null_features(row) -> np.ndarray:
    return row[4] if len(row) > 4 else row[0]  # a NULL's own features are f_n already


def report(head: ConfidenceHead, rows, min_hit_probability: float = 0.0) -> dict:
    """AUROC among detections (hit vs not), over all looks (target in view vs not), reliability of P(hit).

    With ``min_hit_probability`` the detector reports a refused mask as a NULL (with the NULL regression's
    c): the detections and the looks' c are then those it reports, and ``auroc_masks_hit`` is P(hit)'s
    AUROC over every mask, before the filter.
    """
    reported = np.array([_reported(head.detection, r, min_hit_probability) for r in rows])
    c = np.array([float(head.detection(r[0])) if k else float(head.null(_null_features(r)))
                  for r, k in zip(rows, reported)])
    masks = np.array([bool(r[1]) for r in rows])
    hit = np.array([r[2] for r in rows])
    view = np.array([r[3] for r in rows])
    out = {
        "n_looks": len(rows), "n_detections": int(reported.sum()),
        "auroc_detections_hit": auroc(c[reported], hit[reported]),
        "auroc_all_in_view": auroc(c, view),
        "reliability_detections": reliability(c[reported], hit[reported]),
    }
    if min_hit_probability > 0:
        p_mask = np.array([float(head.detection(r[0])) for r in rows if r[1]])
        out.update(min_hit_probability=min_hit_probability, n_masks=int(masks.sum()),
                   auroc_masks_hit=auroc(p_mask, hit[masks]))
    return out


def plot_reliability(table: list[dict], path, title: str = "") -> tuple[np.ndarray, np.ndarray]:
    """Write the reliability diagram of ``reliability``'s table to ``path`` (PNG); returns (predicted, observed).

    Each bin is a point at (mean predicted P(hit), observed hit rate) with its look count beside it; a
    calibrated confidence lies on the diagonal.
    """
    if not table:
        raise ValueError("no detections to draw a reliability diagram of")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pred = np.array([b["predicted"] for b in table])
    obs = np.array([b["observed"] for b in table])
    fig, ax = plt.subplots(figsize=(4.2, 4.2))
    ax.plot([0, 1], [0, 1], color="0.6", lw=1, ls="--", label="calibrated")
    ax.plot(pred, obs, "o-", color="C0", label="observed")
    for b, x, y in zip(table, pred, obs):
        ax.annotate(str(b["n"]), (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7)
    ax.set(xlim=(0, 1), ylim=(0, 1), xlabel="predicted P(hit)", ylabel="observed hit rate")
    ax.set_title(title, fontsize=9)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return pred, obs


def filter_sweep(head: ConfidenceHead, rows, thresholds) -> list[dict]:
    """TPR / TNR of the detector with masks of P(hit) < p made NULL, for each p (a detector dataset's rows)."""
    p_hit = np.array([float(head.detection(r[0])) if r[1] else -1.0 for r in rows])
    hit, positive = np.array([r[2] for r in rows]), np.array([r[3] for r in rows])
    out = []
    for p in thresholds:
        kept = p_hit >= p  # a NULL's p_hit is −1: never kept
        out.append({"min_hit_probability": float(p),
                    "tpr": float((kept & hit & positive).sum() / max(positive.sum(), 1)),
                    "tnr": float((~kept & ~positive).sum() / max((~positive).sum(), 1))})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom_plugins.detectors.hu.confidence", description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--data", required=True, nargs="+", help="--looks search dataset folder(s); their --split looks are pooled")
    p.add_argument("--split", default="train", help="split to fit on (train) or to report on (--report)")
    p.add_argument("--checkpoint", default=None)
    p.add_argument("--limit", type=int, default=None)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--write", action="store_true", help="store the fitted head in the checkpoint's meta")
    p.add_argument("--report", action="store_true", help="only report the checkpoint's head on --split")
    p.add_argument("--plot", default=None, metavar="PNG",
                   help="also draw the reliability diagram of the reported detections to this file")
    p.add_argument("--tune-filter", action="store_true",
                   help="choose min_hit_probability on --split (validation) for --target-tnr")
    p.add_argument("--target-tnr", type=float, default=0.92)
    p.add_argument("--verify", choices=("auto", "yes", "no"), default="auto",
                   help="fit with the verification features (auto: when the checkpoint has auxiliary heads)")
    p.add_argument("--language", choices=("yes", "no"), default="yes",
                   help="fit with the expression's features (whether it names a spatial relation)")
    p.add_argument("--quadratic", choices=("yes", "no"), default="yes",
                   help="fit P(hit) on the features and their pairwise products (head.Logistic)")
    a = p.parse_args(argv)

    import torch

    from lcom.api import iter_pooled

    from . import checkpoint as ck
    from .detector import HuDetector

    torch.set_num_threads(a.threads)
    det = HuDetector(checkpoint=a.checkpoint, min_hit_probability=0.0)
    if a.report or a.tune_filter:
        verify = det.confidence_head is not None and det.confidence_head.verify
        language = det.confidence_head is not None and det.confidence_head.language
    else:
        verify = a.verify == "yes" or (a.verify == "auto" and len(det.model.aux) > 0)
        language = a.language == "yes"
    rows = collect(det, iter_pooled(a.data, a.split, a.limit), verify=verify, language=language)
    # the checkpoint's NULL filter: what the detector reports as NULL, for the NULL regression and the report
    gate = float(det.meta.get("min_hit_probability", 0.0))
    if a.tune_filter:
        if det.confidence_head is None:
            raise SystemExit(f"{det.path} has no confidence head; fit one first (--write on a training split)")
        sweep = filter_sweep(det.confidence_head, rows, [round(x, 3) for x in np.linspace(0.0, 0.9, 91)])
        ok = [r for r in sweep if r["tnr"] >= a.target_tnr]
        best = max(ok, key=lambda r: (r["tpr"], -r["min_hit_probability"])) if ok else max(sweep, key=lambda r: r["tnr"])
        for r in sweep[::5]:
            print(f"  min_hit_probability {r['min_hit_probability']:.2f}: TPR {r['tpr']:.3f} TNR {r['tnr']:.3f}")
        print("chosen:", json.dumps(best))
        if a.write:
            raw = ck.load_raw(det.path)
            raw["meta"]["min_hit_probability"] = best["min_hit_probability"]
            raw["meta"]["filter_tuning"] = {"data": list(a.data), "split": a.split, "target_tnr": a.target_tnr, **best}
            torch.save(raw, det.path)
            print(f"wrote min_hit_probability = {best['min_hit_probability']} into {det.path}")
        return 0
    if a.report:
        if det.confidence_head is None:
            raise SystemExit(f"{det.path} has no confidence head; fit one with --write on a training split")
        head = det.confidence_head
    else:
        head = fit(rows, verify, gate, language, a.quadratic == "yes")
    out = report(head, rows, gate)
    print(json.dumps({"split": a.split, **out}, indent=1))
    if a.plot:
        from pathlib import Path

        names = ", ".join(Path(d).name for d in a.data)
        plot_reliability(out["reliability_detections"], a.plot, f"P(hit) of reported detections\n{names}, {a.split}")
        print(f"wrote the reliability diagram {a.plot}")
    if a.write and not a.report:
        raw = ck.load_raw(det.path)
        raw["meta"]["confidence_head"] = {**head.to_dict(), "fitted_on": {"data": list(a.data), "split": a.split,
                                                                          "n_looks": len(rows)}}
        torch.save(raw, det.path)
        print(f"wrote the confidence head into {det.path}")
    return 0


if __name__ == "__main__":
    from lcom.api import one_line_errors

    raise SystemExit(one_line_errors(main)())  # a missing folder or a bad checkpoint: one line, exit 2
