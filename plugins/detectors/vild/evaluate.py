"""Ranking and open-vocabulary evaluation of detector=vild on held-out scenes.

    python -m lcom_plugins.detectors.vild.evaluate --data data/household --split test [--weights W] [--json OUT]

For every positive sample (the target is visible) it scores all proposals
and asks two questions, for the generator's own expression and for rewrites
whose colour or category word lies *outside* the generator's vocabulary
("crimson" for red, "sneaker" for shoe, ...):

* **top-1**: does the highest-scoring region lie on the target (≥ half its
  pixels on the target's mask)? (what h_L returns)
* **object ranking**: does the target's best region outscore the best region
  of every other visible object? Chance is 1 / (1 + distractor objects),
  reported beside it; background regions are not distractors here.

TPR / TNR / σ come from the generic ``python -m lcom.stats detector=vild``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time

import numpy as np

from lcom_plugins.shared.vocabulary import VOCABULARY  # the household generator's words (see that module)

#: out-of-template words → the generator's word (checked against the generator's vocabulary at run time)
COLOUR_SYNONYMS = {
    "red": ["crimson", "scarlet"], "blue": ["navy", "azure"], "green": ["emerald"], "yellow": ["golden", "lemon"],
    "orange": ["tangerine"], "purple": ["violet", "lavender"], "pink": ["rose"], "white": ["ivory", "snowy"],
    "black": ["ebony", "jet"], "brown": ["chocolate", "tan"], "grey": ["gray", "silver"],
}
CATEGORY_SYNONYMS = {
    "mug": ["teacup", "beaker"], "cup": ["glass", "tumbler"], "bowl": ["dish"], "apple": ["fruit"],
    "banana": ["plantain"], "bottle": ["flask"], "book": ["novel"], "laptop": ["computer"], "vase": ["urn"],
    "plant": ["houseplant", "flowerpot"], "pillow": ["cushion"], "towel": ["washcloth"], "soap": ["cleanser"],
    "remote": ["controller"], "teddy_bear": ["stuffed animal", "plush toy"], "lamp": ["lantern"],
    "ball": ["football"], "shoe": ["sneaker", "boot"], "clock": ["timepiece"], "box": ["carton", "crate"],
}


def rewrite(expression: str, category: str, colour: str, which: str, k: int = 0) -> str | None:
    """``expression`` with its colour (``which='colour'``) or category noun replaced by synonym ``k``."""
    e = expression
    if which == "colour":
        syn = COLOUR_SYNONYMS.get(colour, [])
        pat = rf"\b{re.escape(colour)}\b"
    else:
        syn = CATEGORY_SYNONYMS.get(category, [])
        pat = rf"\b{re.escape(category.replace('_', ' '))}\b"
    if not syn or not re.search(pat, e):
        return None
    return re.sub(pat, syn[k % len(syn)], e, count=1)


def _on(mask: np.ndarray, target: np.ndarray) -> bool:
    a = int(mask.sum())
    return a > 0 and int((mask & target).sum()) >= 0.5 * a


def evaluate(detector, data: str, split: str = "test", limit: int | None = None, progress: bool = True,
             paraphrases: str | None = None) -> dict:
    """Top-1 and object ranking per condition; ``paraphrases``: a paraphrase file or a shipped one's name
    (``shipped``, ``other_words``; lcom.detect.paraphrase), adding the condition ``paraphrase`` and the
    canonical expressions of the same looks (``canonical``)."""
    from lcom.api import load_paraphrases, shard_paths

    from .proposals import propose

    vocab = set(VOCABULARY)
    for table in (COLOUR_SYNONYMS, CATEGORY_SYNONYMS):
        for words in table.values():
            for w in words:
                if set(w.split()) <= vocab:
                    raise AssertionError(f"synonym {w!r} is inside the generator's vocabulary")
    phrasings = load_paraphrases(paraphrases) if paraphrases else None
    conds = ("original", "colour", "category", "both") + (("canonical", "paraphrase") if phrasings else ())
    res = {c: {"n": 0, "top1": 0, "rank": 0, "chance": 0.0} for c in conds}
    files = shard_paths(data, split)
    n_seen, t0, ms, offset = 0, time.time(), [], 0
    for f in files:
        with np.load(f, allow_pickle=False) as zf:
            z = {k: zf[k] for k in ("rgb", "depth", "mask", "positive", "expression", "category", "colour",
                                    "segmentation", "target_id") + (("objects",) if phrasings else ())
                 + (("asset_split",) if "asset_split" in zf.files else ())}
        base, offset = offset, offset + len(z["positive"])
        for i in np.nonzero(z["positive"])[0]:
            if limit is not None and n_seen >= limit:
                break
            n_seen += 1
            rgb, depth = z["rgb"][i], z["depth"][i].astype(np.float32)
            target, seg, tid = z["mask"][i], z["segmentation"][i], int(z["target_id"][i])
            others = [int(k) for k in np.unique(seg) if 0 <= k < 1000 and k != tid and (seg == k).sum() >= 12]
            t = time.perf_counter()
            regions = propose(rgb, depth, detector.proposal_config)
            if not regions:
                continue
            emb = detector.backend.encode_regions(rgb, depth, regions)
            ms.append((time.perf_counter() - t) * 1000)
            on_t = np.array([_on(r.mask, target) for r in regions])
            owner = [np.array([_on(r.mask, seg == k) for r in regions]) for k in others]
            expr, cat, col = str(z["expression"][i]), str(z["category"][i]), str(z["colour"][i])
            variants = {"original": expr, "colour": rewrite(expr, cat, col, "colour", n_seen),
                        "category": rewrite(expr, cat, col, "category", n_seen)}
            both = variants["colour"] and rewrite(variants["colour"], cat, col, "category", n_seen)
            variants["both"] = both or None
            if phrasings is not None:  # the look's own index in the split: the phrasing lcom.stats gives it
                text = phrasings.rewrite(cat, col, base + int(i), tid, str(z["objects"][i]))
                variants["canonical"], variants["paraphrase"] = (expr, text) if text else (None, None)
            for c, e in variants.items():
                if not e:
                    continue
                s = emb @ detector.backend.encode_text([e])[0]
                best_t = s[on_t].max() if on_t.any() else -np.inf
                best_o = max([s[o].max() for o in owner if o.any()], default=-np.inf)
                top1, rank = bool(on_t[int(np.argmax(s))]), bool(best_t > best_o)
                chance = 1.0 / (1 + sum(bool(o.any()) for o in owner))
                keys = [c]
                if c == "original" and "asset_split" in z:  # also per asset split (docs/household.md)
                    keys.append(f"split:{str(z['asset_split'][i]) or 'primitive'}")
                if c in ("colour", "category"):  # also per unseen word
                    old = set(expr.split())
                    keys.append(f"{c}:{' '.join(w for w in e.split() if w not in old)}")
                for k in keys:
                    r = res.setdefault(k, {"n": 0, "top1": 0, "rank": 0, "chance": 0.0})
                    r["n"] += 1
                    r["top1"] += top1
                    r["rank"] += rank
                    r["chance"] += chance
        if progress:
            print(f"  {f}: {n_seen} positives, {time.time() - t0:.0f}s", flush=True)
    out = {}
    for c, r in res.items():
        n = max(r["n"], 1)
        out[c] = {"n": r["n"], "top1": r["top1"] / n, "object_rank": r["rank"] / n, "chance": r["chance"] / n}
    out["ms_per_frame_median"] = float(np.median(ms)) if ms else float("nan")
    return out


def records(detector, data: str, split: str, limit: int | None = None) -> list:
    """``lcom.tools.stats`` records of ``detector`` (run with ``threshold: null``) on a split."""
    from lcom.api import evaluate_detector, iter_samples, manifest

    res = manifest(data).get("resolution") or 0.25
    exprs = sorted({s.expression for s in iter_samples(data, split, limit=limit)})
    detector.backend.encode_text(exprs)  # one batch: far cheaper than one sentence per look
    return evaluate_detector(detector, iter_samples(data, split, limit=limit), resolution=res, progress=False)


def at_threshold(recs: list, t: float | None) -> dict:
    """TPR / TNR / σ had the detector returned NULL below score ``t`` (records taken with threshold null)."""
    import math

    pos = [r for r in recs if r.positive]
    neg = [r for r in recs if not r.positive]
    keep = (lambda r: r.detected) if t is None else (lambda r: r.detected and r.confidence >= t)
    hits = [r for r in pos if r.hit and keep(r)]
    err = [(r.dx**2 + r.dy**2) / 2 for r in hits]
    return {"threshold": t, "tpr": len(hits) / max(len(pos), 1), "tnr": sum(not keep(r) for r in neg) / max(len(neg), 1),
            "sigma": float(np.mean(err)) if err else math.nan, "n_pos": len(pos), "n_neg": len(neg)}


def youden_threshold(recs: list) -> float:
    """The score threshold maximising TPR + TNR (Youden's J) over the records' confidences."""
    cs = np.unique([r.confidence for r in recs if r.detected])
    best = max(cs, key=lambda t: (lambda m: m["tpr"] + m["tnr"])(at_threshold(recs, float(t))))
    return round(float(best), 3)


def main(argv: list | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", required=True)
    ap.add_argument("--split", default="test")
    ap.add_argument("--weights", default=None)
    ap.add_argument("--limit", type=int, default=None)
    ap.add_argument("--json", default=None, help="also write the results here")
    ap.add_argument("--paraphrases", default=None,
                    help="a paraphrase file, or a shipped one by name: shipped (lcom/data/paraphrases.yaml), "
                         "other_words (lcom/data/other_words.yaml): also rank with its phrasings")
    ap.add_argument("--thresholds", action="store_true",
                    help="instead: fit a NULL threshold on val (Youden) and report TPR/TNR/σ on --split with and "
                         "without it")
    a = ap.parse_args(argv)
    from .detector import VildDetector

    try:  # bad input (a missing dataset or weights file, a malformed paraphrase file): one line, exit code 2
        det = VildDetector(weights=a.weights)
        if a.thresholds:
            t = youden_threshold(records(det, a.data, "val", a.limit))
            test = records(det, a.data, a.split, a.limit)
            out = {"always": at_threshold(test, None), "fitted_on_val": at_threshold(test, t)}
        else:
            out = evaluate(det, a.data, a.split, a.limit, paraphrases=a.paraphrases)
    except (ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(out, indent=1))
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(out, fh, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
