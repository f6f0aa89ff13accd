"""How many housing resonances the detected impacts ring: the spectral breadth of an impact.

A tooth impact is a force pulse of about 0.1 ms (docs/physics.md#contact) whose spectrum is flat
to several kHz: it rings every housing mode it reaches, so the impacts' mean spectrum shows several
resonance peaks across the impact band (through a shaft/bearing stage the upper ones weaker,
-40 dB/decade above the stage, but still peaks).  An injector or valve tick, or a bearing defect
impulse seen through one structural resonance, rings ONE narrow resonance: one peak, however loud
(its skirts and its flat static response below the resonance, ``2 zeta`` = -28 dB at zeta = 2 %
under the peak, carry no peak of their own).  Three sub-bands of an octave each (the impact
detector's) cannot tell the two apart; a spectrum of 125 Hz resolution can.

:func:`power_spectra_at` reads the signal once more (blockwise, nothing held but the windows) and
averages the power spectra of short Hann windows at given times; :func:`resonance_count` counts the
peaks of the impacts' own power spectrum (impact windows minus background windows) that stand
:data:`RING_MIN_EXCESS_DB` over the background, :data:`RING_MIN_PROMINENCE_DB` over their
surroundings and within :data:`RING_WITHIN_DB` of the strongest.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RING_MIN_EXCESS_DB", "RING_MIN_PROMINENCE_DB", "RING_WITHIN_DB", "WINDOW_S", "PRE_S",
           "power_spectra_at", "window_starts", "resonance_count"]

WINDOW_S = 8e-3
"""Window length [s] (Hann: 125 Hz bins; modes closer than about 300 Hz count as one)."""
PRE_S = 3e-3
"""The window starts this long before the detected envelope peak [s]: the impact's arrival can come up to
a few ms before the peak of its envelope (the detector's rising edge, rattle._onset_rise_db)."""
RING_MIN_EXCESS_DB = 6.0
"""A resonance peak of the impacts' own power stands this far over the background's power there [dB] ..."""
RING_MIN_PROMINENCE_DB = 4.0
"""... this far over the spectrum around it (scipy.signal.find_peaks prominence, in dB) ..."""
RING_WITHIN_DB = 30.0
"""... and within this much of the strongest peak [dB]."""
MAX_WINDOWS = 400
"""Windows averaged at most, each kind (evenly strided over the record)."""


def _strided(i: np.ndarray, n_max: int) -> np.ndarray:
    return i[:: max(1, int(np.ceil(i.size / n_max)))] if i.size else i


def power_spectra_at(blocks, fs: float, starts: list, n_win: int) -> list:
    """Mean power spectra of Hann windows starting at given samples.

    Parameters
    ----------
    blocks : iterable of ndarray
        The signal in consecutive 1-D blocks [Pa].
    fs : float
        Sample rate [Hz].
    starts : list of ndarray of int
        For each set of windows, their first samples (sample index; sorted, inside the signal).
    n_win : int
        Window length [samples].

    Returns
    -------
    list of ndarray
        For each set, the mean one-sided power spectral density on ``numpy.fft.rfftfreq(n_win, 1/fs)``
        [Pa^2/Hz] (NaN without any window).
    """
    w = np.hanning(n_win)
    nf = n_win // 2 + 1
    sums = [np.zeros(nf) for _ in starts]
    counts = [0 for _ in starts]
    ptr = [0 for _ in starts]
    tail = np.zeros(0)
    t0 = 0  # sample index of tail[0]
    for blk in blocks:
        buf = np.concatenate((tail, blk)) if tail.size else np.asarray(blk, dtype=float)
        end = t0 + buf.size
        for s, st in enumerate(starts):
            j0 = ptr[s]
            j1 = int(np.searchsorted(st, end - n_win, side="right"))  # windows complete within buf
            for a in range(j0, j1, 64):  # at most 64 windows at once
                idx = st[a:min(j1, a + 64)] - t0
                seg = buf[idx[:, None] + np.arange(n_win)[None, :]] * w
                sums[s] += (np.abs(np.fft.rfft(seg, axis=1)) ** 2).sum(axis=0)
            counts[s] += j1 - j0
            ptr[s] = j1
        keep = min(buf.size, n_win)
        tail = buf[buf.size - keep:].copy()
        t0 = end - keep
    scale = 2.0 / (fs * np.sum(w ** 2))
    return [s_ * scale / c if c else np.full(nf, np.nan) for s_, c in zip(sums, counts)]


def window_starts(t_s: np.ndarray, fs: float, n_total: int) -> np.ndarray:
    """First samples of the windows at the given envelope-peak times (``PRE_S`` before, at most
    :data:`MAX_WINDOWS`, inside the record).

    Parameters
    ----------
    t_s : ndarray
        Envelope-peak times [s].
    fs : float
        Sample rate [Hz].
    n_total : int
        Samples in the record (count).
    """
    n_win = int(round(WINDOW_S * fs))
    st = np.round((np.asarray(t_s, dtype=float) - PRE_S) * fs).astype(np.int64)
    st = st[(st >= 0) & (st + n_win <= n_total)]
    return _strided(np.unique(st), MAX_WINDOWS)


def resonance_count(f_hz: np.ndarray, p_imp: np.ndarray, p_bg: np.ndarray, band_hz: tuple) -> int:
    """Resonance peaks of the impacts' own power spectrum within ``band_hz`` (see the module docstring).

    Parameters
    ----------
    f_hz : ndarray
        Frequencies of the spectra [Hz].
    p_imp, p_bg : ndarray
        Mean power spectra of the impact windows and of the background windows [Pa^2/Hz].
    band_hz : (float, float)
        The impact band [Hz].
    """
    from scipy.signal import find_peaks

    p_imp = np.asarray(p_imp, dtype=float)
    p_bg = np.asarray(p_bg, dtype=float)
    sel = (f_hz >= band_hz[0]) & (f_hz <= band_hz[1])
    if sel.sum() < 3 or not np.all(np.isfinite(p_imp[sel])) or not np.all(np.isfinite(p_bg[sel])):
        return 0
    own = np.maximum(p_imp[sel] - p_bg[sel], 0.0)
    top = float(own.max())
    if not top > 0:
        return 0
    ld = 10.0 * np.log10(np.maximum(own, top * 1e-8) / top)
    pk, _ = find_peaks(np.concatenate(([-np.inf], ld, [-np.inf])), prominence=RING_MIN_PROMINENCE_DB)
    pk = pk - 1
    ok = (own[pk] >= (10 ** (RING_MIN_EXCESS_DB / 10) - 1.0) * p_bg[sel][pk]) & (ld[pk] >= -RING_WITHIN_DB)
    return int(np.sum(ok))
