"""Synchronous (crank-angle) averages of an envelope over the firing periods: whole-train evidence.

A single impact under the background's own loudest moments cannot be heard (docs/physics.md#detection-limits); a
train of them locked to the firing can.  Averaged over N firing periods at the same firing phase, the locked part of
an envelope keeps its height while the part that is not locked to the firing (noise, random impulses) falls like
``1/sqrt(N)`` against it.  :func:`locked_excess` measures that: the spread of the phase-bin means over what the
cycle-to-cycle scatter of each bin would give by chance (an analysis of variance over the phase bins), chunk by
chunk (a tacholess crank angle drifts over a long record, so the chunks are combined without their phases).

Not a verdict input (measured, docs/physics.md#synchronous-average): it hears faint rattle against the same record
without it, but the real idle backgrounds' own firing-locked sound (combustion, valves) spreads its figure over two
orders of magnitude, so alone it does not tell a record with rattle from one without.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

SYNC_CHUNK_S = 4.0
"""Length of the chunks whose synchronous averages are judged separately [s] (as :data:`rattle.PHASE_CHUNK_S`)."""

SYNC_MAX_BINS = 60
"""Most phase bins per firing period (3 deg of a four-cylinder's 180 deg firing period) [-]."""

SYNC_MIN_BINS = 6
"""Fewest phase bins: below it (fewer than two envelope samples per bin) nothing is judged [-]."""

SYNC_ONSET_S = 1e-3
"""The rise of the onset-sharpened envelope is taken over this lag [s]: an impact's envelope rises within about a
millisecond (the housing resonances ring up), a combustion burst over several."""


SYNC_NULL_DRAWS = 16
"""Draws of the null (every period turned by a random phase) per chunk [-]."""

SYNC_NULL_SEED = 20261217
"""Seed of the null's draws (the same record gives the same figure)."""


def _spread(v: np.ndarray):
    """``sum_b (M_b - mean M)^2 / (s_b^2 / n)`` of the periods' bin means ``v`` (n, B), and ``M - mean M``."""
    n = v.shape[0]
    mb = v.mean(axis=0)
    var = v.var(axis=0, ddof=1)
    scale = float(np.median(var))
    if not scale > 0:
        return None, None
    dev = mb - mb.mean()
    return float(np.sum(dev ** 2 / (np.maximum(var, 1e-6 * scale) / n))), dev


@dataclass(frozen=True)
class LockedExcess:
    """What :func:`locked_excess` measured.

    Attributes
    ----------
    z : float
        Standardised excess of the phase-bin means' spread over chance, summed over the chunks [-]: about N(0, 1)
        when nothing is locked to the firing; for a locked train it grows like sqrt(N) of the N periods averaged
        (at a fixed chunk length: each chunk's excess grows like its periods, the sum's null deviation like the
        square root of the chunks).
    snr : float
        The locked part's power over the cycle-to-cycle scatter of one firing period, estimated without bias
        (the excess per averaged period, mean over the bins) [-]; 0 when nothing is locked.
    periods : int
        Firing periods averaged.
    chunks : int
        Chunks judged.
    n_bins : int
        Phase bins per firing period.
    profile : ndarray, shape (n_bins,)
        The first chunk's synchronous average (bin means), minus its mean [units of the input].
    """

    z: float
    snr: float
    periods: int
    chunks: int
    n_bins: int
    profile: np.ndarray


def onset_rise(x: np.ndarray, fs: float, lag_s: float = SYNC_ONSET_S) -> np.ndarray:
    """The envelope's rise over ``lag_s``: ``max(0, x[n] - x[n - lag])`` (0 for the first ``lag`` samples)."""
    x = np.asarray(x, dtype=float)
    d = max(1, int(round(lag_s * fs)))
    out = np.zeros_like(x)
    if x.size > d:
        np.maximum(x[d:] - x[:-d], 0.0, out=out[d:])
    return out


def locked_excess(x: np.ndarray, fs: float, theta: np.ndarray, fo: float, *, chunk_s: float = SYNC_CHUNK_S,
                  max_bins: int = SYNC_MAX_BINS, highpass_s: float | None = None) -> LockedExcess:
    """How far the synchronous average of ``x`` over the firing periods stands out of its own cycle-to-cycle scatter.

    Parameters
    ----------
    x : ndarray, shape (m,)
        An envelope (or its onset rise, :func:`onset_rise`) at ``fs`` [Hz].
    theta : ndarray, shape (m,)
        Crank angle at the samples of ``x`` [rad].
    fo : float
        Firing order (firing periods per revolution) [-].
    chunk_s, max_bins : float, int
        Chunk length [s] (whole firing periods) and the most phase bins per firing period.
    highpass_s : float, optional
        Judge only the part of each period sharper than this [s]: each period's circular moving average over it
        is removed first (a linear filter, so a locked part keeps its lock; a 30 ms cosine keeps 1.3 % of its power
        at 8 ms, a 1.5 ms pulse about a third).

    Returns
    -------
    LockedExcess

    Notes
    -----
    Firing period k and phase bin b of each sample come from the crank angle; ``V[k, b]`` is the mean of ``x`` over
    those samples.  Per chunk of N periods, the bin means ``M_b`` and the bins' scatter over the periods ``s_b^2``
    give ``S = sum_b (M_b - mean M)^2 / (s_b^2 / N)``.  Its null is drawn by turning each period by a random whole
    number of bins (:data:`SYNC_NULL_DRAWS` draws: the period's own shape and scatter kept, its phase lost); for
    Gaussian scatter its mean is about B - 1 and its variance 2 (B - 1).  The excess ``lambda = S - mean(null)`` is
    near 0 when ``x`` has no part locked to the firing and ``N sum_b (locked_b - mean)^2 / s_b^2`` when it has.
    ``z`` is the chunks' summed excess over the square root of their summed null variances; ``snr`` the mean of
    ``lambda / (N B)``.
    """
    x = np.asarray(x, dtype=float)
    theta = np.asarray(theta, dtype=float)
    m = min(x.size, theta.size)
    x, theta = x[:m], theta[:m]
    empty = LockedExcess(0.0, 0.0, 0, 0, 0, np.zeros(0))
    if m < 4 or fo <= 0:
        return empty
    u = fo * theta / (2 * math.pi)  # firing periods (the phase of each as the crank angle's own, as elsewhere)
    u = u - math.floor(u[0])
    total = float(u[-1] - u[0])
    if not total > 2:
        return empty
    per_period = m / total
    n_bins = int(min(max_bins, per_period // 2))
    if n_bins < SYNC_MIN_BINS:
        return empty
    k = np.floor(u).astype(np.int64)
    b = np.minimum(((u - k) * n_bins).astype(np.int64), n_bins - 1)
    n_per = int(k[-1]) + 1
    idx = k * n_bins + b
    s = np.bincount(idx, weights=x, minlength=n_per * n_bins).reshape(n_per, n_bins)
    c = np.bincount(idx, minlength=n_per * n_bins).reshape(n_per, n_bins)
    full = np.all(c > 0, axis=1)  # whole periods only (the first and last are cut)
    full[0] = full[-1] = False
    v = s[full] / c[full]
    kk = np.flatnonzero(full)
    f_fire = total / (m / fs)
    if highpass_s is not None:  # each period minus its circular moving average over highpass_s: the sharp part
        w = int(round(highpass_s * f_fire * n_bins)) | 1
        if w >= 3 and w < n_bins:
            cs = np.cumsum(np.concatenate([v[:, -(w // 2):], v, v[:, : w // 2]], axis=1), axis=1)
            cs = np.concatenate([np.zeros((v.shape[0], 1)), cs], axis=1)
            v = v - (cs[:, w:] - cs[:, :-w]) / w
    # equal chunks of about chunk_s (no short remainder: its null would be poorly measured)
    n_chunks = max(1, int(round(kk.size / max(chunk_s * f_fire, 3.0))))
    edges = np.linspace(0, kk.size, n_chunks + 1).astype(int)
    rng = np.random.default_rng(SYNC_NULL_SEED)
    lam_sum, null_var, snr_num, chunks, periods = 0.0, 0.0, 0.0, 0, 0
    profile = np.zeros(n_bins)
    cols = np.arange(n_bins)
    for e0, e1 in zip(edges[:-1], edges[1:]):
        n = int(e1 - e0)
        if n < 3:
            continue
        vc = v[e0:e1]
        stat, dev = _spread(vc)
        if stat is None:
            continue
        # the null: each period turned by a random whole number of bins (its own shape kept, its phase lost)
        shift = rng.integers(0, n_bins, size=(SYNC_NULL_DRAWS, n))
        nulls = np.array([_spread(vc[np.arange(n)[:, None], (cols[None, :] + sh[:, None]) % n_bins])[0] or 0.0
                          for sh in shift])
        lam_sum += stat - float(nulls.mean())
        null_var += float(nulls.var(ddof=1))
        snr_num += (stat - float(nulls.mean())) / (n * n_bins)
        if chunks == 0:
            profile = dev
        chunks += 1
        periods += n
    if chunks == 0 or not null_var > 0:
        return empty
    z = lam_sum / math.sqrt(null_var)
    snr = max(0.0, snr_num / chunks)
    return LockedExcess(float(z), float(snr), periods, chunks, n_bins, profile)
