"""The factored belief of a search for N targets (docs/design.md §9).

The targets are independent and static (MOS's OO-POMDP), so the joint belief
over (o_1, …, o_N) is the product of one exact :class:`lcom.model.belief.Belief`
per target::

    b(o_1, …, o_N) = Π_i b_i(o_i)

One Look gives N observations (z_i, c_i), one detection per expression on
the same frame; observation i depends on o_i only, so Bayes' rule on the
product is the product of the per-target updates::

    b_i'(o) ∝ p(z_i | o, r, c_i) · b_i(o)        (the same LCOM or evidence model for every i)

and each update costs what one target's does (linear in N, not |cells|^N).
A wrong Find(X, Y) declared for target i zeroes b_i(X, Y). A right one ends
target i's search; the tasks place the targets in distinct cells, so the
cell is then zeroed in the beliefs of the other unfound targets too.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from lcom.model.belief import Belief, BeliefError

Cell = tuple[int, int]


class FactoredBelief:
    """b_1, …, b_N over one map, with which targets are found (see the module docstring)."""

    def __init__(self, beliefs: Sequence[Belief]):
        if not beliefs:
            raise BeliefError("a factored belief needs at least one target's belief")
        self.beliefs = list(beliefs)
        self.grid = self.beliefs[0].grid
        self.found = [False] * len(self.beliefs)
        self._found_cells: list = []
        self.looked: dict = {}  # Pose → looks taken from it (one Look serves every target)

    def __len__(self) -> int:
        return len(self.beliefs)

    # ------------------------------------------------------------- updates
    def update(self, i: int, likelihood: np.ndarray) -> None:
        """Target i's observation: b_i' ∝ p(z_i | o) · b_i."""
        self.beliefs[i].update(likelihood)

    def zero(self, i: int, cell: Cell) -> None:
        """A wrong Find at ``cell`` declared for target i."""
        self.beliefs[i].zero(cell)

    def mark_found(self, i: int, cell: Cell) -> None:
        """Target i was found at ``cell``: no other target is there (distinct cells)."""
        self.found[i] = True
        self._found_cells.append(cell)
        for j in self.unfound():
            try:
                self.beliefs[j].zero(cell)
            except BeliefError:
                # b_j held all its mass where target i is: its evidence is contradicted, start it afresh
                # (uniform over the cells no found target holds)
                prior = self.grid.candidate_mask.astype(np.float64)
                prior[[self.grid.flat(*c) for c in self._found_cells]] = 0.0
                looked = self.beliefs[j].looked
                self.beliefs[j] = Belief(self.grid, prior)
                self.beliefs[j].looked = looked

    # ------------------------------------------------------------- queries
    def unfound(self) -> list[int]:
        return [i for i, f in enumerate(self.found) if not f]

    @property
    def done(self) -> bool:
        return all(self.found)

    def mass(self) -> np.ndarray:
        """Σ_{i unfound} b_i(o): the expected number of unfound targets in each cell."""
        idx = self.unfound()
        if not idx:
            return np.zeros(self.beliefs[0].probs.size)
        return np.sum([self.beliefs[i].probs for i in idx], axis=0)

    @property
    def probs(self) -> np.ndarray:
        """The mean of the unfound targets' beliefs (a distribution over cells, for views and traces)."""
        m = self.mass()
        k = len(self.unfound())
        v = m / k if k else m
        v.setflags(write=False)
        return v

    def owner(self, cell: Cell) -> int:
        """The unfound target the belief says is most likely at ``cell`` (lowest index on ties): Find's target."""
        idx = self.unfound()
        if not idx:
            raise BeliefError("every target is found; nothing is left to declare")
        flat = self.grid.flat(*cell)
        return max(idx, key=lambda i: (self.beliefs[i].probs[flat], -i))

    def best(self) -> tuple[int, Cell, float]:
        """(target, cell, probability) of the largest b_i(o) over the unfound targets (lowest index on ties)."""
        best = None
        for i in self.unfound():
            p = self.beliefs[i].probs
            k = int(np.argmax(p))
            if best is None or p[k] > best[2]:
                best = (i, self.grid.unflat(k), float(p[k]))
        if best is None:
            raise BeliefError("every target is found; nothing is left to declare")
        return best

    def entropy(self) -> float:
        """Σ_{i unfound} H(b_i) in nats: the joint entropy of the independent unfound targets."""
        return float(sum(self.beliefs[i].entropy() for i in self.unfound()))

    def copy(self) -> FactoredBelief:
        f = FactoredBelief([b.copy() for b in self.beliefs])
        f.found, f.looked, f._found_cells = list(self.found), dict(self.looked), list(self._found_cells)
        return f
