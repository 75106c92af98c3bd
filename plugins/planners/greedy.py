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

``sweep: true`` (3D only) is the baseline that ignores heights when choosing where to go: it scores each
place (x, y, θ) at the current camera height by the 2D marginal b(x, y) = Σ_k b(x, y, k) over the union of
its pitches' footprints, U = b2(∪_φ cells(V(x, y, θ, φ))) / (d + 1) (or the ``gain`` form), d the Moves'
cost; there it Looks at every pitch in turn (Tilt between them, the fewest tilts: first toward the nearer
end) before choosing again; never crouches. The belief stays exact over voxels, and Find is the same rule.

Deterministic given the belief (ties: lowest pose index), so it needs no seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lcom.api import LOOK, Find, Find3, Move, Planner, Tilt, bfs, hookimpl


@dataclass
class GreedyConfig:
    """``planner=greedy``'s options: type, default, meaning and check in one place (its structured config)."""

    name: str = "greedy"
    find_threshold: float = 0.5  # Find the MAP cell once it holds at least this much of the belief
    max_look_repeats: int = 3  # looks in a row from one pose before moving on (repeat_looks informative)
    utility: str = "rate"  # rate: b(V(p)) / (d + 1); gain: b(V(p)) ε_TPR R_find + R_move d
    sweep: bool = False  # 3D only: choose (x, y, θ) on the 2D marginal, then Look at every pitch there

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
        self.sweep = bool(cfg.sweep)
        if self.sweep:  # the pitches it sweeps exist only in 3D: a 2D run refuses it (lcom.run.app)
            self.dims = (3,)
            self.why_3d = ("planner.sweep=true Looks at every pitch of a camera that tilts, which only a search in 3D "
                           "has; use env.dims=3, or planner.sweep=false in 2D")

    def reset(self, problem, seed: int) -> None:
        self.problem = problem
        self._looks_here = 0
        self._last_pose = None
        self._stop = None  # the sweep's place (x, y, θ, height) and the pitches looked at there
        self._swept: set = set()  # places swept (a deterministic sensor's spent views)
        self._last_swept, self._in_row = None, 0  # the last sweep's place, if not moved since, and sweeps in a row
        self._footprints: dict = {}  # camera height → (place, cell) pairs of the union of the pitches' views

    def plan(self, belief, pose):
        if getattr(self.problem, "table", None) is not None:  # a search in 3D
            return self._plan_sweep(belief, pose) if self.sweep else self._plan_voxels(belief, pose)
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

    def _plan_sweep(self, belief, pose):
        """The sweep baseline: Find the MAP voxel, else sweep the pitches here, else walk to the best place."""
        p = belief.probs
        best = int(np.argmax(p))
        if p[best] >= self.find_threshold:
            return Find3(*belief.vmap.unflat(best))
        place = (pose.x, pose.y, pose.theta, pose.height)
        if self._stop is not None and self._stop[0] == place:
            action = self._sweep_step(pose, self._stop[1])
            if action is not None:
                return action
            self._in_row = self._in_row + 1 if self._last_swept == place else 1
            self._swept.add(place)
            self._last_swept, self._stop = place, None
        problem = self.problem
        n = problem.vmap.n_cells
        places, cells = self._footprint(pose.height)
        mass = np.bincount(places, weights=belief.marginal()[cells], minlength=4 * n)  # index cell · 4 + θ
        dist, first = bfs(problem.grid, pose.pose2d)
        cost = np.maximum(dist, 0) * abs(problem.rewards.move)
        if self.utility == "rate":
            gain = mass / (cost + 1.0)
        else:
            gain = mass * problem.planning_noise.tpr * problem.rewards.find_success - cost
        gain[dist < 0] = -np.inf
        here = problem.grid.flat(pose.x, pose.y) * 4 + pose.theta
        if not problem.repeat_looks_informative:  # a deterministic sensor's swept places are spent
            for x, y, t, h in self._swept:
                if h == pose.height:
                    gain[problem.grid.flat(x, y) * 4 + t] = -np.inf
        elif self._last_swept == place and self._in_row >= self.max_look_repeats:
            gain[here] = -np.inf  # swept here max_look_repeats times in a row: go elsewhere
        target = int(np.argmax(gain))
        if target == here or first[target] < 0:
            self._stop = (place, set())
            return LOOK
        return Move(int(first[target]))

    def _sweep_step(self, pose, looked: set):
        """Look at this pitch if not yet looked at, else Tilt toward the nearest unlooked one (ties: the side
        with fewer left, so the sweep ends at the far end); None once every pitch has been looked at."""
        if pose.pitch not in looked:
            return LOOK
        ranks = self.problem._ranks(self.problem.table.params.pitches_deg)
        rest = [j for j in range(len(ranks)) if j not in looked]
        if not rest:
            return None
        here = ranks[pose.pitch]

        def side(j):
            return sum((ranks[i] > here) == (ranks[j] > here) for i in rest)

        j = min(rest, key=lambda j: (abs(ranks[j] - here), side(j), ranks[j]))
        return Tilt(bool(ranks[j] > here))

    def _footprint(self, height: int) -> tuple[np.ndarray, np.ndarray]:
        """(place, cell) pairs, place = cell · 4 + θ: the cells of ∪_φ V(x, y, θ, φ, height), each pair once."""
        if height not in self._footprints:
            t = self.problem.table
            n, npitch = t.vmap.n_cells, t.n_pitches
            lo, hi = height * 4 * npitch * n, (height + 1) * 4 * npitch * n
            local = np.repeat(np.arange(hi - lo, dtype=np.int64), np.diff(t.indptr[lo:hi + 1]))
            place = (local % n) * 4 + local // (npitch * n)
            key = np.unique(place * n + t.indices[t.indptr[lo]:t.indptr[hi]].astype(np.int64) % n)
            self._footprints[height] = (key // n, key % n)
        return self._footprints[height]

    def update(self, action, detection, belief, pose) -> None:
        if action == LOOK and self._stop is not None:
            self._stop[1].add(pose.pitch)
        if isinstance(action, Move):
            self._last_swept = None
        if action == LOOK:
            self._looks_here = self._looks_here + 1 if self._last_pose == pose else 1
        else:
            self._looks_here = 0
        self._last_pose = pose


@hookimpl
def lcom_register_planners(register):
    register("greedy", GreedyPlanner, description="one-step lookahead: walk to the best view, look, find the MAP cell",
             config=GreedyConfig)
