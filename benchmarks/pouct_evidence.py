"""planner=pouct with planning_model static vs evidence vs greedy under noise=evidence (env=grid).

The sensor is ``detector=simulated detector.profile=<name>``: looks drawn from an evidence model. Until
the fitted densities of vild / hu are in the detector plugins' config.yaml (calibration.evidence), ``--hand-made``
substitutes a hand-made model imitating that detector (printed with the results), by handing the runner
that calibration in place of the YAML's (lcom.run.config.detector_calibration, patched in this process only).

Run names: greedy, or a planning_model (static, auto, evidence) with optional ``:key=value`` overrides.
``auto`` is the evidence model for the noise=evidence episodes and static for the SPL references (a
perfect sensor without evidence model), which an explicit ``evidence`` refuses (recorded as errors).

    python benchmarks/pouct_evidence.py --profile vild --tasks 30 [--hand-made] [--out runs/pouct_evidence]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np


def _bump(knots, centre, width, floor=0.02):
    return np.exp(-0.5 * ((knots - centre) / width) ** 2) + floor


def hand_made(profile: str) -> dict:
    """A calibration.evidence section imitating a detector: its static rates, separable confidences."""
    k = np.linspace(0.0, 0.6, 25)
    if profile == "vild":  # ViLD: reports something on almost every look (TNR 0.02), TP more confident
        sigma, rates = 0.15, {"tpr": 0.55, "wrong_place": 0.25, "tnr": 0.05}
        dens = {"tp": _bump(k, 0.38, 0.08), "wp": _bump(k, 0.27, 0.08), "miss": _bump(k, 0.12, 0.06),
                "fp": _bump(k, 0.20, 0.07), "tn": _bump(k, 0.10, 0.06)}
    else:  # Hu: TPR 0.26, TNR 0.91
        sigma, rates = 0.30, {"tpr": 0.3, "wrong_place": 0.08, "tnr": 0.91}
        dens = {"tp": _bump(k, 0.45, 0.08), "wp": _bump(k, 0.33, 0.09), "miss": _bump(k, 0.15, 0.08),
                "fp": _bump(k, 0.30, 0.09), "tn": _bump(k, 0.10, 0.07)}
    return {"sigma": sigma, "rates": rates, "confidence": k.round(4).tolist(),
            "density": {e: v.round(5).tolist() for e, v in dens.items()}}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--profile", default="vild")
    ap.add_argument("--tasks", type=int, default=30)
    ap.add_argument("--hand-made", action="store_true")
    ap.add_argument("--runs", nargs="*", default=["greedy", "static", "auto"])
    ap.add_argument("--extra", nargs="*", default=[])
    ap.add_argument("--out", default="runs/pouct_evidence")
    a = ap.parse_args()

    import lcom.run.config as C
    from lcom.run.app import run

    if a.hand_made:
        orig = C.detector_calibration

        def patched(name):
            cal = dict(orig(name))
            cal["evidence"] = hand_made(name)
            return cal

        C.detector_calibration = patched
    rows = {}
    for name in a.runs:
        over = ["env=grid", "detector=simulated", f"detector.profile={a.profile}", "noise=evidence",
                f"tasks={a.tasks}", "quiet=true", *a.extra]
        if name == "greedy":
            over.append("planner=greedy")
        else:
            model, *more = name.split(":")
            over += ["planner=pouct", f"planner.planning_model={model}", *more]
        t0 = time.perf_counter()
        s = run(C.compose(over), output_dir=str(Path(a.out) / a.profile / name.replace(":", "_").replace("=", "-")))
        rows[name] = {k: s.get(k) for k in ("completion", "completion_se", "spl", "spl_se", "spl_geo", "spl_geo_se",
                                            "actions", "actions_se", "errors")}
        rows[name]["seconds"] = round(time.perf_counter() - t0, 1)
        print(name, json.dumps(rows[name]), flush=True)
    out = Path(a.out) / a.profile / "summary.json"
    out.write_text(json.dumps({"profile": a.profile, "hand_made": a.hand_made, "tasks": a.tasks, "rows": rows,
                               "evidence": hand_made(a.profile) if a.hand_made else None}, indent=1))


if __name__ == "__main__":
    main()
