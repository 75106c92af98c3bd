"""``search: compiled`` for N ≤ 4 targets: the PO-UCT simulations of several independent objects.

The model is docs/design.md §9's, as in MOS (Wandzel et al., 2019): the
targets are independent and static, so the state is s = (o_1, …, o_n, r),
one root state is drawn per simulation with each unfound target's cell
drawn from its own exact belief,

    o_k ~ b_k        (k = 1 … n, independently; bisection on b_k's CDF)

and a Look from r yields one observation per target still unfound in the
simulation, each drawn from the same planning sensor model as one target's
(:mod:`.sensor`; static fan sensor §4, or the evidence model §4b):

    z_k ~ p(z | o_k, r)      the tree's edge is the tuple (z_1, …, z_n)

Find(c) is judged for the unfound target the node's belief puts most
likely at c (lowest k on ties, §9's rule),

    k*(c) = argmax_{k unfound} b_k(c | the simulated looks and Finds so far)

where b_k(c | ·) is the single-target posterior of :mod:`.compiled` over
target k's own observations (its z_k of each Look, its failed Finds, and
the cells where other targets were found, which it cannot hold). A right
Find earns R_find and removes k* from the unfound set; a wrong one earns
R_fail. The simulated episode ends (reward 0 ever after) when every target
is found or when the wrong Finds reach the episode's limit (the task's N).

Tree policy, expansion, leaf value and backups are :mod:`.compiled`'s with
the one-target numbers replaced by sums over the unfound set u:

* view mass m_u(q) = Σ_{k ∈ u} m_k(q), m_k updated by target k's looks;
* Look's value R_look + γ · m_u(q) · ε_TPR · S, and V_u, the value of
  walking to the best view, by value iteration per unfound set u (at most
  2⁴ = 16 sets; :func:`.values.view_values` runs them as one array);
* Find's prior Q = b_{k*}(c) R_find + (1 − b_{k*}(c)) R_fail.

With n = 1 every formula is the single-target one. The planner uses
:mod:`.compiled` itself when one target is left (the same tree as a
search for one target, bit for bit).

Speed. Everything a simulation runs is compiled without reference counts
(``_nrt=False``, :mod:`.compiled`'s "Reference counts"; only
:func:`simulate_multi`, which allocates the scratch arrays, keeps them), and
a Look's children are found through an open-addressing index of the
(Q-node, observation key) edges (:func:`new_edge_index`) rather than by
walking the sibling list: a Look's observation is a tuple of n
observations, so the root's Look has hundreds of children (662 in 2,000
simulations of benchmarks/bench_multi_target_pouct.py, a walk of 325 nodes
a simulation). Neither changes the tree: the same nodes, visits, values and
random draws as the sibling walk with reference counts.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit

from .compiled import (
    FIND,
    FOUND,
    LOOK,
    MOVE,
    NONE,
    NOT_FOUND,
    _add_q,
    _backup,
    _contains,
    _find_prob,
    _posterior,
    _sample_look_at,
    _view_mass,
    obs_key,
    ucb_child,
    view_index,
)
from .compiled_exact import _random


class MultiTables(NamedTuple):
    """The belief tables of one plan for n targets (k = 0 … n − 1 the unfound targets, in index order)."""

    n: int
    wrong_left: int  # wrong Finds the episode still allows: the simulated episode ends at the last one
    gamma: float  # the policy's γ and the rewards its heuristic values use
    move: float
    look: float
    find: float
    fail: float
    S: float  # the value of a true detection (values.py)
    next_pose: np.ndarray  # int64 (n_poses · 4,): T(p, d)
    mass: np.ndarray  # float64 (n, n_poses): m_k(q) = b_k(V(q))
    V: np.ndarray  # float64 (2ⁿ, n_poses): V_u, row u = the bit mask of the unfound targets
    Vmove: np.ndarray  # float64 (2ⁿ, n_poses): the best Move's value under u
    probs: np.ndarray  # float64 (n, n_cells): b_k(c) at the root
    base_cells: np.ndarray  # int64: the root's Find candidates, in action order
    spent: np.ndarray  # bool (n_poses,): poses the real belief has looked from (track)
    cdf: np.ndarray  # float64: the root CDFs of b_k over its non-zero cells, one after the other
    cells: np.ndarray  # int64: those cells
    cdf_off: np.ndarray  # int64 (n + 1,): target k's CDF is cdf[cdf_off[k]:cdf_off[k + 1]]
    code_base: int  # the radix of the Look key: one target's observation code lies in [0, code_base)
    code_off: int  # added to a target's obs_key to make its code non-negative


@njit(cache=True, nogil=True, _nrt=False)
def look_key(H, M, zs, bs, u):
    """The tree key of a Look's observation tuple: Σ_k code_k · base^k, code_k = obs_key(z_k, b_k) + offset
    (a target already found contributes the code of NONE)."""
    key = 0
    mul = 1
    for k in range(H.n):
        if u & (1 << k):
            code = obs_key(zs[k], bs[k], M.binned, M.n_bins) + H.code_off
        else:
            code = NONE + H.code_off
        key += code * mul
        mul *= H.code_base
    return key


@njit(cache=True, nogil=True, _nrt=False)
def _unfound_mass(M, H, p, u, track, looks_q, looks_z, looks_b, n_looks):
    """m_u(p) = Σ_{k ∈ u} m_k(p), each after target k's looks from p since the root (track: the root's)."""
    m = 0.0
    for k in range(H.n):
        if u & (1 << k):
            if track:
                m += H.mass[k, p]
            else:
                m += _view_mass(M, p, H.mass[k], looks_q, looks_z[k], looks_b[k], n_looks)
    return m


@njit(cache=True, nogil=True, _nrt=False)
def _leaf(M, H, p, u, done, spent, track, looks_q, looks_z, looks_b, n_looks):
    """max(look here, walk on) under the unfound set u; 0 once the simulated episode has ended."""
    if done:
        return 0.0
    walk = H.Vmove[u, p]
    if track and spent:
        return walk
    m = _unfound_mass(M, H, p, u, track, looks_q, looks_z, looks_b, n_looks)
    look = H.look + H.gamma * m * M.tpr * H.S
    return look if look > walk else walk


@njit(cache=True, nogil=True, _nrt=False)
def _posteriors(M, H, u, looks_q, looks_z, looks_b, n_looks, w, pos, post):
    """Each unfound target's posterior after its own looks (:func:`.compiled._posterior`: mode, q0, the
    lumped likelihood, the normaliser, as rows of ``post``; its weights in row k of ``w``)."""
    for k in range(H.n):
        if u & (1 << k):
            mode, q0, rest_lik, tot = _posterior(M, looks_q, looks_z[k], looks_b[k], n_looks, H.probs[k],
                                                 H.mass[k], w[k], pos)
            post[k, 0], post[k, 1], post[k, 2], post[k, 3] = mode, q0, rest_lik, tot


@njit(cache=True, nogil=True, _nrt=False)
def _owner(M, H, c, u, looks_q, looks_z, looks_b, failed, n_failed, w, post):
    """(k*, b_{k*}(c)): the unfound target most likely at c after the simulated history (lowest k on ties),
    from the posteriors :func:`_posteriors` left in ``post`` and ``w``."""
    best_k, best_b = -1, -1.0
    for k in range(H.n):
        if not u & (1 << k):
            continue
        b = _find_prob(M, c, int(post[k, 0]), int(post[k, 1]), post[k, 2], post[k, 3], looks_q, looks_z[k],
                       looks_b[k], failed[k], n_failed[k], H.probs[k], w[k])
        if b > best_b:
            best_k, best_b = k, b
    return best_k, best_b


@njit(cache=True, nogil=True, _nrt=False)
def _expand_multi(S, H, M, T, owner, v, p, u, done, spent, looks_q, looks_z, looks_b, n_looks, failed, n_failed,
                  w, pos, post):
    """A new node's actions at their prior values (or at visits_init, value_init): Moves, Look, Find at the
    root's candidates and at every target's detections since the root; every action at 0 once done."""
    prior, vi = S.prior, S.value_init
    g = H.gamma
    n = S.prior_visits if prior else S.visits_init
    T.v_firstq[v] = T.counts[1]
    for d in range(4):
        nxt = H.next_pose[p * 4 + d]
        if S.prune and nxt == p:
            continue
        if done:
            val = 0.0 if prior else vi
        else:
            val = H.move + g * H.V[u, nxt] if prior else vi
        _add_q(T, MOVE, d, n, val)
    if not done and not (spent and S.prune):
        look_ok = True
        if M.futile_mass > 0.0:
            look_ok = _unfound_mass(M, H, p, u, S.track, looks_q, looks_z, looks_b, n_looks) >= M.futile_mass
        if look_ok:
            if not prior:
                val = vi
            elif spent:
                val = H.look + g * H.Vmove[u, p]
            else:
                val = H.look + g * _unfound_mass(M, H, p, u, S.track, looks_q, looks_z, looks_b, n_looks) * M.tpr * H.S
            _add_q(T, LOOK, -1, n, val)
    if done:
        T.v_nq[v] = T.counts[1] - T.v_firstq[v]
        return
    _posteriors(M, H, u, looks_q, looks_z, looks_b, n_looks, w, pos, post)  # every Find's owner needs them
    base = H.base_cells
    nb = base.size
    for i in range(nb + n_looks * H.n):
        if i < nb:
            c = base[i]
        else:
            j = i - nb
            c = looks_z[j % H.n, j // H.n]  # look by look, target by target
            if c < 0 or _contains(base, nb, c):
                continue
            dup = False
            for jj in range(j):
                if looks_z[jj % H.n, jj // H.n] == c:
                    dup = True
                    break
            if dup:
                continue
        k, b = _owner(M, H, c, u, looks_q, looks_z, looks_b, failed, n_failed, w, post)
        owner[T.counts[1]] = k  # the target this node's Find(c) is judged for: fixed by the node's history
        _add_q(T, FIND, c, n, b * H.find + (1.0 - b) * H.fail if prior else vi)
    T.v_nq[v] = T.counts[1] - T.v_firstq[v]


@njit(cache=True, nogil=True)
def expand_root(S, H, M, T, owner, w, pos):
    """Make V-node 0, the root, and expand it (the search's first simulation)."""
    n = H.n
    L = S.max_depth + 2
    looks_q = np.empty(L, np.int64)
    looks_z = np.empty((n, L), np.int64)
    looks_b = np.empty((n, L), np.int64)
    failed = np.empty((n, L), np.int64)
    n_failed = np.zeros(n, np.int64)
    T.counts[0], T.counts[1] = 1, 0
    T.v_visits[0], T.v_obs[0], T.v_next[0] = S.visits_init, -99, -1
    p = S.root_pose
    _expand_multi(S, H, M, T, owner, 0, p, (1 << n) - 1, False, S.track and H.spent[p], looks_q, looks_z, looks_b, 0,
                  failed, n_failed, w, pos, np.zeros((n, 4)))


@njit(cache=True, nogil=True, _nrt=False)
def _draw_targets(H, mt_belief, targets):
    """A simulation's root state: o_k ~ b_k for every target, independently (bisection on b_k's root CDF)."""
    for k in range(H.n):
        lo0, hi0 = H.cdf_off[k], H.cdf_off[k + 1]
        u01 = _random(mt_belief)
        lo, hi = lo0, hi0
        while lo < hi:
            mid = (lo + hi) // 2
            if u01 < H.cdf[mid]:
                hi = mid
            else:
                lo = mid + 1
        targets[k] = H.cells[lo if lo < hi0 else hi0 - 1]


@njit(cache=True, nogil=True, _nrt=False)
def _find_step(S, H, k, c, targets, u, wrong, failed, n_failed):
    """A simulated Find(c) judged for target k (the node's owner). Right: R_win, k leaves the unfound set u
    and c becomes a cell no other target can hold. Wrong: R_lose, c a cell k cannot hold, one more wrong
    Find. Returns (reward, observation, u, wrong, done)."""
    if targets[k] == c:
        r = S.r_win
        u &= ~(1 << k)
        for j in range(H.n):  # the targets lie in distinct cells: no other one is here
            if u & (1 << j):
                failed[j, n_failed[j]] = c
                n_failed[j] += 1
        obs = FOUND
        done = u == 0
    else:
        r = S.r_lose
        failed[k, n_failed[k]] = c
        n_failed[k] += 1
        wrong += 1
        obs = NOT_FOUND
        done = wrong >= H.wrong_left
    return r, obs, u, wrong, done


@njit(cache=True, nogil=True, _nrt=False)
def _edge_slot(edges, q, obs):
    """The row of edge (Q-node q, observation key obs) in the open-addressing table ``edges`` (rows: q, obs,
    child V-node; q = −1 an empty row): the row holding it, or the empty row where it goes. The table has
    at least twice as many rows as the tree has V-nodes, so it always has an empty row."""
    mask = edges.shape[0] - 1
    h = q * 1000003 + obs  # int64 arithmetic wraps: only the bits matter
    h = (h ^ (h >> 29)) * -7046029254386353131  # × 0x9E3779B97F4A7C15 (as int64)
    i = (h ^ (h >> 32)) & mask
    while True:
        eq = edges[i, 0]
        if eq < 0 or (eq == q and edges[i, 1] == obs):
            return i
        i = (i + 1) & mask


@njit(cache=True, nogil=True, _nrt=False)
def edge_index(T, edges):
    """Fill ``edges`` (every row −1 on entry; rows a power of two ≥ 2 · V-node capacity) with every Look's
    children: after the tree's arrays grew, the index of the grown tree."""
    for q in range(T.counts[1]):
        if T.q_kind[q] == LOOK:
            child = T.q_child[q]
            while child >= 0:
                i = _edge_slot(edges, q, T.v_obs[child])
                edges[i, 0], edges[i, 1], edges[i, 2] = q, T.v_obs[child], child
                child = T.v_next[child]


def new_edge_index(T):
    """An index of the Look edges of tree ``T`` (:class:`.compiled.Tree`), sized for its V-node capacity."""
    rows = 1 << int(2 * T.v_visits.size - 1).bit_length()
    edges = np.full((rows, 3), -1, dtype=np.int64)
    edge_index(T, edges)
    return edges


@njit(cache=True, nogil=True)
def simulate_multi(n_todo, max_children, S, H, M, T, owner, mt_belief, mt_obs, w, pos, edges):
    """Run up to ``n_todo`` simulations from the root (V-node 0); returns how many ran (see the module
    docstring; UCB1, expansion and backups as :func:`.compiled.simulate`). ``edges`` indexes the Looks'
    children (:func:`new_edge_index`). This allocates the scratch arrays; :func:`_simulations` runs."""
    n = H.n
    L = S.max_depth + 2
    path_v = np.empty(L, np.int64)
    path_q = np.empty(L, np.int64)
    path_r = np.empty(L, np.float64)
    looks_q = np.empty(L, np.int64)
    looks_z = np.empty((n, L), np.int64)
    looks_b = np.empty((n, L), np.int64)
    failed = np.empty((n, L), np.int64)  # per target: cells it cannot hold (its wrong Finds, others' found cells)
    n_failed = np.zeros(n, np.int64)
    looked = np.empty(L, np.int64)
    targets = np.empty(n, np.int64)
    zs = np.empty(n, np.int64)
    bs = np.empty(n, np.int64)
    post = np.zeros((n, 4))  # per target: its posterior's (mode, q0, lumped likelihood, normaliser)
    return _simulations(n_todo, max_children, S, H, M, T, owner, mt_belief, mt_obs, w, pos, edges, path_v, path_q,
                        path_r, looks_q, looks_z, looks_b, failed, n_failed, looked, targets, zs, bs, post)


@njit(cache=True, nogil=True, _nrt=False)
def _simulations(n_todo, max_children, S, H, M, T, owner, mt_belief, mt_obs, w, pos, edges, path_v, path_q, path_r,
                 looks_q, looks_z, looks_b, failed, n_failed, looked, targets, zs, bs, post):
    """The simulations of :func:`simulate_multi`, over its scratch arrays (no reference counts: this and
    everything it calls allocate nothing; docs/planners/pouct.md, "Speed")."""
    max_depth, track, c, gamma = S.max_depth, S.track, S.c, S.gamma_tree
    n = H.n
    full = (1 << n) - 1
    done_sims = 0
    while done_sims < n_todo:
        if T.counts[0] + 1 > T.v_visits.size or T.counts[1] + max_children > T.q_kind.size:
            break
        _draw_targets(H, mt_belief, targets)  # o_k ~ b_k, independently
        pose, u, wrong, done, repeat = S.root_pose, full, 0, False, False
        n_looked = n_looks = 0
        for k in range(n):
            n_failed[k] = 0
        node, depth = 0, 0
        value = 0.0
        while True:
            best_i = ucb_child(T, node, c)  # UCB1 as pomdp_py's
            kind, arg = T.q_kind[best_i], T.q_arg[best_i]
            r = 0.0
            if kind == MOVE:
                if not done:
                    r = S.r_move
                    pose = H.next_pose[pose * 4 + arg]
                    repeat = False
                obs = NONE
            elif kind == LOOK:
                obs = NONE
                if not done:
                    r = S.r_look
                    informative = True
                    if track:
                        if repeat:
                            informative = False
                        elif H.spent[pose] or _contains(looked, n_looked, pose):
                            repeat = True
                            informative = False
                        else:
                            looked[n_looked] = pose
                            n_looked += 1
                    if informative:
                        for k in range(n):
                            if u & (1 << k):
                                zs[k], bs[k] = _sample_look_at(M, pose, view_index(M, pose, targets[k]), mt_obs)
                            else:
                                zs[k], bs[k] = NONE, -1
                        obs = look_key(H, M, zs, bs, u)
                        looks_q[n_looks] = pose
                        for k in range(n):
                            looks_z[k, n_looks], looks_b[k, n_looks] = zs[k], bs[k]
                        n_looks += 1
            else:
                if done:
                    obs = FOUND
                else:
                    r, obs, u, wrong, done = _find_step(S, H, owner[best_i], arg, targets, u, wrong, failed, n_failed)
            path_v[depth], path_q[depth], path_r[depth] = node, best_i, r
            depth += 1
            spent = track and (H.spent[pose] or _contains(looked, n_looked, pose))
            if depth > max_depth:
                value = _leaf(M, H, pose, u, done, spent, track, looks_q, looks_z, looks_b, n_looks)
                break
            if kind == LOOK:  # a Look has up to (|V| + 1)ⁿ children (hundreds): found through the index
                slot = _edge_slot(edges, best_i, obs)
                child = edges[slot, 2]
            else:
                slot = -1
                child = T.q_child[best_i]
                while child >= 0 and T.v_obs[child] != obs:
                    child = T.v_next[child]
            if child < 0:
                child = T.counts[0]
                T.counts[0] = child + 1
                T.v_visits[child], T.v_obs[child], T.v_next[child] = S.visits_init, obs, T.q_child[best_i]
                T.q_child[best_i] = child
                if slot >= 0:
                    edges[slot, 0], edges[slot, 1], edges[slot, 2] = best_i, obs, child
                _expand_multi(S, H, M, T, owner, child, pose, u, done, spent, looks_q, looks_z, looks_b, n_looks, failed,
                              n_failed, w, pos, post)
                value = _leaf(M, H, pose, u, done, spent, track, looks_q, looks_z, looks_b, n_looks)
                break
            node = child
        _backup(T, path_v, path_q, path_r, depth, value, gamma)
        done_sims += 1
    return done_sims
