"""pomdp_py's POUCT with a rollout that does not grow the tree and looks further ahead.

pomdp_py 1.3.5's ``POUCT._rollout`` adds a tree node, expanded with every
action, at each rollout step, and stops at the tree's depth bound. POMCP
(Silver & Veness 2010) adds one node per simulation — the leaf, which
pomdp_py's ``_simulate`` already adds — and rolls out with the rollout
policy alone, to the discount horizon. This subclass keeps pomdp_py's tree
search, UCB1 and backups untouched and overrides only ``_rollout``:

* no node creation;
* the rollout runs ``rollout_depth`` steps past the tree's bound
  (``max_depth``), or until a Find succeeds. With depth 3 alone, a target
  five Moves away is beyond every simulated Look, all actions then look
  alike, and the cheapest (Look) wins wherever the robot stands;
* the heuristic rollout steps on plain ints — the same T (``next_pose``
  table), R (this problem's rewards) and fan-sensor sampler
  (``FanObservationModel.sample_look``) as the tree, without allocating
  states.

* a simulation that reaches the depth bound on an existing path is
  evaluated by a rollout from there, instead of pomdp_py's 0: with
  deterministic Moves the top of the tree fills up after a few hundred
  simulations, and from then on pomdp_py would credit no path with anything
  beyond 4 steps (``_simulate`` is overridden for that one check only and
  hands every other call to pomdp_py's).

``rollout_depth=0`` restores pomdp_py's horizon and its leaf values.

**The search loop** (``search="fast"``, the default): :meth:`LeanPOUCT._search`
replaces pomdp_py's recursive ``_simulate`` with one iterative loop per
simulation — UCB1 descent, the generative step, node expansion with the
ActionPrior, the leaf value or rollout, then the backups — over pomdp_py's
own ``VNode``/``QNode``/``RootVNode`` tree, so ``agent.tree``, pomdp_py's
``update`` (tree reuse) and ``argmax`` work unchanged. It is pomdp_py
1.3.5's algorithm step for step (same UCB1 ``Q + c·√(ln(N+1)/n)``, unvisited
actions first, ties to the first child, ``_expand_vnode`` order, the same
calls to the models in the same order, so the same random draws), without
the per-level costs of the compiled recursion calling back into Python
(cpdef dispatch to our overrides, ``sample_generative_model``'s tuples, a
history tuple rebuilt at every level: here the history is built only when
a policy method needs it). ``search="pomdp_py"`` runs pomdp_py's own loop;
tests/planners/test_pouct_search.py checks the two grow the same tree.

With a deterministic detector (the policy's ``track_looks``) the heuristic
rollout keeps the set of poses looked from (the real belief's spent views,
the tree path's ``state.looked``, its own looks): it does not choose a Look
from a spent pose, and one taken by an ε step costs R_look and observes
nothing.
"""

from __future__ import annotations

import math
import time
from array import array

import numpy as np
import pomdp_py
from pomdp_py.algorithms.po_uct import QNode, RootVNode, VNode

from .actions import LOOK, MOVE
from .observation import NONE, NOT_FOUND
from .settings import LOOPS as SEARCHES  # PouctPlanner resolves its "auto" to one of these


class LeanPOUCT(pomdp_py.POUCT):
    def __init__(
        self, *, transition, observation, reward, policy, max_depth: int, discount_factor: float,
        rollout_depth: int = 0, leaf: str = "rollout", search: str = "fast", **kw,
    ):
        if search not in SEARCHES:
            raise ValueError(f"unknown search {search!r}; choose one of {', '.join(SEARCHES)}")
        super().__init__(max_depth=max_depth, discount_factor=discount_factor, rollout_policy=policy, **kw)
        if search == "compiled" and leaf != "value":
            raise ValueError("search='compiled' supports leaf='value' only; use search='fast' for rollouts")
        self.search = search
        self._fast = search == "fast"
        self._compiled = search == "compiled"
        self._ctree = None  # the last compiled plan's tree (arrays), see compiled_tree()
        # The fast loop computes with exactly the values pomdp_py's own loop uses:
        # read back from pomdp_py where it exposes them (value_init, γ are C floats),
        # rounded as it stores them where it does not (the exploration constant).
        self._c = float(self._exploration_f32(kw.get("exploration_const", math.sqrt(2))))
        self._num_sims_ = int(kw.get("num_sims", -1))
        self._time_ = float(kw.get("planning_time", -1.0))
        if self._num_sims_ < 0 and self._time_ < 0:
            self._time_ = 1.0
        self._nvi, self._vi, self._prior = int(self.num_visits_init), float(self.value_init), self.action_prior
        self._f32 = array("f", [0.0])
        self._leaf_value = policy.leaf_value if leaf == "value" else None
        self._leaf_from = policy.leaf_value_from if leaf == "value" else None
        self._track = bool(policy.track_looks)
        self._T, self._O, self._R, self._policy = transition, observation, reward, policy
        self._max_depth_ = int(max_depth)
        self._horizon = int(max_depth) + int(rollout_depth)
        self._gamma = float(self.discount_factor)  # the C float pomdp_py multiplies with

    @staticmethod
    def _exploration_f32(c: float) -> float:
        import struct

        return struct.unpack("f", struct.pack("f", float(c)))[0]

    # ------------------------------------------------------------ the fast loop
    def plan(self, agent):
        self._agent_ = agent  # pomdp_py's own _agent is a C attribute, not visible from Python
        return pomdp_py.POUCT.plan(self, agent)

    def _search(self):
        if self._compiled:
            return self._compiled_search()
        if not self._fast:
            return pomdp_py.POUCT._search(self)
        agent = self._agent_
        sample_belief = agent.belief.random
        n_sims, budget = self._num_sims_, self._time_
        by_sims = n_sims > 0
        simulate = self._simulate_once
        clock = time.perf_counter
        start = clock()
        count = 0
        while True:
            simulate(sample_belief())
            count += 1
            elapsed = clock() - start
            if by_sims:
                if count >= n_sims:
                    break
            elif elapsed > budget:
                break
        return agent.tree.argmax(), elapsed, count

    # ------------------------------------------------------------ the compiled loop
    def _compiled_search(self):
        """The simulations of :meth:`_simulate_once` run by the numba kernel of :mod:`.compiled`.

        The first simulation, which only makes and expands the root, runs
        here (it asks the history-based policy, root bonus included); the
        rest run compiled on array copies of the same tables and of the two
        random streams, which are put back afterwards.
        """
        from . import compiled as K

        agent = self._agent_
        if agent.tree is not None:
            raise RuntimeError("search='compiled' does not reuse trees; use search='fast' with tree_reuse")
        policy, belief, obs_model, t = self._policy, agent.belief, self._O, self._O.t
        clock = time.perf_counter
        start = clock()
        history = agent.history
        state = belief.random()  # simulation 1: the root
        prior = self._prior
        preferred = () if prior is None else prior.get_preferred_actions(state, history)
        root = self._template(policy.get_all_actions(state=state, history=history), preferred)
        n_sims, budget = self._num_sims_, self._time_
        by_sims = n_sims > 0
        todo = n_sims - 1 if by_sims else 1 << 62
        chunk = todo if by_sims else 256  # a time budget is checked every `chunk` simulations
        n_base = policy.find_cells.size
        max_children = 5 + n_base + self._max_depth_ + 1
        cap_v = min(todo, 4096 if not by_sims else 1 << 16) + 1  # ≤ a V-node per simulation; grown when full
        tree = _ArrayTree(cap_v, len(root) + (cap_v - 1) * max_children)
        for i, (a, n, q) in enumerate(root):
            tree.q_kind[i], tree.q_arg[i], tree.q_n[i], tree.q_val[i], tree.q_child[i] = a.kind, a.arg, n, q, -1
        tree.v_visits[0], tree.v_firstq[0], tree.v_nq[0], tree.v_obs[0] = self._nvi, 0, len(root), -99  # root: no obs
        tree.counts[:] = (1, len(root))
        # the Gaussian row sums of every pose a tree Look can happen at (≤ max_depth Moves away)
        nxt = t.next_pose
        frontier, seen = {belief.pose}, {belief.pose}
        for _ in range(self._max_depth_):
            frontier = {q for p in frontier for q in nxt[p * 4 : p * 4 + 4]} - seen
            seen |= frontier
        t.ensure_rowsums(seen)
        mass, V, Vmove = policy.value_arrays
        spent = np.zeros(t.n_poses, dtype=np.bool_)
        if policy.track_looks and policy.spent_views:
            spent[list(policy.spent_views)] = True
        Rm = self._R
        S = K.SearchConsts(
            root_pose=int(belief.pose), max_depth=self._max_depth_, track=bool(policy.track_looks),
            prune=bool(policy.prune_noops), prior=prior is not None, prior_visits=0 if prior is None else int(prior.visits),
            visits_init=self._nvi, value_init=self._vi, c=self._c, gamma_tree=self._gamma, r_move=float(Rm.move),
            r_look=float(Rm.look), r_win=float(Rm.success), r_lose=float(Rm.failure),
        )
        H = K.BeliefTables(
            gamma=policy.gamma, move=policy.r_move, look=policy.r_look, find=policy.r_find, fail=policy.r_fail,
            S=float(policy.detection_value), next_pose=t.next_pose_array.ravel(), mass=mass, V=V, Vmove=Vmove,
            probs=policy.root_probs, base_cells=policy.find_cells, spent=spent,
        )
        M = self._sensor(t)
        mt_b, mt_o = K.mt_state(belief.rng), K.mt_state(obs_model.rng)
        w = np.empty(max(t.max_view, 1))
        pos = np.full(t.n_cells, -1, dtype=np.int64)
        count, elapsed = 1, clock() - start
        while todo > 0 and (by_sims or elapsed <= budget):
            if tree.counts[0] + 1 > tree.v_visits.size or tree.counts[1] + max_children > tree.q_kind.size:
                tree.grow(max_children)
            ran = K.simulate(min(chunk, todo), max_children, S, H, M, tree.arrays(), belief.cdf_array,
                             belief.cells_array, mt_b, mt_o, w, pos)
            if ran <= 0:  # cannot happen with the arrays grown above; never spin on it
                raise RuntimeError(f"the compiled search made no progress (tree counts {tree.counts.tolist()})")
            count += ran
            todo -= ran
            elapsed = clock() - start
        K.set_mt_state(belief.rng, mt_b)
        K.set_mt_state(obs_model.rng, mt_o)
        tree.root_actions = [a for a, _, _ in root]
        tree.history = history
        tree.binned, tree.n_bins = bool(M.binned), int(M.n_bins)
        self._ctree = tree
        best = int(np.argmax(tree.q_val[: len(root)]))  # pomdp_py's argmax: the first of the largest values
        return tree.root_actions[best], elapsed, count

    def _sensor(self, t):
        """The policy's planning sensor model (:mod:`.sensor`) with the Gaussian row sums pooled so far."""
        return self._policy.sensor._replace(rs_off=t.rowsum_off, rs_pool=t.rowsum_pool)

    def compiled_tree(self):
        """The last compiled plan's tree as pomdp_py nodes (``RootVNode``/``VNode``/``QNode``), or None.

        Built on request (for inspection and the equivalence tests); the search itself keeps arrays.
        """
        tree = self._ctree
        if tree is None:
            return None
        from .compiled import decode_obs

        acts, space = self._policy.actions, self._O.space
        markers = {-2: space.none, -3: space.not_found, -4: space.found}

        def observation(key):
            z, b = decode_obs(key, tree.binned, tree.n_bins)
            if z < -1:
                return markers[z]
            if tree.binned:
                return space.of_detection(None if z < 0 else z, b)
            return space.null if z < 0 else space.cells[z]

        def action(i):
            kind, arg = int(tree.q_kind[i]), int(tree.q_arg[i])
            return acts.moves[arg] if kind == MOVE else acts.look if kind == LOOK else acts.find(arg)

        def fill(vnode, v):
            first, nq = int(tree.v_firstq[v]), int(tree.v_nq[v])
            for i in range(first, first + nq):
                q = QNode(int(tree.q_n[i]), float(tree.q_val[i]))
                vnode.children[action(i)] = q
                kids, c = [], int(tree.q_child[i])
                while c >= 0:
                    kids.append(c)
                    c = int(tree.v_next[c])
                for c in reversed(kids):  # creation order, as the Python loops insert them
                    z = int(tree.v_obs[c])
                    child = VNode(int(tree.v_visits[c]))
                    q.children[observation(z)] = child
                    fill(child, c)

        root = RootVNode(int(tree.v_visits[0]), tree.history)
        fill(root, 0)
        return root

    def _expand(self, vnode, history, state):
        """pomdp_py's ``_expand_vnode`` at the root (a fresh node), from the history-based policy."""
        prior = self._prior
        preferred = () if prior is None else prior.get_preferred_actions(state, history)
        children = vnode.children
        for a, n, q in self._template(self._policy.get_all_actions(state=state, history=history), preferred):
            children[a] = QNode(n, q)

    def _simulate_once(self, state) -> None:
        """One PO-UCT simulation from root state ``state``: descend by UCB1, expand, evaluate, back up.

        Below the root the policy is asked about a node through the looks
        ((pose, z, b) triples) and failed Finds since the root, kept as the path
        grows — what its history-based methods replay from the history
        (:mod:`.policy`) — so no history tuple is built on the way down.
        """
        agent = self._agent_
        root_history = agent.history
        node = agent.tree
        if node is None:  # the first simulation of a fresh plan makes the root and evaluates it
            node = agent.tree = RootVNode(self._nvi, root_history)
            self._expand(node, root_history, state)
            self._rollout(state, root_history, node, 0)
            return
        T, Om, Rm = self._T.sample, self._O.sample, self._R
        r_move, r_look, r_win, r_lose = Rm.move, Rm.look, Rm.success, Rm.failure
        c, gamma, max_depth = self._c, self._gamma, self._max_depth_
        log, sqrt, inf = math.log, math.sqrt, math.inf
        f32, track = self._f32, self._track
        obs_none = self._O.space.none
        path = []  # (vnode, qnode, reward, action, observation) per tree level
        looks, failed = [], []  # what the policy's _replay_looks would find: (pose, z, b) triples
        depth = 0
        while True:
            # UCB1 over the node's children, exactly as pomdp_py's _ucb.
            # pomdp_py keeps the running best in a C float: round it the same way (f32),
            # or near-ties (common with c = 10000) would break differently.
            best_a = best_q = None
            best = -inf
            ln = log(node.num_visits + 1)
            for a, q in node.children.items():
                nv = q.num_visits
                if nv == 0:  # +inf: the first unvisited child wins (nothing after it is > inf)
                    best_a, best_q = a, q
                    break
                val = q.value + c * sqrt(ln / nv)
                if val > best:
                    best_a, best_q = a, q
                    f32[0] = val
                    best = f32[0]
            kind = best_a.kind
            # T and O, with their two commonest cases inlined: a Move's memoised successor
            # (transition.py) observes NONE; a Look is the identity with a simulated sensor.
            if kind == MOVE and not state.found:
                succ = state.succ
                nxt = succ[best_a.arg] if succ is not None else None
                if nxt is None:
                    nxt = T(state, best_a)
                obs = obs_none
            else:
                nxt = state if (kind == LOOK and not track) else T(state, best_a)
                obs = Om(nxt, best_a)
            # R(s, a) of .reward, inlined; and the looks / failed Finds the policy reads
            if kind == MOVE:
                r = r_move
            elif kind == LOOK:
                r = r_look
                if not (track and obs.z == NONE):
                    looks.append((nxt.pose, obs.z, obs.b))
            else:
                r = r_win if best_a.arg == state.target else r_lose
                if obs.z == NOT_FOUND:
                    failed.append(best_a.arg)
            if state.found:
                r = 0.0
            path.append((node, best_q, r, best_a, obs))
            depth += 1
            state = nxt
            if depth > max_depth:
                if self._leaf_from is not None:
                    value = self._leaf_from(state, looks)
                elif self._horizon > depth:
                    value = self._evaluate(state, root_history, path, obs, depth)
                else:
                    value = 0.0
                break
            child = best_q.children.get(obs)
            if child is None:
                child = VNode(self._nvi)
                best_q.children[obs] = child
                prior = self._prior
                template = self._template(self._policy.actions_from(state, looks),
                                          () if prior is None else prior.preferred_from(state, looks, failed))
                children = child.children
                for a, n, q in template:
                    children[a] = QNode(n, q)
                if self._leaf_from is not None:
                    value = self._leaf_from(state, looks)
                else:
                    value = self._evaluate(state, root_history, path, obs, depth)
                break
            node = child
        for vnode, q, r, _, _ in reversed(path):
            value = r + gamma * value
            vnode.num_visits += 1
            n = q.num_visits + 1
            q.num_visits = n
            q.value = q.value + (value - q.value) / n

    def _template(self, actions, preferred) -> list:
        """The (action, visits, value) children _expand_vnode gives a node, in its insertion order:
        every valid action at (num_visits_init, value_init), then the prior's triples over them."""
        nvi, vi = self._nvi, self._vi
        out = {a: (nvi, vi) for a in actions}
        for a, n, q in preferred:
            out[a] = (n, q)
        return [(a, n, q) for a, (n, q) in out.items()]

    def _evaluate(self, state, root_history, path, obs, depth) -> float:
        """The rollout value of a node the fast loop reached (``leaf="rollout"``)."""
        if self._policy.rollout_kind != "heuristic":
            return self._random_rollout(state, root_history + tuple((a, o) for *_, a, o in path), depth)
        return self._heuristic_rollout(state, obs.z, depth)

    def _simulate(self, state, history, root, parent, observation, depth):
        if depth > self._max_depth_:
            if self._leaf_value is not None:
                return self._leaf_value(state, history)
            if self._horizon > depth:
                return self._rollout(state, history, root, depth)
        return pomdp_py.POUCT._simulate(self, state, history, root, parent, observation, depth)

    def _rollout(self, state, history, root, depth):
        """Σ_k γ^k R(s_k, a_k) along the rollout policy, from ``depth`` up to ``max_depth + rollout_depth``.

        With ``leaf="value"`` a new node is valued by the belief heuristic
        instead (:meth:`SearchPolicyModel.leaf_value`): no sampling, so no
        variance from the rollout.
        """
        if self._leaf_value is not None:
            return self._leaf_value(state, history)
        if self._policy.rollout_kind != "heuristic":
            return self._random_rollout(state, history, depth)
        return self._heuristic_rollout(state, history[-1][1].z if history else -2, depth)

    def _heuristic_rollout(self, state, last_z: int, depth: int) -> float:
        """The heuristic rollout from ``state``, the last observation's z being ``last_z``."""
        if state.found:
            return 0.0
        pick, look = self._policy.rollout_step, self._O.sample_look
        detect, find, look_action = self._policy.detection_update, self._policy.actions.find, self._policy.actions.look
        next_pose, R = self._T.next_pose, self._R
        r_move, r_look, r_win, r_lose = R.move, R.look, R.success, R.failure
        gamma, horizon = self._gamma, self._horizon
        pose, target = state.pose, state.target
        post = None  # the rollout's belief over candidate cells, after its first detection
        total, disc = 0.0, 1.0
        track = self._policy.track_looks
        spent = set(self._policy.spent_views) | set(state.looked) if track else None
        while depth < horizon:
            if last_z >= 0 or (post is not None and last_z == -1):
                post, cell = detect(post, pose, last_z)
                if cell >= 0:
                    a = find(cell)
                elif track and pose in spent:  # looking again here would repeat: move on
                    a = pick(pose, last_z, True)
                else:
                    a = look_action
            else:
                a = pick(pose, last_z, True) if track and pose in spent else pick(pose, last_z)
            kind = a.kind
            if kind == MOVE:
                pose = next_pose[pose * 4 + a.arg]
                total += disc * r_move
                last_z = -2
            elif kind == LOOK:
                total += disc * r_look
                if track:
                    if pose in spent:
                        last_z = -2  # a repeated view: no information
                    else:
                        spent.add(pose)
                        last_z = look(pose, target).z
                else:
                    last_z = look(pose, target).z
            elif a.arg == target:  # FIND at o_d: the episode ends
                return total + disc * r_win
            else:
                total += disc * r_lose
                last_z, post = -3, None
            disc *= gamma
            depth += 1
        return total

    def _random_rollout(self, state, history, depth):
        T, Om, R, policy = self._T, self._O, self._R, self._policy
        gamma, horizon = self._gamma, self._horizon
        total, disc = 0.0, 1.0
        while depth < horizon and not state.found:
            a = policy.rollout(state, history)
            nxt = T.sample(state, a)
            total += disc * R.sample(state, a, nxt)
            history = history + ((a, Om.sample(nxt, a)),)
            disc *= gamma
            depth += 1
            state = nxt
        return total



class _ArrayTree:
    """The compiled search's tree: V-nodes and Q-nodes as flat arrays (see :mod:`.compiled`)."""

    def __init__(self, cap_v: int, cap_q: int):
        self.counts = np.zeros(2, dtype=np.int64)  # V-nodes used, Q-nodes used
        self.v_visits, self.v_obs, self.v_next, self.v_firstq, self.v_nq = (
            np.zeros(cap_v, dtype=np.int64) for _ in range(5))
        self.q_kind, self.q_arg, self.q_n, self.q_child = (np.zeros(cap_q, dtype=np.int64) for _ in range(4))
        self.q_val = np.zeros(cap_q, dtype=np.float32)  # pomdp_py keeps Q values as C floats
        self.root_actions: list = []
        self.history: tuple = ()
        self.binned, self.n_bins = False, 1  # how the observation keys of v_obs read (compiled.decode_obs)

    def arrays(self):
        """The arrays as the kernel's :class:`.compiled.Tree` (rebuilt after each grow)."""
        from .compiled import Tree

        return Tree(self.counts, self.v_visits, self.v_obs, self.v_next, self.v_firstq, self.v_nq, self.q_kind,
                    self.q_arg, self.q_n, self.q_val, self.q_child)

    def grow(self, max_children: int) -> None:
        """Double the V-node arrays and add room for as many new V-nodes' children to the Q-node arrays."""
        n_v = self.v_visits.size
        for name in ("v_visits", "v_obs", "v_next", "v_firstq", "v_nq"):
            setattr(self, name, np.concatenate([getattr(self, name), np.zeros_like(getattr(self, name))]))
        extra = max(self.q_kind.size, n_v * max_children)
        for name in ("q_kind", "q_arg", "q_n", "q_child", "q_val"):
            a = getattr(self, name)
            setattr(self, name, np.concatenate([a, np.zeros(extra, dtype=a.dtype)]))
