"""The policy model: which actions the tree considers, and the rollout policy.

**Find(X, Y) kept tractable.** The paper's action space has a Find for every
candidate cell — hundreds of actions per tree node, almost all of them a
sure −1000. The tree instead considers, at each node,

    Moves ∪ {Look} ∪ {Find(c) : c among the ``find_top_k`` most probable cells of
    the root belief, with b(c) ≥ ``find_min_prob``}
        ∪ {Find(z) : z a detection earlier in the simulated history},

so "look, see the object at z, Find(z)" stays plannable for any z while a
node has at most 5 + k + depth actions. Cells outside that set have too
little belief for a Find to pay (a Find at c is worth 2·b(c)·1000 − 1000 in
expectation), and with the paper's exploration constant every action of a
node is tried about equally often, so each hopeless Find in the set would
drag the node's value estimate towards −1000.

**Rollout policy** (``rollout="heuristic"``, the default): with probability
ε a uniformly random Move or Look; otherwise, after a simulated detection,
Find the most probable cell of a small rollout belief once it holds at least
``find_threshold`` of the mass, else Look again. The rollout belief covers
the root's 16 most probable cells and the first detected cell, and each
later look multiplies it by the planning model's p(z | o, r) (Find(z) after
one detection would hit the exact cell only ~1 time in 5 at σ ≈ 0.8). Without a detection:
Look when the pose sees a high-belief view; else the Move that
leads towards the nearest such view (a direction field from a reverse BFS
over poses, computed once per plan). "High-belief views" are the poses whose
fan region holds at least ``view_fraction`` of the best view's belief mass.
``rollout="random"`` is pomdp_py's uniform random rollout over the node's
actions, for comparison.
"""

from __future__ import annotations

import random
from collections import deque

import numpy as np
import pomdp_py

from .actions import ActionSpace
from .planner import ROLLOUTS
from .tables import SearchTables


class SearchPolicyModel(pomdp_py.RolloutPolicy):
    def __init__(
        self,
        tables: SearchTables,
        actions: ActionSpace,
        rng: random.Random,
        rollout: str = "heuristic",
        epsilon: float = 0.2,
        view_fraction: float = 0.8,
        find_threshold: float = 0.5,
    ):
        if rollout not in ROLLOUTS:
            raise ValueError(f"unknown rollout {rollout!r}; choose one of {', '.join(ROLLOUTS)}")
        self.t, self.actions, self.rng = tables, actions, rng
        self.rollout_kind, self.epsilon, self.view_fraction = rollout, float(epsilon), float(view_fraction)
        self.find_threshold = float(find_threshold)
        self._explore = actions.moves + (actions.look,)
        self._base = self._explore
        self._base_cells: frozenset = frozenset()
        self._root_len = 0
        self._with_extra: dict[tuple, tuple] = {}
        self._dist: list[int] = []
        self._toward: list[int] = []
        self._cands: list[tuple[int, int, int, float]] = []
        self._probs = np.zeros(0)

    # ------------------------------------------------------------ per plan
    def set_root(self, probs: np.ndarray, find_cells: list[int], history_len: int) -> None:
        """Fix the root's Find candidates and the rollout's direction field for one plan."""
        a = self.actions
        self._base = self._explore + tuple(a.find(c) for c in find_cells)
        self._base_cells = frozenset(find_cells)
        self._root_len = history_len
        self._with_extra = {}
        if self.rollout_kind == "heuristic":
            self._direction_field(probs)
            w = self.t.width
            top = np.argsort(-probs, kind="stable")[:16]
            self._cands = [(int(c), int(c) % w, int(c) // w, float(probs[c])) for c in top if probs[c] > 0]
            self._probs = probs

    def detection_update(self, post, p: int, z: int):
        """One rollout look from pose ``p`` that returned z (a cell, or NULL = −1).

        ``post`` is the rollout's belief over candidate cells: None before its
        first detection, else (cells, weights). Candidates: the root's 16 most
        probable cells and the first detected cell, weighted by the planning
        model's exact p(z | o, r) (DESIGN.md §4 at the static noise). Returns
        (post, the cell to Find once it holds ``find_threshold`` of the
        candidates' mass, else −1: look again).
        """
        if post is None:
            if z < 0:
                return None, -1
            cells = [c for c, *_ in self._cands]
            wts = [b for *_, b in self._cands]
            if z not in cells:
                cells.append(z)
                wts.append(max(float(self._probs[z]), 1e-12))
        else:
            cells, wts = post
        t = self.t
        pos = t.view_pos(p)
        nv, d, tpr, tnr = len(pos), t.delta, t.tpr, t.tnr
        if z < 0:
            inside, outside = (1.0 - tpr) * (1.0 - d), tnr * (1.0 - d)
            wts = [b * (inside if c in pos else outside) for c, b in zip(cells, wts)]
        else:
            k, fp, smooth = pos[z], ((1.0 - tnr) + tnr * d) / nv, (1.0 - tpr) * d / nv
            new = []
            for c, b in zip(cells, wts):
                j = pos.get(c)
                new.append(b * (fp if j is None else tpr * t.gauss_prob(p, j, k) + smooth))
            wts = new
        total = sum(wts)
        best = max(range(len(wts)), key=wts.__getitem__)
        return (cells, wts), (cells[best] if wts[best] >= self.find_threshold * total else -1)

    def _direction_field(self, probs: np.ndarray) -> None:
        fan, t = self.t.problem.fan, self.t
        cs = np.concatenate([[0.0], np.cumsum(probs[fan.indices])])
        mass = cs[fan.indptr[1:]] - cs[fan.indptr[:-1]]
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
    def get_all_actions(self, state=None, history=None):
        """A(h): Moves, Look, the root's Find candidates, Find at detections since the root."""
        if history is None or len(history) <= self._root_len:
            return self._base
        extra = tuple(o.z for _, o in history[self._root_len :] if o.z >= 0 and o.z not in self._base_cells)
        if not extra:
            return self._base
        acts = self._with_extra.get(extra)
        if acts is None:
            seen: list[int] = []
            for z in extra:
                if z not in seen:
                    seen.append(z)
            acts = self._base + tuple(self.actions.find(z) for z in seen)
            self._with_extra[extra] = acts
        return acts

    def sample(self, state, **kwargs):
        return self.rng.choice(self._base)

    def rollout(self, state, history=None):
        if self.rollout_kind == "random":
            return self.rng.choice(self.get_all_actions(state, history))
        last_z = history[-1][1].z if history else -2
        return self.rollout_action(state, last_z)

    def rollout_action(self, state, last_z: int):
        """The heuristic rollout's action from ``state`` given the last observation's z."""
        if last_z >= 0:
            _, cell = self.detection_update(None, state.pose, last_z)
            return self.actions.find(cell) if cell >= 0 else self.actions.look
        return self.rollout_step(state.pose, last_z)

    def rollout_step(self, p: int, last_z: int):
        """The heuristic rollout's move-or-look at pose ``p`` (detections: see :meth:`detection_update`)."""
        if self.rng.random() < self.epsilon:
            return self._explore[int(self.rng.random() * 5)]
        d = self._dist[p]
        if d == 0:
            return self.actions.look
        if d < 0:
            return self._explore[int(self.rng.random() * 4)]
        return self.actions.moves[self._toward[p]]
