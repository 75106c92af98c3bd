"""Spatial-language hints as belief priors (the paper's future work).

A hint such as "it is in the kitchen" names a region H of the map. With
confidence κ that the hint is right, the initial belief over the candidate
cells C becomes

    b₀(o) = κ · 1[o ∈ H ∩ C] / |H ∩ C|  +  (1 − κ) · 1[o ∈ C] / |C|

so a wrong hint slows the search down but never rules the target out.
Environments supply hints through :meth:`lcom.plugin.interfaces.Environment.hints`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lcom.model.grid import GridMap


@dataclass(frozen=True)
class Hint:
    """A named region: ``cells`` are flat cell indices of the map."""

    text: str
    cells: tuple[int, ...]


def hint_prior(grid: GridMap, hints: list[Hint], confidence: float = 0.8) -> np.ndarray:
    """b₀ from the intersection of the hints' regions (uniform over C if they share no candidate)."""
    if not 0.0 <= confidence <= 1.0:
        raise ValueError(f"hint confidence must be a probability in [0, 1], got {confidence}")
    cand = grid.candidate_mask
    uniform = cand / cand.sum()
    if not hints:
        return uniform
    region = cand.copy()
    for h in hints:
        m = np.zeros(grid.n_cells, dtype=bool)
        m[np.asarray(h.cells, dtype=np.int64)] = True
        region &= m
    if not region.any():
        return uniform
    return confidence * region / region.sum() + (1.0 - confidence) * uniform
