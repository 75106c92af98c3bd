"""Numba functions that compute exactly what CPython and numpy compute, bit for bit.

* CPython's ``random.Random`` (MT19937, ``Modules/_randommodule.c``): the
  search kernels (:mod:`.compiled`, :mod:`.compiled_multi`) draw from copies
  of the Python models' streams (:func:`mt_state`) and put them back
  (:func:`set_mt_state`), so a compiled plan draws the numbers the Python
  loop would and leaves the streams where it would.
* numpy's pairwise ``sum`` of float64 (the multi-look posterior weights).
* The view masses m(q) = b(V(q)) of :func:`.values.view_masses` (numpy's
  ``cumsum`` over ``probs[fan.indices]``, differenced at the views' bounds,
  without building the gathered array: a 64×64 room's fan table holds 2.5
  million cells) and the value iteration of :func:`.values.view_values`
  (numpy's loop over whole arrays, one pass per step of the walk): about a
  tenth of numpy's time there, the same numbers.

The generator is compiled without reference counts (``_nrt=False``, as the
kernels' helpers are: :mod:`.compiled`, "Reference counts"); ``pairwise_sum``
allocates, so it says ``_nrt=True`` (a callee inherits an unset flag from the
caller that compiles it first).

The kernels inline or link these functions into their own machine code, and
numba's on-disk cache of a kernel is checked against the kernel's file only:
after an edit here, clear the cache (the ``*.nbi`` and ``*.nbc`` files under
this package's ``__pycache__``) or the kernels keep the old code.
"""

from __future__ import annotations

import numpy as np
from numba import njit


# ---------------------------------------------------------------- CPython's Mersenne Twister
@njit(cache=True, nogil=True, _nrt=False)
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


@njit(cache=True, nogil=True, _nrt=False)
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


@njit(cache=True, nogil=True, _nrt=True)  # it allocates its stack: reference-counted even when the caller is not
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


@njit(cache=True, nogil=True)
def view_mass_rows(probs, indptr, indices):
    """m[r, q] = probs[r, V(q)].sum() as numpy's ``cs = cumsum(probs[r, indices])``, ``cs[hi] − cs[lo]``
    computes it (a sequential sum from the first cell of the table; ``indptr`` non-decreasing, as a CSR's)."""
    n_rows, n_poses = probs.shape[0], indptr.size - 1
    out = np.empty((n_rows, n_poses))
    for r in range(n_rows):
        acc = 0.0  # cs[i]: the sum of the first i gathered cells
        i = 0
        for q in range(n_poses):
            while i < indptr[q]:
                acc += probs[r, indices[i]]
                i += 1
            lo = acc
            while i < indptr[q + 1]:
                acc += probs[r, indices[i]]
                i += 1
            out[r, q] = acc - lo
    return out


@njit(cache=True, nogil=True)
def value_rows(L, nxt, r_move, gamma, max_iter):
    """Each row of :func:`.values.view_values`' value iteration, as its numpy loop computes it: from V = L,
    V ← max(L, max_d r_move + γ V[nxt[:, d]]) (every pose from the previous V) until V stays the same or
    ``max_iter`` times. A row that has converged is a fixed point, so rows iterated one by one end where
    numpy's rows, iterated together until all have converged, end."""
    n_rows, n = L.shape
    V = L.copy()
    nv = np.empty(n)
    for r in range(n_rows):
        for _ in range(max_iter):
            same = True
            for p in range(n):
                best = r_move + gamma * V[r, nxt[p, 0]]
                for d in range(1, nxt.shape[1]):
                    x = r_move + gamma * V[r, nxt[p, d]]
                    if x > best:
                        best = x
                y = L[r, p] if L[r, p] >= best else best
                nv[p] = y
                if y != V[r, p]:
                    same = False
            if same:
                break
            V[r, :] = nv
    return V
