"""``planner=greedy``: one-step lookahead toward high-belief views.

At each step:

1. If the MAP cell's probability reaches ``find_threshold``, Find it.
2. Otherwise score every reachable pose p by how fast looking there finds
   belief mass (``utility: rate``, the default)::

       U(p) = b(V(p)) / (d(r, p) + 1)

   or by the expected gain minus the cost of getting there (``utility: gain``)::

       U(p) = b(V(p)) · ε_TPR · R_find  +  R_move · d(r, p)

   where b(V(p)) is the belief mass inside p's fan region and d the fewest
   Moves from the current pose (R_move < 0). If the best pose is the current
   one, Look; else take the first Move of a shortest path to it. ``gain``
   walks across the room for a few percent more mass; ``rate`` prefers to
   turn and look nearby (measured: benchmarks/bench_pouct.py, docs/results.md).

With several targets (a :class:`lcom.model.factored.FactoredBelief`,
docs/design.md §9) the same rule runs over every unfound target at once:
Find the cell of the largest b_i(o) once it reaches ``find_threshold``, else
score the poses by the expected number of unfound targets in view,
b(V(p)) = Σ_{i unfound} b_i(V(p)), per path cost.

In 3D (a :class:`lcom.model.problem3d.SearchProblem3D`, docs/design.md §11) the rule is the same over
voxels and poses (x, y, θ, pitch, height): Find(X, Y, Z) of the MAP voxel once it reaches
``find_threshold``, else the pose whose visible volume holds the most belief mass per path cost,
d = moves·|R_move| + tilts·|R_tilt| + height changes·|R_height| (BFS over the 2D Moves plus the tilt and
height steps), approached Moves first, then tilts, then the height.

Deterministic given the belief (ties: lowest pose index), so it needs no seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lcom.api import LOOK, Find, Find3, Move, Planner, bfs, hookimpl


@dataclass
class GreedyConfig:
    """``planner=greedy``'s options: type, default, meaning and check in one place (its structured config)."""

    name: str = "greedy"
    find_threshold: float = 0.5  # Find the MAP cell once it holds at least this much of the belief
    max_look_repeats: int = 3  # looks in a row from one pose before moving on (repeat_looks informative)
    utility: str = "rate"  # rate: b(V(p)) / (d + 1); gain: b(V(p)) ε_TPR R_find + R_move d

    def __post_init__(self) -> None:
        if self.utility not in ("rate", "gain"):
            raise ValueError(f"planner.utility must be 'rate' or 'gain', got {self.utility!r}")
        if not 0.0 < self.find_threshold <= 1.0:
            raise ValueError(f"planner.find_threshold must be in (0, 1], got {self.find_threshold}")
        if self.max_look_repeats < 1:
            raise ValueError(f"planner.max_look_repeats must be >= 1, got {self.max_look_repeats}")


class GreedyPlanner(Planner):
    max_targets = 1 << 30  # any number: the utility sums the unfound targets' beliefs
    dims = (2, 3)  # 2D, and 3D over voxels (one target)

    def __init__(self, **options):
        """Keyword options: the fields of :class:`GreedyConfig` (their defaults and checks live there)."""
        options.pop("name", None)
        cfg = GreedyConfig(**options)
        self.utility = cfg.utility
        self.find_threshold = float(cfg.find_threshold)
        self.max_look_repeats = int(cfg.max_look_repeats)

    def reset(self, problem, seed: int) -> None:
        self.problem = problem
        self._looks_here = 0
        self._last_pose = None

    def plan(self, belief, pose):
        if getattr(self.problem, "table", None) is not None:  # a search in 3D
            return self._plan_voxels(belief, pose)
        if hasattr(belief, "beliefs"):  # several targets: the best Find over them, the summed mass
            _, (x, y), p_best = belief.best()
            if p_best >= self.find_threshold:
                return Find(x, y)
            p = belief.mass()
        else:
            p = belief.probs
            best_cell = int(np.argmax(p))
            if p[best_cell] >= self.find_threshold:
                x, y = belief.grid.unflat(best_cell)
                return Find(x, y)
        fan = self.problem.fan
        cs = np.concatenate([[0.0], np.cumsum(p[fan.indices])])
        mass = cs[fan.indptr[1:]] - cs[fan.indptr[:-1]]
        dist, first = bfs(belief.grid, pose)
        r = self.problem.rewards
        if self.utility == "rate":
            gain = mass / (np.maximum(dist, 0) + 1.0)  # unreachable poses are masked below
        else:
            gain = mass * self.problem.planning_noise.tpr * r.find_success + r.move * dist
        gain[dist < 0] = -np.inf
        here = fan.pose_index(pose)
        if not self.problem.repeat_looks_informative:
            # a second look from a pose repeats the first: those views are spent
            for p_ in belief.looked:
                gain[fan.pose_index(p_)] = -np.inf
        elif self._last_pose == pose and self._looks_here >= self.max_look_repeats:
            gain[here] = -np.inf  # repeated identical views add little: go elsewhere
        target = int(np.argmax(gain))
        if target == here or first[target] < 0:
            return LOOK
        return Move(int(first[target]))

    def _plan_voxels(self, belief, pose):
        """The rule in 3D: Find the MAP voxel, else walk, turn, tilt and crouch to the best view and Look."""
        p = belief.probs
        best = int(np.argmax(p))
        if p[best] >= self.find_threshold:
            return Find3(*belief.vmap.unflat(best))
        problem = self.problem
        table = problem.table
        cs = np.concatenate([[0.0], np.cumsum(p[table.indices])])
        mass = cs[table.indptr[1:]] - cs[table.indptr[:-1]]
        cost, _, first = problem.path_costs(pose)
        reachable = np.isfinite(cost)
        cost = np.where(reachable, cost, 0.0)
        if self.utility == "rate":
            gain = mass / (cost + 1.0)
        else:
            gain = mass * problem.planning_noise.tpr * problem.rewards.find_success - cost
        gain[~reachable] = -np.inf
        here = table.pose_index(pose)
        if not problem.repeat_looks_informative:
            for p_ in belief.looked:
                gain[table.pose_index(p_)] = -np.inf
        elif self._last_pose == pose and self._looks_here >= self.max_look_repeats:
            gain[here] = -np.inf
        target = int(np.argmax(gain))
        if target == here or first[target] < 0:
            return LOOK
        return problem.action_of(int(first[target]))

    def update(self, action, detection, belief, pose) -> None:
        if action == LOOK:
            self._looks_here = self._looks_here + 1 if self._last_pose == pose else 1
        else:
            self._looks_here = 0
        self._last_pose = pose


@hookimpl
def lcom_register_planners(register):
    register("greedy", GreedyPlanner, description="one-step lookahead: walk to the best view, look, find the MAP cell",
             config=GreedyConfig)
