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
from dataclasses import asdict
from pathlib import Path

import numpy as np
from omegaconf import DictConfig, OmegaConf

from lcom.detect import paraphrase as para
from lcom.detect.calibration import (
    Record,
    evaluate_detector,
    fit_curve,
    fit_evidence,
    rates,
    suggest_calibration,
    summarize,
)
from lcom.detect.detection_data import iter_samples, load_split, manifest, shard_paths
from lcom.detect.mask_detector import MaskDetector
from lcom.plugin.host import build, get_plugin_host
from lcom.run.cli import hydra_main

log = logging.getLogger(__name__)

#: per-sample labels a dataset may carry (household asset datasets): the rates are reported per value of each
GROUP_KEYS = ("asset_split", "category")


def sample_labels(data: str, split: str, limit: int | None = None) -> dict[str, np.ndarray]:
    """The dataset's :data:`GROUP_KEYS` arrays in sample order (the keys its shards lack are left out)."""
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
            out[key][v] = {**rates(rs), "exact_cell_rate_of_hits":
                           sum(r.exact_cell for r in hits) / len(hits) if hits else math.nan}
    return out


def _absolute(path: str) -> str:
    """``path`` against the folder the command was started in (Hydra may have changed into its run folder;
    outside a Hydra run, the working folder)."""
    from hydra.utils import to_absolute_path

    return to_absolute_path(path)


def paraphrase_summary(detector, data: str, cfg, records: list[Record], resolution: float) -> dict:
    """The looks a paraphrase can name (:meth:`lcom.detect.paraphrase.Paraphrases.rewrite`), scored with both phrasings.

    ``cfg.paraphrases``: a paraphrase file, or a shipped one by its name (``shipped``, ``other_words``:
    :data:`lcom.detect.paraphrase.NAMED`).

    ``canonical``: those looks' records with the dataset's own expressions (a subset
    of ``records``); ``paraphrased``: the same looks, the same detector, each
    expression replaced by its paraphrase (:meth:`~lcom.detect.paraphrase.Paraphrases.phrase`).
    """
    import dataclasses

    name = str(cfg.paraphrases)
    path = para.resolve(name) if name in para.NAMED else _absolute(name)
    table_ = para.load_paraphrases(path)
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
        text = table_.rewrite(cat, col, i, int(lab["target_id"][i]), str(lab["objects"][i]))
        if text:
            new[i] = text
    looks = (dataclasses.replace(s, expression=new[s.index]) for s in iter_samples(data, cfg.split, cfg.get("limit"))
             if s.index in new)
    rewritten = evaluate_detector(detector, looks, resolution, float(cfg.hit_radius), progress=bool(cfg.get("progress", True)))
    canonical = summarize([r for r in records if r.index in new])
    paraphrased = summarize(rewritten)
    ratio = paraphrased["tpr"] / canonical["tpr"] if canonical["tpr"] > 0 else float("nan")
    return {"file": path, "looks": len(new), "canonical": canonical, "paraphrased": paraphrased,
            "tpr_ratio": ratio, "examples": [new[i] for i in sorted(new)[:5]]}


def paraphrase_line(p: dict) -> str:
    c, q = p["canonical"], p["paraphrased"]
    return (f"paraphrases ({p['looks']} looks): TPR {q['tpr']:.3f} vs canonical {c['tpr']:.3f} "
            f"(ratio {p['tpr_ratio']:.2f}), TNR {q['tnr']:.3f} vs {c['tnr']:.3f}")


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
    d = OmegaConf.to_container(det_cfg, resolve=True) if isinstance(det_cfg, DictConfig) else dict(det_cfg)
    name = d.pop("name")
    d.pop("calibration", None)
    det = build(get_plugin_host().detectors.get(name), d)
    if not isinstance(det, MaskDetector):
        raise TypeError(f"lcom.tools.stats needs a mask detector (a lcom.detect.mask_detector.MaskDetector); {name!r} is not")
    return det


def run(cfg: DictConfig, out_dir: str | None = None, detector=None) -> dict:
    """Evaluate, write stats.json / stats.md / calibration.yaml / confidence.png into ``out_dir``."""
    if out_dir is None:
        if cfg.get("out"):
            out_dir = cfg.out
        else:
            from hydra.core.hydra_config import HydraConfig

            out_dir = HydraConfig.get().runtime.output_dir
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = cfg.data
    data = _absolute(str(data))
    res = cfg.get("resolution") or manifest(data).get("resolution") or 0.25
    detector = detector or build_detector(cfg.detector)
    name = cfg.detector.name
    records = evaluate_detector(detector, iter_samples(data, cfg.split, cfg.get("limit")), float(res),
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
    return hydra_main(run, "stats", argv, prog="python -m lcom.stats")


if __name__ == "__main__":
    import sys

    sys.exit(main())
