"""``python -m lcom.report DIR [DIR ...] [--baseline DIR]``: one table over runs, with paired differences.

Each DIR is a run directory (one ``episodes.jsonl``) or a folder holding
several (a Hydra multirun: every ``episodes.jsonl`` below it is one run).
For every run: completion, SPL, SPL_geo, actions and seconds, mean ± SE
(:func:`lcom.model.metrics.summarise`), and beside them the detector's measured
statistics the run searched with (TPR / TNR / σ: the static values of its
calibration, from the run's ``run_config.json``). ``--markdown``, ``--csv``
and ``--plot`` write the table and bar charts to files. Against a baseline run, the **paired**
differences: for each (task, repeat) that both runs finished, the
difference of the episode's success, SPL terms and actions, then the mean
and standard error of those differences — the comparison that resolves a
gain of a few points, where two independent means' error bars overlap.

The baseline is ``--baseline DIR``, or by default, for each run, the run
with the same detector and planner whose noise is ``static``. ``--paper`` adds a column with the seed
paper's own completion / SPL (AI2-THOR) beside the runs whose detector family and g_L it reported
(``lcom/data/paper_results.yaml``).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from lcom.model.metrics import mean_se, spl_terms, summarise
from lcom.run.config import detector_calibration
from lcom.run.rundir import CORRUPT, read_episodes

KEYS = ("completion", "spl", "spl_geo", "actions")
PAPER_RESULTS = Path(__file__).resolve().parents[1] / "data" / "paper_results.yaml"
COLUMNS = KEYS + ("seconds",)


class ReportError(ValueError):
    """Nothing to report (no episodes), or an unreadable run."""


def load_run(path: Path) -> dict:
    """A run's main and perfect-sensor records by (task_id, repeat), and its meta (detector, planner, noise)."""
    main, ref = {}, {}
    bad: list[int] = []
    try:
        episodes = read_episodes(path, bad)
    except OSError as e:
        raise ReportError(f"cannot read {path} ({e.strerror or e})") from None
    if bad:  # said, not skipped silently: the table leaves those episodes out
        where = ", ".join(map(str, bad[:5])) + (" ..." if len(bad) > 5 else "")
        one = len(bad) == 1
        print(f"warning: {path}: {len(bad)} unreadable line{'' if one else 's'} (line {where}) left out; a rerun of "
              f"`python -m lcom` in that directory moves {'it' if one else 'them'} to {CORRUPT} and reruns "
              f"{'its episode' if one else 'their episodes'}", file=sys.stderr)
    for (role, task_id, repeat), r in episodes.items():
        (main if role == "main" else ref)[(task_id, int(repeat))] = r
    if not main:
        raise ReportError(f"{path} holds no finished episode")
    first = next(iter(main.values()))
    meta = {k: first.get(k, "?") for k in ("env", "detector", "planner", "noise")}
    meta["targets"] = int(first.get("targets", 1))
    if meta["targets"] > 1:  # several targets: joint or sequential (the run's config says which)
        try:
            meta["multi"] = json.loads((path.parent / "run_config.json").read_text()).get("multi", "joint")
        except (OSError, ValueError):
            meta["multi"] = "?"
    return {"path": path, "main": main, "ref": ref, "meta": meta, "detector_stats": detector_stats(path)}


def detector_stats(episodes_path: Path) -> dict | None:
    """The static (TPR, TNR, σ) the run's detector was calibrated with, from its ``run_config.json``."""
    import json

    cfg_path = Path(episodes_path).parent / "run_config.json"
    try:
        det = json.loads(cfg_path.read_text(encoding="utf-8"))["detector"]
    except (OSError, ValueError, KeyError, TypeError):
        return None
    cal = det.get("calibration") or {}
    if det.get("profile"):  # a simulated sensor imitating a detector uses that detector's calibration

        try:
            cal = detector_calibration(det["profile"])
        except Exception:
            return None
    st = cal.get("static") or {}
    return {k: float(st[k]) for k in ("tpr", "tnr", "sigma") if k in st} or None


def _job_order(path: Path):
    """Sort key of a run's episodes.jsonl: a multirun's numbered job folders in numeric order (2 before 10)."""
    return [(0, int(part), "") if part.isdigit() else (1, 0, part) for part in path.parts]


def find_runs(dirs: list[str]) -> list[dict]:
    runs = []
    for d in dirs:
        p = Path(d)
        if not p.exists():
            raise ReportError(f"{d} does not exist; pass a run directory of `python -m lcom` (or a multirun folder)")
        files = [p] if p.is_file() else sorted(p.rglob("episodes.jsonl"), key=_job_order)
        if not files:
            raise ReportError(f"no episodes.jsonl in {d}; pass a run directory of `python -m lcom` (or a multirun folder)")
        runs += [load_run(f) for f in files]
    return runs


def episode_terms(run: dict, key) -> dict:
    """One episode's success, SPL terms and actions."""
    r = run["main"][key]
    s = bool(r["success"])
    ref = run["ref"].get(key)
    lb = ref["actions"] if ref is not None and ref.get("success") else None
    return {
        "completion": float(s),
        "spl": spl_terms([s], [r["actions"]], [lb])[0] if lb else math.nan,
        "spl_geo": spl_terms([s], [r["actions"]], [r.get("lower_bound", -1)])[0],
        "actions": float(r["actions"]),
    }


def paired(run: dict, base: dict) -> dict:
    """Mean ± SE of run − base over the (task, repeat) pairs both finished."""
    keys = sorted(set(run["main"]) & set(base["main"]))
    out = {"pairs": len(keys)}
    for k in KEYS:
        d = []
        for key in keys:
            a, b = episode_terms(run, key)[k], episode_terms(base, key)[k]
            if not (math.isnan(a) or math.isnan(b)):
                d.append(a - b)
        out[k], out[k + "_se"] = mean_se(d)
    return out


def label(run: dict) -> str:
    m = run["meta"]
    several = f"/{m['targets']} targets {m['multi']}" if m.get("targets", 1) > 1 else ""
    return f"{m['detector']}/{m['planner']}/{m['noise']}{several}"


HEADER = ["run", "episodes", "completion", "SPL", "SPL_geo", "actions", "seconds", "detector TPR/TNR/σ", "vs",
          "Δ completion", "Δ SPL", "Δ SPL_geo", "Δ actions"]


def _baseline_of(run: dict, runs: list[dict], baseline: dict | None) -> dict | None:
    if baseline is not None:
        return baseline if baseline is not run else None
    cands = [b for b in runs if b is not run and b["meta"]["noise"] == "static"
             and all(b["meta"][k] == run["meta"][k] for k in ("env", "detector", "planner"))]
    return cands[0] if cands else None


def rows(runs: list[dict], baseline: dict | None = None) -> list[dict]:
    """Per run: its label, means ± SE, detector statistics, and paired differences against its baseline."""
    out = []
    for run in runs:
        s = summarise(run["main"].values(), run["ref"] or None)
        row = {"run": f"{label(run)} ({run['path'].parent.name})", "episodes": s["episodes"]}
        for k in COLUMNS:
            row[k], row[k + "_se"] = s[k], s[k + "_se"]
        row["detector_stats"] = run.get("detector_stats")
        base = _baseline_of(run, runs, baseline)
        row["vs"] = None
        if base is not None:
            d = paired(run, base)
            row["vs"] = f"{label(base)} ({d['pairs']} pairs)"
            for k in KEYS:
                row["d_" + k], row["d_" + k + "_se"] = d[k], d[k + "_se"]
        out.append(row)
    return out


def _pm(m, s) -> str:
    return "–" if m is None or (isinstance(m, float) and math.isnan(m)) else f"{m:.3f} ± {s:.3f}"


def _stats(st: dict | None) -> str:
    return "–" if not st else "/".join(f"{st[k]:.3f}" if k in st else "?" for k in ("tpr", "tnr", "sigma"))


def paper_results() -> dict:
    """{detector family: {noise: {completion, spl}}}: the seed paper's Table 1 (``lcom/data/paper_results.yaml``)."""
    import yaml

    return yaml.safe_load(PAPER_RESULTS.read_text(encoding="utf-8"))


def paper_cell(run: dict, paper: dict) -> str:
    """The paper's completion / SPL for ``run``'s detector family and g_L, or – where the paper has none."""
    m = run["meta"]
    family = next((f for f in paper if str(m["detector"]) == f or str(m["detector"]).startswith(f + "_")), None)
    got = paper.get(family, {}).get(str(m["noise"])) if family else None
    return f"{got['completion']:.3f} / {got['spl']:.3f}" if got else "–"


def report(runs: list[dict], baseline: dict | None = None, paper: bool = False) -> str:
    """The Markdown table: each run's means, the detector's statistics, and its paired differences (and with
    ``paper``, the seed paper's completion / SPL for the same detector family and g_L)."""
    header = HEADER + (["paper (AI2-THOR) completion / SPL"] if paper else [])
    table = paper_results() if paper else {}
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for run, r in zip(runs, rows(runs, baseline)):
        cells = [r["run"], str(r["episodes"])] + [_pm(r[k], r[k + "_se"]) for k in COLUMNS] + [_stats(r["detector_stats"])]
        if r["vs"]:
            cells += [r["vs"]] + [_pm(r["d_" + k], r["d_" + k + "_se"]) for k in KEYS]
        else:
            cells += ["–"] * 5
        if paper:
            cells.append(paper_cell(run, table))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_csv(runs: list[dict], path: str, baseline: dict | None = None) -> None:
    """The table as CSV: one row per run, means and SEs in their own columns."""
    import csv

    fields = ["run", "episodes"] + [x for k in COLUMNS for x in (k, k + "_se")] + ["detector_tpr", "detector_tnr",
                                                                                    "detector_sigma", "vs"]
    fields += [x for k in KEYS for x in ("d_" + k, "d_" + k + "_se")]
    with open(path, "w", newline="", encoding="utf-8") as f:
        w = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        w.writeheader()
        for r in rows(runs, baseline):
            st = r.pop("detector_stats") or {}
            w.writerow({**r, **{"detector_" + k: st.get(k, "") for k in ("tpr", "tnr", "sigma")}})


def plot(runs: list[dict], path: str) -> None:
    """Bar charts of completion and SPL (mean ± SE) per run, like the paper's figures (matplotlib PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sums = [summarise(r["main"].values(), r["ref"] or None) for r in runs]
    names = [label(r) for r in runs]
    fig, axes = plt.subplots(1, 2, figsize=(max(6.0, 1.1 * len(runs) + 3), 3.8))
    for ax, key, title in ((axes[0], "completion", "task completion"), (axes[1], "spl", "SPL")):
        m = [s[key] for s in sums]
        e = [s[key + "_se"] for s in sums]
        ax.bar(range(len(runs)), m, yerr=e, capsize=4, color="tab:blue", alpha=0.8)
        ax.set_xticks(range(len(runs)), names, rotation=30, ha="right", fontsize=8)
        ax.set_title(title)
        ax.set_ylim(0, 1)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def check_writable(path: str, option: str) -> None:
    """Refuse an output file that cannot be written, before any run is read (``--plot /proc/x.png``).

    The folder must exist and take a new file: a trial file is made beside it and removed, which
    also catches the file systems that refuse even root.
    """
    import os
    import tempfile

    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if p.is_dir():
        raise ReportError(f"{option} {path} is a folder; give a file name")
    if not folder.is_dir():
        raise ReportError(f"{option} {path}: no folder {folder}; create it or give another path")
    try:
        fd, trial = tempfile.mkstemp(prefix=".lcom-report-", dir=folder)
        os.close(fd)
        os.unlink(trial)
    except OSError as e:
        raise ReportError(f"{option} {path}: cannot write in {folder} ({e.strerror or e}); give another path") from None


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m lcom.report", description=__doc__.split("\n\n")[0])
    p.add_argument("dirs", nargs="+", help="run directories or multirun folders")
    p.add_argument("--baseline", help="the run every other is paired against (default: the static-noise run "
                                      "with the same detector and planner)")
    p.add_argument("--markdown", help="also write the table to this file")
    p.add_argument("--csv", help="also write the table as CSV to this file")
    p.add_argument("--plot", help="write bar charts of completion and SPL (mean ± SE) to this PNG")
    p.add_argument("--paper", action="store_true", help="add the seed paper's completion / SPL (AI2-THOR) beside "
                                                        "the runs of the detector family and g_L it reported")
    a = p.parse_args(argv)
    outputs = [(opt, path) for opt, path in (("--markdown", a.markdown), ("--csv", a.csv), ("--plot", a.plot))
               if path]
    try:
        for opt, path in outputs:
            check_writable(path, opt)
        runs = find_runs(a.dirs)
        base = find_runs([a.baseline])[0] if a.baseline else None
        text = report(runs, base, a.paper)
        print(text, end="")
        for opt, path in outputs:
            try:
                if opt == "--markdown":
                    Path(path).write_text(text, encoding="utf-8")
                elif opt == "--csv":
                    write_csv(runs, path, base)
                else:
                    plot(runs, path)
            except OSError as e:  # the check above passed, the write did not (disk full, a race)
                raise ReportError(f"{opt} {path}: cannot write ({e.strerror or e})") from None
    except ReportError as e:
        print(f"error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
