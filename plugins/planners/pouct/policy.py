"""The policy model: which actions the tree considers, the leaf value, the action prior, the rollout policy.

**Leaf value and action prior** (the defaults): :meth:`SearchPolicyModel.leaf_value`
values a leaf from the root belief without sampling, and :class:`HeuristicPrior`
(a pomdp_py ``ActionPrior``) starts each new node's actions at heuristic Q
values (:meth:`SearchPolicyModel.prior_values`), its Finds at the exact
posterior of the simulated looks (:meth:`SearchPolicyModel.find_prob`). See
docs/pouct.md, "How it searches".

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

**Rollout policy** (``leaf="rollout"`` only; ``rollout="heuristic"``): with probability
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

**Deterministic detectors** (``track_looks``: the problem's
``repeat_looks_informative`` is False). A Look from a spent pose — one in the
real belief's ``looked`` (``set_root(spent=...)``) or looked from earlier in
the simulated history (``state.looked``) — carries no information, so it is
valued as its cost alone: its view is left out of the value tables (V walks
to unspent views only), the leaf value at a spent pose is the walk on, the
prior of such a Look is R_look + γ · (walk on), the rollout does not choose
it (and gets nothing from one an ε step takes), and the rate heuristic
(``prior_bonus``) skips spent views. Such a Look leads back to the same
state at cost R_look, so it is worse than whatever follows it (unless every
policy is worth less than looking forever, R_look / (1 − γ)); with
``prune_spent_looks`` (the default) a tree node at a spent pose does not
offer it at all, so that the noise of the simulated returns cannot make the
root pick it. Once spent Looks are gone, a Move into a wall the robot already
faces (the same state at cost R_move) became the planner's way to stall
until the leaf (seen on env=household), so such no-op Moves are pruned too.
With a simulated sensor nothing changes.
"""

from __future__ import annotations

import random
from collections import deque

import numpy as np
import pomdp_py

from .actions import LOOK, MOVE, ActionSpace
from .tables import ROLLOUTS, SearchTables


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
        rewards=None,
        gamma: float = 0.9,
        leaf_scale: float = 0.5,
        track_looks: bool = False,
        prune_spent_looks: bool = True,
        rollouts: bool = True,
    ):
        if rollout not in ROLLOUTS:
            raise ValueError(f"unknown rollout {rollout!r}; choose one of {', '.join(ROLLOUTS)}")
        self.t, self.actions, self.rng = tables, actions, rng
        self.rollout_kind, self.epsilon, self.view_fraction = rollout, float(epsilon), float(view_fraction)
        self.rollouts = bool(rollouts)  # False (leaf="value"): no rollout runs, so no direction field per plan
        self.find_threshold = float(find_threshold)
        self.gamma = float(gamma)
        self.leaf_scale = float(leaf_scale)
        self.track_looks = bool(track_looks)
        self._spent: frozenset = frozenset()  # pose indices of the real belief's looked views (track_looks)
        self._prune = self.track_looks and bool(prune_spent_looks)
        self._no_look: dict[tuple, tuple] = {}
        from lcom.problem import Rewards

        r = Rewards() if rewards is None else rewards  # the one place the paper's rewards are written down
        self.r_move, self.r_look = float(r.move), float(r.look)
        self.r_find, self.r_fail = float(r.find_success), float(r.find_failure)
        self._explore = actions.moves + (actions.look,)
        self._base = self._explore
        self._base_cells: frozenset = frozenset()
        self.find_cells = np.zeros(0, dtype=np.int64)  # the root's Find candidates, in action order
        self._root_len = 0
        self._root_pose = 0
        self.root_preferred = None  # the rate heuristic's action at the root (HeuristicPrior)
        self._with_extra: dict[tuple, tuple] = {}
        self._dist: list[int] = []
        self._toward: list[int] = []
        self._cands: list[tuple[int, int, int, float]] = []
        self._probs = np.zeros(0)

    # ------------------------------------------------------------ per plan
    def set_root(
        self, probs: np.ndarray, find_cells: list[int], history_len: int, pose: int = 0, spent=frozenset()
    ) -> None:
        """Fix the root's Find candidates, value tables and the rollout's direction field for one plan.

        ``spent``: pose indices already looked from (used only with ``track_looks``).
        """
        a = self.actions
        self._root_pose = pose
        self._spent = frozenset(spent) if self.track_looks else frozenset()
        self._post_cache: dict = {}
        self._lik1: dict = {}
        self._factors: dict = {}
        self._wcache: dict = {}
        self._move_q: dict = {}
        self._probs_list = probs.tolist()
        self._base = self._explore + tuple(a.find(c) for c in find_cells)
        self._base_cells = frozenset(find_cells)
        self.find_cells = np.asarray(find_cells, dtype=np.int64)
        self._root_len = history_len
        self._with_extra = {}
        self._no_look = {}
        self._probs = probs
        self._value_tables(probs)
        if self.rollouts and self.rollout_kind == "heuristic":
            self._direction_field(probs)
            w = self.t.width
            top = np.argsort(-probs, kind="stable")[:16]
            self._cands = [(int(c), int(c) % w, int(c) // w, float(probs[c])) for c in top if probs[c] > 0]

    # ------------------------------------------------------------ leaf value
    def rate_action(self, probs: np.ndarray, pose, skip_here: bool = False):
        """The greedy planner's rate heuristic at the root: argmax_q b(V(q)) / (d(r, q) + 1).

        Look if the best view is the current pose, else the first Move of a
        shortest path to it (``skip_here``: the current view has been looked
        at ``max_look_repeats`` times in a row; go elsewhere).
        """
        from lcom.navigation import bfs

        t = self.t
        fan = t.problem.fan
        cs = np.concatenate([[0.0], np.cumsum(probs[fan.indices])])
        mass = cs[fan.indptr[1:]] - cs[fan.indptr[:-1]]
        dist, first = bfs(t.problem.grid, pose)
        u = mass / (np.maximum(dist, 0) + 1.0)
        u[dist < 0] = -np.inf
        here = t.pose_index(pose)
        if skip_here:
            u[here] = -np.inf
        for q in self._spent:  # deterministic detector: those views are spent
            u[q] = -np.inf
        q = int(np.argmax(u))
        if q == here or first[q] < 0:
            return self.actions.look
        return self.actions.moves[int(first[q])]

    def _value_tables(self, probs: np.ndarray) -> None:
        """The belief-based value heuristic of one plan (see :meth:`leaf_value`).

        m(q) = b(V(q)) for every pose q. Looking from q is worth
        L(q) = R_look + γ · m(q) · ε_TPR · S, with S = γ R_look + γ² R_find the
        value of a true detection (one confirming look, then Find). V solves
        V(p) = max(L(p), max_d R_move + γ V(T(p, d))) on the deterministic pose
        graph (value iteration, numpy, once per plan): the discounted value of
        walking to the best view and looking there.
        """
        t = self.t
        fan = t.problem.fan
        g, rm, rl, rf = self.gamma, self.r_move, self.r_look, self.r_find
        cs = np.concatenate([[0.0], np.cumsum(probs[fan.indices])])
        mass = cs[fan.indptr[1:]] - cs[fan.indptr[:-1]]
        S = self.leaf_scale * (g * rl + g * g * rf)
        L = rl + g * mass * t.tpr * S
        if self._spent:  # a spent view gives nothing: V walks to the unspent ones
            L[np.fromiter(self._spent, np.int64)] = -np.inf
        nxt = t.next_pose_array
        V = L.copy()
        for _ in range(t.n_poses + 1):
            nv = np.maximum(L, (rm + g * V[nxt]).max(axis=1))
            if np.array_equal(nv, V):
                break
            V = nv
        if self._spent and np.isneginf(V).any():  # no unspent view reachable: useless looks forever
            V[np.isneginf(V)] = rl / (1.0 - g) if g < 1.0 else rl * t.n_poses
        self._S = S
        vmove = (rm + g * V[nxt]).max(axis=1)
        self.value_arrays = (mass, V, vmove)  # the same numbers as numpy arrays, for the compiled search
        self._mass = mass.tolist()
        self._V = V.tolist()
        self._Vmove = vmove.tolist()
        self._next = t.next_pose

    def _view_mass(self, p: int, history) -> float:
        """m(p) updated by the looks made from pose p since the root (binary event 'object in V(p)').

        The poses along the simulated history are replayed from the root pose
        with T, so a look from p counts also after walking away and back.
        """
        if history is None or len(history) <= self._root_len:
            return self._mass[p]
        return self._view_mass_from(p, self._replay_looks(history)[0])

    def _view_mass_from(self, p: int, looks) -> float:
        """:meth:`_view_mass` given the looks since the root as (pose, z) pairs."""
        m = self._mass[p]
        if not looks:
            return m
        tpr, fp = self.t.tpr, 1.0 - self.t.tnr
        for q, z in looks:
            if q == p:
                if z >= 0:
                    num = m * tpr
                    den = num + (1.0 - m) * fp
                else:
                    num = m * (1.0 - tpr)
                    den = num + (1.0 - m) * (1.0 - fp)
                if den > 0:
                    m = num / den
        return m

    def leaf_value(self, state, history) -> float:
        """Value estimate at a leaf: max(look here, walk on), from the root belief and the looks since the last Move."""
        if state.found:
            return 0.0
        if self.track_looks or history is None or len(history) <= self._root_len:
            return self.leaf_value_from(state, ())
        return self.leaf_value_from(state, self._replay_looks(history)[0])

    def leaf_value_from(self, state, looks) -> float:
        """:meth:`leaf_value` given the looks since the root as (pose, z) pairs."""
        if state.found:
            return 0.0
        p = state.pose
        walk = self._Vmove[p]
        if self.track_looks:
            if p in self._spent or p in state.looked:
                return walk  # a look here would repeat an earlier one: walk on
            look = self.r_look + self.gamma * self._mass[p] * self.t.tpr * self._S
            return look if look > walk else walk
        look = self.r_look + self.gamma * self._view_mass_from(p, looks) * self.t.tpr * self._S
        return look if look > walk else walk

    def prior_values(self, state, history) -> list:
        """(action, heuristic Q) for Moves, Look and the root's Finds at this node (for the ActionPrior)."""
        if history is None or len(history) <= self._root_len:
            return self.prior_values_from(state, (), (), root=True)
        return self.prior_values_from(state, *self._replay_looks(history))

    def prior_values_from(self, state, looks, failed, root: bool = False) -> list:
        """:meth:`prior_values` given the looks ((pose, z) pairs) and failed Finds since the root."""
        p = state.pose
        g = self.gamma
        moves = self._move_q.get(p)  # the Moves' Q depend on the pose only (per plan)
        if moves is None:
            rm, V, nxt = self.r_move, self._V, self._next
            if self._prune:  # no Move that leaves the pose as it is (same state, cost R_move)
                moves = [(m, rm + g * V[nxt[p * 4 + m.arg]]) for m in self.actions.moves if nxt[p * 4 + m.arg] != p]
            else:
                moves = [(m, rm + g * V[nxt[p * 4 + m.arg]]) for m in self.actions.moves]
            self._move_q[p] = moves
        out = list(moves)
        spent = self.track_looks and (p in self._spent or p in state.looked)
        if spent and self._prune:
            pass  # the node does not offer the Look (get_all_actions)
        elif spent:
            out.append((self.actions.look, self.r_look + g * self._Vmove[p]))  # pure cost, then walk on
        elif self.track_looks:
            out.append((self.actions.look, self.r_look + g * self._mass[p] * self.t.tpr * self._S))
        else:
            out.append((self.actions.look, self.r_look + g * self._view_mass_from(p, looks) * self.t.tpr * self._S))
        rf, rl_ = self.r_find, self.r_fail
        acts = self._base if root else self._actions_from(looks)  # Moves, Look, then the Finds
        if len(acts) <= 5:
            return out
        if root:
            probs = self._probs_list
            for a in acts[5:]:
                b = probs[a.arg]
                out.append((a, b * rf + (1.0 - b) * rl_))
        else:
            for a in acts[5:]:
                b = self._find_prob(a.arg, looks, failed)
                out.append((a, b * rf + (1.0 - b) * rl_))
        return out

    def find_prob(self, c: int, history) -> float:
        """b(c | simulated history since the root), exact on the cells of the views that detected something.

        The looks since the root are replayed (poses by T). Cells inside the
        first detecting view get the planning model's exact p(z | o, r) for
        every look; the rest of the mass is lumped and given the likelihood of
        an object outside each view (a false positive 1/|V| · (1 − ε_TNR), or
        a null ε_TNR), which is exact for cells that no look saw.
        """
        return self._find_prob(c, *self._replay_looks(history))

    def _find_prob(self, c: int, looks: list, failed: list) -> float:
        if c in failed:
            return 0.0
        b = self._looks_prob(c, looks)
        if failed:
            gone = sum(self._looks_prob(f, looks) for f in dict.fromkeys(failed))  # first-seen order: a fixed sum order
            b = b / (1.0 - gone) if gone < 1.0 else 0.0
        return b

    def _replay_looks(self, history) -> tuple[list, list]:
        """([(pose, z)] of the informative looks since the root, [cells of failed Finds]), poses by T."""
        nxt = self._next
        looks, failed = [], []
        q = self._root_pose
        for i in range(self._root_len, len(history)):
            a, o = history[i]
            if a.kind == MOVE:
                q = nxt[q * 4 + a.arg]
            elif a.kind == LOOK:
                if o.z == -2 and self.track_looks:
                    continue  # a repeated look (NONE): no information
                looks.append((q, o.z))
            elif o.z == -3:  # NOT_FOUND: a failed Find is perfect information (docs/design.md §2)
                failed.append(a.arg)
        return looks, failed

    def _looks_prob(self, c: int, looks: list) -> float:
        key = tuple(looks)
        post = self._post_cache.get(key)
        if post is None:
            post = self._post_cache[key] = self._looks_posterior(looks)
        bc = self._probs_list[c]
        if post is None:
            return bc
        index, w, rest_lik, tot = post
        i = index.get(c)
        if i is not None:
            return float(w[i] if w is not None else bc * self._lik1[key][i]) / tot
        return bc * rest_lik / tot  # a cell outside the first detecting view

    def _looks_posterior(self, looks):
        """(cell → index, unnormalised posterior weights over the first detecting view, the lumped
        likelihood of cells outside it, the normaliser), or None if no look detected anything."""
        t = self.t
        q0 = next((lk[0] for lk in looks if lk[1] >= 0), None)
        if q0 is None:
            return None
        rest = max(1.0 - self._mass[q0], 0.0)  # b(outside V(q0)), from the per-plan view masses
        if len(looks) == 1:  # the common case, one detecting look: a dot product, weights on demand
            q = looks[0][0]
            pos = t.view_pos(q)
            lik, fp = self._detection_lik(looks[0], pos)
            pl = self._probs_list
            tot = sum([pl[o] * li for o, li in zip(t.view(q), lik)]) + rest * fp
            if not tot > 0:
                return None
            self._lik1[tuple(looks)] = lik
            return pos, None, fp, tot
        w, rest_lik, w_sum = self._weights(q0, tuple(looks))
        tot = w_sum + rest * rest_lik
        if not tot > 0:
            return None
        return t.view_pos(q0), w, rest_lik, tot

    def _detection_lik(self, look, pos):
        """(p(z | o) for every o of V(q), p(z | o outside V(q))) of one detecting look (q, z, ...)."""
        t = self.t
        q, z = look[0], look[1]
        return t.det_lik(q, pos[z]), ((1.0 - t.tnr) + t.tnr * t.delta) / len(pos)

    def _weights(self, q0: int, looks: tuple):
        """(b(o) · Π p(z | o, r) over V(q0), Π of the outside likelihoods, Σ of the weights) for a
        look sequence, built from its cached prefix (the same products, in the same order, as
        multiplying look by look)."""
        key = (q0, looks)
        out = self._wcache.get(key)
        if out is None:
            if not looks:
                w = self._probs[np.asarray(self.t.view(q0))]
                out = (w, 1.0, float(w.sum()))
            else:  # numpy: a view holds up to ~100 cells, where a list product costs ~5x more
                w0, rest_lik, _ = self._weights(q0, looks[:-1])
                f, r = self._look_factors(q0, *looks[-1])
                w = w0 * f
                out = (w, rest_lik * r, float(w.sum()))
            self._wcache[key] = out
        return out

    def _look_factors(self, q0: int, q: int, z: int):
        """(p(z | o, r = q) for each cell o of V(q0), the same for a cell outside every view), cached per plan."""
        key = (q0, q, z)
        out = self._factors.get(key)
        if out is None:
            t = self.t
            tpr, tnr, d = t.tpr, t.tnr, t.delta
            pos = t.view_pos(q)
            cells = t.view(q0)
            if z >= 0:
                fp = ((1.0 - tnr) + tnr * d) / len(pos)
                lik = t.det_lik(q, pos[z])
                f = [fp if (j := pos.get(o)) is None else lik[j] for o in cells]
                out = (np.asarray(f), fp)
            else:
                inside, outside = (1.0 - tpr) * (1.0 - d), tnr * (1.0 - d)
                out = (np.asarray([inside if o in pos else outside for o in cells]), outside)
            self._factors[key] = out
        return out

    def detection_update(self, post, p: int, z: int):
        """One rollout look from pose ``p`` that returned z (a cell, or NULL = −1).

        ``post`` is the rollout's belief over candidate cells: None before its
        first detection, else (cells, weights). Candidates: the root's 16 most
        probable cells and the first detected cell, weighted by the planning
        model's exact p(z | o, r) (docs/design.md §4 at the static noise). Returns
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
        null_in, null_out, tpr, smooth, fp = self._rollout_rates(len(pos))
        if z < 0:
            inside, outside = null_in, null_out
            wts = [b * (inside if c in pos else outside) for c, b in zip(cells, wts)]
        else:
            k = pos[z]
            new = []
            for c, b in zip(cells, wts):
                j = pos.get(c)
                new.append(b * (fp if j is None else tpr * t.gauss_prob(p, j, k) + smooth))
            wts = new
        total = sum(wts)
        best = max(range(len(wts)), key=wts.__getitem__)
        return (cells, wts), (cells[best] if wts[best] >= self.find_threshold * total else -1)

    def _rollout_rates(self, nv: int) -> tuple:  # nv = 0 (an empty view) only ever sees a NULL
        """(null | o ∈ V, null | o ∉ V, TP rate, flat in-view detection term, detection | o ∉ V) of a
        rollout look over a view of ``nv`` cells: the static planning model's."""
        t = self.t
        d, tpr, tnr = t.delta, t.tpr, t.tnr
        return ((1.0 - tpr) * (1.0 - d), tnr * (1.0 - d), tpr, (1.0 - tpr) * d / max(nv, 1), ((1.0 - tnr) + tnr * d) / max(nv, 1))

    def _direction_field(self, probs: np.ndarray) -> None:
        t = self.t
        mass = self.value_arrays[0].copy()  # b(V(q)) of every pose, from _value_tables
        if self._spent:  # the rollout heads for unspent views only
            mass[np.fromiter(self._spent, np.int64)] = 0.0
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
        """A(h): Moves, Look, the root's Find candidates, Find at detections since the root.

        With ``prune_spent_looks`` and a deterministic detector, no Look at a spent pose.
        """
        acts = self._actions_of(history)
        if self._prune:
            p, spent = self._node_spent(state, history)
            return self._pruned(acts, p, spent)
        return acts

    def actions_from(self, state, looks):
        """:meth:`get_all_actions` at a node with ``state`` and the looks ((pose, z) pairs) since the root."""
        acts = self._actions_from(looks)
        if self._prune:
            p = state.pose
            return self._pruned(acts, p, p in self._spent or p in state.looked)
        return acts

    def _pruned(self, acts, p: int, spent: bool):
        key = (acts, p, spent)
        out = self._no_look.get(key)
        if out is None:
            nxt = self._next
            out = self._no_look[key] = tuple(
                a for a in acts
                if not (a.kind == LOOK and spent) and not (a.kind == MOVE and nxt[p * 4 + a.arg] == p)
            )
        return out

    def _node_spent(self, state, history) -> tuple[int, bool]:
        """(pose, whether a Look there repeats an earlier one), from the state or the history replayed."""
        if state is not None:
            return state.pose, state.pose in self._spent or state.pose in state.looked
        q, looked = self._root_pose, set()
        if history is not None:
            nxt = self._next
            for i in range(self._root_len, len(history)):
                a = history[i][0]
                if a.kind == MOVE:
                    q = nxt[q * 4 + a.arg]
                elif a.kind == LOOK:
                    looked.add(q)
        return q, q in self._spent or q in looked

    def _actions_of(self, history):
        if history is None or len(history) <= self._root_len:
            return self._base
        return self._actions_from(tuple((None, o.z) for _, o in history[self._root_len :] if o.z >= 0))

    def _actions_from(self, looks):
        """The base actions plus Find at each detection (z ≥ 0) among ``looks``, in first-seen order.

        A look is a tuple whose second item is z: (pose, z) here, (pose, z, bin) in the evidence model.
        """
        if not looks:
            return self._base
        base = self._base_cells
        extra = tuple(lk[1] for lk in looks if lk[1] >= 0 and lk[1] not in base)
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

    def is_spent(self, p: int, looked=()) -> bool:
        """Whether a Look from pose ``p`` repeats an earlier one (never with a simulated sensor)."""
        return self.track_looks and (p in self._spent or p in looked)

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


class HeuristicPrior(pomdp_py.ActionPrior):
    """pomdp_py ActionPrior: every new node starts each Move, Look and root Find at its heuristic Q.

    Q(Move d) = R_move + γ V(T(p, d)), Q(Look) = the look value with the
    node's own looks folded in, Q(Find c) = b(c) R_find + (1 − b(c)) R_fail
    (see :meth:`SearchPolicyModel.prior_values`), each worth ``visits``
    pseudo-visits. The search then refines them with real simulations: an
    action whose simulated returns beat the heuristic overtakes it after a
    few dozen visits. Find(z) at a simulated detection gets no prior (UCB
    tries it first).
    """

    def __init__(self, policy: SearchPolicyModel, visits: int, bonus: float = 0.0):
        self.policy, self.visits, self.bonus = policy, int(visits), float(bonus)

    def get_preferred_actions(self, state, history):
        n, policy = self.visits, self.policy
        out = [(a, n, q) for a, q in policy.prior_values(state, history)]
        pref = policy.root_preferred
        if pref is not None and (history is None or len(history) <= policy._root_len):
            out = [(a, n, q + self.bonus if a is pref else q) for a, n, q in out]
        return out

    def preferred_from(self, state, looks, failed):
        """:meth:`get_preferred_actions` at a node below the root, given its looks and failed Finds."""
        n = self.visits
        return [(a, n, q) for a, q in self.policy.prior_values_from(state, looks, failed)]
