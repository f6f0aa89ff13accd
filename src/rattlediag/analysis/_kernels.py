"""numba kernels of the analysis package (imported lazily)."""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["viterbi_path"]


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
            best = -1e300
            arg = j
            lo = max(0, j - max_step)
            hi = min(m - 1, j + max_step)
            for i in range(lo, hi + 1):
                d = i - j
                v = acc[i] - penalty * d * d
                if v > best:
                    best = v
                    arg = i
            new[j] = best + np.float64(score[t, j])
            back[t, j] = arg
        acc[:] = new
    path = np.empty(n, dtype=np.int64)
    path[n - 1] = int(np.argmax(acc))
    for t in range(n - 1, 0, -1):
        path[t - 1] = back[t, path[t]]
    return path
