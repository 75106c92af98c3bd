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

**The search loops.** ``search="compiled"`` (what ``search="auto"`` picks
with ``leaf="value"`` and no tree reuse) runs the simulations as one numba
kernel over array copies of the tables (:mod:`.compiled`);
``search="pomdp_py"`` (``auto``'s choice for rollouts and tree reuse) runs
pomdp_py 1.3.5's own loop, whose ``agent.tree``, ``update`` (tree reuse) and
``argmax`` this class uses unchanged. tests/planners/test_pouct_search.py
checks that the two grow the same tree. A third loop, the same algorithm as
Python over pomdp_py's nodes, ran 0.9–1.8× pomdp_py's loop and 1/8–1/18 of
the compiled one, so it is not kept (docs/planners/pouct.md "Search loops").

With a deterministic detector (the policy's ``track_looks``) the heuristic
rollout keeps the set of poses looked from (the real belief's spent views,
the tree path's ``state.looked``, its own looks): it does not choose a Look
from a spent pose, and one taken by an ε step costs R_look and observes
nothing.
"""

from __future__ import annotations

import math
import time

import numpy as np
import pomdp_py
from pomdp_py.algorithms.po_uct import QNode, RootVNode, VNode

from .actions import LOOK, MOVE
from .settings import LOOPS as SEARCHES  # PouctPlanner resolves its "auto" to one of these


class LeanPOUCT(pomdp_py.POUCT):
    def __init__(
        self, *, transition, observation, reward, policy, max_depth: int, discount_factor: float,
        rollout_depth: int, leaf: str, search: str, **kw,
    ):
        if search not in SEARCHES:
            raise ValueError(f"unknown search {search!r}; choose one of {', '.join(SEARCHES)}")
        super().__init__(max_depth=max_depth, discount_factor=discount_factor, rollout_policy=policy, **kw)
        if search == "compiled" and leaf != "value":
            raise ValueError("search='compiled' supports leaf='value' only; use search='pomdp_py' for rollouts")
        self.search = search
        self._compiled = search == "compiled"
        self._ctree = None  # the last compiled plan's tree (arrays), see compiled_tree()
        # The compiled loop computes with exactly the values pomdp_py's own loop uses:
        # read back from pomdp_py where it exposes them (value_init, γ are C floats),
        # rounded as it stores them where it does not (the exploration constant).
        self._c = float(self._exploration_f32(kw.get("exploration_const", math.sqrt(2))))
        self._num_sims_ = int(kw.get("num_sims", -1))
        self._time_ = float(kw.get("planning_time", -1.0))
        if self._num_sims_ < 0 and self._time_ < 0:
            self._time_ = 1.0
        self._nvi, self._vi, self._prior = int(self.num_visits_init), float(self.value_init), self.action_prior
        self._leaf_value = policy.leaf_value if leaf == "value" else None
        self._T, self._O, self._R, self._policy = transition, observation, reward, policy
        self._max_depth_ = int(max_depth)
        self._horizon = int(max_depth) + int(rollout_depth)
        self._gamma = float(self.discount_factor)  # the C float pomdp_py multiplies with

    @staticmethod
    def _exploration_f32(c: float) -> float:
        import struct

        return struct.unpack("f", struct.pack("f", float(c)))[0]

    # ------------------------------------------------------------ the loop
    def plan(self, agent):
        self._agent_ = agent  # pomdp_py's own _agent is a C attribute, not visible from Python
        return pomdp_py.POUCT.plan(self, agent)

    def _search(self):
        if self._compiled:
            return self._compiled_search()
        return pomdp_py.POUCT._search(self)

    # ------------------------------------------------------------ the compiled loop
    def _compiled_search(self):
        """pomdp_py's simulations (UCB1 descent, expansion with the ActionPrior, leaf value, backups) run by
        the numba kernel of :mod:`.compiled`.

        The first simulation, which only makes and expands the root, runs
        here (it asks the history-based policy, root bonus included); the
        rest run compiled on array copies of the same tables and of the two
        random streams, which are put back afterwards.
        """
        from . import compiled as K
        from .compiled_exact import mt_state, set_mt_state

        agent = self._agent_
        if agent.tree is not None:
            raise RuntimeError("search='compiled' does not reuse trees; use search='pomdp_py' with tree_reuse")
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
        mt_b, mt_o = mt_state(belief.rng), mt_state(obs_model.rng)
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
        set_mt_state(belief.rng, mt_b)
        set_mt_state(obs_model.rng, mt_o)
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

    def _template(self, actions, preferred) -> list:
        """The (action, visits, value) children pomdp_py's _expand_vnode gives a node, in its insertion order:
        every valid action at (num_visits_init, value_init), then the prior's triples over them."""
        nvi, vi = self._nvi, self._vi
        out = {a: (nvi, vi) for a in actions}
        for a, n, q in preferred:
            out[a] = (n, q)
        return [(a, n, q) for a, (n, q) in out.items()]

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
