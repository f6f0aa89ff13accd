"""The test/training generator's engine (testing.synth.engine_signal): cycle-to-cycle combustion timing,
cylinder imbalance (half orders) and governor wander, each recovered from the signal against its truth."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from rattlediag.testing.synth import engine_signal, firing_times

CLEAN = dict(combustion_timing_sd_deg=0.0, cylinder_imbalance_sd=0.0, speed_wander_sd=0.0)


def _line(p, fs, f):
    """Complex amplitude of a line at ``f`` over the whole record (an exact number of its periods)."""
    t = np.arange(p.size) / fs
    return 2.0 * np.mean(p * np.exp(-2j * math.pi * f * t))


def test_all_scatter_off_is_the_periodic_engine():
    s = engine_signal(fs=8000.0, duration_s=3.0, rpm=800.0, seed=4, **CLEAN)
    t = np.arange(s.p.size) / s.fs
    np.testing.assert_array_equal(s.theta, 2 * math.pi / 60 * (800.0 * t))
    assert sorted(s.orders) == [2.0, 4.0, 6.0, 8.0]  # firing orders only
    np.testing.assert_array_equal(s.firing_times_s, firing_times(s.theta, s.fs, 2.0, 0.0))
    np.testing.assert_array_equal(s.cylinder_factors, np.ones(4))
    np.testing.assert_array_equal(s.rpm, np.full(s.p.size, 800.0))


def test_imbalance_puts_half_orders_in_proportion_to_it():
    kw = dict(fs=8000.0, duration_s=6.0, rpm=800.0, combustion_Pa=0.0, noise_Pa=0.0, seed=3,
              combustion_timing_sd_deg=0.0, speed_wander_sd=0.0)
    s0 = engine_signal(cylinder_imbalance_sd=0.0, **kw)
    s1 = engine_signal(cylinder_imbalance_sd=0.05, **kw)
    s2 = engine_signal(cylinder_imbalance_sd=0.10, **kw)
    h = 800.0 / 60.0
    a = {o: [abs(_line(s.p, s.fs, o * h)) for s in (s0, s1, s2)] for o in (0.5, 1.0, 1.5, 2.0, 2.5)}
    # identical cylinders: order 0.5 (and 1, 1.5, 2.5) exactly absent (REFERENCE 4.2)
    for o in (0.5, 1.0, 1.5, 2.5):
        assert a[o][0] < 1e-9 * a[2.0][0]
        assert a[o][1] > 1e-3 * a[2.0][1]
        assert a[o][2] == pytest.approx(2.0 * a[o][1], rel=1e-6)  # linear in the imbalance
    # the amplitude is A_env(o)/N |sum_j b_j exp(-i o phi_j)| for the drawn cylinder factors (phi_j = j pi for
    # a four-stroke four-cylinder); A_env at orders below 2 is the order-2 amplitude 0.2 Pa
    b = s1.cylinder_factors - 1.0
    assert abs(np.mean(b)) < 1e-12 and np.std(b) > 0
    for o in (0.5, 1.0, 1.5):
        want = 0.2 / 4 * abs(np.sum(b * np.exp(-1j * o * np.arange(4) * math.pi)))
        assert a[o][1] == pytest.approx(want, rel=1e-3)
    assert a[2.0][1] == pytest.approx(0.2, rel=1e-3)  # the firing order keeps its level


def test_combustion_timing_jitter_is_recovered_from_the_bursts():
    sd = 2.0  # deg CA: larger than the default so that the bursts' own noise carrier does not hide it
    kw = dict(fs=16000.0, duration_s=8.0, rpm=800.0, order_amplitudes_Pa={}, noise_Pa=0.0, seed=6,
              cylinder_imbalance_sd=0.0, speed_wander_sd=0.0)
    s = engine_signal(combustion_timing_sd_deg=sd, **kw)
    ref = engine_signal(combustion_timing_sd_deg=0.0, **kw)  # the same bursts (carrier, levels) on time
    assert s.firing_times_s.size == ref.firing_times_s.size
    truth = (s.firing_times_s - ref.firing_times_s) * 6.0 * 800.0  # deg CA
    # each burst's energy centroid in a window from 3 ms before to 9 ms after its nominal firing
    e = s.p**2
    t = np.arange(s.p.size) / s.fs
    est = []
    for tf in ref.firing_times_s:
        sl = slice(int((tf - 0.003) * s.fs), int((tf + 0.009) * s.fs))
        est.append(np.sum(t[sl] * e[sl]) / np.sum(e[sl]))
    c0 = []
    for tf in ref.firing_times_s:
        sl = slice(int((tf - 0.003) * s.fs), int((tf + 0.009) * s.fs))
        c0.append(np.sum(t[sl] * ref.p[sl] ** 2) / np.sum(ref.p[sl] ** 2))
    ok = (ref.firing_times_s > 0.01) & (ref.firing_times_s < 7.98)
    d = (np.array(est) - np.array(c0))[ok] * 6.0 * 800.0
    assert np.corrcoef(d, truth[ok])[0, 1] > 0.9
    assert np.std(d) == pytest.approx(sd, rel=0.15)


def test_wander_sd_and_band_are_recovered_from_the_phase_of_the_firing_order():
    fs, T = 2000.0, 60.0
    s = engine_signal(fs=fs, duration_s=T, rpm=800.0, order_amplitudes_Pa={2.0: 0.2}, combustion_Pa=0.0,
                      noise_Pa=0.0, seed=9, combustion_timing_sd_deg=0.0, cylinder_imbalance_sd=0.0,
                      speed_wander_sd=1e-3)
    t = np.arange(s.p.size) / fs
    f2 = 2 * 800.0 / 60.0
    z = sosfiltfilt(butter(4, 3.0, fs=fs, output="sos"), s.p * np.exp(-2j * math.pi * f2 * t))
    ph = np.unwrap(np.angle(z))
    sl = slice(int(3 * fs), int((T - 3) * fs), 20)
    eps = np.gradient(ph[sl], t[sl]) / (2 * math.pi * f2)
    eps -= eps.mean()
    eps_true = s.rpm[sl] / 800.0 - 1.0
    assert np.corrcoef(eps, eps_true)[0, 1] > 0.98
    assert np.std(eps) == pytest.approx(1e-3, rel=0.2)
    assert np.std(eps) == pytest.approx(np.std(eps_true), rel=0.05)
    P = np.abs(np.fft.rfft(eps * np.hanning(eps.size))) ** 2
    f = np.fft.rfftfreq(eps.size, 20 / fs)
    assert np.sum(P[(f > 0.07) & (f < 1.1)]) > 0.9 * np.sum(P[f > 0.02])


def test_the_rattle_rides_the_wandering_crank():
    s = engine_signal(fs=16000.0, duration_s=6.0, rpm=800.0, rattle_Pa=0.5, rattle_jitter_deg=0.0, rattle_miss=0.0,
                      rattle_phases_deg=(90.0, 200.0), seed=2, speed_wander_sd=5e-3)
    ph = np.mod(2.0 * np.interp(s.impact_times_s, np.arange(s.p.size) / s.fs, s.theta), 2 * math.pi)
    assert np.max(np.abs(np.degrees(ph) - 90.0)) < 0.05  # the interpolation of the crank between samples
    # while a steady crank would put them up to several degrees off
    ph0 = np.degrees(np.mod(2.0 * 2 * math.pi / 60 * 800.0 * s.impact_times_s, 2 * math.pi))
    assert np.max(np.abs(ph0 - 90.0)) > 2.0


def test_reproducible_by_seed():
    a, b, c = (engine_signal(fs=8000.0, duration_s=2.0, rpm=800.0, rattle_Pa=0.3, seed=k) for k in (5, 5, 6))
    np.testing.assert_array_equal(a.p, b.p)
    np.testing.assert_array_equal(a.firing_times_s, b.firing_times_s)
    assert not np.allclose(a.p, c.p)
