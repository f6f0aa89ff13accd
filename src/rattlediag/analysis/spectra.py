"""Spectrograms, A-weighting and frame helpers.

Spectrograms have shape ``(n_freqs, n_frames)`` and come back with their axes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..units import P_REF

__all__ = ["Spectrogram", "spectrogram", "a_weighting_db", "frames", "stft_power", "parabolic_offset",
           "prediction_error_filter"]


def parabolic_offset(y0, y1, y2, *, curvature_max: float = 0.0):
    """Where the parabola through ``(-1, y0), (0, y1), (1, y2)`` peaks, relative to the middle point.

    Parameters
    ----------
    y0, y1, y2 : array_like
        Values at the middle point's left neighbour, the point, its right neighbour [unit].
    curvature_max : float
        The parabola must bend down by more than this (``y0 - 2 y1 + y2 < curvature_max``) [unit]; elsewhere the
        offset is 0.

    Returns
    -------
    ndarray
        The vertex's offset ``(y0 - y2) / (2 (y0 - 2 y1 + y2))``, clipped to [-0.5, 0.5] [samples].
    """
    den = y0 - 2 * y1 + y2
    down = den < curvature_max
    return np.clip(np.where(down, 0.5 * (y0 - y2) / np.where(down, den, -1.0), 0.0), -0.5, 0.5)


def prediction_error_filter(power: np.ndarray, n: int, order: int, loading: float = 1e-6) -> np.ndarray:
    """The order-``order`` linear-prediction error (whitening) filter of a signal with power spectrum ``power``.

    The autocorrelation is the inverse FFT of the power spectrum (``power``: the summed ``|rfft|^2`` of blocks of
    ``n`` samples), the predictor its Yule-Walker solution (Levinson recursion, :func:`scipy.linalg.solve_toeplitz`)
    with the zero lag loaded by ``1 + loading`` (a floor under spectral nulls).  Filtering with
    ``[1, a_1, ..., a_p]`` leaves what the past ``p`` samples do not predict: a stationary background (engine lines,
    coloured noise) comes out nearly white, an impact ringing a resonance as a short burst at its arrival
    (linear-prediction filtering, Randall & Antoni, *Mech. Syst. Signal Process.* 25 (2011) 485-520, sec. 3.2).

    Parameters
    ----------
    power : ndarray
        One-sided power spectrum (``n // 2 + 1`` bins) [unit^2 per bin, any scale].
    n : int
        Block length it was computed on [samples] (> ``order``).
    order : int
        Predictor length [samples] (>= 1).
    loading : float
        Relative diagonal loading of the autocorrelation (dimensionless, >= 0).

    Returns
    -------
    ndarray, shape (order + 1,)
        FIR coefficients, ``[1.0]`` for a silent signal.
    """
    from scipy.linalg import solve_toeplitz

    order = int(order)
    r = np.fft.irfft(np.asarray(power, dtype=float), n=int(n))[: order + 1]
    if order < 1 or r.size < order + 1 or not r[0] > 0:
        return np.ones(1)
    r = r.copy()
    r[0] *= 1.0 + loading
    a = solve_toeplitz(r[:order], -r[1 : order + 1])
    if not np.all(np.isfinite(a)):
        return np.ones(1)
    return np.concatenate(([1.0], a))


def a_weighting_db(f_hz):
    """A-weighting [dB] of IEC 61672-1 (:func:`rattlediag.levels.a_weighting_db`).

    Parameters
    ----------
    f_hz : array_like
        Frequency [Hz].
    """
    from ..levels import a_weighting_db as _a

    return np.asarray(_a(f_hz), dtype=float)


def frames(x: np.ndarray, n_win: int, hop: int) -> np.ndarray:
    """Read-only view of overlapping frames, shape (n_frames, n_win); the last partial frame is dropped.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Signal [unit].
    n_win : int
        Frame length (samples).
    hop : int
        Hop between frame starts (samples), >= 1.
    """
    if x.size < n_win:
        return np.zeros((0, n_win))
    return np.lib.stride_tricks.sliding_window_view(x, n_win)[::hop]


def stft_power(
    x: np.ndarray, fs: float, *, n_win: int, hop: int, n_fft: int | None = None, chunk: int = 256
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Power spectrum per frame (Hann window), computed in chunks of frames.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Signal [unit].
    fs : float
        Sample rate [Hz].
    n_win : int
        Frame (window) length [samples].
    hop : int
        Hop between frames [samples].
    n_fft : int, optional
        FFT length (zero padding), default ``n_win``.
    chunk : int
        Frames transformed at once.

    Returns
    -------
    freqs_hz : ndarray, shape (n_freqs,)
        Bin frequencies [Hz].
    times_s : ndarray, shape (n_frames,)
        Frame centres [s].
    power : ndarray, shape (n_frames, n_freqs), float32
        ``|X|^2 * 2 / (sum w)^2``: the peak bin of a sine of amplitude A is A^2/2 [unit^2].
    """
    n_fft = n_fft or n_win
    w = np.hanning(n_win + 2)[1:-1]
    scale = 2.0 / np.sum(w) ** 2
    fr = frames(x, n_win, hop)
    out = np.empty((fr.shape[0], n_fft // 2 + 1), dtype=np.float32)
    for i in range(0, fr.shape[0], chunk):
        seg = fr[i : i + chunk] * w
        out[i : i + chunk] = (np.abs(np.fft.rfft(seg, n=n_fft, axis=1)) ** 2) * scale
    freqs = np.fft.rfftfreq(n_fft, 1.0 / fs)
    times = (np.arange(fr.shape[0]) * hop + n_win / 2) / fs
    return freqs, times, out


@dataclass(frozen=True, eq=False)
class Spectrogram:
    """A power spectrogram with its axes.

    Attributes
    ----------
    freqs_hz : ndarray, shape (n_freqs,)
        Bin frequencies [Hz].
    times_s : ndarray, shape (n_frames,)
        Frame centres [s].
    power : ndarray, shape (n_freqs, n_frames)
        Mean-square pressure per bin [Pa^2] (A-weighted when ``weighting == "A"``).
    weighting : str
        "Z" or "A".
    """

    freqs_hz: np.ndarray
    times_s: np.ndarray
    power: np.ndarray
    weighting: str

    @property
    def level_db(self) -> np.ndarray:
        """Level per bin [dB re 20 µPa]."""
        return 10.0 * np.log10(np.maximum(self.power, 1e-30) / P_REF**2)


def spectrogram(
    x: np.ndarray, fs: float, *, n_fft: int = 8192, hop: int = 2048, weighting: str = "Z",
    max_frames: int | None = None,
) -> Spectrogram:
    """Short-time power spectrum of a pressure signal.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Sound pressure [Pa] (or any unit: the power is in unit^2).
    fs : float
        Sample rate [Hz].
    n_fft : int
        Window and FFT length [samples] (Hann window), >= 16; longer than the signal: the largest
        power of two that fits is used, with a warning.
    hop : int
        Hop between frames [samples], 1..n_fft.
    weighting : {"Z", "A"}
        Frequency weighting of the power (IEC 61672-1 A-weighting).
    max_frames : int, optional
        Average consecutive frames so that at most this many remain (for display of long files).

    Returns
    -------
    Spectrogram

    Notes
    -----
    With the scaling ``2|X|^2/(sum w)^2`` the peak bin of a sine of amplitude A
    holds A^2/2 (its mean square); the sum over all bins times
    ``sum(w)^2/(n_fft sum(w^2))`` is the frame's mean square (Parseval).
    """
    if weighting not in ("Z", "A"):
        raise ParameterError(f"weighting={weighting!r} must be 'Z' or 'A'", param="weighting")
    if not (math.isfinite(fs) and fs > 0):
        raise ParameterError(f"fs={fs} must be > 0 [Hz]", param="fs")
    if int(n_fft) != n_fft or n_fft < 16:
        raise ParameterError(f"n_fft={n_fft} must be an integer >= 16 [samples]", param="n_fft")
    if int(hop) != hop or not 1 <= hop <= n_fft:
        raise ParameterError(f"hop={hop} must be an integer in 1..n_fft={n_fft} [samples]", param="hop")
    n_fft, hop = int(n_fft), int(hop)
    if n_fft > x.size:
        import warnings

        from ..errors import RattleDiagWarning

        short = int(max(16, 1 << int(math.floor(math.log2(max(x.size, 16))))))
        warnings.warn(f"n_fft={n_fft} is longer than the signal ({x.size} samples): spectrogram frames of {short} "
                      f"samples used instead", RattleDiagWarning, stacklevel=2)
        n_fft = short
        hop = min(hop, n_fft)
    f, t, p = stft_power(np.asarray(x, dtype=float), fs, n_win=n_fft, hop=hop)
    if max_frames is not None and p.shape[0] > max_frames:
        k = int(math.ceil(p.shape[0] / max_frames))
        m = p.shape[0] // k
        p = p[: m * k].reshape(m, k, -1).mean(axis=1)
        t = t[: m * k].reshape(m, k).mean(axis=1)
    if weighting == "A":
        p = p * (10.0 ** (a_weighting_db(np.maximum(f, 1e-3)) / 10.0)).astype(np.float32)
    return Spectrogram(freqs_hz=f, times_s=t, power=np.ascontiguousarray(p.T), weighting=weighting)
