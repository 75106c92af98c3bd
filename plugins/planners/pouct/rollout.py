"""The rollout policy of the PO-UCT tree: head for the most probable view, look, Find a detection.

:class:`HeuristicRollout` is the part of :class:`.policy.SearchPolicyModel`
that simulates past the tree (``leaf: rollout``) and answers pomdp_py's
``sample`` / ``rollout``: with probability ε a random Move or Look, else a
step along the precomputed direction field towards the views that hold the
most belief mass, a Look there, and a Find at a simulated detection.
"""

from __future__ import annotations

from collections import deque

import numpy as np


class HeuristicRollout:
    """Mixin of :class:`.policy.SearchPolicyModel`: the rollout policy (it sets the tables these read)."""

    def _rollout_rates(self, nv: int) -> tuple:  # nv = 0 (an empty view) only ever sees a NULL
        """(null | o ∈ V, null | o ∉ V, TP rate, flat in-view detection term, detection | o ∉ V) of a
        rollout look over a view of ``nv`` cells: the static planning model's."""
        t = self.t
        d, tpr, tnr = t.delta, t.tpr, t.tnr
        return ((1.0 - tpr) * (1.0 - d), tnr * (1.0 - d), tpr, (1.0 - tpr) * d / max(nv, 1), ((1.0 - tnr) + tnr * d) / max(nv, 1))

    def _direction_field(self, probs: np.ndarray) -> None:
        t = self.t
        mass = self.value_arrays[0].copy()  # b(V(q)) of every pose, from _value_tables
        if self.spent_views:  # the rollout heads for unspent views only
            mass[np.fromiter(self.spent_views, np.int64)] = 0.0
        best = float(mass.max())
        goals = np.flatnonzero(mass >= self.view_fraction * best) if best > 0 else np.zeros(0, np.int64)
        dist = [-1] * t.n_poses
        toward = [-1] * t.n_poses
        q = deque(goals.tolist())
        for g in q:
            dist[g] = 0
        preds = t.predecessors
        while q:
            p = q.popleft()
            dp = dist[p] + 1
            for src, d in preds[p]:
                if dist[src] < 0:
                    dist[src] = dp
                    toward[src] = d
                    q.append(src)
        self._dist, self._toward = dist, toward

    # ------------------------------------------------------------ pomdp_py API
    def sample(self, state, **kwargs):
        return self.rng.choice(self._base)

    def rollout(self, state, history=None):
        if self.rollout_kind == "random":
            return self.rng.choice(self.get_all_actions(state, history))
        last_z = history[-1][1].z if history else -2
        return self.rollout_action(state, last_z)

    def is_spent(self, p: int, looked=()) -> bool:
        """Whether a Look from pose ``p`` repeats an earlier one (never with a simulated sensor)."""
        return self.track_looks and (p in self.spent_views or p in looked)

    def rollout_action(self, state, last_z: int):
        """The heuristic rollout's action from ``state`` given the last observation's z."""
        spent = self.track_looks and self.is_spent(state.pose, state.looked)
        if last_z >= 0:
            _, cell = self.detection_update(None, state.pose, last_z)
            if cell >= 0 or not spent:
                return self.actions.find(cell) if cell >= 0 else self.actions.look
        return self.rollout_step(state.pose, last_z, spent)

    def rollout_step(self, p: int, last_z: int, spent: bool = False):
        """The heuristic rollout's move-or-look at pose ``p`` (detections: see :meth:`detection_update`).

        ``spent``: a Look from ``p`` would repeat an earlier one; Move instead.
        """
        if self.rng.random() < self.epsilon:
            return self._explore[int(self.rng.random() * 5)]
        d = self._dist[p]
        if d == 0:
            if spent:
                return self._explore[int(self.rng.random() * 4)]
            return self.actions.look
        if d < 0:
            return self._explore[int(self.rng.random() * 4)]
        return self.actions.moves[self._toward[p]]
