"""Prewhitening of the impact band: the linear-prediction error filter and what it does to the impact detector."""

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from rattlediag import config
from rattlediag.analysis._blocks import StreamFIR
from rattlediag.analysis.pipeline import SpeedSource, analyze_array, whiten_order
from rattlediag.analysis.spectra import prediction_error_filter


def _block_power(x, n):
    """Summed |rfft|^2 of the blocks of n samples, as the pipeline's first pass sums them."""
    m = x.size // n
    X = np.fft.rfft(x[: m * n].reshape(m, n), axis=1)
    return np.sum(X.real**2 + X.imag**2, axis=0)


def test_the_filter_of_an_ar2_process_is_its_generating_polynomial():
    # x[n] = 1.6 x[n-1] - 0.9 x[n-2] + e[n]: a resonance at about 0.1 fs; the predictor that whitens it is the
    # inverse of its generating filter, [1, -1.6, 0.9], whatever the order asked for (the higher taps vanish)
    rng = np.random.default_rng(1)
    e = rng.standard_normal(400_000)
    x = lfilter([1.0], [1.0, -1.6, 0.9], e)
    h = prediction_error_filter(_block_power(x, 1 << 15), 1 << 15, 6, loading=0.0)
    np.testing.assert_allclose(h[:3], [1.0, -1.6, 0.9], atol=0.01)
    np.testing.assert_allclose(h[3:], 0.0, atol=0.01)
    r = np.convolve(x, h)[: x.size]
    assert np.var(r[100:]) == pytest.approx(np.var(e), rel=0.02)  # the residual is the innovation


def test_white_noise_is_left_as_it_is_and_silence_gives_the_identity():
    x = np.random.default_rng(2).standard_normal(1 << 17)
    h = prediction_error_filter(_block_power(x, 1 << 14), 1 << 14, 32)
    assert h[0] == 1.0 and np.max(np.abs(h[1:])) < 0.02
    assert prediction_error_filter(np.zeros(513), 1024, 8).tolist() == [1.0]


def test_loading_keeps_a_band_the_signal_lacks_from_being_raised():
    # noise low-passed to a fifth of the band: the inverse filter lifts the band the signal lacks; the diagonal
    # loading (a white floor 30 dB under the mean power) bounds that lift, so the empty band stays >= 10 dB lower
    from scipy.signal import butter, sosfilt, welch

    x = sosfilt(butter(8, 0.2, output="sos"), np.random.default_rng(3).standard_normal(1 << 18))
    p = _block_power(x, 1 << 14)

    def empty_over_full_db(loading):
        h = prediction_error_filter(p, 1 << 14, 64, loading=loading)
        f, s = welch(np.convolve(x, h)[: x.size], nperseg=1024)
        return 10 * math.log10(np.mean(s[f > 0.3]) / np.mean(s[(f > 0.02) & (f < 0.08)]))

    assert empty_over_full_db(1e-3) < empty_over_full_db(0.0) - 10.0


def test_stream_fir_in_blocks_equals_one_convolution():
    rng = np.random.default_rng(4)
    h = rng.standard_normal(65)
    x = rng.standard_normal(10_000)
    f = StreamFIR(h)
    cuts = [0, 7, 64, 65, 1000, 1001, 4096, 10_000]
    y = np.concatenate([f(x[a:b]) for a, b in zip(cuts[:-1], cuts[1:])])
    np.testing.assert_allclose(y, np.convolve(x, h)[: x.size], atol=1e-10)
    assert StreamFIR(np.array([2.0]))(x[:5]).tolist() == (2.0 * x[:5]).tolist()


def test_the_order_follows_the_duration_and_stops_at_its_limit():
    assert whiten_order(16000.0, 4.0) == 64
    assert whiten_order(8000.0, 4.0) == 32
    assert whiten_order(48000.0, 4.0) == 192
    assert whiten_order(96000.0, 20.0) == 256
    assert whiten_order(16000.0, 0.0) == 0


def _impacts_over_coloured_noise(seed: int, snr_db: float, fs: float = 16000.0, dur: float = 6.0, rpm: float = 800.0):
    """Impacts ringing three housing modes (1.4, 2.9, 5.3 kHz), once per firing at 60 deg with 3 % jitter, over noise
    falling at 40 dB/decade above 2 kHz (as combustion noise falls with frequency) at ``snr_db`` in the 1-7 kHz band."""
    from scipy.signal import butter, sosfilt

    rng = np.random.default_rng(seed)
    n = int(fs * dur)
    t = np.arange(int(0.03 * fs)) / fs
    ir = sum(a * np.exp(-2 * math.pi * f * 0.02 * t) * np.sin(2 * math.pi * f * t)
             for a, f in ((1.0, 1400.0), (1.0, 2900.0), (1.0, 5300.0)))
    f_fire = rpm / 60.0 * 2.0
    times = (np.arange(int(dur * f_fire)) + 60.0 / 360.0 + rng.normal(0.0, 0.03, int(dur * f_fire))) / f_fire
    times = times[(times > 0.05) & (times < dur - 0.05)]
    x_imp = np.zeros(n)
    for ti, a in zip(times, rng.lognormal(0.0, 0.3, times.size)):
        i = int(ti * fs)
        x_imp[i:i + ir.size] += a * ir[: n - i]
    bg = sosfilt(butter(2, 2000.0, fs=fs, output="sos"), rng.standard_normal(n))
    band = butter(4, [1000.0, 7000.0], btype="band", fs=fs, output="sos")
    g = math.sqrt(np.mean(sosfilt(band, bg) ** 2) * 10 ** (snr_db / 10) / np.mean(sosfilt(band, x_imp) ** 2))
    return bg + g * x_imp, times.size


@pytest.mark.parametrize("seed,extra", [(0, None), (1, None), (0, "dc"), (0, "line")])
def test_prewhitening_finds_impacts_a_coloured_background_hides(seed, extra):
    """A background falling with frequency hides impacts ringing the upper kHz in the band envelope; the
    prediction-error filter flattens the background and leaves each impact as a burst at its arrival, so the
    detector finds them (the whole analysis, speed given).  A DC offset or a strong 50 Hz line below the band does not
    change that (the filter is fitted to the band only)."""
    x, n_true = _impacts_over_coloured_noise(seed, snr_db=-3.0)
    rms = float(np.std(x))
    if extra == "dc":
        x = x + 10.0 * rms
    elif extra == "line":
        x = x + 30.0 * rms * math.sqrt(2.0) * np.sin(2 * math.pi * 50.0 * np.arange(x.size) / 16000.0)
    off = config.replace(config.default(), "analysis.prewhiten_ms", 0.0).analysis
    plain = analyze_array(x, 16000.0, speed=SpeedSource(rpm=800.0), acfg=off).features.n_impacts
    white = analyze_array(x, 16000.0, speed=SpeedSource(rpm=800.0)).features.n_impacts
    assert white >= 0.8 * n_true
    assert white <= 1.1 * n_true  # no ring-down counted twice
    assert plain < 0.5 * white


def _pipeline_filter(x, fs):
    """The prewhitening filter analyze fits to ``x``: its background spectrum fed in 131072-sample blocks."""
    from types import SimpleNamespace

    import rattlediag.analysis.pipeline as P

    order = whiten_order(fs, 4.0)
    bs = P.BackgroundSpectrum(P.whiten_frame(order, fs))
    for i in range(0, x.size, 131072):
        bs.update(x[i:i + 131072])
    band = (1000.0, min(8000.0, 0.45 * fs))
    h = P._whitening_filter(SimpleNamespace(background=bs), SimpleNamespace(whiten_order=order, fs=fs, band=band))
    return h, band


@pytest.mark.parametrize("fs", [8000.0, 16000.0, 48000.0])
def test_a_white_background_gives_a_near_identity_filter(fs):
    # nothing in white noise is predictable: the predictor fitted to its background percentile is zero and the
    # filter passes the band unchanged. The 25th percentile of N frames' periodogram bins (exponential) scatters by
    # 2 / sqrt(N) (N ~ 1000 frames of 8 ms hop in 8 s: 6 % = 0.3 dB a bin), so the band stays within +-1 dB
    x = np.random.default_rng(7).standard_normal(int(8 * fs))
    h, band = _pipeline_filter(x, fs)
    f = np.fft.rfftfreq(4096, 1.0 / fs)
    gain_db = 10 * np.log10(np.abs(np.fft.rfft(h, 4096)) ** 2)[(f >= band[0]) & (f <= band[1])]
    assert h[0] == 1.0 and np.max(np.abs(h[1:])) < 0.03
    assert np.max(np.abs(gain_db)) < 1.0


def test_the_background_percentile_keeps_a_rattle_that_fills_the_record(monkeypatch):
    """Over white noise a rattle in every firing period dominates the record's spectrum at its housing modes: a
    predictor fitted to the loudest frames (the 100th percentile: the impacts' own spectrum) learns their ring-downs
    and cancels them, the background percentile much less.  What it still loses is physical, not a white fit (a white
    background alone gives the identity, above): the slowest mode (1.3 kHz, 2 % damping) stays over the noise for
    about 18 ms of the 37.5 ms firing period, so only about a tenth of the 16 ms frames (hop 8 ms) miss every
    ring-down and their 25th percentile holds some, notching the filter by up to 9.5 dB at the modes.  Measured
    (benchmarks/whiten_background.py): 79 of 213 impacts found, 0.64-0.72 of those found without prewhitening on
    seeds 4-6 (8 ms frames: 100, 0.79-0.85, measured and not shipped, docs/physics.md#rattle-features), the
    loudest frames 40; at 40 dB all 211 are found either way."""
    import rattlediag.analysis.pipeline as P
    from test_timing_scatter import FS, RPM, _case

    x, _ = _case("rattle", 25.0, 4)
    off = config.replace(config.default(), "analysis.prewhiten_ms", 0.0).analysis
    # the impact band's prewhitening alone: the lower band (its own prewhitener on the decimated signal,
    # tests/test_lower_band.py) would take the record where the impact band's fails
    monkeypatch.setattr(P, "_low_band_inputs", lambda *a, **k: None)

    def found(acfg=None):
        return analyze_array(x, FS, speed=SpeedSource(rpm=RPM), with_orders=False, acfg=acfg).features.n_impacts

    pct = found()
    assert pct >= 0.6 * found(off)
    monkeypatch.setattr(P, "WHITEN_PERCENTILE", 100.0)
    assert pct >= 1.5 * found()
    x, _ = _case("rattle", 40.0, 4)
    monkeypatch.setattr(P, "WHITEN_PERCENTILE", 25.0)
    assert found() == found(off)
