"""What the PO-UCT tree believes at a node: the planning sensor model over a node's simulated looks.

:class:`BeliefValues` is the part of :class:`.policy.SearchPolicyModel` that
turns the real belief (the root) and the looks simulated on the way to a
node into numbers: the posterior over the object's cell given those looks
(``_looks_posterior``), the view masses and the value of a leaf, the
heuristic Q of each action (the ActionPrior), and the Find probabilities.
See :mod:`.policy` for the whole policy.

A simulated look is a (pose, z, b) triple, b the confidence bin (always 0
under the static model), and every likelihood comes from the planning
sensor model of :mod:`.sensor` (:meth:`BeliefValues.set_sensor`) — the
same numbers the compiled search (:mod:`.compiled`) reads, so the static
and the evidence model, in Python and in numba, are one model.
"""

from __future__ import annotations

import numpy as np

from .actions import LOOK, MOVE


def view_masses(fan, probs: np.ndarray) -> np.ndarray:
    """m(q) = b(V(q)) for every pose q (``probs`` 1-D), or one row per belief (``probs`` 2-D).

    The numbers of ``cs = cumsum(probs[..., fan.indices])`` (a 0 in front),
    ``cs[..., indptr[1:]] − cs[..., indptr[:-1]]``, bit for bit, summed by
    :func:`.compiled_exact.view_mass_rows` without the gathered array.
    """
    from .compiled_exact import view_mass_rows

    rows = np.ascontiguousarray(probs, dtype=np.float64).reshape(-1, probs.shape[-1])
    return view_mass_rows(rows, fan.indptr, fan.indices).reshape(probs.shape[:-1] + (fan.indptr.size - 1,))


def view_values(policy, mass: np.ndarray, S: float) -> tuple[np.ndarray, np.ndarray]:
    """(V, the best Move's value) of the view masses ``mass`` (one row per belief when 2-D).

    Looking from q is worth L(q) = R_look + γ · m(q) · ε_TPR · S, with
    S = γ R_look + γ² R_find (times ``leaf_scale``) the value of a true
    detection (one confirming look, then Find). V solves
    V(p) = max(L(p), max_d R_move + γ V(T(p, d))) on the deterministic pose
    graph (value iteration once per plan, :func:`.compiled_exact.value_rows`:
    the numbers of the numpy loop ``V = maximum(L, (R_move + γ V[..., nxt]).max(-1))``
    until V stays the same, at most n_poses + 1 times): the discounted value
    of walking to the best view and looking there. A spent view
    (``policy.spent_views``, deterministic detectors) gives nothing: V walks
    to the unspent ones.
    """
    from .compiled_exact import value_rows

    t = policy.t
    g, rm, rl = policy.gamma, policy.r_move, policy.r_look
    L = rl + g * mass * t.tpr * S
    if policy.spent_views:
        L[..., np.fromiter(policy.spent_views, np.int64)] = -np.inf
    nxt = t.next_pose_array
    rows = np.ascontiguousarray(L, dtype=np.float64).reshape(-1, L.shape[-1])
    V = value_rows(rows, nxt, float(rm), float(g), t.n_poses + 1).reshape(L.shape)
    if policy.spent_views and np.isneginf(V).any():  # no unspent view reachable: useless looks forever
        V[np.isneginf(V)] = rl / (1.0 - g) if g < 1.0 else rl * t.n_poses
    return V, (rm + g * V[..., nxt]).max(axis=-1)


class BeliefValues:
    """Mixin of :class:`.policy.SearchPolicyModel`: belief-derived values (it sets the tables these read)."""

    def set_sensor(self, sensor) -> None:
        """Plan with ``sensor`` (a :class:`.sensor.PlanningSensor`): its per-bin numbers as Python floats."""
        self.sensor = sensor
        self._tp_w, self._flat_in = sensor.tp_w.tolist(), sensor.flat_in.tolist()
        self._det_out, self._null_in, self._null_out = (sensor.det_out.tolist(), sensor.null_in.tolist(),
                                                        sensor.null_out.tolist())
        self._vm = (sensor.vm_det_in.tolist(), sensor.vm_det_out.tolist(), sensor.vm_null_in.tolist(),
                    sensor.vm_null_out.tolist())
        self._dlik: dict = {}

    def rate_action(self, probs: np.ndarray, pose, skip_here: bool = False):
        """The greedy planner's rate heuristic at the root: argmax_q b(V(q)) / (d(r, q) + 1).

        Look if the best view is the current pose, else the first Move of a
        shortest path to it (``skip_here``: the current view has been looked
        at ``max_look_repeats`` times in a row; go elsewhere).
        """
        from lcom.api import bfs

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
        for q in self.spent_views:  # deterministic detector: those views are spent
            u[q] = -np.inf
        q = int(np.argmax(u))
        if q == here or first[q] < 0:
            return self.actions.look
        return self.actions.moves[int(first[q])]

    def _value_tables(self, probs: np.ndarray) -> None:
        """The belief-based value heuristic of one plan (see :meth:`leaf_value` and :func:`view_values`)."""
        t = self.t
        mass = view_masses(t.problem.fan, probs)
        S = self.leaf_scale * (self.gamma * self.r_look + self.gamma * self.gamma * self.r_find)
        V, vmove = view_values(self, mass, S)
        self.detection_value = S  # S: what a true detection is worth at a leaf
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
        if history is None or len(history) <= self.root_len:
            return self._mass[p]
        return self._view_mass_from(p, self._replay_looks(history)[0])

    def _view_mass_from(self, p: int, looks) -> float:
        """:meth:`_view_mass` given the looks since the root as (pose, z, b) triples.

        m ← m·P(z, b | o ∈ V) / (m·P(z, b | o ∈ V) + (1 − m)·P(z, b | o ∉ V)) with the sensor's view-mass
        factors (static: ε_TPR against 1 − ε_TNR for a detection); a marker (b < 0) carries nothing.
        """
        m = self._mass[p]
        if not looks:
            return m
        det_in, det_out, null_in, null_out = self._vm
        for q, z, b in looks:
            if q == p and b >= 0:
                if z >= 0:
                    num = m * det_in[b]
                    den = num + (1.0 - m) * det_out[b]
                else:
                    num = m * null_in[b]
                    den = num + (1.0 - m) * null_out[b]
                if den > 0:
                    m = num / den
        return m

    def leaf_value(self, state, history) -> float:
        """Value estimate at a leaf: max(look here, walk on), from the root belief and the looks since the last Move."""
        if state.found:
            return 0.0
        if self.track_looks or history is None or len(history) <= self.root_len:
            return self.leaf_value_from(state, ())
        return self.leaf_value_from(state, self._replay_looks(history)[0])

    def leaf_value_from(self, state, looks) -> float:
        """:meth:`leaf_value` given the looks since the root as (pose, z, b) triples."""
        if state.found:
            return 0.0
        p = state.pose
        walk = self._Vmove[p]
        if self.track_looks:
            if p in self.spent_views or p in state.looked:
                return walk  # a look here would repeat an earlier one: walk on
            look = self.r_look + self.gamma * self._mass[p] * self.t.tpr * self.detection_value
            return look if look > walk else walk
        look = self.r_look + self.gamma * self._view_mass_from(p, looks) * self.t.tpr * self.detection_value
        return look if look > walk else walk

    def prior_values(self, state, history) -> list:
        """(action, heuristic Q) for Moves, Look and the root's Finds at this node (for the ActionPrior)."""
        if history is None or len(history) <= self.root_len:
            return self.prior_values_from(state, (), (), root=True)
        return self.prior_values_from(state, *self._replay_looks(history))

    def prior_values_from(self, state, looks, failed, root: bool = False) -> list:
        """:meth:`prior_values` given the looks ((pose, z, b) triples) and failed Finds since the root."""
        p = state.pose
        g = self.gamma
        moves = self._move_q.get(p)  # the Moves' Q depend on the pose only (per plan)
        if moves is None:
            rm, V, nxt = self.r_move, self._V, self._next
            if self.prune_noops:  # no Move that leaves the pose as it is (same state, cost R_move)
                moves = [(m, rm + g * V[nxt[p * 4 + m.arg]]) for m in self.actions.moves if nxt[p * 4 + m.arg] != p]
            else:
                moves = [(m, rm + g * V[nxt[p * 4 + m.arg]]) for m in self.actions.moves]
            self._move_q[p] = moves
        out = list(moves)
        spent = self.track_looks and (p in self.spent_views or p in state.looked)
        if spent and self.prune_noops:
            pass  # the node does not offer the Look (get_all_actions)
        elif spent:
            out.append((self.actions.look, self.r_look + g * self._Vmove[p]))  # pure cost, then walk on
        elif self.track_looks:
            out.append((self.actions.look, self.r_look + g * self._mass[p] * self.t.tpr * self.detection_value))
        else:
            out.append((self.actions.look, self.r_look + g * self._view_mass_from(p, looks) * self.t.tpr * self.detection_value))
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
        """([(pose, z, b)] of the informative looks since the root, [cells of failed Finds]), poses by T."""
        nxt = self._next
        looks, failed = [], []
        q = self._root_pose
        for i in range(self.root_len, len(history)):
            a, o = history[i]
            if a.kind == MOVE:
                q = nxt[q * 4 + a.arg]
            elif a.kind == LOOK:
                if o.z == -2 and self.track_looks:
                    continue  # a repeated look (NONE): no information
                looks.append((q, o.z, o.b))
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

    def det_lik(self, p: int, k: int, b: int) -> list:
        """p(z = V(p)[k], b | o = V(p)[j]) for every j of V(p): tp_w[b] η'N(z | o, σ) + flat_in[b] / |V| (cached)."""
        key = (p, k, b)
        lik = self._dlik.get(key)
        if lik is None:
            g, rs = self.t.gauss_block(p)
            lik = self._dlik[key] = (self._tp_w[b] * (g[:, k] / rs) + self._flat_in[b] / len(rs)).tolist()
        return lik

    def _detection_lik(self, look, pos):
        """(p(z, b | o) for every o of V(q), p(z, b | o outside V(q))) of one detecting look (q, z, b)."""
        q, z, b = look
        return self.det_lik(q, pos[z], b), self._det_out[b] / len(pos)

    def _weights(self, q0: int, looks: tuple):
        """(b(o) · Π p(z | o, r) over V(q0), Π of the outside likelihoods, Σ of the weights) for a
        look sequence, built from its cached prefix (the same products, in the same order, as
        multiplying look by look)."""
        key = (q0, looks)
        out = self._wcache.get(key)
        if out is None:
            if not looks:
                w = self.root_probs[np.asarray(self.t.view(q0))]
                out = (w, 1.0, float(w.sum()))
            else:  # numpy: a view holds up to ~100 cells, where a list product costs ~5x more
                w0, rest_lik, _ = self._weights(q0, looks[:-1])
                f, r = self._look_factors(q0, *looks[-1])
                w = w0 * f
                out = (w, rest_lik * r, float(w.sum()))
            self._wcache[key] = out
        return out

    def _look_factors(self, q0: int, q: int, z: int, b: int):
        """(p(z, b | o, r = q) for each cell o of V(q0), the same for a cell outside every view), cached per plan."""
        key = (q0, q, z, b)
        out = self._factors.get(key)
        if out is None:
            t = self.t
            pos = t.view_pos(q)
            cells = t.view(q0)
            if b < 0:  # a marker (a look after the Find succeeded): no information
                out = (np.ones(len(cells)), 1.0)
            elif z >= 0:
                fp = self._det_out[b] / len(pos)
                lik = self.det_lik(q, pos[z], b)
                out = (np.asarray([fp if (j := pos.get(o)) is None else lik[j] for o in cells]), fp)
            else:
                inside, outside = self._null_in[b], self._null_out[b]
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
                wts.append(max(float(self.root_probs[z]), 1e-12))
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
