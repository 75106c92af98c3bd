"""PO-UCT for several targets (docs/design.md §9): one plan's tables and the compiled search over them.

:func:`plan_multi` is what :meth:`.planner.PouctPlanner.plan` runs when the
agent hands it a :class:`lcom.model.factored.FactoredBelief` with two to
four unfound targets. It builds, from the real per-target beliefs b_k:

* each b_k's CDF over its non-zero cells (the root sampler, one draw per
  target per simulation, from the planner's root-belief stream);
* the view masses m_k(q) = b_k(V(q)) and, for every set u of targets still
  unfound in a simulation, the value tables V_u (:func:`.values.view_values`
  on Σ_{k ∈ u} m_k);
* the Find candidates: for each unfound target, its ``find_top_k`` most
  probable cells holding at least ``find_min_prob`` (in target order, each
  cell once);

then runs :func:`.compiled_multi.simulate_multi` with the planner's
settings, sensor model and random streams, and returns the root action of
highest value (the first of the largest, as pomdp_py's argmax). The model
itself is in :mod:`.compiled_multi`'s docstring.
"""

from __future__ import annotations

import time

import numpy as np

from .actions import FIND, LOOK, MOVE
from .settings import MAX_TARGETS
from .values import view_masses, view_values

#: the V-nodes a tree starts with under a time budget and under a simulation budget (it grows as needed)
NODES_TIMED, NODES_COUNTED = 4096, 1 << 16


def unfound_sets(n: int) -> np.ndarray:
    """(2ⁿ, n) 0/1: row u says which of the n targets the bit mask u holds."""
    return ((np.arange(1 << n)[:, None] >> np.arange(n)[None, :]) & 1).astype(np.float64)


def _root_cdfs(probs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Each row's CDF over its non-zero cells (last entry 1, as RootBelief.set), concatenated, and offsets."""
    cdfs, cells, off = [], [], [0]
    for row in probs:
        nz = np.flatnonzero(row > 0)
        if nz.size == 0:
            raise ValueError("a target's belief has no mass on any cell; the planner has nothing to search for")
        cdf = np.cumsum(row[nz])
        cdf = cdf / cdf[-1]
        cdf[-1] = 1.0
        cdfs.append(cdf)
        cells.append(nz.astype(np.int64))
        off.append(off[-1] + nz.size)
    return np.concatenate(cdfs), np.concatenate(cells), np.asarray(off, dtype=np.int64)


def find_candidates(belief, unfound, k: int, min_prob: float, width: int) -> list[int]:
    """The root's Find cells: each unfound target's k most probable cells with b_i(c) ≥ min_prob, each once."""
    out: list[int] = []
    for i in unfound:
        b = belief.beliefs[i]
        for x, y in b.top_k(k):
            c = y * width + x
            if b.probs[c] >= min_prob and c not in out:
                out.append(c)
    return out


def reachable_poses(next_pose: list, pose: int, steps: int) -> set:
    """The poses within ``steps`` Moves of ``pose`` (where a tree Look can happen)."""
    frontier, seen = {pose}, {pose}
    for _ in range(steps):
        frontier = {q for p in frontier for q in next_pose[p * 4: p * 4 + 4]} - seen
        seen |= frontier
    return seen


def plan_multi(planner, belief, pose_index: int, wrong_so_far: int):
    """PO-UCT over the unfound targets of ``belief`` (a FactoredBelief) from pose index ``pose_index``.

    Returns the root's best planner action; sets ``planner.last_num_sims`` and ``planner.last_root``
    ((core action, visits, value, the target a Find is judged for or None) of every root action, in the
    tree's order).
    """
    from . import compiled as K
    from . import compiled_multi as KM
    from .compiled_exact import mt_state, set_mt_state
    from .search import _ArrayTree

    clock = time.perf_counter
    start = clock()
    t, policy, pouct, cfg = planner._tables, planner._policy, planner._pouct, planner.config
    unfound = belief.unfound()
    n = len(unfound)
    if not 2 <= n <= MAX_TARGETS:
        raise ValueError(f"planner=pouct plans for 2 to {MAX_TARGETS} unfound targets at once, got {n}")
    probs = np.stack([np.asarray(belief.beliefs[i].probs, dtype=np.float64) for i in unfound])
    base = find_candidates(belief, unfound, cfg.find_top_k, cfg.find_min_prob, t.width)
    track = bool(policy.track_looks)
    spent_set = frozenset(t.pose_index(q) for q in belief.looked) if track else frozenset()
    policy.spent_views = spent_set  # view_values reads it (as set_root sets it for one target)
    mass = view_masses(t.problem.fan, probs)  # (n, n_poses)
    g = policy.gamma
    S_val = policy.leaf_scale * (g * policy.r_look + g * g * policy.r_find)
    V, Vmove = view_values(policy, unfound_sets(n) @ mass, S_val)
    cdf, cells, off = _root_cdfs(probs)
    spent = np.zeros(t.n_poses, dtype=np.bool_)
    if spent_set:
        spent[list(spent_set)] = True
    n_bins = int(policy.sensor.n_bins)
    code_off = 4 + n_bins  # obs_key's smallest value, a NULL of the last bin, is −4 − n_bins
    code_base = t.n_cells * n_bins + code_off
    if code_base ** n >= 2 ** 63:
        raise ValueError(f"a Look's observation key for {n} targets on {t.n_cells} cells × {n_bins} bins does not "
                         "fit 64 bits; plan fewer targets at once (multi=sequential)")
    t.ensure_rowsums(reachable_poses(t.next_pose, pose_index, pouct._max_depth_))
    M = policy.sensor._replace(rs_off=t.rowsum_off, rs_pool=t.rowsum_pool)  # with the row sums pooled so far
    R, prior = pouct._R, pouct._prior
    S = K.SearchConsts(
        root_pose=int(pose_index), max_depth=pouct._max_depth_, track=track, prune=bool(policy.prune_noops),
        prior=prior is not None, prior_visits=0 if prior is None else int(prior.visits), visits_init=pouct._nvi,
        value_init=pouct._vi, c=pouct._c, gamma_tree=pouct._gamma, r_move=float(R.move), r_look=float(R.look),
        r_win=float(R.success), r_lose=float(R.failure),
    )
    H = KM.MultiTables(
        n=n, wrong_left=max(1, len(belief) - int(wrong_so_far)), gamma=g, move=policy.r_move, look=policy.r_look,
        find=policy.r_find, fail=policy.r_fail, S=float(S_val), next_pose=t.next_pose_array.ravel(), mass=mass,
        V=V, Vmove=Vmove, probs=probs, base_cells=np.asarray(base, dtype=np.int64), spent=spent, cdf=cdf,
        cells=cells, cdf_off=off, code_base=int(code_base), code_off=int(code_off),
    )
    n_sims, budget = pouct._num_sims_, pouct._time_
    by_sims = n_sims > 0
    todo = n_sims - 1 if by_sims else 1 << 62  # the root's expansion is the first simulation (as pomdp_py counts)
    chunk = todo if by_sims else 256
    max_children = 5 + len(base) + (pouct._max_depth_ + 1) * n
    cap_v = min(todo, NODES_TIMED if not by_sims else NODES_COUNTED) + 1
    tree = _ArrayTree(cap_v, max_children * cap_v)
    owner = np.full(tree.q_kind.size, -1, dtype=np.int64)  # per Q-node: the target its Find is judged for
    w = np.empty((n, max(t.max_view, 1)))
    pos = np.full(t.n_cells, -1, dtype=np.int64)
    KM.expand_root(S, H, M, tree.arrays(), owner, w, pos)
    edges = KM.new_edge_index(tree.arrays())
    mt_b, mt_o = mt_state(planner._root.rng), mt_state(pouct._O.rng)
    count, elapsed = 1, clock() - start
    while todo > 0 and (by_sims or elapsed <= budget):
        if tree.counts[0] + 1 > tree.v_visits.size or tree.counts[1] + max_children > tree.q_kind.size:
            tree.grow(max_children)
            owner = np.concatenate([owner, np.full(tree.q_kind.size - owner.size, -1, dtype=np.int64)])
            edges = KM.new_edge_index(tree.arrays())
        ran = KM.simulate_multi(min(chunk, todo), max_children, S, H, M, tree.arrays(), owner, mt_b, mt_o, w, pos, edges)
        if ran <= 0:
            raise RuntimeError(f"the compiled search made no progress (tree counts {tree.counts.tolist()})")
        count += ran
        todo -= ran
        elapsed = clock() - start
    set_mt_state(planner._root.rng, mt_b)
    set_mt_state(pouct._O.rng, mt_o)
    acts = planner._actions
    nq = int(tree.v_nq[0])

    def action(i):
        kind, arg = int(tree.q_kind[i]), int(tree.q_arg[i])
        return acts.moves[arg] if kind == MOVE else acts.look if kind == LOOK else acts.find(arg)

    planner.last_root = [(action(i).core, int(tree.q_n[i]), float(tree.q_val[i]),
                          unfound[owner[i]] if tree.q_kind[i] == FIND else None) for i in range(nq)]
    planner.last_num_sims = count
    planner.last_tree = (tree, owner)  # for inspection: the arrays of .compiled.Tree and each Q-node's judged target
    return action(int(np.argmax(tree.q_val[:nq])))
