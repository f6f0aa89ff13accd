"""The synchronous average over the firing periods (rattlediag.analysis.synchronous): whole-train evidence.

The truths are computed here: a locked profile ``A cos(phase)`` in white noise of standard deviation ``sigma`` has,
per phase bin of ``c`` samples, a locked power ``A^2 / 2`` over the bins and a cycle-to-cycle scatter ``sigma^2 / c``
(closed form); the excess over chance summed over the chunks grows like the number of periods N and its null
standard deviation like sqrt(N), so ``z`` grows like sqrt(N); impulses at random times are not locked and average
out (``z`` about N(0, 1)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter, sosfilt

from rattlediag.analysis.synchronous import SYNC_CHUNK_S, locked_excess, onset_rise

FS = 4000.0  # the impact band's envelope rate [Hz]
FO = 2.0  # four cylinders, four strokes
F_FIRE = FS / 120.0  # 120 samples per firing period: 60 bins of exactly 2 samples
RPM = 60.0 * F_FIRE / FO


def _theta(n: int, rpm: float = RPM) -> np.ndarray:
    return 2 * math.pi * rpm / 60.0 * (np.arange(n) + 0.5) / FS


def _cosine_case(rng, duration_s: float, a: float, sigma: float = 1.0):
    n = int(duration_s * FS)
    th = _theta(n)
    return a * np.cos(FO * th) + sigma * rng.standard_normal(n) + 5.0, th


def test_locked_power_matches_closed_form():
    """snr = (A^2 / 2) / (sigma^2 / c) for c = 2 samples per bin: A^2 / sigma^2, within 4 standard errors."""
    rng = np.random.default_rng(1)
    a, sigma, dur = 0.2, 1.0, 40.0
    x, th = _cosine_case(rng, dur, a, sigma)
    le = locked_excess(x, FS, th, FO)
    assert le.n_bins == 60
    truth = (a * a / 2.0) / (sigma * sigma / 2.0)
    # lambda per chunk ~ N B snr with variance 2 (B - 1) + 4 lambda (non-central chi-square); snr is its mean / (N B)
    n_per = le.periods / le.chunks
    lam = n_per * le.n_bins * truth
    se = math.sqrt((2 * (le.n_bins - 1) + 4 * lam) / le.chunks) / (n_per * le.n_bins)
    assert abs(le.snr - truth) < 4 * se, (le.snr, truth, se)


def test_excess_grows_like_sqrt_n():
    """z at 4x the record (4x the periods averaged, the same chunks) is twice z: the averaged excess over its
    scatter grows like sqrt(N).  Mean of 4 draws each, at 4 standard errors of the ratio."""
    rng = np.random.default_rng(2)
    a = 0.12

    def z_of(duration_s):
        x, th = _cosine_case(rng, duration_s, a)
        return locked_excess(x, FS, th, FO).z

    z1 = np.mean([z_of(2 * SYNC_CHUNK_S) for _ in range(4)])
    z4 = np.mean([z_of(8 * SYNC_CHUNK_S) for _ in range(4)])
    # per chunk lambda ~ N B snr (+- sqrt(2 (B - 1) + 4 lambda)); z = C lambda / sqrt(C 2 (B - 1))
    snr, b, n = a * a, 60, SYNC_CHUNK_S * F_FIRE
    lam = n * b * snr
    z_pred = lambda c: c * lam / math.sqrt(c * 2 * (b - 1))  # noqa: E731
    sd = lambda c: math.sqrt(c * (2 * (b - 1) + 4 * lam)) / math.sqrt(c * 2 * (b - 1)) / 2.0  # noqa: E731 (4 draws)
    assert abs(z1 - z_pred(2)) < 4 * sd(2), (z1, z_pred(2))
    assert abs(z4 - z_pred(8)) < 4 * sd(8), (z4, z_pred(8))
    ratio_sd = 2.0 * math.hypot(sd(2) / z_pred(2), sd(8) / z_pred(8))
    assert abs(z4 / z1 - 2.0) < 4 * ratio_sd, (z4 / z1, ratio_sd)


def _impulse_envelope(rng, times_s: np.ndarray, n: int, amp: float) -> np.ndarray:
    """RMS envelope (square, 400 Hz low-pass, root) of decaying 1.5 kHz impacts at ``times_s`` in unit noise."""
    x = rng.standard_normal(n)
    k = np.arange(int(0.01 * FS))
    ir = np.exp(-k / 8.0) * np.sin(2 * math.pi * 1500.0 / FS * k)
    for t in times_s:
        i = int(t * FS)
        if 0 <= i < n - k.size:
            x[i:i + k.size] += amp * rng.lognormal(0.0, 0.3) * ir
    return np.sqrt(np.maximum(sosfilt(butter(2, 400.0, fs=FS, output="sos"), x * x), 0.0))


@pytest.mark.parametrize("rise", [False, True])
def test_random_impulses_average_out_locked_ones_do_not(rise):
    """The same impulses, one per firing period on average: at random times z is about N(0, 1) (mean of 12 draws
    within 4 / sqrt(12), each under 5); locked at one phase with 2 % timing jitter, z is far out."""
    rng = np.random.default_rng(3)
    dur, n = 20.0, int(20.0 * FS)
    th = _theta(n)
    k = np.arange(int(dur * F_FIRE))

    def z_of(times):
        e = _impulse_envelope(rng, times, n, 2.0)
        return locked_excess(onset_rise(e, FS) if rise else e, FS, th, FO).z

    z_random = np.array([z_of(np.sort(rng.uniform(0, dur, k.size))) for _ in range(12)])
    assert abs(z_random.mean()) < 4.0 / math.sqrt(12), z_random
    assert np.all(np.abs(z_random) < 5.0), z_random
    z_locked = [z_of((k + 0.3 + rng.normal(0.0, 0.02, k.size)) / F_FIRE) for _ in range(3)]
    assert min(z_locked) > 10.0, z_locked


def test_highpass_keeps_the_power_of_the_sharp_part():
    """Per-period removal of an 8 ms circular moving average: z scales with the locked power that survives, computed
    here on the noise-free 60-bin profile with its own circular convolution.  A locked 1.5 ms pulse keeps about a
    third of its power; a locked cosine of the firing period (30 ms), of the same power, keeps (1 - sinc(pi 8/30))^2
    = 1.3 % of it."""
    rng = np.random.default_rng(4)
    n = int(20.0 * FS)
    th = _theta(n)
    bins = (np.arange(60) + 0.5) / 60.0
    w = int(round(8e-3 * F_FIRE * 60)) | 1  # 15 bins

    def kept(profile_of):
        p = profile_of(bins) - profile_of(bins).mean()
        hp = p - np.convolve(np.concatenate([p[-(w // 2):], p, p[:w // 2]]), np.ones(w) / w, mode="valid")
        return float(np.sum(hp ** 2) / np.sum(p ** 2))

    pulse = lambda ph: np.exp(-0.5 * ((ph - 0.5) / (1.5e-3 * F_FIRE)) ** 2)  # noqa: E731
    broad = lambda ph: np.cos(2 * math.pi * ph)  # noqa: E731
    for prof in (pulse, broad):
        ph = np.mod(FO * th / (2 * math.pi), 1.0)
        gain = 0.15 / math.sqrt(np.mean((prof(bins) - prof(bins).mean()) ** 2) / 0.5)  # the same power for both
        x = gain * prof(ph) + rng.standard_normal(n)
        z0 = locked_excess(x, FS, th, FO).z
        z8 = locked_excess(x, FS, th, FO, highpass_s=8e-3).z
        # z0 ~ 40 +- 1.5: the ratio is known to about 10 %, and to 1 / z0 near 0
        assert z0 > 20.0
        assert abs(z8 / z0 - kept(prof)) < 0.12 * kept(prof) + 3.0 / z0, (z8 / z0, kept(prof))


def test_onset_rise_closed_form():
    """The rise over the lag of a ramp of slope s is s * lag; a falling signal has none."""
    lag = int(round(1e-3 * FS))
    ramp = 0.25 * np.arange(200.0)
    assert np.allclose(onset_rise(ramp, FS)[lag:], 0.25 * lag)
    assert np.all(onset_rise(ramp, FS)[:lag] == 0.0)
    assert np.all(onset_rise(ramp[::-1], FS) == 0.0)


def test_nothing_to_average():
    """Fewer than two envelope samples per bin at the coarsest binning, or under two periods: nothing is judged."""
    th = _theta(int(FS))
    assert locked_excess(np.ones(th.size), FS, th * 100.0, FO).periods == 0
    assert locked_excess(np.ones(50), FS, th[:50], FO).z == 0.0
