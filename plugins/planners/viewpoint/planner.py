"""``planner=viewpoint``: PO-UCT over "go there and look" macro-actions (docs/planners/viewpoint.md, "planner=viewpoint").

Each call:

1. samples viewpoints from the current belief (:func:`.viewpoints.sample_viewpoints`; plus the current pose
   and the viewpoint of the macro being executed, so a plan can keep its course), with a deterministic
   detector by the fresh share of each cell's belief (``stale_weight``: :meth:`ViewpointPlanner._freshness`);
2. searches a tree of ``LookFrom(v)`` and ``Find(X, Y)`` macro-actions over exact beliefs (:mod:`.search`);
3. returns the first primitive step of the best macro: a Move of its shortest path, the Look if the robot is at
   v, or the Find.

It replans after every primitive step. Tree reuse (``tree_reuse``): a Move
changes the pose but not the belief, so when the executed Move is the first
step of the chosen ``LookFrom(v)`` and the robot reached the pose T predicts,
the next plan keeps that macro's subtree (its post-look belief nodes are still
exact) and moves its value to the shorter path: with X the mean return after
the macro, Q = R(p, v) + γ^{d+1} X before and R(p', v) + γ^d X after.

Seeding: ``reset(problem, seed)`` gives the search its own ``numpy`` generator from ``seed``; the planner does
not touch Python's global ``random``. Same seed, same belief and pose: same actions.
"""

from __future__ import annotations

from dataclasses import fields
from typing import Any

import numpy as np

from lcom.api import LOOK, Find, Move, Planner

from .search import MacroSearch, Node, find_cell
from .sensor import PlanningSensor
from .settings import ViewpointConfig
from .viewpoints import PoseGraph, sample_viewpoints, view_mass

_GRAPHS: dict = {}  # one PoseGraph per map in a process: its distance rows are reused across episodes


def pose_graph(grid) -> PoseGraph:
    g = _GRAPHS.get(grid)
    if g is None:
        if len(_GRAPHS) > 64:
            _GRAPHS.clear()
        g = _GRAPHS[grid] = PoseGraph(grid)
    return g


class ViewpointPlanner(Planner):
    """PO-UCT over LookFrom(viewpoint) and Find macro-actions (see the module docstring)."""

    def __init__(self, **options):
        """Keyword options: the fields of :class:`.settings.ViewpointConfig` (their defaults and checks live there)."""
        options.pop("name", None)
        try:
            cfg = ViewpointConfig(**options)
        except TypeError:
            unknown = sorted(set(options) - {f.name for f in fields(ViewpointConfig)})
            raise TypeError(f"planner=viewpoint has no option(s) {unknown}; "
                            "see plugins/planners/viewpoint/settings.py") from None
        self.config = cfg
        self.problem = None
        self.last_num_sims = 0
        self.tree_reused = False
        self.last_search: MacroSearch | None = None

    def reset(self, problem, seed: int) -> None:
        self.problem = problem
        self.rng = np.random.default_rng(seed)
        self.graph = pose_graph(problem.grid)
        self.sensor = PlanningSensor(problem, self.config.confidence_bins)
        self.gamma = float(problem.discount if self.config.discount is None else self.config.discount)
        self.repeat_informative = bool(getattr(problem, "repeat_looks_informative", True))
        self._entry_pose = np.repeat(np.arange(problem.fan.indptr.size - 1), np.diff(problem.fan.indptr))
        self._carry = None  # (viewpoint, children, visits, mean return after the macro, expected pose)
        self._chosen = None  # (viewpoint or None, pose index the plan was made at)
        self.last_num_sims = 0
        self.tree_reused = False

    def plan(self, belief, pose):
        if self.problem is None:
            raise RuntimeError("ViewpointPlanner.plan() called before reset(problem, seed)")
        grid, fan, cfg = self.problem.grid, self.problem.fan, self.config
        p = fan.pose_index(grid.check_pose(pose))
        probs = np.asarray(belief.probs, dtype=np.float64)
        dist = self.graph.dist(p)
        spent = frozenset(fan.pose_index(q) for q in getattr(belief, "looked", ())) \
            if not self.repeat_informative else frozenset()
        fresh = None
        if spent:
            counts = self._look_counts(belief)
            fresh = self._freshness(belief, counts)
            if cfg.spent_overlap is not None:
                # a pose with that share of its fan inside the fans already looked through is spent too, as if a
                # deterministic detector answered near-identical views alike. Off by default (null): it drops the
                # closer views of cells just looked at (greedy's next view, after a miss with hu), which the
                # stale-view weights f already value at f(o) of a fresh look
                spent = self._similar(spent, counts, dist, probs)
            mass = probs if fresh is None else probs * fresh
            vps = sample_viewpoints(fan, mass, dist, cfg.num_viewpoints, cfg.num_far, exclude=spent)
        else:
            vps = sample_viewpoints(fan, probs, dist, cfg.num_viewpoints, cfg.num_far)
        extra = []
        if p not in spent and fan.indptr[p + 1] > fan.indptr[p]:
            extra.append(p)  # LookFrom(here) = Look
        if cfg.greedy_viewpoint:
            g = self._greedy_pose(probs, dist, spent)
            if g is not None:
                extra.append(g)
        carry = self._carry if self._carry is not None and self._carry[4] == p else None
        if carry is not None:
            extra.append(carry[0])
        for v in extra:
            if v not in vps:
                vps.append(v)
        search = MacroSearch(self.problem, self.graph, self.sensor, self.rng, cfg, self.gamma, vps,
                             self.repeat_informative, fresh)
        root = Node(probs.copy(), p, spent)
        search.expand(root, root.belief, exact=True)
        self.tree_reused = False
        if cfg.tree_reuse and carry is not None and carry[0] in root.actions:
            i = root.actions.index(carry[0])
            v, kids, visits, after = carry[:4]
            root.children[i] = kids
            root.N += visits - root.n[i]
            root.n[i] = visits
            root.q[i] = root.reward[i] + root.disc[i] * after
            self.tree_reused = True
        search.run(root, cfg.num_sims, cfg.planning_time)
        self.last_num_sims = search.num_sims
        self.last_search = search
        i = search.best(root)
        a = root.actions[i]
        self._carry = None
        if a < 0:
            self._chosen = (None, p)
            return Find(*grid.unflat(find_cell(a)))
        if a == p:
            self._chosen = (None, p)
            return LOOK
        first = int(self.graph.first_moves(p, np.asarray([a]))[0])
        if first < 0:  # unreachable cannot be offered; defensive: look instead of a Move that cannot get there
            self._chosen = (None, p)
            return LOOK
        after = (root.q[i] - root.reward[i]) / root.disc[i]
        nxt = int(self.graph.next_pose[p, first])
        self._chosen = (a, p, root.children[i], float(root.n[i]), float(after), nxt, first)
        return Move(first)

    def _similar(self, spent: frozenset, counts: np.ndarray, dist: np.ndarray, probs: np.ndarray) -> frozenset:
        """``spent`` and every pose with ``spent_overlap`` of its fan already looked through, while the poses
        not so spent still see at least half the belief (a rule that does not depend on the pose, so the offered
        set does not flip between two neighbouring poses)."""
        grid, fan = self.problem.grid, self.problem.fan
        seen = (counts > 0).astype(np.float64)
        sizes = np.diff(fan.indptr)
        overlap = view_mass(fan, seen) / np.maximum(sizes, 1)
        similar = spent | frozenset(np.flatnonzero((overlap >= self.config.spent_overlap) & (sizes > 0)).tolist())
        offered = (dist >= 0) & (sizes > 0)
        offered[np.fromiter(similar, dtype=np.int64)] = False
        covered = np.zeros(grid.n_cells, dtype=bool)
        covered[fan.indices[offered[self._entry_pose]]] = True
        return similar if probs[covered].sum() >= 0.5 else spent

    def _greedy_pose(self, probs: np.ndarray, dist: np.ndarray, spent) -> int | None:
        """planner=greedy's view: the pose not looked from with the most belief mass per path cost, b(V(q)) / (d + 1).

        The sampled viewpoints count only mass no earlier pick sees, so a pose one step closer to the cells just
        looked at is rarely among them, though the belief (independent looks) counts its look in full."""
        rate = view_mass(self.problem.fan, probs) / (np.maximum(dist, 0) + 1.0)
        rate[dist < 0] = -1.0
        if spent:
            rate[np.fromiter(spent, dtype=np.int64)] = -1.0
        q = int(np.argmax(rate))
        return q if rate[q] > 0 else None

    def _look_counts(self, belief) -> np.ndarray:
        """n(o): the number of poses looked from (``belief.looked``) whose fan holds cell o."""
        fan = self.problem.fan
        n = np.zeros(self.problem.grid.n_cells)
        for q in getattr(belief, "looked", ()):
            n[fan.cells(q)] += 1.0
        return n

    def _freshness(self, belief, counts: np.ndarray | None = None) -> np.ndarray | None:
        """f(o) = stale_weight^n(o), n(o) from :meth:`_look_counts` (or ``counts``) (None: all fresh).

        A deterministic detector answers a view it has seen the same way from a neighbouring pose too (the same
        distractor fires again, a miss stays a miss), which the independent-looks model cannot express: f is the
        share of a cell's belief a new look can still tell something about (docs/planners/viewpoint.md, "Stale views")."""
        rho = float(self.config.stale_weight)
        if rho >= 1.0 or self.repeat_informative:
            return None
        return rho ** (self._look_counts(belief) if counts is None else counts)

    def update(self, action: Any, detection, belief, pose) -> None:
        if self.problem is None:
            raise RuntimeError("ViewpointPlanner.update() called before reset(problem, seed)")
        chosen, self._chosen = self._chosen, None
        self._carry = None
        if chosen is None or chosen[0] is None or not isinstance(action, Move):
            return
        v, _, kids, visits, after, nxt, first = chosen
        if action.direction == first:
            self._carry = (v, kids, visits, after, nxt)
