"""Sound levels: A-weighting, Leq, SPL against time, 1/3-octave bands, loudness.

All functions take sound pressure in pascal with the time axis last and the
sample rate ``fs`` [Hz] explicit.  Levels are in dB re 20 µPa
(:data:`rattlediag.units.P_REF`).

Functions
---------
a_weighting_db(f_hz)                      A-weighting [dB] (IEC 61672-1 analytic form)
a_weighting_sos(fs)                       digital A-weighting filter (second-order sections)
leq_db(p, fs, *, weighting)               equivalent continuous level (exact frequency-domain weighting)
spl_time(p, fs, *, weighting, time_weighting)   sound level meter: L_AF(t), L_AS(t), ...
third_octave_levels(p, fs, *, weighting)  1/3-octave band levels (IEC 61260-1 base-10 bands)
loudness_zwst(p, fs, *, field_type)       ISO 532-1 stationary loudness (MOSQITO)
loudness_zwtv(p, fs, *, field_type)       ISO 532-1 time-varying loudness (MOSQITO)
"""

from __future__ import annotations

import contextlib
import io
import logging
import math

import numpy as np

from .errors import ParameterError
from .units import P_REF

__all__ = [
    "A_WEIGHTING_TABLE_DB",
    "CLASS1_TOLERANCE_DB",
    "a_weighting_db",
    "a_weighting_sos",
    "leq_db",
    "spl_time",
    "third_octave_centres_hz",
    "third_octave_levels",
    "loudness_zwst",
    "loudness_zwtv",
]

_log = logging.getLogger(__name__)

# Pole frequencies of the A-weighting [Hz] (IEC 61672-1:2013, Annex E).
_F1, _F2, _F3, _F4 = 20.598997, 107.65265, 737.86223, 12194.217
# Normalisation A1000 = 20 log10 R_A(1 kHz) = -1.99966 dB (IEC 61672-1 rounds it to -2.000), so that
# A(1 kHz) = 0 dB exactly; with it the formula reproduces every entry of the IEC table.
_A1000 = 20.0 * math.log10(
    _F4**2 * 1e12 / ((1e6 + _F1**2) * math.sqrt((1e6 + _F2**2) * (1e6 + _F3**2)) * (1e6 + _F4**2))
)

A_WEIGHTING_TABLE_DB = {
    10.0: -70.4, 12.5: -63.4, 16.0: -56.7, 20.0: -50.5, 25.0: -44.7, 31.5: -39.4, 40.0: -34.6,
    50.0: -30.2, 63.0: -26.2, 80.0: -22.5, 100.0: -19.1, 125.0: -16.1, 160.0: -13.4, 200.0: -10.9,
    250.0: -8.6, 315.0: -6.6, 400.0: -4.8, 500.0: -3.2, 630.0: -1.9, 800.0: -0.8, 1000.0: 0.0,
    1250.0: 0.6, 1600.0: 1.0, 2000.0: 1.2, 2500.0: 1.3, 3150.0: 1.2, 4000.0: 1.0, 5000.0: 0.5,
    6300.0: -0.1, 8000.0: -1.1, 10000.0: -2.5, 12500.0: -4.3, 16000.0: -6.6, 20000.0: -9.3,
}
"""IEC 61672-1:2013 Table 3: A-weighting at the nominal 1/3-octave frequencies [dB].

The table is defined at the exact base-10 frequencies ``1000 * 10**(n/10)`` Hz."""

CLASS1_TOLERANCE_DB = {
    10.0: (3.5, -math.inf), 12.5: (3.0, -math.inf), 16.0: (2.5, -4.5), 20.0: (2.5, -2.5),
    25.0: (2.5, -2.0), 31.5: (2.0, -1.5), 40.0: (1.5, -1.5), 50.0: (1.5, -1.5), 63.0: (1.5, -1.5),
    80.0: (1.5, -1.5), 100.0: (1.5, -1.5), 125.0: (1.5, -1.5), 160.0: (1.5, -1.5), 200.0: (1.4, -1.4),
    250.0: (1.4, -1.4), 315.0: (1.4, -1.4), 400.0: (1.4, -1.4), 500.0: (1.4, -1.4), 630.0: (1.4, -1.4),
    800.0: (1.4, -1.4), 1000.0: (1.1, -1.1), 1250.0: (1.4, -1.4), 1600.0: (1.6, -1.6),
    2000.0: (1.6, -1.6), 2500.0: (1.6, -1.6), 3150.0: (1.6, -1.6), 4000.0: (1.6, -1.6),
    5000.0: (2.1, -2.1), 6300.0: (2.1, -2.6), 8000.0: (2.1, -3.1), 10000.0: (2.6, -3.6),
    12500.0: (3.0, -6.0), 16000.0: (3.5, -17.0), 20000.0: (4.0, -math.inf),
}
"""Class-1 tolerance limits (upper, lower) [dB] of IEC 61672-1:2002, Table 2, at the nominal
1/3-octave frequencies (the deviation of a weighting from its design goal must stay inside)."""


def _check_signal(p, fs) -> tuple[np.ndarray, float]:
    """Validate a pressure signal and its sample rate; returns float arrays."""
    try:
        fs = float(fs)
    except (TypeError, ValueError):
        raise ParameterError(f"fs={fs!r} must be a number [Hz]") from None
    if not (math.isfinite(fs) and fs > 0):
        raise ParameterError(f"fs={fs!r} Hz must be finite and > 0")
    p = np.asarray(p, dtype=float)
    if p.ndim < 1 or p.shape[-1] == 0:
        raise ParameterError(f"signal must have at least one sample on its last axis, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ParameterError("signal holds non-finite samples (NaN or inf)")
    return p, fs


def _check_weighting(weighting: str) -> str:
    w = str(weighting).upper()
    if w not in ("A", "Z"):
        raise ParameterError(f"weighting={weighting!r} is not known: use 'A' or 'Z'")
    return w


def a_weighting_db(f_hz):
    """A-weighting gain [dB] at frequency ``f_hz`` [Hz].

    Parameters
    ----------
    f_hz : float or array_like
        Frequency [Hz], >= 0.

    Returns
    -------
    float or ndarray
        A(f) [dB]; ``-inf`` at 0 Hz.

    Notes
    -----
    ``A(f) = 20 log10(R_A(f)) - A1000`` with
    ``R_A = f4^2 f^4 / ((f^2 + f1^2) sqrt((f^2 + f2^2)(f^2 + f3^2)) (f^2 + f4^2))``
    and ``A1000 = 20 log10 R_A(1 kHz)`` (-1.99966 dB; the standard rounds it to -2.000 dB,
    REFERENCE §5 writes ``+2.00``), so that A(1 kHz) = 0 dB exactly.

    References
    ----------
    IEC 61672-1:2013, Electroacoustics - Sound level meters - Part 1, Annex E, equations (E.6).
    """
    f = np.asarray(f_hz, dtype=float)
    f2 = f * f
    with np.errstate(divide="ignore"):
        ra = (_F4**2 * f2 * f2) / (
            (f2 + _F1**2) * np.sqrt((f2 + _F2**2) * (f2 + _F3**2)) * (f2 + _F4**2)
        )
        out = 20.0 * np.log10(ra) - _A1000
    return float(out) if out.ndim == 0 else out


def a_weighting_sos(fs: float) -> np.ndarray:
    """Digital A-weighting filter as second-order sections, for sample rate ``fs`` [Hz].

    The analog prototype (IEC 61672-1 Annex E: double poles at f1 and f4, single poles
    at f2 and f3, four zeros at 0 Hz) is mapped by the bilinear transform. Within the
    class-1 tolerance for ``fs >= 44.1 kHz`` (tested); the warping near Nyquist makes it
    fall short of class 1 above about 10 kHz at lower rates.

    Parameters
    ----------
    fs : float
        Sample rate [Hz].

    Returns
    -------
    ndarray, shape (n_sections, 6)
        Second-order sections for :func:`scipy.signal.sosfilt`.
    """
    from scipy import signal

    fs = float(fs)
    if not (math.isfinite(fs) and fs > 0):
        raise ParameterError(f"fs={fs!r} Hz must be finite and > 0")
    w = 2.0 * math.pi
    zeros = [0.0] * 4
    poles = [-w * _F1, -w * _F1, -w * _F2, -w * _F3, -w * _F4, -w * _F4]
    k = (w * _F4) ** 2 * 10.0 ** (-_A1000 / 20.0)
    z, p, kd = signal.bilinear_zpk(zeros, poles, k, fs)
    sos = signal.zpk2sos(z, p, kd)
    # renormalise exactly to 0 dB at 1 kHz
    _, h = signal.sosfreqz(sos, worN=[1000.0], fs=fs)
    sos[0, :3] /= abs(h[0])
    return sos


def _band_power_weights(n: int, fs: float, weighting: str) -> tuple[np.ndarray, np.ndarray]:
    """Frequencies of the rfft bins and the one-sided power factors (with weighting)."""
    f = np.fft.rfftfreq(n, d=1.0 / fs)
    fac = np.full(f.size, 2.0)
    fac[0] = 1.0
    if n % 2 == 0:
        fac[-1] = 1.0
    if weighting == "A":
        with np.errstate(divide="ignore"):
            fac = fac * 10.0 ** (np.asarray(a_weighting_db(f)) / 10.0)
    return f, fac


def _mean_square(p: np.ndarray, fs: float, weighting: str) -> np.ndarray:
    """Mean square [Pa^2] along the last axis, weighted in the frequency domain."""
    if weighting == "Z":
        return np.mean(p * p, axis=-1)
    n = p.shape[-1]
    _, fac = _band_power_weights(n, fs, weighting)
    x = np.fft.rfft(p, axis=-1)
    return np.sum(fac * (x.real**2 + x.imag**2), axis=-1) / float(n) ** 2


def _to_db(ms) -> float | np.ndarray:
    with np.errstate(divide="ignore"):
        out = 10.0 * np.log10(np.asarray(ms, dtype=float) / P_REF**2)
    return float(out) if np.ndim(out) == 0 else out


def leq_db(p, fs, *, weighting: str = "Z"):
    """Equivalent continuous sound pressure level [dB re 20 µPa].

    Parameters
    ----------
    p : array_like, shape (..., n_samples)
        Sound pressure [Pa].
    fs : float
        Sample rate [Hz].
    weighting : {'Z', 'A'}
        Frequency weighting. 'A' is applied exactly in the frequency domain
        (Parseval over the whole record with the analytic A(f)).

    Returns
    -------
    float or ndarray
        ``10 log10(mean(p_w^2) / p0^2)``; ``-inf`` for a silent signal.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(48000) / 48000
    >>> round(leq_db(np.sqrt(2) * np.sin(2 * np.pi * 1000 * t), 48000), 2)
    93.98
    """
    p, fs = _check_signal(p, fs)
    return _to_db(_mean_square(p, fs, _check_weighting(weighting)))


_TIME_CONSTANTS_S = {"fast": 0.125, "slow": 1.0}


def spl_time(p, fs, *, weighting: str = "A", time_weighting: str = "fast"):
    """Time-weighted sound level, as a sound level meter shows it.

    Parameters
    ----------
    p : array_like, shape (n_samples,)
        Sound pressure [Pa].
    fs : float
        Sample rate [Hz].
    weighting : {'A', 'Z'}
        Frequency weighting, applied by the digital filter :func:`a_weighting_sos`.
    time_weighting : {'fast', 'slow'}
        Exponential time weighting, time constant 0.125 s (F) or 1 s (S).

    Returns
    -------
    t_s : ndarray, shape (n_samples,)
        Time of each sample [s].
    level_db : ndarray, shape (n_samples,)
        ``L(t) = 10 log10((1/tau) int p_w^2(s) exp(-(t-s)/tau) ds / p0^2)`` [dB re 20 µPa],
        starting from rest (``-inf`` before the first non-zero sample).

    References
    ----------
    IEC 61672-1:2013, 5.7 (time weightings F and S).
    """
    from scipy import signal

    p, fs = _check_signal(p, fs)
    if p.ndim != 1:
        raise ParameterError(f"spl_time needs a 1-D signal, got shape {p.shape}")
    w = _check_weighting(weighting)
    tw = str(time_weighting).lower()
    if tw not in _TIME_CONSTANTS_S:
        raise ParameterError(f"time_weighting={time_weighting!r} is not known: use 'fast' or 'slow'")
    x = signal.sosfilt(a_weighting_sos(fs), p) if w == "A" else p
    alpha = 1.0 - math.exp(-1.0 / (_TIME_CONSTANTS_S[tw] * fs))
    ms = signal.lfilter([alpha], [1.0, alpha - 1.0], x * x)
    return np.arange(p.size) / fs, _to_db(np.maximum(ms, 0.0))


def third_octave_centres_hz(f_min: float = 25.0, f_max: float = 20000.0) -> np.ndarray:
    """Exact base-10 1/3-octave mid-band frequencies ``1000 * 10**(n/10)`` [Hz] in a range.

    Parameters
    ----------
    f_min, f_max : float
        Range [Hz]; bands whose nominal frequency lies inside are returned (IEC 61260-1:2014, 5.4).

    Returns
    -------
    ndarray
        Mid-band frequencies [Hz], increasing.
    """
    n = np.arange(math.floor(10 * math.log10(f_min / 1000.0) - 1e-9) - 1, math.ceil(10 * math.log10(f_max / 1000.0)) + 2)
    fm = 1000.0 * 10.0 ** (n / 10.0)
    keep = (fm >= f_min / 1.06) & (fm <= f_max * 1.06)
    return fm[keep]


def third_octave_levels(p, fs, *, weighting: str = "Z", f_min: float = 25.0, f_max: float = 20000.0):
    """1/3-octave band levels [dB re 20 µPa].

    The band power is the power of the record's spectrum between the band edges
    ``fm * 10**(-1/20)`` and ``fm * 10**(1/20)`` (ideal band filters; the bands tile the
    spectrum, so the band powers add up to the Leq). Bands whose upper edge exceeds the
    Nyquist frequency are left out.

    Parameters
    ----------
    p : array_like, shape (..., n_samples)
        Sound pressure [Pa].
    fs : float
        Sample rate [Hz].
    weighting : {'Z', 'A'}
        Frequency weighting of the band levels.
    f_min, f_max : float
        Range of mid-band frequencies [Hz].

    Returns
    -------
    centres_hz : ndarray, shape (n_bands,)
        Exact mid-band frequencies [Hz].
    levels_db : ndarray, shape (..., n_bands)
        Band levels [dB re 20 µPa].
    """
    p, fs = _check_signal(p, fs)
    w = _check_weighting(weighting)
    fm = third_octave_centres_hz(f_min, f_max)
    fm = fm[fm * 10.0 ** 0.05 <= fs / 2.0]
    n = p.shape[-1]
    f, fac = _band_power_weights(n, fs, w)
    x = np.fft.rfft(p, axis=-1)
    pw = fac * (x.real**2 + x.imag**2) / float(n) ** 2
    edges = np.concatenate([fm * 10.0 ** -0.05, fm[-1:] * 10.0 ** 0.05])
    idx = np.searchsorted(f, edges, side="left")
    csum = np.concatenate([np.zeros(pw.shape[:-1] + (1,)), np.cumsum(pw, axis=-1)], axis=-1)
    band = csum[..., idx[1:]] - csum[..., idx[:-1]]
    return fm, _to_db(band)


def _prepare_for_mosqito(p, fs) -> tuple[np.ndarray, float]:
    from scipy import signal

    p, fs = _check_signal(p, fs)
    if p.ndim != 1:
        raise ParameterError(f"loudness needs a 1-D signal, got shape {p.shape}")
    if fs < 48000.0:
        # ISO 532-1 filter banks are specified at 48 kHz; resample here (polyphase, exact
        # rational ratio when possible) instead of letting MOSQITO print and FFT-resample.
        from fractions import Fraction

        r = Fraction(48000, 1) / Fraction(fs).limit_denominator(1000)
        _log.info("loudness: resampling from %g Hz to 48 kHz (ISO 532-1)", fs)
        p = signal.resample_poly(p, r.numerator, r.denominator)
        fs = 48000.0
    return p, fs


def _quiet(fn, *args, **kw):
    """Call a MOSQITO function with its stdout chatter captured and logged."""
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf), np.errstate(divide="ignore", invalid="ignore"):
        out = fn(*args, **kw)
    if buf.getvalue().strip():
        _log.info("mosqito: %s", buf.getvalue().strip())
    return out


def _check_field(field_type: str) -> str:
    if field_type not in ("free", "diffuse"):
        raise ParameterError(f"field_type={field_type!r} is not known: use 'free' or 'diffuse'")
    return field_type


def loudness_zwst(p, fs, *, field_type: str = "free"):
    """Stationary loudness after ISO 532-1:2017 (Zwicker method), via MOSQITO.

    Parameters
    ----------
    p : array_like, shape (n_samples,)
        Sound pressure [Pa] of a stationary sound.
    fs : float
        Sample rate [Hz]; below 48 kHz the signal is resampled to 48 kHz first.
    field_type : {'free', 'diffuse'}
        Sound field.

    Returns
    -------
    n_sone : float
        Total loudness [sone].
    specific : ndarray, shape (240,)
        Specific loudness [sone/Bark].
    bark : ndarray, shape (240,)
        Critical-band rate axis [Bark].

    References
    ----------
    ISO 532-1:2017, Acoustics - Methods for calculating loudness - Part 1: Zwicker method.
    """
    from mosqito.sq_metrics import loudness_zwst as _zwst

    p, fs = _prepare_for_mosqito(p, fs)
    n, spec, bark = _quiet(_zwst, p, fs, field_type=_check_field(field_type))
    return float(n), np.asarray(spec, dtype=float), np.asarray(bark, dtype=float)


def loudness_zwtv(p, fs, *, field_type: str = "free"):
    """Time-varying loudness after ISO 532-1:2017 (Zwicker method), via MOSQITO.

    Parameters
    ----------
    p : array_like, shape (n_samples,)
        Sound pressure [Pa].
    fs : float
        Sample rate [Hz]; below 48 kHz the signal is resampled to 48 kHz first.
    field_type : {'free', 'diffuse'}
        Sound field.

    Returns
    -------
    n_sone : ndarray, shape (n_times,)
        Total loudness against time [sone] (2 ms steps).
    specific : ndarray, shape (240, n_times)
        Specific loudness [sone/Bark].
    bark : ndarray, shape (240,)
        Critical-band rate axis [Bark].
    t_s : ndarray, shape (n_times,)
        Time axis [s].
    """
    from mosqito.sq_metrics import loudness_zwtv as _zwtv

    p, fs = _prepare_for_mosqito(p, fs)
    n, spec, bark, t = _quiet(_zwtv, p, fs, field_type=_check_field(field_type))
    return (np.asarray(n, dtype=float), np.asarray(spec, dtype=float), np.asarray(bark, dtype=float),
            np.asarray(t, dtype=float))
