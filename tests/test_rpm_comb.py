"""Tacholess speed under a strong, coherent combustion comb (analysis/speed.py, docs/physics.md#comb).

A diesel's combustion clatter repeats from firing to firing: one burst waveform per firing, shifted by the firing's
own timing scatter (0.5-1 deg CA) and scaled by a few per cent.  Where the order lines are the firing harmonics alone,
the whole sound then repeats every firing, and its spectrum (the firing harmonics, and a dense comb of them in the
burst's band) is also the complete order comb of an engine at 2, 3, 4, ... times the speed.  Only the rate of the
combustion events, in the envelope of a mid band, tells the true speed apart.  Signals from
``benchmarks/rpm_comb.py`` (:func:`comb_case`, known truth).
"""

from __future__ import annotations

import numpy as np
import pytest

from rattlediag.analysis import speed

CASES = [  # (rpm, cylinders, strokes, fs [Hz], burst band [Hz])
    (600.0, 4, 4, 16000.0, (300.0, 900.0)),
    (700.0, 4, 4, 48000.0, (300.0, 900.0)),
    (700.0, 6, 4, 16000.0, (300.0, 900.0)),
    (800.0, 6, 4, 48000.0, (300.0, 2500.0)),
    (600.0, 3, 4, 16000.0, (300.0, 900.0)),
    (800.0, 3, 4, 48000.0, (300.0, 2500.0)),
    (800.0, 2, 2, 16000.0, (300.0, 900.0)),
    (700.0, 2, 2, 48000.0, (300.0, 2500.0)),
]


@pytest.fixture(scope="module")
def comb(load_script):
    return load_script("benchmarks/rpm_comb.py")


def _case(comb, seed, rpm, cyl, strokes, fs, band, **kw):
    args = dict(rpm=rpm, cylinders=cyl, strokes=strokes, fs=fs, band_Hz=band, comb_db=6.0, timing_sd_deg=0.7,
                amp_sd=0.03, per_cylinder=False, half_orders=0.0, duration_s=8.0)
    args.update(kw)
    return comb.comb_case(seed, **args)


@pytest.mark.parametrize("rpm,cyl,strokes,fs,band", CASES)
def test_a_repeated_burst_per_firing_reads_the_true_speed(comb, rpm, cyl, strokes, fs, band):
    # the sound repeats every firing: the line spectrum alone cannot tell the speed from its multiples
    # (every order of 4 rpm on a four-cylinder is a true firing harmonic); the envelope's event rate can
    for seed in (1, 2, 3):
        x, fs_, t, r = _case(comb, seed, rpm, cyl, strokes, fs, band)
        tr = comb.estimate(x, fs_, cyl, strokes)
        ratio = float(np.median(tr.rpm) / np.median(r))
        assert ratio == pytest.approx(1.0, abs=0.05), (seed, ratio)


def _dominance(comb, x, fs, rpm, cyl, strokes, multiples):
    from rattlediag.analysis._blocks import Decimator, decimation_factor

    q = decimation_factor(fs)
    P = speed.prepare(Decimator(fs, q)(x), fs / q)
    fire_hz = np.asarray(multiples) * rpm / 60.0 * cyl / (strokes / 2.0)
    d = speed._envelope_dominance(P["env"], P["fs_e"], P["starts"], P["win"], fire_hz)
    return np.median(d, axis=0)


def test_envelope_events_are_at_the_firing_rate_not_a_multiple(comb):
    # one event per firing: at the true rate no envelope line stands between the firing lines (dominance
    # not below 0); at m times the rate (m = 2..6) the true lines lie between the hypothesis' own ones
    x, fs, t, r = _case(comb, 4, 700.0, 4, 4, 16000.0, (300.0, 900.0))
    d = _dominance(comb, x, fs, float(np.median(r)), 4, 4, [1, 2, 3, 4, 5, 6])
    assert d[0] >= 0.0
    assert np.all(d[1:] < 0.0), d


def test_a_dead_cylinder_keeps_the_true_speed(comb):
    # one cylinder of four without combustion: its cycle-rate envelope lines are a third of the firing
    # lines (|sum_j f_j exp(-2 pi i j k / 4)| / sum_j f_j = 1/3, -9.5 dB), so the true rate is not charged
    for seed in (1, 2):
        x, fs, t, r = _case(comb, seed, 700.0, 4, 4, 16000.0, (300.0, 900.0), cylinder_factors=(0.0, 1.0, 1.0, 1.0))
        assert _dominance(comb, x, fs, float(np.median(r)), 4, 4, [1])[0] >= 0.0
        tr = comb.estimate(x, fs, 4, 4)
        assert float(np.median(tr.rpm) / np.median(r)) == pytest.approx(1.0, abs=0.05)


def test_fresh_noise_per_firing_is_unchanged(comb):
    # the control: the same engines with a fresh noise burst every firing (no comb) read their speed
    for rpm, cyl, strokes, fs, band in CASES[::3]:
        x, fs_, t, r = _case(comb, 1, rpm, cyl, strokes, fs, band, coherent=False)
        tr = comb.estimate(x, fs_, cyl, strokes)
        assert float(np.median(tr.rpm) / np.median(r)) == pytest.approx(1.0, abs=0.05)


def test_dominance_kernel_is_its_numpy_form(rng):
    # the numba loop against the same arithmetic written with numpy temporaries
    from rattlediag.analysis._kernels import envelope_dominance_rows

    n_fr, nb, L, n_c, n_u = 7, 50, 4, 30, 21
    zp = np.where(rng.random((n_fr, nb + 1)) < 0.3, rng.uniform(0, 20, (n_fr, nb + 1)), 0.0).astype(np.float32)
    zp[:, nb] = 0.0
    ib_f = rng.integers(0, nb + 1, (L, n_c))
    ib_b = rng.integers(0, nb + 1, (L, n_c, n_u))
    inv_nf = (1.0 / rng.integers(1, 5, n_c)).astype(np.float32)
    out = np.zeros((n_fr, n_c), dtype=np.float32)
    envelope_dominance_rows(zp, ib_f, ib_b, np.float32(3.0), inv_nf, out)
    zf = zp[:, ib_f]
    zb = zp[:, ib_b].max(axis=3)
    ref = np.where(zf > 0, zf - zb - np.where(zb > 0, 3.0, 0.0), 0.0).sum(axis=1) * inv_nf
    np.testing.assert_allclose(out, ref, rtol=1e-6, atol=1e-5)
