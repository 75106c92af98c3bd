"""``search: compiled``: the PO-UCT simulations of :mod:`.search` compiled with numba.

The same algorithm as the ``fast`` loop of :class:`.search.LeanPOUCT`, which
is pomdp_py 1.3.5's POUCT step for step (tests/planners/test_pouct_search.py
checks that all three grow the same tree, bit for bit): UCB1
``Q + c·√(ln(N + 1) / n)`` with pomdp_py's float32 running best, unvisited
actions first, ties to the first child; the generative step of the search
POMDP (docs/design.md §2) with the fixed fan sensor (§4 at the static noise);
node expansion with the HeuristicPrior; the belief-based leaf value; the
backups ``Q ← Q + (G − Q) / n`` stored as pomdp_py stores them (C float).

What it changes is where the tree lives: flat numpy arrays instead of
pomdp_py ``VNode``/``QNode`` objects, so that one simulation is a few
microseconds of machine code instead of tens of Python calls.

* Tree: a V-node holds its visits, its observation key and a contiguous
  block of Q-nodes (its actions, in pomdp_py's ``_expand_vnode`` order); a
  Q-node holds its action (kind, arg), visits, value (float32, as pomdp_py's
  ``cdef float``) and the head of its list of child V-nodes (one per
  observation seen, searched linearly: a Look has a handful).
* Random draws: the two ``random.Random`` streams the Python models draw
  from (the root belief's and the observation model's) are copied in, as
  MT19937 states, advanced here with CPython's own generator
  (``genrand_uint32``, ``random()`` = 53-bit ``(a·2²⁶ + b) / 2⁵³``) and copied
  back, so a compiled plan draws exactly the numbers the Python loop would
  and leaves the streams where the Python loop would.
* Sums follow numpy's and Python's orders (numpy's pairwise ``sum`` for the
  multi-look posterior weights, left-to-right elsewhere), and every table
  (fan views, ``exp(−d²/2σ)``, the Gaussian row sums, the value tables of
  :meth:`.policy.SearchPolicyModel.set_root`) is the very array the Python
  models read.

Supported: ``leaf="value"``, with or without the action prior (any
``prior_bonus``: the root is expanded in Python), simulated or deterministic
detectors (``track_looks``), budget by simulations or time. Not supported:
rollouts (``leaf="rollout"``) and tree reuse; the planner refuses them with
``search=compiled`` and names ``search=fast``.

numba is imported here, and this module only when a compiled plan runs, so
listing plugins stays fast. The first plan of a process compiles the kernel
(or loads it from numba's on-disk cache).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

MOVE, LOOK, FIND = 0, 1, 2
NULL, NONE, NOT_FOUND, FOUND = -1, -2, -3, -4

# int parameters (ip) and float parameters (fp) of the kernel, by position
I_ROOT_POSE, I_MAX_DEPTH, I_TRACK, I_PRUNE, I_PRIOR, I_PRIOR_VISITS, I_NVI, I_WIDTH = range(8)
(F_C, F_GAMMA_TREE, F_GAMMA, F_RM, F_RL, F_RF, F_RFAIL, F_R_MOVE, F_R_LOOK, F_R_WIN, F_R_LOSE,
 F_TPR, F_TNR, F_DELTA, F_S, F_VI) = range(16)


# ---------------------------------------------------------------- CPython's Mersenne Twister
@njit(cache=True, nogil=True)
def _genrand_uint32(mt):
    """CPython's ``genrand_uint32`` (Modules/_randommodule.c) on ``mt`` = 624 words + the index."""
    idx = mt[624]
    if idx >= 624:
        for kk in range(227):
            y = (mt[kk] & 0x80000000) | (mt[kk + 1] & 0x7FFFFFFF)
            mt[kk] = mt[kk + 397] ^ (y >> 1) ^ (0x9908B0DF if y & 1 else 0)
        for kk in range(227, 623):
            y = (mt[kk] & 0x80000000) | (mt[kk + 1] & 0x7FFFFFFF)
            mt[kk] = mt[kk - 227] ^ (y >> 1) ^ (0x9908B0DF if y & 1 else 0)
        y = (mt[623] & 0x80000000) | (mt[0] & 0x7FFFFFFF)
        mt[623] = mt[396] ^ (y >> 1) ^ (0x9908B0DF if y & 1 else 0)
        idx = 0
    y = mt[idx]
    mt[624] = idx + 1
    y ^= y >> 11
    y ^= (y << 7) & 0x9D2C5680
    y ^= (y << 15) & 0xEFC60000
    y ^= y >> 18
    return y


@njit(cache=True, nogil=True)
def _random(mt):
    """``random.Random.random()``: 53 random bits as a float in [0, 1)."""
    a = _genrand_uint32(mt) >> 5
    b = _genrand_uint32(mt) >> 6
    return (a * 67108864.0 + b) * (1.0 / 9007199254740992.0)


def mt_state(rng) -> np.ndarray:
    """The state of a ``random.Random`` as the kernel's int64[625] (624 words, then the index)."""
    version, internal, _ = rng.getstate()
    if version != 3 or len(internal) != 625:
        raise RuntimeError(f"unexpected random.Random state layout (version {version}, {len(internal)} words)")
    return np.array(internal, dtype=np.int64)


def set_mt_state(rng, mt: np.ndarray) -> None:
    """Put the kernel's advanced state back into ``rng`` (its gauss_next is kept)."""
    version, _, gauss_next = rng.getstate()
    rng.setstate((version, tuple(int(x) for x in mt), gauss_next))


# ---------------------------------------------------------------- sums in numpy's order
@njit(cache=True, nogil=True)
def _pairwise_block(a, lo, n):
    """numpy's pairwise_sum base case (n ≤ 128): 8 running sums, combined as a tree, then the tail."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r0, r1, r2, r3 = a[lo], a[lo + 1], a[lo + 2], a[lo + 3]
    r4, r5, r6, r7 = a[lo + 4], a[lo + 5], a[lo + 6], a[lo + 7]
    i = 8
    m = n - n % 8
    while i < m:
        r0 += a[lo + i]
        r1 += a[lo + i + 1]
        r2 += a[lo + i + 2]
        r3 += a[lo + i + 3]
        r4 += a[lo + i + 4]
        r5 += a[lo + i + 5]
        r6 += a[lo + i + 6]
        r7 += a[lo + i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=True, nogil=True)
def pairwise_sum(a, lo, n):
    """numpy's ``pairwise_sum`` for float64 (what ``ndarray.sum()`` computes): bit-identical results.

    Above 128 numpy splits at n/2 rounded down to a multiple of 8 and adds
    the halves; that recursion runs here on an explicit stack (numba cannot
    cache a recursive function called from another).
    """
    if n <= 128:
        return _pairwise_block(a, lo, n)
    st_lo = np.empty(64, np.int64)
    st_n = np.empty(64, np.int64)
    st_stage = np.empty(64, np.int64)
    st_left = np.empty(64, np.float64)
    top = 0
    st_lo[0], st_n[0], st_stage[0] = lo, n, 0
    ret = 0.0
    while top >= 0:
        start, m = st_lo[top], st_n[top]
        if m <= 128:
            ret = _pairwise_block(a, start, m)
            top -= 1
            continue
        n2 = m // 2
        n2 -= n2 % 8
        stage = st_stage[top]
        if stage == 0:  # the left half first
            st_stage[top] = 1
            top += 1
            st_lo[top], st_n[top], st_stage[top] = start, n2, 0
        elif stage == 1:  # then the right half
            st_left[top] = ret
            st_stage[top] = 2
            top += 1
            st_lo[top], st_n[top], st_stage[top] = start + n2, m - n2, 0
        else:
            ret = st_left[top] + ret
            top -= 1
    return ret


# ---------------------------------------------------------------- the fan sensor
@njit(cache=True, nogil=True)
def _gauss(indices, lo, j, k, width, exp_d2):
    """exp(−|V[k] − V[j]|² / 2σ): the unnormalised true-positive Gaussian (tables.gauss_block's G[j, k])."""
    a, b = indices[lo + j], indices[lo + k]
    dx = a % width - b % width
    dy = a // width - b // width
    return exp_d2[dx * dx + dy * dy]


@njit(cache=True, nogil=True)
def _sample_look(p, target, mt, indptr, indices, rs_off, rs_pool, exp_d2, width, tpr, tnr, delta):
    """FanObservationModel.sample_look: z for a Look from pose p with the object at ``target``."""
    lo = indptr[p]
    nv = indptr[p + 1] - lo
    if nv == 0:
        return NULL
    j = -1
    for i in range(nv):
        if indices[lo + i] == target:
            j = i
            break
    u = _random(mt)
    if j >= 0:
        if u < tpr:  # event A: true positive, Gaussian around o_d restricted to V
            u2 = _random(mt)
            rsj = rs_pool[rs_off[p] + j]
            # bisect_right on the cdf cumsum(G[j] / rowsum[j]) whose last entry is set to 1
            acc = 0.0
            k = 0
            while k < nv - 1:
                acc += _gauss(indices, lo, j, k, width, exp_d2) / rsj
                if acc > u2:
                    break
                k += 1
            return indices[lo + k]
    elif u < 1.0 - tnr:  # event B: false positive, uniform over V
        return indices[lo + int(_random(mt) * nv)]
    if _random(mt) < delta:  # event C with the δ smoothing
        return indices[lo + int(_random(mt) * nv)]
    return NULL


# ---------------------------------------------------------------- the policy's values
@njit(cache=True, nogil=True)
def _view_mass(p, mass, looks_q, looks_z, n_looks, tpr, tnr):
    """SearchPolicyModel._view_mass_from: m(p) after the looks from p since the root."""
    m = mass[p]
    fp = 1.0 - tnr
    for i in range(n_looks):
        if looks_q[i] == p:
            if looks_z[i] >= 0:
                num = m * tpr
                den = num + (1.0 - m) * fp
            else:
                num = m * (1.0 - tpr)
                den = num + (1.0 - m) * (1.0 - fp)
            if den > 0:
                m = num / den
    return m


@njit(cache=True, nogil=True)
def _contains(arr, n, x):
    for i in range(n):
        if arr[i] == x:
            return True
    return False


@njit(cache=True, nogil=True)
def _leaf_value(p, found, spent, mass, Vmove, looks_q, looks_z, n_looks, track, fp):
    """SearchPolicyModel.leaf_value_from: max(look here, walk on); 0 once found."""
    if found:
        return 0.0
    walk = Vmove[p]
    if track:
        if spent:
            return walk
        look = fp[F_RL] + fp[F_GAMMA] * mass[p] * fp[F_TPR] * fp[F_S]
    else:
        look = fp[F_RL] + fp[F_GAMMA] * _view_mass(p, mass, looks_q, looks_z, n_looks, fp[F_TPR], fp[F_TNR]) \
            * fp[F_TPR] * fp[F_S]
    return look if look > walk else walk


@njit(cache=True, nogil=True)
def _posterior(looks_q, looks_z, n_looks, probs, mass, indptr, indices, rs_off, rs_pool, exp_d2, width, fp,
               w, pos):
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
    tpr, tnr, d = fp[F_TPR], fp[F_TNR], fp[F_DELTA]
    rest = 1.0 - mass[q0]
    if rest < 0.0:
        rest = 0.0
    if n_looks == 1:
        q, z = looks_q[0], looks_z[0]
        lo = indptr[q]
        nv = indptr[q + 1] - lo
        k = 0
        while indices[lo + k] != z:
            k += 1
        fpos = ((1.0 - tnr) + tnr * d) / nv
        sm = (1.0 - tpr) * d / nv
        off = rs_off[q]
        tot = 0.0
        for j in range(nv):
            lik = tpr * (_gauss(indices, lo, j, k, width, exp_d2) / rs_pool[off + j]) + sm
            tot += probs[indices[lo + j]] * lik
        tot = tot + rest * fpos
        if not tot > 0:
            return 0, -1, 0.0, 0.0
        return 1, q0, fpos, tot
    lo0 = indptr[q0]
    nv0 = indptr[q0 + 1] - lo0
    for j in range(nv0):
        w[j] = probs[indices[lo0 + j]]
    rest_lik = 1.0
    for i in range(n_looks):
        q, z = looks_q[i], looks_z[i]
        lo = indptr[q]
        nv = indptr[q + 1] - lo
        for j in range(nv):
            pos[indices[lo + j]] = j
        if z >= 0:
            fpos = ((1.0 - tnr) + tnr * d) / nv
            sm = (1.0 - tpr) * d / nv
            k = pos[z]
            off = rs_off[q]
            for j in range(nv0):
                jj = pos[indices[lo0 + j]]
                if jj < 0:
                    w[j] = w[j] * fpos
                else:
                    w[j] = w[j] * (tpr * (_gauss(indices, lo, jj, k, width, exp_d2) / rs_pool[off + jj]) + sm)
            rest_lik = rest_lik * fpos
        else:
            inside, outside = (1.0 - tpr) * (1.0 - d), tnr * (1.0 - d)
            for j in range(nv0):
                w[j] = w[j] * (inside if pos[indices[lo0 + j]] >= 0 else outside)
            rest_lik = rest_lik * outside
        for j in range(nv):
            pos[indices[lo + j]] = -1
    tot = pairwise_sum(w, 0, nv0) + rest * rest_lik
    if not tot > 0:
        return 0, -1, 0.0, 0.0
    return 2, q0, rest_lik, tot


@njit(cache=True, nogil=True)
def _looks_prob(c, mode, q0, rest_lik, tot, looks_q, looks_z, probs, indptr, indices, rs_off, rs_pool, exp_d2,
                width, fp, w):
    """SearchPolicyModel._looks_prob: b(c | the looks since the root), from :func:`_posterior`."""
    bc = probs[c]
    if mode == 0:
        return bc
    if mode == 1:
        q, z = looks_q[0], looks_z[0]
        lo = indptr[q]
        nv = indptr[q + 1] - lo
        i = -1
        k = 0
        for j in range(nv):
            cell = indices[lo + j]
            if cell == c:
                i = j
            if cell == z:
                k = j
        if i >= 0:
            sm = (1.0 - fp[F_TPR]) * fp[F_DELTA] / nv
            lik = fp[F_TPR] * (_gauss(indices, lo, i, k, width, exp_d2) / rs_pool[rs_off[q] + i]) + sm
            return bc * lik / tot
        return bc * rest_lik / tot
    lo0 = indptr[q0]
    for j in range(indptr[q0 + 1] - lo0):
        if indices[lo0 + j] == c:
            return w[j] / tot
    return bc * rest_lik / tot


@njit(cache=True, nogil=True)
def _find_prob(c, mode, q0, rest_lik, tot, looks_q, looks_z, failed, n_failed, probs, indptr, indices, rs_off,
               rs_pool, exp_d2, width, fp, w):
    """SearchPolicyModel._find_prob: b(c) after the looks and the failed Finds since the root."""
    if _contains(failed, n_failed, c):
        return 0.0
    b = _looks_prob(c, mode, q0, rest_lik, tot, looks_q, looks_z, probs, indptr, indices, rs_off, rs_pool, exp_d2,
                    width, fp, w)
    if n_failed:
        gone = 0.0
        for i in range(n_failed):
            if not _contains(failed, i, failed[i]):  # each distinct cell once, in first-seen order
                gone += _looks_prob(failed[i], mode, q0, rest_lik, tot, looks_q, looks_z, probs, indptr, indices,
                                    rs_off, rs_pool, exp_d2, width, fp, w)
        b = b / (1.0 - gone) if gone < 1.0 else 0.0
    return b


# ---------------------------------------------------------------- node expansion
@njit(cache=True, nogil=True)
def _add_q(tree_i, q_kind, q_arg, q_n, q_val, q_child, kind, arg, n, val):
    i = tree_i[1]
    q_kind[i], q_arg[i], q_n[i], q_val[i], q_child[i] = kind, arg, n, val, -1
    tree_i[1] = i + 1


@njit(cache=True, nogil=True)
def _expand(v, p, spent, looks_q, looks_z, n_looks, failed, n_failed, ip, fp, next_pose, V, Vmove, mass, probs,
            base_cells, indptr, indices, rs_off, rs_pool, exp_d2, tree_i, v_firstq, v_nq, q_kind, q_arg, q_n, q_val,
            q_child, w, pos):
    """_expand_vnode for a new node at pose p: its actions (SearchPolicyModel.actions_from) at their
    prior values (prior_values_from) or at (num_visits_init, value_init)."""
    prior, pv, nvi, vi = ip[I_PRIOR] != 0, ip[I_PRIOR_VISITS], ip[I_NVI], fp[F_VI]
    prune, track = ip[I_PRUNE] != 0, ip[I_TRACK] != 0
    g = fp[F_GAMMA]
    width = ip[I_WIDTH]
    v_firstq[v] = tree_i[1]
    n = pv if prior else nvi
    for d in range(4):
        nxt = next_pose[p * 4 + d]
        if prune and nxt == p:
            continue
        _add_q(tree_i, q_kind, q_arg, q_n, q_val, q_child, MOVE, d, n, fp[F_RM] + g * V[nxt] if prior else vi)
    if not (spent and prune):
        if not prior:
            val = vi
        elif spent:
            val = fp[F_RL] + g * Vmove[p]
        elif track:
            val = fp[F_RL] + g * mass[p] * fp[F_TPR] * fp[F_S]
        else:
            val = fp[F_RL] + g * _view_mass(p, mass, looks_q, looks_z, n_looks, fp[F_TPR], fp[F_TNR]) * fp[F_TPR] \
                * fp[F_S]
        _add_q(tree_i, q_kind, q_arg, q_n, q_val, q_child, LOOK, -1, n, val)
    mode, q0, rest_lik, tot = 0, -1, 0.0, 0.0
    if prior:
        mode, q0, rest_lik, tot = _posterior(looks_q, looks_z, n_looks, probs, mass, indptr, indices, rs_off,
                                             rs_pool, exp_d2, width, fp, w, pos)
    nb = base_cells.size
    for i in range(nb + n_looks):
        if i < nb:
            c = base_cells[i]
        else:
            c = looks_z[i - nb]
            if c < 0 or _contains(base_cells, nb, c):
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
            b = _find_prob(c, mode, q0, rest_lik, tot, looks_q, looks_z, failed, n_failed, probs, indptr, indices,
                           rs_off, rs_pool, exp_d2, width, fp, w)
            val = b * fp[F_RF] + (1.0 - b) * fp[F_RFAIL]
        _add_q(tree_i, q_kind, q_arg, q_n, q_val, q_child, FIND, c, n, val)
    v_nq[v] = tree_i[1] - v_firstq[v]


# ---------------------------------------------------------------- the simulations
@njit(cache=True, nogil=True)
def simulate(n_todo, max_children, ip, fp, next_pose, indptr, indices, rs_off, rs_pool, exp_d2, mass, V, Vmove,
             probs, base_cells, root_spent, belief_cdf, belief_cells, mt_belief, mt_obs, tree_i, v_visits, v_obs,
             v_next, v_firstq, v_nq, q_kind, q_arg, q_n, q_val, q_child, w, pos):
    """Run up to ``n_todo`` simulations from the root (V-node 0); returns how many ran.

    Stops early when the next simulation might not fit the arrays (the caller grows them and calls again).
    ``tree_i`` = [V-nodes used, Q-nodes used].
    """
    max_depth, track = ip[I_MAX_DEPTH], ip[I_TRACK] != 0
    c, gamma = fp[F_C], fp[F_GAMMA_TREE]
    root_pose = ip[I_ROOT_POSE]
    width = ip[I_WIDTH]
    tpr, tnr, delta = fp[F_TPR], fp[F_TNR], fp[F_DELTA]
    n_cells = belief_cells.size
    L = max_depth + 2
    path_v = np.empty(L, np.int64)
    path_q = np.empty(L, np.int64)
    path_r = np.empty(L, np.float64)
    looks_q = np.empty(L, np.int64)
    looks_z = np.empty(L, np.int64)
    failed = np.empty(L, np.int64)
    looked = np.empty(L, np.int64)
    done = 0
    while done < n_todo:
        if tree_i[0] + 1 > v_visits.size or tree_i[1] + max_children > q_kind.size:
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
        pose, found, repeat = root_pose, False, False
        n_looked = n_looks = n_failed = 0
        node, depth = 0, 0
        value = 0.0
        while True:
            # UCB1 exactly as pomdp_py's _ucb, with its float32 running best
            first, nq = v_firstq[node], v_nq[node]
            ln = math.log(v_visits[node] + 1)
            best_i = -1
            best = -np.inf
            for i in range(first, first + nq):
                nv = q_n[i]
                if nv == 0:
                    best_i = i
                    break
                val = q_val[i] + c * math.sqrt(ln / nv)
                if val > best:
                    best_i = i
                    best = np.float64(np.float32(val))
            kind, arg = q_kind[best_i], q_arg[best_i]
            # R(s, a) of .reward (on the state before the step), then T and O
            if found:
                r = 0.0
            elif kind == MOVE:
                r = fp[F_R_MOVE]
            elif kind == LOOK:
                r = fp[F_R_LOOK]
            else:
                r = fp[F_R_WIN] if arg == target else fp[F_R_LOSE]
            if kind == MOVE:
                if not found:
                    pose = next_pose[pose * 4 + arg]
                    repeat = False
                obs = NONE
            elif kind == LOOK:
                if found:
                    obs = NONE
                elif track:
                    if repeat:
                        obs = NONE
                    elif root_spent[pose] or _contains(looked, n_looked, pose):
                        repeat = True
                        obs = NONE
                    else:
                        looked[n_looked] = pose
                        n_looked += 1
                        obs = _sample_look(pose, target, mt_obs, indptr, indices, rs_off, rs_pool, exp_d2, width,
                                           tpr, tnr, delta)
                else:
                    obs = _sample_look(pose, target, mt_obs, indptr, indices, rs_off, rs_pool, exp_d2, width,
                                       tpr, tnr, delta)
                if not (track and obs == NONE):
                    looks_q[n_looks] = pose
                    looks_z[n_looks] = obs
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
            spent = track and (root_spent[pose] or _contains(looked, n_looked, pose))
            if depth > max_depth:
                value = _leaf_value(pose, found, spent, mass, Vmove, looks_q, looks_z, n_looks, track, fp)
                break
            child = q_child[best_i]
            while child >= 0 and v_obs[child] != obs:
                child = v_next[child]
            if child < 0:  # a new node: expand it with the prior, value it by the leaf heuristic
                child = tree_i[0]
                tree_i[0] = child + 1
                v_visits[child], v_obs[child], v_next[child] = ip[I_NVI], obs, q_child[best_i]
                q_child[best_i] = child
                _expand(child, pose, spent, looks_q, looks_z, n_looks, failed, n_failed, ip, fp, next_pose, V,
                        Vmove, mass, probs, base_cells, indptr, indices, rs_off, rs_pool, exp_d2, tree_i, v_firstq,
                        v_nq, q_kind, q_arg, q_n, q_val, q_child, w, pos)
                value = _leaf_value(pose, found, spent, mass, Vmove, looks_q, looks_z, n_looks, track, fp)
                break
            node = child
        for k in range(depth - 1, -1, -1):
            value = path_r[k] + gamma * value
            v_visits[path_v[k]] += 1
            i = path_q[k]
            n = q_n[i] + 1
            q_n[i] = n
            q_val[i] = q_val[i] + (value - q_val[i]) / n
        done += 1
    return done
