"""``search: compiled``: the PO-UCT simulations of :mod:`.search` compiled with numba.

pomdp_py 1.3.5's POUCT step for step, as :class:`.search.LeanPOUCT` runs it
through pomdp_py's own loop (tests/planners/test_pouct_search.py checks that
the two grow the same tree, bit for bit): UCB1 ``Q + c·√(ln(N + 1) / n)``
with pomdp_py's float32 running best, unvisited actions first, ties to the
first child; the generative step of the search POMDP (docs/design.md §2)
with the planning sensor model of :mod:`.sensor` (the static fan sensor,
§4, or the evidence model with binned confidence, §4b); node expansion
with the HeuristicPrior; the belief-based leaf value; the backups
``Q ← Q + (G − Q) / n`` stored as pomdp_py stores them (C float).

The kernel's inputs are named structures: :class:`SearchConsts`
(settings and R), :class:`BeliefTables` (the policy's values of one plan),
:class:`.sensor.PlanningSensor` (the sensor) and :class:`Tree` (the tree's
arrays). The tree lives in flat numpy arrays instead of pomdp_py
``VNode``/``QNode`` objects, so that one simulation is a few microseconds of
machine code:

* a V-node holds its visits, its observation key and a contiguous block of
  Q-nodes (its actions, in pomdp_py's ``_expand_vnode`` order); a Q-node
  holds its action (kind, arg), visits, value (float32, as pomdp_py's
  ``cdef float``) and the head of its list of child V-nodes (one per
  observation seen, searched linearly: a Look has a handful);
* the two ``random.Random`` streams the Python models draw from (the root
  belief's and the observation model's) are copied in as MT19937 states,
  advanced with CPython's own generator (:mod:`.compiled_exact`) and copied
  back: a compiled plan draws the numbers the Python loop would;
* sums follow numpy's and Python's orders (numpy's pairwise ``sum`` for the
  multi-look posterior weights, left-to-right elsewhere), and every table
  (fan views, ``exp(−d²/2σ)``, the Gaussian row sums, the value tables of
  :meth:`.policy.SearchPolicyModel.set_root`) is the very array the Python
  models read.

Supported: ``leaf="value"``, with or without the action prior (any
``prior_bonus``: the root is expanded in Python), simulated or deterministic
detectors (``track_looks``), the static and the evidence planning model
(futile Looks pruned as :class:`.evidence.EvidencePolicyModel` prunes them),
budget by simulations or time. Rollouts and tree reuse are refused with
``search=compiled`` (the planner names ``search=pomdp_py``).

What a simulation calls every time (UCB1, a Look, the leaf value, a node's
expansion) and a cell's place in a view are inlined (numba IR,
``inline="always"``): a call increfs and decrefs every array of the
structures it passes (``M`` alone holds 16), an atomic operation each
(docs/planners/pouct.md, "Speed").

Reference counts. The helpers that are called rather than inlined (the
posteriors, the Find probabilities, the view masses, the TP Gaussian) are
compiled without numba's reference counting (``_nrt=False``): they allocate
nothing and keep no array past their return, so the counts did nothing but
cost. With them, every call increfs and decrefs each array of the
structures it is passed, and so does every read of a structure's array
inside a loop (``M.indices[i]``): ``view_index`` ran 250 ns a call that
way, 20 ns with the array bound once, and the several-target loop
(:mod:`.compiled_multi`, compiled the same way throughout) ran at a third
of its present speed. A function that allocates (the ``simulate`` loops'
scratch arrays, ``pairwise_sum``) keeps the counts; one without the flag
inherits its first caller's.

numba is imported here and in :mod:`.compiled_exact` (every plan's view
masses) when a plan runs, not when the plugins are listed. The first plan of
a process compiles the kernel (or loads it from numba's on-disk cache).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from .compiled_exact import _random, pairwise_sum

MOVE, LOOK, FIND = 0, 1, 2
NULL, NONE, NOT_FOUND, FOUND = -1, -2, -3, -4


# ---------------------------------------------------------------- UCB1
@njit(cache=True, nogil=True, inline="always")
def ucb_child(T, node, c):
    """The Q node UCB1 picks under V node ``node``: exactly pomdp_py's _ucb, with its float32 running best
    (an unvisited child first, in order)."""
    first, nq = T.v_firstq[node], T.v_nq[node]
    ln = math.log(T.v_visits[node] + 1)
    best_i = -1
    best = -np.inf
    for i in range(first, first + nq):
        nv = T.q_n[i]
        if nv == 0:
            return i
        val = T.q_val[i] + c * math.sqrt(ln / nv)
        if val > best:
            best_i = i
            best = np.float64(np.float32(val))
    return best_i


# ---------------------------------------------------------------- the plan's constants, by name
class SearchConsts(NamedTuple):
    """The constants of one plan's tree search (pomdp_py's POUCT settings and the problem's R)."""

    root_pose: int
    max_depth: int
    track: bool  # deterministic detector: a Look from a pose looked from before observes NONE
    prune: bool  # no Look at a spent pose, no Move that leaves the pose unchanged
    prior: bool  # the HeuristicPrior expands new nodes (else every action at visits_init, value_init)
    prior_visits: int
    visits_init: int
    value_init: float
    c: float  # the UCB1 exploration constant, as pomdp_py's C float
    gamma_tree: float  # the discount pomdp_py's backups multiply by (a C float)
    r_move: float  # R(s, a) of the problem (reward.py)
    r_look: float
    r_win: float
    r_lose: float


class BeliefTables(NamedTuple):
    """The policy's belief values of one plan (:meth:`.policy.SearchPolicyModel.set_root`)."""

    gamma: float  # the policy's γ (heuristic values)
    move: float  # the rewards its heuristic values use
    look: float
    find: float
    fail: float
    S: float  # the value of a true detection (values.py)
    next_pose: np.ndarray  # int64 (n_poses · 4,): T(p, d)
    mass: np.ndarray  # float64 (n_poses,): m(q) = b(V(q))
    V: np.ndarray  # value of walking to the best view and looking there
    Vmove: np.ndarray  # the best Move's value
    probs: np.ndarray  # float64 (n_cells,): the root belief b(c)
    base_cells: np.ndarray  # int64: the root's Find candidates, in action order
    spent: np.ndarray  # bool (n_poses,): poses the real belief has looked from (track)


class Tree(NamedTuple):
    """The search tree in flat arrays (see :class:`.search._ArrayTree`)."""

    counts: np.ndarray  # [V-nodes used, Q-nodes used]
    v_visits: np.ndarray
    v_obs: np.ndarray  # the observation key of the edge into the node (obs_key)
    v_next: np.ndarray  # the next sibling V-node under the same Q-node (−1: none)
    v_firstq: np.ndarray
    v_nq: np.ndarray
    q_kind: np.ndarray
    q_arg: np.ndarray
    q_n: np.ndarray
    q_val: np.ndarray  # float32, as pomdp_py's cdef float
    q_child: np.ndarray  # the first child V-node (−1: none)


# observation keys of the tree's edges: z itself under the static model; (z, b) → z·B + b for a
# detection and NULL_BIN0 − b for a NULL of bin b under the evidence model; the markers as they are
NULL_BIN0 = -5


@njit(cache=True, nogil=True, _nrt=False)
def obs_key(z, b, binned, n_bins):
    if not binned or z < NULL:
        return z
    if z == NULL:
        return NULL_BIN0 - b
    return z * n_bins + b


def decode_obs(key: int, binned: bool, n_bins: int) -> tuple[int, int]:
    """(z, b) of an edge's observation key (b = −1 for the markers and under the static model)."""
    if not binned:
        return key, -1
    if key >= 0:
        return key // n_bins, key % n_bins
    if key <= NULL_BIN0:
        return NULL, NULL_BIN0 - key
    return key, -1


# ---------------------------------------------------------------- the fan sensor
@njit(cache=True, nogil=True, _nrt=False)
def _gauss(M, lo, j, k):
    """exp(−|V[k] − V[j]|² / 2σ): the unnormalised true-positive Gaussian (tables.gauss_block's G[j, k]),
    from the view cells' coordinates (no integer division)."""
    dx = M.fan_x[lo + j] - M.fan_x[lo + k]
    dy = M.fan_y[lo + j] - M.fan_y[lo + k]
    return M.exp_d2[dx * dx + dy * dy]


@njit(cache=True, nogil=True, inline="always")
def _sample_look(M, p, target, mt):
    """(z, b) of a Look from pose p with the object at ``target``: FanObservationModel.sample_look (static,
    b = 0) or EvidenceObservationModel.sample_look (binned), drawing the same numbers in the same order."""
    lo = M.indptr[p]
    nv = M.indptr[p + 1] - lo
    j = -1
    for i in range(nv):
        if M.indices[lo + i] == target:
            j = i
            break
    return _sample_look_at(M, p, j, mt)


@njit(cache=True, nogil=True, inline="always")
def view_index(M, p, c):
    """The position of cell c in V(p), or −1: bisection (the fan table keeps each view's cells ascending)."""
    lo, hi = M.indptr[p], M.indptr[p + 1]
    a, b = lo, hi
    while a < b:
        mid = (a + b) // 2
        if M.indices[mid] < c:
            a = mid + 1
        else:
            b = mid
    return a - lo if a < hi and M.indices[a] == c else -1


@njit(cache=True, nogil=True, inline="always")
def _sample_look_at(M, p, j, mt):
    """:func:`_sample_look` given the object's position j in V(p) (−1: not in view)."""
    lo = M.indptr[p]
    nv = M.indptr[p + 1] - lo
    if nv == 0 and not M.binned:
        return NULL, 0
    u = _random(mt)
    z = NULL
    if j >= 0:
        if u < M.tpr:  # TP: the Gaussian around o_d restricted to V
            e = 0
            u2 = _random(mt)
            rsj = M.rs_pool[M.rs_off[p] + j]
            # bisect_right on the cdf cumsum(G[j] / rowsum[j]) whose last entry is set to 1
            acc = 0.0
            k = 0
            while k < nv - 1:
                acc += _gauss(M, lo, j, k) / rsj
                if acc > u2:
                    break
                k += 1
            z = M.indices[lo + k]
        elif u < M.tpr + M.wp:  # WP: a uniform cell of V (never under the static model: wp = 0)
            e = 1
            z = M.indices[lo + int(_random(mt) * nv)]
        else:
            e = 2  # MISS
    elif u < M.fpr:  # FP: a uniform cell of V
        e = 3
        if nv:
            z = M.indices[lo + int(_random(mt) * nv)]
    else:
        e = 4  # TN
    if z == NULL and nv and (e == 2 or e == 4) and _random(mt) < M.delta:  # the nulls' δ smoothing
        z = M.indices[lo + int(_random(mt) * nv)]
    if not M.binned:
        return z, 0
    u = _random(mt)
    b = 0
    while b < M.n_bins and M.bin_cdf[e, b] <= u:  # bisect_right on P(b | e)'s cumulative
        b += 1
    return z, (b if b < M.n_bins else M.n_bins - 1)


# ---------------------------------------------------------------- the policy's values
@njit(cache=True, nogil=True, _nrt=False)
def _view_mass(M, p, mass, looks_q, looks_z, looks_b, n_looks):
    """m(p) after the looks from p since the root (values.py / evidence.py ``_view_mass_from``)."""
    m = mass[p]
    for i in range(n_looks):
        b = looks_b[i]
        if looks_q[i] == p and b >= 0:
            if looks_z[i] >= 0:
                num = m * M.vm_det_in[b]
                den = num + (1.0 - m) * M.vm_det_out[b]
            else:
                num = m * M.vm_null_in[b]
                den = num + (1.0 - m) * M.vm_null_out[b]
            if den > 0:
                m = num / den
    return m


@njit(cache=True, nogil=True, _nrt=False)
def _contains(arr, n, x):
    for i in range(n):
        if arr[i] == x:
            return True
    return False


@njit(cache=True, nogil=True, _nrt=False)
def _look_value(M, H, p, track, looks_q, looks_z, looks_b, n_looks):
    """R_look + γ m'(p) ε_TPR S: the value of looking from p (track: the root's m(p), the view being unspent)."""
    m = H.mass[p] if track else _view_mass(M, p, H.mass, looks_q, looks_z, looks_b, n_looks)
    return H.look + H.gamma * m * M.tpr * H.S


@njit(cache=True, nogil=True, inline="always")
def _leaf_value(M, H, p, found, spent, track, looks_q, looks_z, looks_b, n_looks):
    """SearchPolicyModel.leaf_value_from: max(look here, walk on); 0 once found."""
    if found:
        return 0.0
    walk = H.Vmove[p]
    if track and spent:
        return walk
    look = _look_value(M, H, p, track, looks_q, looks_z, looks_b, n_looks)
    return look if look > walk else walk


@njit(cache=True, nogil=True, _nrt=False)
def _posterior(M, looks_q, looks_z, looks_b, n_looks, probs, mass, w, pos):
    """SearchPolicyModel._looks_posterior: (mode, q0, rest likelihood, normaliser).

    mode 0: no look detected anything (b(c) unchanged); 1: one look, a
    detection (weights on demand); 2: several looks, weights over V(q0) in
    ``w``. ``pos`` is scratch (−1 everywhere on entry and on return).
    """
    q0 = -1
    for i in range(n_looks):
        if looks_z[i] >= 0:
            q0 = looks_q[i]
            break
    if q0 < 0:
        return 0, -1, 0.0, 0.0
    rest = 1.0 - mass[q0]
    if rest < 0.0:
        rest = 0.0
    if n_looks == 1:
        q, z, b = looks_q[0], looks_z[0], looks_b[0]
        lo = M.indptr[q]
        nv = M.indptr[q + 1] - lo
        k = 0
        while M.indices[lo + k] != z:
            k += 1
        fpos = M.det_out[b] / nv
        sm = M.flat_in[b] / nv
        off = M.rs_off[q]
        tot = 0.0
        for j in range(nv):
            lik = M.tp_w[b] * (_gauss(M, lo, j, k) / M.rs_pool[off + j]) + sm
            tot += probs[M.indices[lo + j]] * lik
        tot = tot + rest * fpos
        if not tot > 0:
            return 0, -1, 0.0, 0.0
        return 1, q0, fpos, tot
    lo0 = M.indptr[q0]
    nv0 = M.indptr[q0 + 1] - lo0
    for j in range(nv0):
        w[j] = probs[M.indices[lo0 + j]]
    rest_lik = 1.0
    for i in range(n_looks):
        q, z, b = looks_q[i], looks_z[i], looks_b[i]
        if b < 0:  # a marker (a look after the Find succeeded): no information
            continue
        lo = M.indptr[q]
        nv = M.indptr[q + 1] - lo
        for j in range(nv):
            pos[M.indices[lo + j]] = j
        if z >= 0:
            fpos = M.det_out[b] / nv
            sm = M.flat_in[b] / nv
            k = pos[z]
            off = M.rs_off[q]
            for j in range(nv0):
                jj = pos[M.indices[lo0 + j]]
                if jj < 0:
                    w[j] = w[j] * fpos
                else:
                    w[j] = w[j] * (M.tp_w[b] * (_gauss(M, lo, jj, k) / M.rs_pool[off + jj]) + sm)
            rest_lik = rest_lik * fpos
        else:
            inside, outside = M.null_in[b], M.null_out[b]
            for j in range(nv0):
                w[j] = w[j] * (inside if pos[M.indices[lo0 + j]] >= 0 else outside)
            rest_lik = rest_lik * outside
        for j in range(nv):
            pos[M.indices[lo + j]] = -1
    tot = pairwise_sum(w, 0, nv0) + rest * rest_lik
    if not tot > 0:
        return 0, -1, 0.0, 0.0
    return 2, q0, rest_lik, tot


@njit(cache=True, nogil=True, _nrt=False)
def _looks_prob(M, c, mode, q0, rest_lik, tot, looks_q, looks_z, looks_b, probs, w):
    """SearchPolicyModel._looks_prob: b(c | the looks since the root), from :func:`_posterior`."""
    bc = probs[c]
    if mode == 0:
        return bc
    if mode == 1:
        q, z, b = looks_q[0], looks_z[0], looks_b[0]
        lo = M.indptr[q]
        nv = M.indptr[q + 1] - lo
        i = view_index(M, q, c)
        if i >= 0:
            k = view_index(M, q, z)  # a detection lies in its view
            lik = M.tp_w[b] * (_gauss(M, lo, i, k) / M.rs_pool[M.rs_off[q] + i]) + M.flat_in[b] / nv
            return bc * lik / tot
        return bc * rest_lik / tot
    j = view_index(M, q0, c)
    if j >= 0:
        return w[j] / tot
    return bc * rest_lik / tot


@njit(cache=True, nogil=True, _nrt=False)
def _find_prob(M, c, mode, q0, rest_lik, tot, looks_q, looks_z, looks_b, failed, n_failed, probs, w):
    """SearchPolicyModel._find_prob: b(c) after the looks and the failed Finds since the root."""
    if _contains(failed, n_failed, c):
        return 0.0
    b = _looks_prob(M, c, mode, q0, rest_lik, tot, looks_q, looks_z, looks_b, probs, w)
    if n_failed:
        gone = 0.0
        for i in range(n_failed):
            if not _contains(failed, i, failed[i]):  # each distinct cell once, in first-seen order
                gone += _looks_prob(M, failed[i], mode, q0, rest_lik, tot, looks_q, looks_z, looks_b, probs, w)
        b = b / (1.0 - gone) if gone < 1.0 else 0.0
    return b


# ---------------------------------------------------------------- node expansion
@njit(cache=True, nogil=True, _nrt=False)
def _add_q(T, kind, arg, n, val):
    i = T.counts[1]
    T.q_kind[i], T.q_arg[i], T.q_n[i], T.q_val[i], T.q_child[i] = kind, arg, n, val, -1
    T.counts[1] = i + 1


@njit(cache=True, nogil=True, inline="always")
def _expand(S, H, M, T, v, p, spent, looks_q, looks_z, looks_b, n_looks, failed, n_failed, w, pos):
    """_expand_vnode for a new node at pose p: its actions (SearchPolicyModel.actions_from, the evidence
    model's futile Looks left out) at their prior values (prior_values_from) or at (visits_init, value_init)."""
    prior, vi = S.prior, S.value_init
    g = H.gamma
    T.v_firstq[v] = T.counts[1]
    n = S.prior_visits if prior else S.visits_init
    for d in range(4):
        nxt = H.next_pose[p * 4 + d]
        if S.prune and nxt == p:
            continue
        _add_q(T, MOVE, d, n, H.move + g * H.V[nxt] if prior else vi)
    if not (spent and S.prune):
        look_ok = True
        if M.futile_mass > 0.0:  # no Look where even its best case cannot repay its cost (evidence.py)
            m = H.mass[p] if S.track else _view_mass(M, p, H.mass, looks_q, looks_z, looks_b, n_looks)
            look_ok = m >= M.futile_mass
        if look_ok:
            if not prior:
                val = vi
            elif spent:
                val = H.look + g * H.Vmove[p]
            else:
                val = _look_value(M, H, p, S.track, looks_q, looks_z, looks_b, n_looks)
            _add_q(T, LOOK, -1, n, val)
    mode, q0, rest_lik, tot = 0, -1, 0.0, 0.0
    if prior:
        mode, q0, rest_lik, tot = _posterior(M, looks_q, looks_z, looks_b, n_looks, H.probs, H.mass, w, pos)
    base = H.base_cells
    nb = base.size
    for i in range(nb + n_looks):
        if i < nb:
            c = base[i]
        else:
            c = looks_z[i - nb]
            if c < 0 or _contains(base, nb, c):
                continue
            dup = False
            for j in range(i - nb):
                if looks_z[j] == c:
                    dup = True
                    break
            if dup:
                continue
        val = vi
        if prior:
            b = _find_prob(M, c, mode, q0, rest_lik, tot, looks_q, looks_z, looks_b, failed, n_failed, H.probs, w)
            val = b * H.find + (1.0 - b) * H.fail
        _add_q(T, FIND, c, n, val)
    T.v_nq[v] = T.counts[1] - T.v_firstq[v]


# ---------------------------------------------------------------- the simulations
@njit(cache=True, nogil=True, inline="always")
def _backup(T, path_v, path_q, path_r, depth, value, gamma):
    """Back the simulation's return up its path: each Q-node's running mean, each V-node's visit count."""
    for k in range(depth - 1, -1, -1):
        value = path_r[k] + gamma * value
        T.v_visits[path_v[k]] += 1
        i = path_q[k]
        nn = T.q_n[i] + 1
        T.q_n[i] = nn
        T.q_val[i] = T.q_val[i] + (value - T.q_val[i]) / nn


@njit(cache=True, nogil=True)
def simulate(n_todo, max_children, S, H, M, T, belief_cdf, belief_cells, mt_belief, mt_obs, w, pos):
    """Run up to ``n_todo`` simulations from the root (V-node 0); returns how many ran.

    ``S`` the search constants, ``H`` the policy's belief tables, ``M`` the
    planning sensor model (:mod:`.sensor`), ``T`` the tree. Stops early when
    the next simulation might not fit the arrays (the caller grows them and
    calls again).
    """
    max_depth, track, c, gamma = S.max_depth, S.track, S.c, S.gamma_tree
    marker_b = -1 if M.binned else 0  # the bin a NONE look is recorded with (static: a null, as values.py does)
    n_cells = belief_cells.size
    L = max_depth + 2
    path_v = np.empty(L, np.int64)
    path_q = np.empty(L, np.int64)
    path_r = np.empty(L, np.float64)
    looks_q = np.empty(L, np.int64)
    looks_z = np.empty(L, np.int64)
    looks_b = np.empty(L, np.int64)
    failed = np.empty(L, np.int64)
    looked = np.empty(L, np.int64)
    done = 0
    while done < n_todo:
        if T.counts[0] + 1 > T.v_visits.size or T.counts[1] + max_children > T.q_kind.size:
            break
        # s ~ b: bisect_right on the root belief's CDF (RootBelief.random)
        u = _random(mt_belief)
        lo, hi = 0, n_cells
        while lo < hi:
            mid = (lo + hi) // 2
            if u < belief_cdf[mid]:
                hi = mid
            else:
                lo = mid + 1
        target = belief_cells[lo if lo < n_cells else n_cells - 1]
        pose, found, repeat = S.root_pose, False, False
        n_looked = n_looks = n_failed = 0
        node, depth = 0, 0
        value = 0.0
        while True:
            best_i = ucb_child(T, node, c)
            kind, arg = T.q_kind[best_i], T.q_arg[best_i]
            # R(s, a) of .reward (on the state before the step), then T and O
            if found:
                r = 0.0
            elif kind == MOVE:
                r = S.r_move
            elif kind == LOOK:
                r = S.r_look
            else:
                r = S.r_win if arg == target else S.r_lose
            if kind == MOVE:
                if not found:
                    pose = H.next_pose[pose * 4 + arg]
                    repeat = False
                obs = NONE
            elif kind == LOOK:
                z, zb = NONE, marker_b
                if found:
                    pass
                elif track:
                    if repeat:
                        pass
                    elif H.spent[pose] or _contains(looked, n_looked, pose):
                        repeat = True
                    else:
                        looked[n_looked] = pose
                        n_looked += 1
                        z, zb = _sample_look(M, pose, target, mt_obs)
                else:
                    z, zb = _sample_look(M, pose, target, mt_obs)
                obs = obs_key(z, zb, M.binned, M.n_bins)
                if not (track and z == NONE):
                    looks_q[n_looks], looks_z[n_looks], looks_b[n_looks] = pose, z, zb
                    n_looks += 1
            else:
                if found:
                    obs = FOUND
                elif arg == target:
                    found, repeat, n_looked = True, False, 0  # the absorbing state (pose, o_d, found)
                    obs = FOUND
                else:
                    obs = NOT_FOUND
                    failed[n_failed] = arg
                    n_failed += 1
            path_v[depth], path_q[depth], path_r[depth] = node, best_i, r
            depth += 1
            spent = track and (H.spent[pose] or _contains(looked, n_looked, pose))
            if depth > max_depth:
                value = _leaf_value(M, H, pose, found, spent, track, looks_q, looks_z, looks_b, n_looks)
                break
            child = T.q_child[best_i]
            while child >= 0 and T.v_obs[child] != obs:
                child = T.v_next[child]
            if child < 0:  # a new node: expand it with the prior, value it by the leaf heuristic
                child = T.counts[0]
                T.counts[0] = child + 1
                T.v_visits[child], T.v_obs[child], T.v_next[child] = S.visits_init, obs, T.q_child[best_i]
                T.q_child[best_i] = child
                _expand(S, H, M, T, child, pose, spent, looks_q, looks_z, looks_b, n_looks, failed, n_failed, w,
                        pos)
                value = _leaf_value(M, H, pose, found, spent, track, looks_q, looks_z, looks_b, n_looks)
                break
            node = child
        _backup(T, path_v, path_q, path_r, depth, value, gamma)
        done += 1
    return done
