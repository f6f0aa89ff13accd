"""numba kernels of the analysis package (imported lazily)."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["viterbi_path", "viterbi_path_dt", "envelope_dominance_rows"]


@njit(cache=True)
def _banded_best(acc, j, max_step, penalty):
    """Best predecessor of state ``j``: ``max_i acc[i] - penalty (i - j)**2`` over ``|i - j| <= max_step``
    (the first of equal values); returns (value, i)."""
    best = -1e300
    arg = j
    lo = max(0, j - max_step)
    hi = min(acc.size - 1, j + max_step)
    for i in range(lo, hi + 1):
        d = i - j
        v = acc[i] - penalty * d * d
        if v > best:
            best = v
            arg = i
    return best, arg


@njit(cache=True)
def _backtrack(acc, back):
    """State path from the final accumulated scores and the back-pointers."""
    n = back.shape[0]
    path = np.empty(n, dtype=np.int64)
    path[n - 1] = int(np.argmax(acc))
    for t in range(n - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    return path


@njit(cache=True)
def viterbi_path(score, max_step, penalty):
    """Best path through ``score`` (n_frames, n_states), maximising the summed score.

    A move of ``d`` states between consecutive frames costs ``penalty * d**2``;
    moves beyond ``max_step`` states are not allowed.  Returns the state index per frame.
    """
    n, m = score.shape
    acc = score[0].astype(np.float64)
    back = np.zeros((n, m), dtype=np.int16)  # m <= 32767 states
    new = np.empty(m)
    for t in range(1, n):
        for j in range(m):
            best, arg = _banded_best(acc, j, max_step, penalty)
            new[j] = best + np.float64(score[t, j])
            back[t, j] = arg
        acc[:] = new
    return _backtrack(acc, back)


@njit(cache=True)
def viterbi_path_dt(score, max_step, penalty):
    """:func:`viterbi_path` in O(n_states) per frame: the max-plus transform
    ``max_i (acc[i] - penalty (i - j)**2)`` as the upper envelope of parabolas (Felzenszwalb and
    Huttenlocher's distance transform), restricted to ``|i - j| <= max_step`` by falling back to a
    banded scan for the (rare) states whose envelope winner lies outside the band.
    Returns the state index per frame (the same path as :func:`viterbi_path`, ties aside).
    """
    n, m = score.shape
    acc = score[0].astype(np.float64)
    back = np.zeros((n, m), dtype=np.int16)
    new = np.empty(m)
    v = np.empty(m, dtype=np.int64)  # parabola apexes of the envelope
    z = np.empty(m + 1)  # boundaries between them
    p = float(penalty)
    for t in range(1, n):
        # lower envelope of (j - i)^2 + f[i], f = -acc / p (max of acc[i] - p (j - i)^2)
        k = 0
        v[0] = 0
        z[0] = -1e300
        z[1] = 1e300
        for q in range(1, m):
            fq = -acc[q] / p + q * q
            while True:
                r = v[k]
                sq = (fq - (-acc[r] / p + r * r)) / (2.0 * (q - r))
                if sq <= z[k]:
                    k -= 1
                else:
                    break
            k += 1
            v[k] = q
            z[k] = sq
            z[k + 1] = 1e300
        k = 0
        for j in range(m):
            while z[k + 1] < j:
                k += 1
            i = v[k]
            if abs(i - j) <= max_step:
                new[j] = acc[i] - p * (i - j) * (i - j) + np.float64(score[t, j])
                back[t, j] = i
            else:
                best, arg = _banded_best(acc, j, max_step, p)
                new[j] = best + np.float64(score[t, j])
                back[t, j] = arg
        acc[:] = new
    return _backtrack(acc, back)


@njit(cache=True)
def envelope_dominance_rows(zp, ib_f, ib_b, margin, inv_nf, out):
    """Per frame and candidate: sum over the firing steps whose line stands out (``zp[r, ib_f[l, c]] > 0``) of
    ``zf - zb - (margin if zb > 0)``, ``zb`` the largest ``zp[r, ib_b[l, c, u]]`` over the fractions u, times
    ``inv_nf[c]`` (speed._envelope_dominance; the same arithmetic as its numpy form, without the
    (frames, L, n_cand, n_u) temporaries)."""
    n_fr = zp.shape[0]
    L, n_c, n_u = ib_b.shape
    for r in range(n_fr):
        row = zp[r]
        for c in range(n_c):
            acc = np.float32(0.0)
            for l in range(L):
                zf = row[ib_f[l, c]]
                if zf > 0.0:
                    zb = np.float32(0.0)
                    for k in range(n_u):
                        v = row[ib_b[l, c, k]]
                        if v > zb:
                            zb = v
                    acc += zf - zb - (margin if zb > 0.0 else np.float32(0.0))
            out[r, c] = acc * inv_nf[c]
