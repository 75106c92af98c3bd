"""The agent's belief for pomdp_py: root states drawn from the core's exact histogram.

PO-UCT samples a root state per simulation via ``agent.belief.random()``.
pomdp_py's ``Histogram.random`` scans every state (O(n)); this wrapper takes
the core :class:`lcom.model.belief.Belief` once per plan, keeps the CDF of its
non-zero cells as a Python list, and draws by bisection: O(log n) per
simulation with no numpy call on the hot path. The robot pose is fully
observed, so every root state carries the current pose.
"""

from __future__ import annotations

import bisect
import random

import numpy as np
import pomdp_py

from .state import SearchState


class RootBelief(pomdp_py.GenerativeDistribution):
    def __init__(self, rng: random.Random):
        self.rng = rng
        self.pose = 0
        self._cells: list[int] = []
        self._cdf: list[float] = []
        self.root_probs = np.zeros(0)
        self._states: list = []

    def set(self, probs: np.ndarray, pose: int) -> None:
        """Take b(o) (flat probabilities) and the robot's pose index."""
        nz = np.flatnonzero(probs > 0)
        if nz.size == 0:
            raise ValueError("the belief has no mass on any cell; the planner has nothing to search for")
        self.root_probs = probs
        self._cells = nz.tolist()
        cdf = np.cumsum(probs[nz])
        cdf = cdf / cdf[-1]
        cdf[-1] = 1.0
        self.cdf_array, self.cells_array = cdf, nz.astype(np.int64)  # the same, for the compiled search
        self._cdf = cdf.tolist()
        self.pose = pose
        # One state object per root cell, so that the transition model's
        # memoised successors are shared by every simulation of this plan.
        self._states: list = [None] * len(self._cells)

    def random(self, **kwargs) -> SearchState:
        i = bisect.bisect_right(self._cdf, self.rng.random())
        states = self._states
        if i >= len(states):
            i = len(states) - 1
        s = states[i]
        if s is None:
            s = states[i] = SearchState(self.pose, self._cells[i])
        return s

    def mpe(self, **kwargs) -> SearchState:
        return SearchState(self.pose, int(np.argmax(self.root_probs)))

    def __getitem__(self, state) -> float:
        if state.pose != self.pose or state.found:
            return 0.0
        return float(self.root_probs[state.target])

    def get_histogram(self) -> dict:
        return {SearchState(self.pose, c): float(self.root_probs[c]) for c in self._cells}
