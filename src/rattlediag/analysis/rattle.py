"""Rattle features (impacts, impulsiveness, firing lock) and the rattle/no-rattle decision.

Features are computed first (:func:`rattle_features`), the decision is a separate
step (:func:`classify`), so the features can be inspected, plotted and re-used.

Signal facts used (REFERENCE §5): impacts excite the housing resonances (kHz band),
cluster at fixed crank-angle phases once or twice per firing period, and make the
band envelope impulsive and modulated at the firing order; half orders indicate
cylinder imbalance, not rattle.  Engine noise alone (combustion noise, knock) is
also locked to the firing and impulsive, so no single feature decides: a logistic
model over the features does, trained on :func:`rattlediag.analysis.synth.random_case`
seeds 0..199 (see ``_training.py``) and tested on seeds 10000..10199.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

__all__ = ["RattleInputs", "RattleFeatures", "RattleVerdict", "detect_impacts", "rattle_features", "classify",
           "severity_from_prominence", "FEATURE_NAMES"]


@dataclass(frozen=True, eq=False)
class RattleInputs:
    """What the streaming pass collects for the rattle features.

    Attributes
    ----------
    env : ndarray, shape (m,)
        RMS envelope of the impact band [Pa] at ``fs_env`` (square, 400 Hz low-pass, root).
    fs_env : float
        Its sample rate [Hz].
    band_kurtosis, band_crest : float
        Kurtosis and crest factor of the impact-band signal.
    band_ms, low_ms, high_ms : float
        Mean square [Pa^2] in the impact band, in 20-500 Hz, and in the upper part of
        the impact band (above its geometric centre).
    band_hz : (float, float)
        The impact band [Hz].
    """

    env: np.ndarray
    fs_env: float
    band_kurtosis: float
    band_crest: float
    band_ms: float
    low_ms: float
    high_ms: float
    band_hz: tuple[float, float]
    subband_kurtosis: tuple = (3.0, 3.0, 3.0)
    subband_ms: tuple = (1.0, 1.0, 1.0)


FEATURE_NAMES = (
    "log_min_subband_kurtosis", "min_subband_fraction_dB", "log_band_kurtosis", "band_to_low_dB", "upper_band_fraction_dB", "envelope_modulation",
    "impacts_per_firing", "phase_locking", "peak_prominence_dB",
)


@dataclass(frozen=True)
class RattleFeatures:
    """Rattle features of one signal (all dimensionless unless stated).

    Attributes
    ----------
    log_min_subband_kurtosis : float
        ln of the smallest kurtosis of three log-equal sub-bands of the impact band.  A tooth
        impact (contact of about 0.1 ms, REFERENCE §3.2) has a flat force spectrum to several
        kHz and makes every sub-band impulsive; combustion noise is impulsive only in the low
        kHz, knock only around its cavity resonance.
    min_subband_fraction_dB : float
        Smallest share of the three sub-bands in their summed energy [dB] (-4.8 dB when equal):
        impacts through several housing modes fill all three.
    log_band_kurtosis : float
        ln of the impact-band kurtosis (ln 3 for Gaussian noise).
    band_to_low_dB : float
        Impact-band over 20-500 Hz energy [dB] (high/low band ratio).
    upper_band_fraction_dB : float
        Upper half of the impact band over the whole band [dB].
    envelope_modulation : float
        ``|mean(e exp(-i k theta))| / mean(e)`` of the band envelope at the firing order k (0..1).
    impacts_per_firing : float
        Detected impacts per firing period.
    phase_locking : float
        Mean resultant length of the impacts' firing-cycle phases (0 random .. 1 locked).
    peak_prominence_dB : float
        Median impact peak over the envelope median [dB].
    impacts_per_s : float
        Detected impacts per second [1/s].
    impacts_per_cycle : float
        Detected impacts per engine cycle (720 deg four-stroke, 360 deg two-stroke).
    n_impacts : int
        Detected impacts.
    phase_hist_deg : tuple of float
        Bin centres of the firing-cycle phase histogram [deg].
    phase_hist : tuple of int
        Impact counts per bin.
    sides : str
        "single_sided", "double_sided", "irregular" or "none" from the phase histogram.
    """

    log_min_subband_kurtosis: float
    min_subband_fraction_dB: float
    log_band_kurtosis: float
    band_to_low_dB: float
    upper_band_fraction_dB: float
    envelope_modulation: float
    impacts_per_firing: float
    phase_locking: float
    peak_prominence_dB: float
    impacts_per_s: float
    impacts_per_cycle: float
    n_impacts: int
    phase_hist_deg: tuple
    phase_hist: tuple
    sides: str

    def vector(self) -> np.ndarray:
        """The classifier's input, in the order of :data:`FEATURE_NAMES`."""
        return np.array([getattr(self, k) for k in FEATURE_NAMES], dtype=float)

    def to_dict(self) -> dict:
        d = asdict(self)
        d["phase_hist_deg"] = list(self.phase_hist_deg)
        d["phase_hist"] = list(self.phase_hist)
        return d


def detect_impacts(env: np.ndarray, fs_env: float, firing_hz: np.ndarray | float, *, k_mad: float = 8.0) -> np.ndarray:
    """Impact instants: envelope peaks above ``median + k_mad * 1.4826 MAD``.

    The refractory time is ``max(3 ms, 1/8 of the firing period)``: a loose gear crosses
    its backlash at most twice per firing period (single- or double-sided rattle), so two
    peaks closer than an eighth of the period are one impact and its housing ring-down
    (3 ms is about the decay time 1/(zeta omega) of a 2 kHz mode with zeta = 0.025).

    Parameters
    ----------
    env : ndarray, shape (m,)
        Band envelope [Pa].
    fs_env : float
        Its sample rate [Hz].
    firing_hz : float or ndarray, shape (m,)
        Firing frequency [Hz] (per sample or constant).

    Returns
    -------
    ndarray of int
        Sample indices of the impacts.
    """
    from scipy.signal import find_peaks

    if env.size < 3:
        return np.zeros(0, dtype=int)
    med = float(np.median(env))
    mad = 1.4826 * float(np.median(np.abs(env - med)))
    if mad <= 0:
        return np.zeros(0, dtype=int)
    f_fire = float(np.median(firing_hz))
    refr = max(3e-3, 0.125 / max(f_fire, 1e-3))
    pk, _ = find_peaks(env, height=med + k_mad * mad, distance=max(1, int(refr * fs_env)))
    return pk


def _sides(hist: np.ndarray) -> str:
    n = int(hist.sum())
    if n < 8:
        return "none"
    h = hist.astype(float)
    # circular smoothing, then count separated peaks holding >= 15 % of the impacts each
    hs = (np.roll(h, 1) + h + np.roll(h, -1)) / 3
    peaks = [i for i in range(h.size) if hs[i] >= hs[i - 1] and hs[i] > hs[(i + 1) % h.size] and hs[i] > 0]
    big = [i for i in peaks if sum(h[(i + d) % h.size] for d in (-2, -1, 0, 1, 2)) >= 0.15 * n]
    if len(big) == 1:
        return "single_sided"
    if len(big) == 2:
        return "double_sided"
    return "irregular"


def rattle_features(
    inp: RattleInputs, theta_env: np.ndarray, rpm_env: np.ndarray, *, cylinders: int = 4, strokes: int = 4,
    n_bins: int = 36,
) -> RattleFeatures:
    """Compute the rattle features.

    Parameters
    ----------
    inp : RattleInputs
        Band envelope and band statistics.
    theta_env : ndarray, shape (m,)
        Crank angle at the envelope samples [rad].
    rpm_env : ndarray, shape (m,)
        Speed at the envelope samples [rpm].
    cylinders, strokes : int
        Engine layout.
    n_bins : int
        Bins of the firing-cycle phase histogram.
    """
    fo = cylinders / (strokes / 2.0)
    env = np.asarray(inp.env, dtype=float)
    dur = env.size / inp.fs_env
    f_fire = fo * np.asarray(rpm_env) / 60.0
    pk = detect_impacts(env, inp.fs_env, f_fire)
    n_fire = max(float(fo * (theta_env[-1] - theta_env[0]) / (2 * math.pi)), 1e-9) if env.size > 1 else 1e-9
    m = float(np.mean(env)) if env.size else 0.0
    mod = float(np.abs(np.mean(env * np.exp(-1j * fo * theta_env))) / m) if m > 0 else 0.0
    phases = np.mod(fo * theta_env[pk], 2 * math.pi)
    lock = float(np.abs(np.mean(np.exp(1j * phases)))) if pk.size else 0.0
    hist, edges = np.histogram(np.degrees(phases), bins=n_bins, range=(0.0, 360.0))
    med = float(np.median(env)) if env.size else 0.0
    prom = float(20 * np.log10(np.median(env[pk]) / med)) if pk.size and med > 0 else 0.0
    eps = 1e-30
    revs = n_fire / fo
    cycles = revs / (strokes / 2.0)
    sk = [k for k in inp.subband_kurtosis if math.isfinite(k)]
    return RattleFeatures(
        log_min_subband_kurtosis=float(math.log(max(min(sk), 1e-3))) if sk else 0.0,
        min_subband_fraction_dB=float(10 * math.log10(max(min(inp.subband_ms), eps) / max(sum(inp.subband_ms), eps))),
        log_band_kurtosis=float(math.log(max(inp.band_kurtosis, 1e-3))) if math.isfinite(inp.band_kurtosis) else 0.0,
        band_to_low_dB=float(10 * math.log10((inp.band_ms + eps) / (inp.low_ms + eps))),
        upper_band_fraction_dB=float(10 * math.log10((inp.high_ms + eps) / (inp.band_ms + eps))),
        envelope_modulation=mod,
        impacts_per_firing=float(pk.size / n_fire),
        phase_locking=lock,
        peak_prominence_dB=prom,
        impacts_per_s=float(pk.size / dur) if dur > 0 else 0.0,
        impacts_per_cycle=float(pk.size / cycles) if cycles > 0 else 0.0,
        n_impacts=int(pk.size),
        phase_hist_deg=tuple(float(c) for c in 0.5 * (edges[1:] + edges[:-1])),
        phase_hist=tuple(int(h) for h in hist),
        sides=_sides(hist),
    )


# logistic model: P(rattle) = 1 / (1 + exp(-(b0 + sum b_i (f_i - mu_i) / sd_i)))
# trained by rattlediag.analysis._training on synth.random_case seeds 0..199
_MODEL = {
    "mu": [2.710138, -12.796321, 3.158311, -12.704468, -8.876722, 0.445642, 1.065374, 0.771078, 21.580882],
    "sd": [0.615743, 2.402857, 0.474089, 5.121348, 1.497268, 0.195357, 0.539095, 0.263655, 3.159881],
    "coef": [0.281678, -9.883857, 0.396892, 0.106662, 12.899831, -1.71892, -0.75469, 1.197468, 0.770485],
    "intercept": 1.856343,
}


@dataclass(frozen=True)
class RattleVerdict:
    """Decision of the classifier.

    Attributes
    ----------
    detected : bool
        Rattle present (probability >= 0.5).
    confidence : float
        Confidence of the decision 0..1 (the probability of the chosen class).
    probability : float
        Model probability of rattle 0..1.
    severity : int
        0 (no rattle) or 1..10 (see :func:`severity_from_prominence`).
    regime : str
        "single_sided", "double_sided", "irregular" when detected, else "no_impact".
    """

    detected: bool
    confidence: float
    probability: float
    severity: int
    regime: str


def severity_from_prominence(prominence_dB: float, band_to_low_dB: float) -> int:
    """Severity 1..10 of detected rattle, in the spirit of SAE J2555 (higher = worse).

    The mapping is a project convention: ``1 + (peak prominence [dB] - 6) / 3`` plus
    ``(band_to_low_dB + 10) / 6`` (impacts standing out of the band envelope and a
    band that is loud next to the engine's low orders both make rattle more audible),
    rounded and clipped to 1..10.  1 = just detectable, 5 = clearly audible,
    10 = dominant.  Not a calibrated jury rating.
    """
    s = 1.0 + (prominence_dB - 6.0) / 3.0 + (band_to_low_dB + 10.0) / 6.0
    return int(np.clip(round(s), 1, 10))


def classify(feat: RattleFeatures, *, model: dict | None = None) -> RattleVerdict:
    """Rattle or not, with confidence, severity and sidedness.

    Parameters
    ----------
    feat : RattleFeatures
        Features from :func:`rattle_features`.
    model : dict, optional
        Logistic model (keys mu, sd, coef, intercept); default the trained one.
    """
    m = model or _MODEL
    z = (feat.vector() - np.asarray(m["mu"])) / np.asarray(m["sd"])
    logit = float(m["intercept"] + np.dot(np.asarray(m["coef"]), z))
    prob = 1.0 / (1.0 + math.exp(-max(min(logit, 60.0), -60.0)))
    if feat.n_impacts < 3:
        prob = min(prob, 0.05)
    det = prob >= 0.5
    sev = severity_from_prominence(feat.peak_prominence_dB, feat.band_to_low_dB) if det else 0
    regime = (feat.sides if feat.sides in ("single_sided", "double_sided") else "irregular") if det else "no_impact"
    return RattleVerdict(detected=det, confidence=float(prob if det else 1 - prob), probability=prob,
                         severity=sev, regime=regime)
