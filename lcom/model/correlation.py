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

**Correlated observations** (COS-POMDP's observation model, docs/design.md §10 "A correlated object's
detections"). While searching for T the robot also asks the same detector, on the same frame, for a
correlated object C (bigger, or a category that stands near T). Its detection (z_C, c_C) has, through
the run's observation model (the LCOM of §4 or the evidence model of §4b), the likelihood
ℓ(y) = Pr(z_C, c_C | x_C = y) over C's cells y, and ℓ_∅ where no C is in the room (the value of a cell
that no view holds). The table learns, per pair (T, C), the presence p = P(a C in T's room | T) and the
distribution h(d) of the Chebyshev distance d from T to the nearest C (bins 0..D, the last "≥ D"),
Laplace-smoothed. C's cell given T's spreads h(d) evenly over the candidate cells of each ring
(R_d(x) = the candidate cells at distance d from x; rings outside the map drop out and the rest are
renormalised):

    Pr(x_C = y | x_T = x) = p · h(d(x, y)) / (|R_d(x)| · Σ_{d': |R_d'(x)| > 0} h(d'))   for candidate y
    Pr(x_C = ∅ | x_T = x) = 1 − p

and the update of T's belief is COS-POMDP's Pr(z_C | x_T) = Σ_{x_C} Pr(z_C | x_C) Pr(x_C | x_T):

    L(x) = p · Σ_d h(d) · (Σ_{y ∈ R_d(x)} ℓ(y)) / |R_d(x)| / Σ_{d'} h(d')  +  (1 − p) · ℓ_∅
    b'(x) ∝ L(x) · b(x)

Each ring sum is a difference of two box sums of ℓ·1_C, read off one integral image
(:func:`correlated_likelihood`): O(D · cells), no per-cell loop.

C is static, so its looks are not independent given x_T: multiplying b by every look's L(x) counts the
same C again and again (COS-POMDP's per-step approximation). Given x_T the looks at C and at T are
independent, so the exact posterior after looks 1..t is

    b_t(x) ∝ b₀(x) · Π_s p(z_T,s | x) · M_t(x),    M_t(x) = Σ_{x_C} Pr(x_C | x_T = x) · Π_{s ≤ t} ℓ_s(x_C)

— the same sum with the product Λ_t = Π_s ℓ_s (and Λ_∅ = Π_s ℓ_∅,s) in place of one ℓ.
:class:`CorrelatedEvidence` keeps Λ and multiplies b by M_t / M_{t−1} at each look (M_1 = L: the first
look is COS-POMDP's update exactly).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: the table's file format (a JSON object); a file of another format is refused
FORMAT = "lcom-cooccurrence"
VERSION = 2
#: the farthest distance bin of the object pairs (cells, Chebyshev); the last bin holds every d ≥ it
MAX_DISTANCE = 15


class CooccurrenceError(ValueError):
    """A co-occurrence table that is malformed or names an unknown category; the message says which."""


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
    #: ``pair_distance[t][c][d]``: of the ``targets[t]`` objects of category t, how many had the nearest
    #: object of category c in their room at Chebyshev distance d (the last bin: d ≥ max_distance);
    #: pairs that never shared a room are absent
    max_distance: int = MAX_DISTANCE
    pair_distance: dict[str, dict[str, list[int]]] = field(default_factory=dict)
    #: mean footprint radius (metres) of each category's training objects: which of two is bigger
    object_radius: dict[str, float] = field(default_factory=dict)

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

    def add_pairs(self, objects: list[tuple[str, int, int, int]]) -> None:
        """Count one scene's object pairs: (category, x, y, room) per object; for each object and each other
        category in its room, the Chebyshev distance to the nearest object of that category."""
        if not objects:
            return
        cats = np.array([o[0] for o in objects])
        xy = np.array([(o[1], o[2]) for o in objects], dtype=int)
        room = np.array([o[3] for o in objects])
        d = np.abs(xy[:, None, :] - xy[None, :, :]).max(axis=2)  # objects × objects: a scene holds a few
        for i, t in enumerate(cats):
            row = self.pair_distance.setdefault(str(t), {})
            others = (room == room[i]) & (cats != t)
            for c in sorted(set(cats[others].tolist())):
                k = min(int(d[i, others & (cats == c)].min()), self.max_distance)
                bins = row.setdefault(c, [0] * (self.max_distance + 1))
                bins[k] += 1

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

    def kernel(self, target: str, correlated: str) -> CorrelationKernel | None:
        """(p, h) of the pair (module docstring), Laplace-smoothed; None where the two never shared a room."""
        n = self.targets.get(target, 0)
        counts = self.pair_distance.get(target, {}).get(correlated)
        if n == 0 or counts is None:
            return None
        h = np.asarray(counts, dtype=float)
        present = float(h.sum())
        return CorrelationKernel((present + 1.0) / (n + 2.0), (h + 1.0) / (present + h.size))

    def near_rate(self, target: str, correlated: str, within: int = 2) -> float:
        """P(the nearest C is within ``within`` cells of T | T), absence counted as not near (0: never together)."""
        n = self.targets.get(target, 0)
        counts = self.pair_distance.get(target, {}).get(correlated)
        return 0.0 if not n or counts is None else sum(counts[: within + 1]) / n

    def choose_correlated(self, target: str, within: int = 2) -> str | None:
        """``correlated=auto``: of the categories bigger than T (larger mean footprint), the one whose nearest
        object stands within ``within`` cells of T most often (:meth:`near_rate`); ties by name; None if none."""
        size = self.object_radius.get(target)
        scores = {c: self.near_rate(target, c, within) for c in self.pair_distance.get(target, {})
                  if size is None or self.object_radius.get(c, 0.0) > size}
        best = sorted(scores.items(), key=lambda kv: (-kv[1], kv[0]))
        return best[0][0] if best and best[0][1] > 0 else None

    # ------------------------------------------------------------- files
    def to_dict(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "radius": self.radius, "landmarks": self.landmarks,
                "targets": self.targets, "target_near": self.target_near, "cells": self.cells,
                "cell_near": self.cell_near, "source": self.source, "max_distance": self.max_distance,
                "pair_distance": self.pair_distance, "object_radius": self.object_radius}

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
                   cell_near=dict(d["cell_near"]), source=str(d.get("source", "")),
                   max_distance=int(d["max_distance"]),
                   pair_distance={t: {c: [int(k) for k in v] for c, v in r.items()} for t, r in d["pair_distance"].items()},
                   object_radius={c: float(v) for c, v in d["object_radius"].items()})


@dataclass(frozen=True)
class CorrelationKernel:
    """Pr(x_C | x_T) of one pair (module docstring): ``present`` = p, ``rings[d]`` = h(d), summing to one."""

    present: float
    rings: np.ndarray


@dataclass(frozen=True)
class CorrelatedObject:
    """What a search looks for beside its target: C's category, the expression the detector is asked, the
    kernel, and C's true cell (the nearest C to the target, None if its room has none) for simulated sensors."""

    category: str
    expression: str
    kernel: CorrelationKernel
    cell: tuple[int, int] | None = None


def _box_sums(a: np.ndarray, radius: int) -> np.ndarray:
    """Σ of ``a`` (H×W) over the (2r+1)² square around every cell, clipped to the map (an integral image)."""
    h, w = a.shape
    ii = np.zeros((h + 1, w + 1))
    ii[1:, 1:] = a.cumsum(axis=0).cumsum(axis=1)
    ys, xs = np.arange(h), np.arange(w)
    y0, y1 = np.clip(ys - radius, 0, h), np.clip(ys + radius + 1, 0, h)
    x0, x1 = np.clip(xs - radius, 0, w), np.clip(xs + radius + 1, 0, w)
    return (ii[y1][:, x1] - ii[y0][:, x1] - ii[y1][:, x0] + ii[y0][:, x0])


def ring_sums(a: np.ndarray, n_rings: int) -> np.ndarray:
    """``out[d]`` = Σ of ``a`` (H×W) over the cells at Chebyshev distance d of each cell, d = 0 .. n_rings − 1,
    the last ring holding every distance ≥ n_rings − 1 (n_rings × H × W)."""
    out = np.empty((n_rings,) + a.shape)
    inner = np.zeros(a.shape)
    for d in range(n_rings - 1):  # one box sum per ring (D of them), each over every cell at once
        box = _box_sums(a, d)
        out[d] = box - inner
        inner = box
    out[-1] = a.sum() - inner
    return out


def correlated_likelihood(ell: np.ndarray, ell_absent: float, kernel: CorrelationKernel,
                          candidates: np.ndarray, width: int, height: int) -> np.ndarray:
    """L(x) over T's cells (flat) from C's detection likelihood ``ell`` over C's cells (the module docstring).

    ``ell``: Pr(z_C, c_C | x_C = y) for every cell y (flat, the observation model's array); ``ell_absent``:
    its value with no C in the room; ``candidates``: the cells an object can stand on.
    """
    cand = np.asarray(candidates, dtype=float).reshape(height, width)
    lc = np.asarray(ell, dtype=float).reshape(height, width) * cand
    n = kernel.rings.size
    count = ring_sums(cand, n)  # |R_d(x)|
    mass = ring_sums(lc, n)  # Σ_{y ∈ R_d(x)} ℓ(y)
    has = count > 0.5
    h = kernel.rings[:, None, None]
    mean = np.where(has, mass / np.where(has, count, 1.0), 0.0)
    z = (h * has).sum(axis=0)
    inside = (h * mean).sum(axis=0) / np.where(z > 0, z, 1.0)
    out = kernel.present * inside + (1.0 - kernel.present) * float(ell_absent)
    return out.reshape(-1)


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


class CorrelatedEvidence:
    """Every look at C so far, as the factor M_t(x) on T's belief (the module docstring's exact update).

    ``update(ell, ell_absent)`` takes one look's likelihood over C's cells and returns M_t / M_{t−1} over
    T's cells, the factor to multiply T's belief by (M_0 = 1). Λ is rescaled to a maximum of one after
    each look (a constant factor on M, which the belief's renormalisation removes).
    """

    def __init__(self, kernel: CorrelationKernel, candidates: np.ndarray, width: int, height: int):
        self.kernel, self.candidates, self.width, self.height = kernel, np.asarray(candidates, bool), width, height
        self.acc: np.ndarray | None = None
        self.acc_absent = 1.0
        self.m: np.ndarray | None = None
        self.looks = 0

    def update(self, ell: np.ndarray, ell_absent: float) -> np.ndarray:
        ell = np.asarray(ell, dtype=float)
        acc = ell.copy() if self.acc is None else self.acc * ell
        absent = self.acc_absent * float(ell_absent)
        scale = max(float(acc[self.candidates].max(initial=0.0)), absent)
        if not scale > 0:
            raise CooccurrenceError("the correlated object's looks have zero probability wherever it could be")
        self.acc, self.acc_absent = acc / scale, absent / scale
        m = correlated_likelihood(self.acc, self.acc_absent, self.kernel, self.candidates, self.width, self.height)
        prev, self.m = self.m, m
        self.looks += 1
        if prev is None:
            return m
        return np.where(prev > 0, m / np.where(prev > 0, prev, 1.0), 0.0)
