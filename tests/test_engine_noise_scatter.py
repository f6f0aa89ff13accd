"""Cycle-to-cycle scatter, cylinder imbalance and governor wander of the render's engine noise (EngineNoise)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from rattlediag import config, levels
from rattlediag.synthesis.engine_noise import EngineNoise, EngineScatter, SpeedHistory, engine_noise_spectrum

FS = 48000.0


@pytest.fixture(scope="module")
def spec():
    return engine_noise_spectrum(config.default().engine)


@pytest.fixture(scope="module")
def lines_only(spec):
    """The default spectrum without its mechanical noise: the lines alone, deterministic."""
    return dataclasses.replace(spec, mechanical_psd_Pa2_per_Hz=np.zeros_like(spec.mechanical_psd_Pa2_per_Hz))


def _n_cycles(s, k, fs=FS):
    return int(round(k / s.cycle_frequency_Hz * fs))


def _cycle_harmonics(p, s, fs, k_cycles):
    """Complex amplitude of every cycle harmonic over a whole number of cycles (exact bins)."""
    n = p.size
    z = np.fft.rfft(p) * (2.0 / n)
    return z[::k_cycles]  # bin j*k_cycles is cycle harmonic j


def test_no_scatter_the_firing_units_add_up_to_the_periodic_cycle(spec):
    n = _n_cycles(spec, 20)
    a = EngineNoise(spec, fs=FS, seed=3, scatter=EngineScatter.none())
    b = EngineNoise(spec, fs=FS, seed=3, scatter=EngineScatter.none())
    b._events = True  # force the per-firing overlap-add with every firing identical
    pa, pb = a.block(n), b.block(n)
    assert np.max(np.abs(pa - pb)) < 1e-9 * np.std(pa)
    # wander only: the same cycle read at the wandering crank angle (and nothing else changes)
    c = EngineNoise(spec, fs=FS, seed=3, scatter=dataclasses.replace(EngineScatter.none(), wander_sd=1e-3))
    pc = c.block(n)
    d = EngineNoise(spec, fs=FS, seed=3, scatter=dataclasses.replace(EngineScatter.none(), wander_sd=1e-3))
    d._events = True
    assert np.max(np.abs(pc - d.block(n))) < 1e-9 * np.std(pc)
    assert np.max(np.abs(pc - pa)) > 0.01 * np.std(pa)


def test_imbalance_puts_half_orders_in_proportion_to_it(lines_only):
    s = lines_only
    kc = 24
    n = _n_cycles(s, kc, fs=16000.0)
    sc = EngineScatter.none()
    none = EngineScatter.none()

    def harm(eps):
        g = EngineNoise(s, fs=16000.0, seed=1, scatter=sc, cylinder_factors=[1.0 + eps, 1.0, 1.0, 1.0])
        return _cycle_harmonics(g.block(n), s, 16000.0, kc)

    h0, h1, h2 = harm(0.0), harm(0.05), harm(0.10)
    k = np.arange(h0.size)
    fire = (k % 4 == 0) & (k > 0)
    half = (k % 4 != 0) & (k * s.cycle_frequency_Hz < 7000.0)
    top = np.max(np.abs(h0[fire]))
    # REFERENCE 4.2: identical cylinders -> order 0.5 (and every non-firing harmonic) exactly 0
    assert np.max(np.abs(h0[half])) < 1e-9 * top
    # the same as the periodic engine
    p = EngineNoise(s, fs=16000.0, seed=1, scatter=none).block(n)
    np.testing.assert_allclose(h0, _cycle_harmonics(p, s, 16000.0, kc), atol=1e-9 * top)
    # linear in the imbalance: twice the difference, twice the half orders
    big = half & (np.abs(h1) > 1e-6 * top)
    np.testing.assert_allclose(np.abs(h2[big]), 2.0 * np.abs(h1[big]), rtol=1e-6)
    # one cylinder up by eps: the firing harmonics grow by exactly eps/N (X_k = C_k + eps U_k, U_k = C_k/N there)
    f2 = fire & (np.abs(h0) > 1e-3 * top)
    np.testing.assert_allclose(np.abs(h1[f2]) / np.abs(h0[f2]), 1.0 + 0.05 / 4, rtol=1e-6)
    # and the half orders carry eps^2 |C|^2 / N^2 on average where the unit's spectrum is smooth (1-4 kHz)
    f = k * s.cycle_frequency_Hz
    band = (f > 1000.0) & (f < 4000.0)
    ms_half = np.mean(np.abs(h1[band & half]) ** 2)
    ms_pred = 0.05**2 * np.mean(np.abs(h0[band & fire]) ** 2) / 16.0
    assert 10 * math.log10(ms_half / ms_pred) == pytest.approx(0.0, abs=1.0)
    # the lowest orders 0.5, 1 and 1.5 are there at the microphone
    assert np.all(np.abs(h1[1:4]) > 1e-3 * np.abs(h1[4]))


def test_timing_jitter_of_the_firings_is_recovered(lines_only):
    s = lines_only
    sd_deg = 0.7
    sc = dataclasses.replace(EngineScatter.none(), timing_sd_deg=sd_deg)
    n_cyc = 60
    n = _n_cycles(s, n_cyc)
    y = EngineNoise(s, fs=FS, seed=5, scatter=sc).block(n)
    ref = EngineNoise(s, fs=FS, seed=5, scatter=EngineScatter.none())
    x = ref.block(n)
    hp = butter(4, 800.0, btype="high", fs=FS, output="sos")
    yh, xh = sosfiltfilt(hp, y), sosfiltfilt(hp, x)
    gen = EngineNoise(s, fs=FS, seed=5, scatter=sc)
    deg_per_s = 360.0 * s.speed_rpm / 60.0
    est, truth = [], []
    half = int(0.25 * 180.0 / deg_per_s * FS)  # +-45 deg CA around each firing's click
    lag = int(1e-3 * FS)
    for c in range(1, n_cyc - 1):
        amp, dly = gen.firing_draws(c)
        for j, ph in enumerate(gen.firing_phases):
            i0 = int(round((c + ph) / s.cycle_frequency_Hz * FS))
            seg = xh[i0 - half: i0 + half]
            lags = np.arange(-lag, lag + 1)
            cc = np.array([np.dot(yh[i0 - half + m: i0 + half + m], seg) for m in lags])
            b = int(np.argmax(cc))
            frac = 0.5 * (cc[b - 1] - cc[b + 1]) / (cc[b - 1] - 2 * cc[b] + cc[b + 1])
            est.append((lags[b] + frac) / FS * deg_per_s)
            truth.append(dly[j] * 720.0)
    est, truth = np.array(est), np.array(truth)
    assert np.corrcoef(est, truth)[0, 1] > 0.99
    assert np.std(est) == pytest.approx(sd_deg, rel=0.15)  # 232 firings: the sample sd scatters by ~5 %
    assert np.max(np.abs(est - truth)) < 0.1  # deg CA


def test_wander_sd_and_band_are_recovered_from_the_phase_of_an_order_line(lines_only):
    s = lines_only
    fs = 4000.0
    T = 60.0
    sc = dataclasses.replace(EngineScatter.none(), wander_sd=1e-3)
    g = EngineNoise(s, fs=fs, seed=7, scatter=sc)
    y = g.block(int(T * fs))
    t = np.arange(y.size) / fs
    f2 = 4 * s.cycle_frequency_Hz  # the firing order (order 2)
    lp = butter(4, 2.5, fs=fs, output="sos")
    z = sosfiltfilt(lp, y * np.exp(-2j * math.pi * f2 * t))
    phase = np.unwrap(np.angle(z))
    lag = (phase - phase[0]) / (2.0 * math.pi * f2)
    sl = slice(int(3 * fs), int((T - 3) * fs), 40)  # away from the filter's ends, at 100 Hz
    tt = t[sl]
    eps_est = np.gradient(lag[sl], tt)
    eps_true = g.speed_history.eps(tt)
    assert np.corrcoef(eps_est, eps_true)[0, 1] > 0.98
    assert np.std(eps_est) == pytest.approx(1e-3, rel=0.2)  # the realisation over 54 s
    assert np.std(eps_est) == pytest.approx(np.std(eps_true), rel=0.05)
    # its band: the power of the recovered deviation lies within 0.1-1 Hz
    P = np.abs(np.fft.rfft((eps_est - eps_est.mean()) * np.hanning(eps_est.size))) ** 2
    f = np.fft.rfftfreq(eps_est.size, tt[1] - tt[0])
    assert np.sum(P[(f > 0.07) & (f < 1.1)]) > 0.9 * np.sum(P[f > 0.02])


def test_speed_history_warp_inverts_the_crank():
    h = SpeedHistory(2e-3, (0.1, 1.0), seed=4)
    tn = np.linspace(0.0, 30.0, 1001)
    tw = h.warp(tn)
    assert np.max(np.abs(tw + h._lag_exact(tw) - tn)) < 1e-12
    assert np.max(np.abs(tw - tn)) > 1e-4  # it does move them
    # the long-time standard deviation is the one asked for (sum of the component powers)
    assert math.sqrt(np.sum(h.amp**2) / 2.0) == pytest.approx(2e-3, rel=1e-12)
    # the interpolated lag is the closed form to 1e-7 s
    t = np.linspace(3.0, 9.0, 50001)
    assert np.max(np.abs(h.lag(t) - h._lag_exact(t))) < 1e-7


def test_scatter_keeps_the_band_levels(spec):
    # the same seed: the same mechanical noise, so the difference is the scatter's alone; its expectation over
    # three seeds (the scatter's own randomness over 6 s is 0.01-0.16 dB per band)
    n = _n_cycles(spec, 40)
    da, dz = [], []
    for seed in (2, 3, 4):
        a = EngineNoise(spec, fs=FS, seed=seed, scatter=EngineScatter.none()).block(n)
        b = EngineNoise(spec, fs=FS, seed=seed).block(n)
        da.append(levels.leq_db(b, FS, weighting="A") - levels.leq_db(a, FS, weighting="A"))
        fc, la = levels.third_octave_levels(a, FS, f_min=20.0, f_max=16000.0)
        _, lb = levels.third_octave_levels(b, FS, f_min=20.0, f_max=16000.0)
        dz.append(lb - la)
    assert np.mean(da) == pytest.approx(0.0, abs=0.1)
    dz = np.mean(dz, axis=0)
    ff = spec.firing_frequency_Hz
    holds = np.array([math.floor(f * 10**0.05 / ff) >= math.ceil(f * 10**-0.05 / ff) for f in fc])
    # every band that holds a firing harmonic keeps its level, up to the discreteness of the lines: the jitter
    # turns line power into a continuum (the single firing's spectrum, as smooth as the lines' envelope), which
    # fills a band in proportion to its width B, where the lines counted n = the harmonics inside it; so a band
    # moves towards 10 log10(B / (n f_fire)) (at 800 rpm the 1.26 kHz band holds 10 lines in 10.9 spacings:
    # +0.37 dB if all were continuum).  0.25 dB: the scatter's own randomness over 6 s (mean of three seeds)
    n_in = np.array([math.floor(f * 10**0.05 / ff) - math.ceil(f * 10**-0.05 / ff) + 1 for f in fc])
    full = 10 * np.log10(fc * (10**0.05 - 10**-0.05) / (np.maximum(n_in, 1) * ff))
    h = holds & (fc >= 50.0)
    assert np.all(dz[h] <= np.maximum(full[h], 0.0) + 0.25)
    assert np.all(dz[h] >= np.minimum(full[h], 0.0) - 0.25)
    assert np.all(np.abs(dz[h & (fc >= 2000.0)]) < 0.15)  # many lines per band: the level itself
    # the bands between the lowest firing harmonics (20, 31.5, 40, 63 Hz at 800 rpm) gain the half orders of
    # the imbalance: predict's spectrum is the balanced engine's
    assert np.all(dz[~holds] > 0.5)


def test_reproducible_by_seed_and_independent_of_the_block_size(spec):
    g1, g2, g3 = (EngineNoise(spec, fs=FS, seed=s) for s in (11, 11, 12))
    whole = g1.block(40000)
    parts = np.concatenate(list(g2.blocks(40000, 3001)))
    np.testing.assert_allclose(whole, parts, rtol=0, atol=1e-12)
    assert not np.allclose(whole, g3.block(40000))
    assert EngineNoise(spec, fs=FS, seed=11).describe()["scatter"]["timing_sd_deg"] == 0.7


def test_bad_scatter_values_are_refused():
    from rattlediag.errors import ParameterError

    with pytest.raises(ParameterError):
        EngineScatter(timing_sd_deg=-1.0)
    with pytest.raises(ParameterError):
        EngineScatter(wander_band_Hz=(1.0, 0.1))


@pytest.mark.parametrize("key, value", [("speed_wander_band_Hz", "[1.0, 0.1]"), ("engine_timing_sd_deg", "-1"),
                                        ("speed_wander_sd", "0.5"), ("engine_imbalance_sd", "2")])
def test_bad_render_scatter_keys_exit_2(cli, tmp_path, key, value):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(f"[render]\n{key} = {value}\n")
    r = cli("render", cfg, "-o", tmp_path / "x.wav", "--duration", "0.5")
    assert r.exit_code == 2
    assert r.stderr.strip().startswith("error:") and key in r.stderr


RATTLE_DIRECT = """
[transfer_path]
bearing_frequency_Hz = 0.0

[render]
speed_wander_sd = 0.004
"""  # the direct path (the spectrum the detector knows; tests/test_analysis_roundtrip.py) and 4x the default wander


def test_the_rendered_rattle_stays_locked_to_the_wandering_engine(cli, tmp_path):
    from rattlediag import prediction

    cfg = tmp_path / "direct.toml"
    cfg.write_text(RATTLE_DIRECT)
    pred = prediction.predict(config.load(cfg), speeds_rpm=[800.0], n_jobs=1).points[0].level_dBA
    out = tmp_path / "r.wav"
    r = cli("render", cfg, "-o", out, "--duration", "4", "--sample-rate", "16000",
            "--engine-noise-level-dba", f"{pred + 1.0:.1f}")
    assert r.exit_code == 0, r.stderr
    side = json.loads(out.with_suffix(".json").read_text())
    en = side["engine_noise"]
    assert en["rattle_on_engine_crank"] is True and en["scatter"]["speed_wander_sd"] == 0.004
    doc = cli("analyze", out, "--json").json()
    assert doc["rpm"]["median"] == pytest.approx(800.0, rel=0.005)
    assert doc["rattle"]["locked"] is True and doc["rattle"]["detected"] is True
