"""Correlational priors: where a category tends to be, from what stands near it (docs/design.md §10).

Small objects are found faster by way of the big things they sit near: the soap by the sink, the
remote by the sofa (COS-POMDP, Zheng et al. 2022). lcom learns, from generated training scenes,
how often an object of category c lies near a landmark of kind f, and compares it with how often
any candidate cell does. For a cell o let n_f(o) ∈ {0, 1} say whether a landmark of kind f lies
within the radius of o. With

    p_cf = P(n_f(o_d) = 1 | c)        (the target's cell, over training objects of category c)
    q_f  = P(n_f(o) = 1)              (a candidate cell drawn uniformly, over training scenes)

both Laplace-smoothed counts, the landmarks are read as independent evidence about o_d (naive
Bayes), and the prior over the candidate cells C is

    w(o)  = Π_f  (p_cf / q_f)^{n_f(o)} · ((1 − p_cf) / (1 − q_f))^{1 − n_f(o)}
    b₀(o) = κ · w(o) 1[o ∈ C] / Σ_C w  +  (1 − κ) · 1[o ∈ C] / |C|

κ (the run's ``hint_confidence``) mixes in the uniform prior, so a room that breaks the
statistics slows the search down but never rules the target out. A category the table has not
seen gets the uniform prior. Pure numpy over cells; the environment supplies the masks n_f.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: the table's file format (a JSON object); a file of another format is refused
FORMAT = "lcom-cooccurrence"
VERSION = 1


class CooccurrenceError(ValueError):
    pass


@dataclass
class CooccurrenceTable:
    """Counts of "near a landmark of kind f" at training targets (per category) and at candidate cells.

    ``target_near[c][f]`` of ``targets[c]`` training objects of category c lay near kind f;
    ``cell_near[f]`` of ``cells`` candidate cells did. ``radius`` (cells, Chebyshev) is the
    meaning of "near" that the counts were made with; the masks given to :meth:`prior` must use it.
    """

    radius: int
    landmarks: list[str]
    targets: dict[str, int] = field(default_factory=dict)
    target_near: dict[str, dict[str, int]] = field(default_factory=dict)
    cells: int = 0
    cell_near: dict[str, int] = field(default_factory=dict)
    source: str = ""

    # ------------------------------------------------------------- fitting
    def add_scene(self, candidates: np.ndarray, near: dict[str, np.ndarray],
                  objects: list[tuple[str, int]]) -> None:
        """Count one training scene: its candidate mask, landmark masks and (category, flat cell) objects."""
        cand = np.asarray(candidates, dtype=bool)
        self.cells += int(cand.sum())
        for f in self.landmarks:
            m = near.get(f)
            self.cell_near[f] = self.cell_near.get(f, 0) + (int((m & cand).sum()) if m is not None else 0)
        for category, cell in objects:
            self.targets[category] = self.targets.get(category, 0) + 1
            row = self.target_near.setdefault(category, {})
            for f in self.landmarks:
                m = near.get(f)
                row[f] = row.get(f, 0) + (int(bool(m[cell])) if m is not None else 0)

    # ----------------------------------------------------------- the model
    def rates(self, category: str) -> tuple[np.ndarray, np.ndarray] | None:
        """(p_c·, q_·) over :attr:`landmarks`, Laplace-smoothed; None for a category never counted."""
        n = self.targets.get(category, 0)
        if n == 0 or self.cells == 0:
            return None
        row = self.target_near.get(category, {})
        p = np.array([(row.get(f, 0) + 1.0) / (n + 2.0) for f in self.landmarks])
        q = np.array([(self.cell_near.get(f, 0) + 1.0) / (self.cells + 2.0) for f in self.landmarks])
        return p, q

    def weights(self, category: str, near: dict[str, np.ndarray], n_cells: int) -> np.ndarray:
        """w(o) for every cell (the module docstring's product), ones for an unseen category."""
        r = self.rates(category)
        logw = np.zeros(n_cells)
        if r is None:
            return np.exp(logw)
        p, q = r
        for f, pf, qf in zip(self.landmarks, p, q):
            m = near.get(f)
            n = np.zeros(n_cells, dtype=bool) if m is None else np.asarray(m, dtype=bool)
            logw += np.where(n, np.log(pf / qf), np.log((1.0 - pf) / (1.0 - qf)))
        return np.exp(logw - logw.max())

    def prior(self, candidates: np.ndarray, near: dict[str, np.ndarray], category: str,
              confidence: float) -> np.ndarray:
        """b₀ over the cells: κ · w / Σ_C w + (1 − κ) · uniform over C (the module docstring)."""
        if not 0.0 <= confidence <= 1.0:
            raise CooccurrenceError(f"correlation confidence must be a probability in [0, 1], got {confidence}")
        cand = np.asarray(candidates, dtype=bool)
        if not cand.any():
            raise CooccurrenceError("no candidate cell for the target: the map has no free or furniture cell")
        uniform = cand / cand.sum()
        w = self.weights(category, near, cand.size) * cand
        return confidence * w / w.sum() + (1.0 - confidence) * uniform

    def lift(self, category: str) -> dict[str, float]:
        """p_cf / q_f per landmark kind: how much more often than chance the category sits near it."""
        r = self.rates(category)
        return {} if r is None else {f: float(pf / qf) for f, pf, qf in zip(self.landmarks, *r)}

    # ------------------------------------------------------------- files
    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "radius": self.radius, "landmarks": self.landmarks,
                "targets": self.targets, "target_near": self.target_near, "cells": self.cells,
                "cell_near": self.cell_near, "source": self.source}

    def save(self, path: str | Path) -> None:
        Path(path).write_text(json.dumps(self.to_dict(), indent=1, sort_keys=True) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> CooccurrenceTable:
        try:
            d = json.loads(Path(path).read_text())
        except (OSError, json.JSONDecodeError) as e:
            raise CooccurrenceError(f"cannot read the co-occurrence table {path}: {e}") from None
        if not isinstance(d, dict) or d.get("format") != FORMAT:
            raise CooccurrenceError(f"{path} is not an {FORMAT} file (format {d.get('format') if isinstance(d, dict) else None!r})")
        if d.get("version") != VERSION:
            raise CooccurrenceError(f"{path}: version {d.get('version')!r}, this lcom reads version {VERSION}")
        return cls(radius=int(d["radius"]), landmarks=list(d["landmarks"]), targets=dict(d["targets"]),
                   target_near={c: dict(r) for c, r in d["target_near"].items()}, cells=int(d["cells"]),
                   cell_near=dict(d["cell_near"]), source=str(d.get("source", "")))


def near_mask(width: int, height: int, footprints: list[list[tuple[int, int]]], radius: int) -> np.ndarray:
    """Flat bool mask of the cells within Chebyshev ``radius`` of any of the footprints' cells.

    Dilation by a (2r+1)² square, done as a running max along each axis (no per-cell loop).
    """
    grid = np.zeros((height, width), dtype=bool)
    for cells in footprints:
        for x, y in cells:
            grid[y, x] = True
    for axis in (0, 1):
        out = grid.copy()
        for d in range(1, radius + 1):
            shifted = np.roll(grid, d, axis=axis)
            back = np.roll(grid, -d, axis=axis)
            if axis == 0:
                shifted[:d, :] = False
                back[-d:, :] = False
            else:
                shifted[:, :d] = False
                back[:, -d:] = False
            out |= shifted | back
        grid = out
    return grid.reshape(-1)
