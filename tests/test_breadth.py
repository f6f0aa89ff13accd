"""Spectral breadth of impacts: how many housing resonances the detected impacts ring (analysis/breadth.py)."""

from __future__ import annotations

import numpy as np
import pytest

from rattlediag.analysis.breadth import WINDOW_S, power_spectra_at, resonance_count, window_starts


def _modes(fs, n, modes, t0s, rng, amp=1.0):
    t = np.arange(int(0.05 * fs)) / fs
    h = sum(np.exp(-z * 2 * np.pi * f * t) * np.sin(2 * np.pi * f * t) for f, z in modes)
    x = np.zeros(n)
    for t0 in t0s:
        i = int(t0 * fs)
        x[i:i + h.size] += amp * h[: max(0, min(h.size, n - i))]
    return x


def test_blockwise_spectra_equal_the_direct_ones():
    rng = np.random.default_rng(0)
    fs, n = 16000.0, 50_000
    x = rng.normal(size=n)
    n_win = int(round(WINDOW_S * fs))
    st = np.array([0, 5, 4000, 9990, 10000, 20000, n - n_win])
    w = np.hanning(n_win)
    direct = np.mean([np.abs(np.fft.rfft(x[s:s + n_win] * w)) ** 2 for s in st], axis=0) * 2 / (fs * np.sum(w ** 2))
    blocks = (x[a:a + 9999] for a in range(0, n, 9999))  # windows straddle the block edges
    (got,) = power_spectra_at(blocks, fs, [st], n_win)
    assert np.allclose(got, direct, rtol=1e-12)
    # white noise of unit variance: one-sided PSD 2/fs
    assert np.mean(power_spectra_at([x], fs, [window_starts(np.arange(0.1, 3.0, 0.01), fs, n)], n_win)[0][5:-5]) \
        == pytest.approx(2 / fs, rel=0.1)


@pytest.mark.parametrize("modes,expected", [
    ([(3000.0, 0.02)], 1),                                   # an injector tick: one narrow resonance, loud
    ([(3000.0, 0.04)], 1),                                   # a broader one: still one
    ([(1300.0, 0.02), (2500.0, 0.015), (4200.0, 0.01)], 3),  # three housing modes
    ([(1100.0, 0.03), (1700.0, 0.03), (2300.0, 0.03), (2900.0, 0.03), (4100.0, 0.02)], 5),
])
def test_resonance_count_of_impacts_over_noise(modes, expected):
    rng = np.random.default_rng(1)
    fs, dur = 16000.0, 4.0
    n = int(fs * dur)
    t0s = np.arange(0.1, dur - 0.1, 1 / 26.7)
    # the impacts 30 dB over the background at their strongest mode: the skirts of one resonance rise over it too
    x = _modes(fs, n, modes, t0s, rng, amp=1.0) + 0.003 * rng.normal(size=n)
    n_win = int(round(WINDOW_S * fs))
    st_imp = window_starts(t0s + 0.003, fs, n)
    st_bg = window_starts(t0s + 0.018, fs, n)  # late in each firing period: the ring-down has decayed
    p_imp, p_bg = power_spectra_at([x], fs, [st_imp, st_bg], n_win)
    f = np.fft.rfftfreq(n_win, 1 / fs)
    assert resonance_count(f, p_imp, p_bg, (1000.0, 7900.0)) == expected


def test_no_impacts_no_resonances():
    f = np.fft.rfftfreq(128, 1 / 16000.0)
    p = np.ones(f.size)
    assert resonance_count(f, p, p, (1000.0, 7900.0)) == 0
    assert resonance_count(f, np.full(f.size, np.nan), p, (1000.0, 7900.0)) == 0


def test_background_windows_do_not_catch_the_next_impact():
    # rattle alone: the envelope is lowest just before each impact (the previous ring-down has decayed); a
    # background window starting there would hold the next impact and hide its resonances. The analysis
    # takes its background from windows that stay quiet throughout: the three modes are counted (0 before).
    from rattlediag.analysis.pipeline import SpeedSource, analyze_array

    rng = np.random.default_rng(2)
    fs, dur, f_fire = 16000.0, 4.0, 26.7
    n = int(fs * dur)
    t0s = np.arange(0.1, dur - 0.1, 1 / f_fire)
    t0s = t0s + rng.normal(0, 2e-4, t0s.size)
    modes = [(1300.0, 0.02), (2500.0, 0.015), (4200.0, 0.01)]
    x = _modes(fs, n, modes, t0s, rng) * rng.lognormal(0, 0.2) + 1e-4 * rng.normal(size=n)
    r = analyze_array(x, fs, speed=SpeedSource(rpm=f_fire * 30.0))
    assert r.features.n_impacts > 0.9 * t0s.size  # precondition: the impacts are found
    assert r.features.resonances == 3
