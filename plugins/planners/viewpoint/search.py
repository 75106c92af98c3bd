"""PO-UCT over macro-actions, on exact beliefs: the search of ``planner=viewpoint`` (docs/planners/viewpoint.md).

Actions at a belief node with the robot at pose p:

* ``LookFrom(v)`` for each viewpoint v of the plan (:mod:`.viewpoints`): d = d(p, v) Moves along a shortest
  path, then a Look. Its reward and the discount of what follows, over primitive steps::

      R(p, v) = Σ_{t<d} γ^t R_move + γ^d R_look = R_move (1 − γ^d)/(1 − γ) + γ^d R_look,    discount γ^{d+1}

  The Look's (z, c) is drawn from the planning sensor (:mod:`.sensor`) given the simulation's target, and the
  child node holds the exact posterior b'(o) ∝ p(z, c | o, v) b(o) (numpy over every cell).
* ``Find(X, Y)`` at the node's ``find_top_k`` most probable cells holding ≥ ``find_min_prob``: R_find and the
  end if the simulation's target is there, else R_fail, discount γ and the child b with that cell zeroed.

A new node is valued without a rollout, from its belief (the leaf value)::

    tour(b, p) = w_p · b,    w_p(o) = κ · ε_TPR · γ^{t_i(p)} · R_find + C_i(p)   for the cells o first seen at stop i
                             of the tour, C_i the discounted Moves and Looks of its stops 1..i (``tour_costs``)
    V_leaf(b, p) = max( tour(b, p),  b(c*) R_find + (1 − b(c*)) R_fail + γ (tour(b, p) − w_p(c*) b(c*)) )

where the tour from p visits the plan's viewpoints greedily (p's own view again at the cost of one Look, or of a
Move and a Look with a deterministic detector, whose repeated view from p says nothing) by the root belief's uncovered mass per
path cost, t_i its cumulative primitive steps (Moves + Looks) up to the Find after stop i, and c* the node's most
probable cell, and κ = ``tour_scale`` < 1 makes a look deferred to the tour worth less than the same look
taken in the tree, whose outcomes are evaluated exactly: with κ = 1 the tour's "seen ⇒ found" is optimistic, and
deferring looks beats taking them (measured: the robot looked from an emptied view until the step cap). The tour is
linear in b, so in expectation a look adds nothing to it; what a look is worth comes from
the max: the chance that the posterior is peaked enough to Find. Each action of a new node starts at its value
under this leaf with one pseudo-visit (``LookFrom``: R(p, v) + γ^{d+1} V_leaf(b, v), no information;
``Find``: its exact expectation), so UCB does not spend simulations on hopeless ones. UCB1, unvisited actions first
(none, with the prior), ties to the first action.

Stale views (``fresh``, from ``stale_weight``; deterministic detectors): f(o) = ρ^n(o), n(o) the poses already
looked from that saw o. The root's look value is the mixture φ Σ p(z, k) V_leaf(b'_{z,k}) + (1 − φ) V_leaf(b),
φ = Σ_{o∈V} f(o) b(o) / b(V) (:meth:`MacroSearch.fresh_look_value`), and the tour's weights carry f
(docs/planners/viewpoint.md, "Stale views").
"""

from __future__ import annotations

import math
import time

import numpy as np

from .sensor import NULL
from .viewpoints import view_matrix


class Node:
    """A belief node: exact b, the robot's pose, its actions and their statistics."""

    __slots__ = ("belief", "pose", "spent", "actions", "reward", "disc", "n", "q", "N", "children")

    def __init__(self, belief: np.ndarray, pose: int, spent: frozenset):
        self.belief, self.pose, self.spent = belief, pose, spent
        self.actions = None  # list of int: >= 0 LookFrom(pose), < 0 Find(cell −a − 1)
        self.children: list[dict] = []


def find_action(cell: int) -> int:
    return -cell - 1


def find_cell(action: int) -> int:
    return -action - 1


class MacroSearch:
    """One plan's search: viewpoints, tours, tree, simulations."""

    def __init__(self, problem, graph, sensor, rng, cfg, gamma: float, viewpoints: list[int], repeat_informative: bool,
                 fresh: np.ndarray | None = None):
        self.problem, self.graph, self.sensor, self.rng, self.cfg = problem, graph, sensor, rng, cfg
        self.gamma = float(gamma)
        r = problem.rewards
        self.r_move, self.r_look, self.r_find = r.move, r.look, r.find_success
        # a failed Find is priced at the problem's R_fail unless the planner is told otherwise (find_failure)
        self.r_fail = r.find_failure if cfg.find_failure is None else float(cfg.find_failure)
        self.viewpoints = list(viewpoints)
        self.repeat_informative = repeat_informative
        # f(o): the share of a cell's belief a new look can still tell about (None: every look is fresh)
        self.fresh = fresh
        self.n_cells = problem.grid.n_cells
        graph.dist_from(self.viewpoints)
        self._vp_arr = np.asarray(self.viewpoints, dtype=np.int64)
        self._cover = view_matrix(problem.fan, self.viewpoints, self.n_cells)
        self._tours: dict[int, np.ndarray] = {}
        self.num_sims = 0

    # ------------------------------------------------------------ model pieces
    def macro(self, d: int) -> tuple[float, float]:
        """(R, discount) of d Moves then a Look: R_move Σ_{t<d} γ^t + γ^d R_look, and γ^{d+1}."""
        g = self.gamma
        gd = g ** d
        moves = self.r_move * ((1.0 - gd) / (1.0 - g) if g < 1.0 else float(d))
        return moves + gd * self.r_look, gd * g

    def tour_weights(self, pose: int, root_belief: np.ndarray) -> np.ndarray:
        """w_p of the leaf value: each cell's discounted reward if the target is there (see the module docstring)."""
        w = self._tours.get(pose)
        if w is not None:
            return w
        g, k = self.gamma, len(self.viewpoints)
        w = np.zeros(self.n_cells)
        left = root_belief.copy() if self.fresh is None else root_belief * self.fresh
        unseen = np.ones(self.n_cells)
        todo = np.ones(k, dtype=bool)
        at, t = pose, 0
        scale = self.cfg.tour_scale * self.sensor.tpr * self.r_find
        # the tour's own step costs (``tour_costs``): a target first seen at stop i pays the Moves and Looks of
        # stops 1..i, one no stop sees pays the whole tour (linear in b, like the reward part)
        costs = self.cfg.tour_costs
        paid = 0.0  # discounted cost of the stops so far
        cost = np.zeros(self.n_cells)
        # a second look at the cells of the view just taken: from the same pose (an informative sensor) or, for
        # a deterministic one, from a neighbouring pose (one Move; the sampled set holds no near-duplicate view)
        relook = 0 if self.repeat_informative else 1
        for _ in range(k):
            if not todo.any():
                break
            d = self.graph.dist(at)[self._vp_arr].copy()
            if at == pose:
                d[self._vp_arr == pose] = relook
            m = self._cover @ left
            ok = todo & (d >= 0)
            if not ok.any():
                break
            score = np.where(ok, m / np.maximum(d + 1.0, 1.0), -1.0)
            j = int(np.argmax(score))
            if costs:
                r, _ = self.macro(int(d[j]))
                paid += g ** t * r
            t += int(d[j]) + 1  # the Moves and the Look; the Find follows at step t
            new = unseen * self._cover[j]
            w += new * (scale * g ** t)
            cost += new * paid
            unseen -= new
            left *= 1.0 - self._cover[j]
            todo[j] = False
            at = self.viewpoints[j]
        w += unseen * (scale * g ** (t + 4))  # cells no stop sees: found later, a few steps past the tour
        if costs:
            paid += g ** t * self.macro(3)[0]  # ... after a few more Moves and a Look
        cost += unseen * paid
        if self.fresh is not None:
            w *= self.fresh  # a stale cell's target is found by the tour's looks with f(o) of the chance
            cost = self.fresh * cost + (1.0 - self.fresh) * paid  # ... and otherwise pays the whole tour
        if costs:
            w += cost
        self._tours[pose] = w
        return w

    def leaf(self, b: np.ndarray, pose: int, root_belief: np.ndarray) -> float:
        w = self.tour_weights(pose, root_belief)
        tour = float(w @ b)
        c = int(np.argmax(b))
        pc = float(b[c])
        find = pc * self.r_find + (1.0 - pc) * self.r_fail + self.gamma * (tour - w[c] * pc)
        return max(tour, find)

    def look_value(self, b: np.ndarray, v: int, root_belief: np.ndarray) -> float:
        """E over the look's binned outcomes (z, k) of V_leaf(b'_{z,k}, v): exact, no sampling.

        b'_{z,k}(o) ∝ b(o) p(z, k | o, v) for every z ∈ V(v) ∪ {NULL} and bin k at once (the rows of
        :meth:`.sensor.PlanningSensor.binned_rows`); Σ_{z,k} p(z, k) V_leaf(b'_{z,k}) needs, per outcome, the
        tour value w_v · b'·p(z, k) and the most probable cell of b' (its mass and w_v there).
        """
        view, A, out_det, in_null, out_null = self.sensor.binned_rows(v)
        w = self.tour_weights(v, root_belief)
        g, rf, rl = self.gamma, self.r_find, self.r_fail
        bv, wv = b[view], w[view]
        out_mask = np.ones(b.size, dtype=bool)
        out_mask[view] = False
        b_out = b[out_mask]
        m_out, wb_out = float(b_out.sum()), float(w[out_mask] @ b_out)
        j_out = int(np.argmax(b_out)) if b_out.size else -1
        bmax_out = float(b_out[j_out]) if b_out.size else 0.0
        w_at_out = float(w[out_mask][j_out]) if b_out.size else 0.0
        m_in, wb_in = float(bv.sum()), float(wv @ bv)
        j_in = int(np.argmax(bv))
        total = 0.0
        for k in range(len(A)):
            # detections z = V_i: joint[i] = Σ_o b(o) p(z_i, k | o); tour[i] = Σ_o w(o) b(o) p(z_i, k | o)
            M = A[k] * bv[None, :]
            joint = M.sum(axis=1) + out_det[k] * m_out
            tour = M @ wv + out_det[k] * wb_out
            jm = np.argmax(M, axis=1)
            top_in = M[np.arange(view.size), jm]
            top_out = out_det[k] * bmax_out
            use_in = top_in >= top_out
            top = np.where(use_in, top_in, top_out)
            w_top = np.where(use_in, wv[jm], w_at_out)
            # per outcome, unnormalised by p(z, k): Find = top R_find + (joint − top) R_fail + γ (tour − w top)
            find = top * rf + (joint - top) * rl + g * (tour - w_top * top)
            total += float(np.maximum(tour, find).sum())
            # the null of bin k
            jn = in_null[k] * m_in + out_null[k] * m_out
            if jn > 0:
                tn = in_null[k] * wb_in + out_null[k] * wb_out
                ti, to = in_null[k] * float(bv[j_in]), out_null[k] * bmax_out
                top, wt = (ti, float(wv[j_in])) if ti >= to else (to, w_at_out)
                fn = top * rf + (jn - top) * rl + g * (tn - wt * top)
                total += max(tn, fn)
        return total

    def fresh_look_value(self, b: np.ndarray, v: int, root_belief: np.ndarray) -> float:
        """The look's exact expectation with stale views: with φ = Σ_{o∈V} f(o) b(o) / b(V) the look tells what
        :meth:`look_value` says, else it repeats an earlier answer and leaves b as it is::

            E V(v) = φ Σ_{z,k} p(z, k) V_leaf(b'_{z,k}, v) + (1 − φ) V_leaf(b, v)
        """
        if self.fresh is None:
            return self.look_value(b, v, root_belief)
        fan = self.problem.fan
        view = fan.cells(fan.pose_of(v))  # V(v) alone: binned_rows would build the look's matrices twice
        m = float(b[view].sum())
        phi = float(self.fresh[view] @ b[view]) / m if m > 0 else 1.0
        if phi >= 1.0:
            return self.look_value(b, v, root_belief)
        stay = self.leaf(b, v, root_belief)
        return stay if phi <= 0.0 else phi * self.look_value(b, v, root_belief) + (1.0 - phi) * stay

    # ------------------------------------------------------------ tree
    def expand(self, node: Node, root_belief: np.ndarray, exact: bool = False) -> None:
        """The node's actions, each at its prior: 1 pseudo-visit at the leaf's no-information value, or with
        ``exact`` (the root) ``prior_visits`` pseudo-visits at the exact expectation over the look's outcomes."""
        b, p = node.belief, node.pose
        dist = self.graph.dist(p)
        acts, rew, disc, q = [], [], [], []
        for v in self.viewpoints:
            d = int(dist[v])
            if d < 0 or (not self.repeat_informative and v in node.spent):
                continue
            r, g = self.macro(d)
            acts.append(v)
            rew.append(r)
            disc.append(g)
            q.append(r + g * (self.fresh_look_value(b, v, root_belief) if exact else self.leaf(b, v, root_belief)))
        k = min(self.cfg.find_top_k, int((b > 0).sum()))
        top = np.argpartition(-b, k - 1)[:k]
        top = top[np.argsort(-b[top], kind="stable")]
        for c in top.tolist():
            pc = float(b[c])
            if pc < self.cfg.find_min_prob and acts:
                continue
            rest = b.copy()
            rest[c] = 0.0
            s = rest.sum()
            after = self.leaf(rest / s, p, root_belief) if s > 0 else 0.0
            acts.append(find_action(c))
            rew.append(0.0)  # the reward depends on the target: drawn in simulate()
            disc.append(self.gamma)
            q.append(pc * self.r_find + (1.0 - pc) * (self.r_fail + self.gamma * after))
        node.actions = acts
        node.reward = rew
        node.disc = disc
        visits = float(self.cfg.prior_visits) if exact else 1.0
        node.n = np.full(len(acts), visits)
        node.q = np.asarray(q, dtype=np.float64)
        node.N = float(node.n.sum())
        node.children = [dict() for _ in acts]

    def select(self, node: Node) -> int:
        c = self.cfg.exploration_const
        ucb = node.q + c * np.sqrt(math.log(node.N + 1.0) / node.n)
        return int(np.argmax(ucb))

    def child(self, node: Node, i: int, target: int, root_belief: np.ndarray):
        """(reward, discount, child node or None for the end, new?) of action i with the simulation's target."""
        a = node.actions[i]
        kids = node.children[i]
        if a < 0:
            cell = find_cell(a)
            if cell == target:
                return self.r_find, 0.0, None, False
            kid = kids.get(NULL)
            if kid is not None:
                return self.r_fail, self.gamma, kid, False
            b = node.belief.copy()
            b[cell] = 0.0
            b /= b.sum()
            kid = kids[NULL] = Node(b, node.pose, node.spent)
            return self.r_fail, self.gamma, kid, True
        z, c, cbin = self.sensor.sample(a, target, self.rng)
        key = (z, cbin)
        kid = kids.get(key)
        if kid is not None:
            return node.reward[i], node.disc[i], kid, False
        post = node.belief * self.sensor.likelihood(a, z, c)
        s = post.sum()
        if not (s > 0 and math.isfinite(s)):  # a draw the rounding made impossible: keep the prior belief
            post = node.belief.copy()
        else:
            post /= s
        kid = kids[key] = Node(post, a, node.spent | {a})
        return node.reward[i], node.disc[i], kid, True

    def run(self, root: Node, num_sims: int | None, planning_time: float | None) -> None:
        root_belief = root.belief
        if root.actions is None:
            self.expand(root, root_belief, exact=True)
        cdf = np.cumsum(root_belief)
        start = time.perf_counter()
        sims = 0
        max_depth = self.cfg.max_depth
        while True:
            if num_sims is not None and sims >= num_sims:
                break
            if planning_time is not None and sims % 16 == 0 and time.perf_counter() - start >= planning_time:
                break
            target = min(int(np.searchsorted(cdf, self.rng.random() * cdf[-1], side="right")), cdf.size - 1)
            path = []
            node = root
            value = 0.0
            for depth in range(max_depth):
                i = self.select(node)
                r, g, kid, new = self.child(node, i, target, root_belief)
                path.append((node, i, r, g))
                if kid is None:
                    value = 0.0
                    break
                if new or depth == max_depth - 1:
                    value = self.leaf(kid.belief, kid.pose, root_belief)
                    break
                if kid.actions is None:
                    self.expand(kid, root_belief)
                node = kid
            for node, i, r, g in reversed(path):
                value = r + g * value
                node.n[i] += 1.0
                node.N += 1.0
                node.q[i] += (value - node.q[i]) / node.n[i]
            sims += 1
        self.num_sims = sims

    def best(self, root: Node) -> int:
        """Index of the root action with the highest value (ties: the first)."""
        return int(np.argmax(root.q))
