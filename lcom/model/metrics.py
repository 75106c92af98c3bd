"""Metrics of paper §V (docs/design.md §7).

* completion rate: mean of S_i;
* SPL = (1/N) Σ S_i · l_i / max(p_i, l_i), p_i the actions taken and l_i the
  actions the same planner took with a perfect sensor on the same task and
  seed (the paper's definition: ``spl``), or the geometric lower bound
  (fewest Moves to a pose that sees the target + Look + Find: ``spl_geo``);
* mean actions and mean seconds per search;
* with several targets per task (docs/design.md §9): completion is every
  target found, ``targets_found`` the fraction of each task's targets found
  (per-target completion), and SPL's l_i the perfect-sensor run of the same
  multi-target task.

Each is reported as mean ± standard error: across repeats when there are
several (each repeat's mean is one sample), else across episodes.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import Iterable, Mapping, Sequence


def spl_terms(success: Sequence[bool], taken: Sequence[float], shortest: Sequence[float]) -> list[float]:
    """Per-episode S_i · l_i / max(p_i, l_i); an episode with unknown l_i (≤ 0 or NaN) scores 0 if failed.

    A successful episode whose reference is unknown cannot be scored: that is an error.
    """
    out = []
    for s, p, lb in zip(success, taken, shortest, strict=True):
        if not s:
            out.append(0.0)
            continue
        if lb is None or not lb > 0:
            raise ValueError(f"SPL needs a positive shortest-path length for each success, got {lb}")
        out.append(float(lb) / max(float(p), float(lb)))
    return out


def target_completion(record: Mapping) -> float:
    """The fraction of an episode's targets found: its ``found`` list, or 1/0 from ``success`` (one target)."""
    found = record.get("found")
    if found:
        return sum(bool(f) for f in found) / len(found)
    return float(bool(record["success"]))


def mean_se(values: Sequence[float]) -> tuple[float, float]:
    """Mean and standard error (sample std / √n; 0 for n = 1)."""
    n = len(values)
    if n == 0:
        return (math.nan, math.nan)
    m = sum(values) / n
    if n == 1:
        return (m, 0.0)
    var = sum((v - m) ** 2 for v in values) / (n - 1)
    return (m, math.sqrt(var / n))


def summarise(records: Iterable[Mapping], reference: Mapping[tuple, Mapping] | None = None) -> dict:
    """Aggregate episode records (dicts with success, actions, seconds, repeat, task_id, lower_bound).

    ``reference`` maps (task_id, repeat) → the perfect-sensor record of the same planner.
    """
    records = [r for r in records]
    by_repeat: dict[int, list[Mapping]] = defaultdict(list)
    for r in records:
        by_repeat[int(r.get("repeat", 0))].append(r)

    multi = any(int(r.get("targets", 1)) > 1 for r in records)

    def per_episode(rs: list[Mapping]) -> dict[str, list[float]]:
        out: dict[str, list[float]] = {"completion": [], "actions": [], "seconds": [], "spl_geo": [], "spl": [],
                                       "targets_found": []}
        for r in rs:
            s = bool(r["success"])
            out["completion"].append(float(s))
            out["targets_found"].append(target_completion(r))
            # an episode that crashed counts as a failure, but has no meaningful length
            out["actions"].append(math.nan if r.get("error") else float(r["actions"]))
            out["seconds"].append(math.nan if r.get("error") else float(r["seconds"]))
            out["spl_geo"].append(spl_terms([s], [r["actions"]], [r.get("lower_bound", -1)])[0])
            if reference is not None:
                ref = reference.get((r["task_id"], int(r.get("repeat", 0))))
                lb = ref["actions"] if ref is not None and ref.get("success") else None
                out["spl"].append(spl_terms([s], [r["actions"]], [lb])[0] if lb else math.nan)
        return out

    keys = ["completion", "spl", "spl_geo", "actions", "seconds"] + (["targets_found"] if multi else [])
    summary: dict = {"episodes": len(records), "repeats": len(by_repeat), "errors": sum(1 for r in records if r.get("error"))}
    if len(by_repeat) > 1:
        per_rep = {k: [] for k in keys}
        for rs in by_repeat.values():
            pe = per_episode(rs)
            for k in keys:
                vals = [v for v in pe[k] if not math.isnan(v)]
                if vals:
                    per_rep[k].append(sum(vals) / len(vals))
        for k in keys:
            summary[k], summary[k + "_se"] = mean_se(per_rep[k])
    else:
        pe = per_episode(records)
        for k in keys:
            summary[k], summary[k + "_se"] = mean_se([v for v in pe[k] if not math.isnan(v)])
    return summary


def format_table(rows: Sequence[Mapping]) -> str:
    """A plain-text results table (one row per configuration), columns aligned to their widest cell."""
    cols = ["config", "episodes", "completion", "spl", "spl_geo", "actions", "seconds"]
    if any("targets_found" in row for row in rows):  # several targets: per-target completion beside completion
        cols.insert(3, "targets_found")
    table = [cols]
    for row in rows:
        cells = []
        for c in cols:
            v = row.get(c, "")
            if c in ("completion", "targets_found", "spl", "spl_geo", "actions", "seconds") and isinstance(v, float):
                se = row.get(c + "_se", 0.0)
                cells.append(f"{v:.3f}±{se:.3f}" if not math.isnan(v) else "n/a")
            else:
                cells.append(str(v))
        table.append(cells)
    widths = [max(len(r[i]) for r in table) for i in range(len(cols))]
    return "\n".join("  ".join(x.ljust(w) if i == 0 else x.rjust(w) for i, (x, w) in enumerate(zip(r, widths))).rstrip()
                     for r in table)
