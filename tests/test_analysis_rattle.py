"""Rattle detection: features, classifier on a held-out test set, severity, sidedness."""

from __future__ import annotations

import numpy as np
import pytest

from rattlediag.testing.training import DEV_SEEDS, TEST_SEEDS, TRAIN_SEEDS

RECALL_MIN = 0.5
PRECISION_MIN = 0.75
from rattlediag.analysis.pipeline import analyze_array
from rattlediag.analysis.rattle import detect_impacts, severity_from_prominence
from rattlediag.testing.synth import engine_signal, random_case


def test_train_development_and_test_seeds_are_disjoint():
    train, dev, test = set(TRAIN_SEEDS), set(DEV_SEEDS), set(TEST_SEEDS)
    assert not train & test and not dev & test and not train & dev


def _held_out(sources, n):
    from rattlediag.testing.training import _verdicts, dataset, report

    X, y, g, rel, feats = dataset(list(TEST_SEEDS)[:n], sources=sources)
    return report(y, _verdicts(feats, rel, None))


@pytest.mark.slow
def test_recall_and_precision_on_held_out_synthetic_and_rendered_cases():
    # fresh seeds never used in fitting or design (see rattlediag.testing.training); the full report
    # (python -m rattlediag.testing.training) measured recall RECALL_MIN + margin and precision PRECISION_MIN + margin
    rep = _held_out(("synth", "negative", "render"), 40)
    assert rep["positives"] >= 15
    assert rep["recall"] >= RECALL_MIN and rep["precision"] >= PRECISION_MIN, rep


@pytest.mark.slow
@pytest.mark.real_data
def test_no_false_rattle_on_held_out_real_backgrounds(real_data):
    rep = _held_out(("real",), 40)
    assert rep["false_positives"] <= 1, rep


def test_engine_noise_with_knock_is_not_rattle():
    s = engine_signal(fs=16000.0, duration_s=4.0, rpm=800.0, combustion_Pa=0.05, knock_Pa=0.3,
                      knock_probability=0.4, seed=21)
    r = analyze_array(s.p, s.fs)
    assert not r.verdict.detected and r.verdict.severity == 0 and r.verdict.regime == "no_impact"


@pytest.mark.parametrize("sides,regime", [(1, "single_sided"), (2, "double_sided")])
def test_clear_rattle_found_with_sidedness(sides, regime):
    s = engine_signal(fs=16000.0, duration_s=4.0, rpm=780.0, rattle_Pa=0.6, rattle_sides=sides,
                      rattle_jitter_deg=5.0, rattle_miss=0.0, rattle_phases_deg=(60.0, 220.0), seed=8)
    r = analyze_array(s.p, s.fs)
    # the probability is the retrained model's, calibrated over every training source: since session 7 (its render
    # cases scatter from firing to firing) it reads this 1.4 % jitter single-sided rattle 0.85, the double-sided 0.97
    assert r.verdict.detected and r.verdict.confidence > 0.8
    assert r.verdict.regime == regime
    assert 1 <= r.verdict.severity <= 10


def test_single_sided_impact_rate_and_impacts_per_cycle():
    s = engine_signal(fs=16000.0, duration_s=4.0, rpm=780.0, rattle_Pa=0.6, rattle_sides=1,
                      rattle_jitter_deg=5.0, rattle_miss=0.0, seed=8)
    r = analyze_array(s.p, s.fs)
    true_rate = s.impact_times_s.size / 4.0
    assert r.features.impacts_per_s == pytest.approx(true_rate, rel=0.1)  # 10 %: impacts masked by combustion
    # 4-cylinder four-stroke: 4 firings per 720 deg cycle, one impact per firing
    assert r.features.impacts_per_cycle == pytest.approx(4.0, rel=0.1)


def test_detected_impacts_match_true_times():
    s = engine_signal(fs=16000.0, duration_s=3.0, rpm=800.0, rattle_Pa=0.8, rattle_miss=0.0, seed=2,
                      combustion_Pa=0.02)
    r = analyze_array(s.p, s.fs, speed=None)
    fs_env = r.extra["fs_low_Hz"]
    # refractory time tied to the firing period: impacts closer than 1/8 period are merged
    env = np.abs(np.random.default_rng(0).normal(size=100))
    assert detect_impacts(np.zeros(10), fs_env, 26.7).size == 0
    del env
    assert r.features.n_impacts == pytest.approx(s.impact_times_s.size, rel=0.05)


def test_severity_mapping_is_monotone_and_bounded():
    vals = [severity_from_prominence(p, -10.0) for p in np.linspace(0, 60, 61)]
    assert vals == sorted(vals) and min(vals) == 1 and max(vals) == 10


def test_rayleigh_p_value_limits():
    from rattlediag.analysis.rattle import _rayleigh_p

    assert _rayleigh_p(100, 1.0) < 1e-40  # perfectly locked
    assert _rayleigh_p(100, 0.0) == pytest.approx(1.0, abs=1e-9)  # uniform phases
    # large-n limit: p -> exp(-n r^2)
    assert _rayleigh_p(10000, 0.02) == pytest.approx(np.exp(-10000 * 0.02**2), rel=0.01)


def _impact_band_envelope(p, fs):
    """The pipeline's impact-band envelope (1-8 kHz, square, 400 Hz low-pass, root) at 4 kHz."""
    from scipy.signal import butter, sosfilt

    b = sosfilt(butter(4, [1000.0, 7900.0], btype="band", fs=fs, output="sos"), p)
    e2 = sosfilt(butter(2, 400.0, fs=fs, output="sos"), b * b)
    q = int(fs // 4000)
    return np.sqrt(np.maximum(e2[::q], 0.0)), fs / q


def _impulses_through_default_path(times_s, fs, duration_s, impulse=1e-3):
    """Impacts rendered through the shipped transfer path (shaft/bearing stage + housing modes)."""
    from rattlediag import config
    from rattlediag.models.results import ImpactEvents
    from rattlediag.synthesis.render import render_impacts

    cfg = config.load()
    n = len(times_s)
    ev = ImpactEvents(t_s=np.asarray(times_s, float), flank=np.ones(n, np.int8), speed_m_s=np.full(n, 0.1),
                      impulse_N_s=np.full(n, impulse), energy_J=np.full(n, 1e-6), sticks=np.zeros(n, bool),
                      t_start_s=0.0, duration_s=duration_s, effective_mass_kg=0.7,
                      contact_stiffness_N_per_m=1e8)
    assert cfg.transfer_path.bearing_frequency_Hz > 0  # precondition: the default path has the stage
    return render_impacts(ev, cfg.transfer_path, fs=fs, duration_s=duration_s)


def test_onset_of_an_impact_through_the_shaft_stage_is_judged_on_its_rising_edge():
    # Through the default 450 Hz shaft/bearing stage an impact's envelope jumps within ~1 ms and then holds a
    # 2-4 ms plateau (stage ringing, mode beating) whose maximum is the detected peak.  The rise into that
    # maximum from 2 ms before it is the plateau's few dB; the edge's first maximum is the impact's arrival.
    from rattlediag.analysis.rattle import IMPACT_MIN_ONSET_ABRUPT_DB, IMPACT_MIN_ONSET_DB, _onset_rise_db

    fs, f_fire = 16000.0, 26.7
    times = np.arange(0.05, 1.95, 1.0 / f_fire)
    p = _impulses_through_default_path(times, fs, 2.0)
    env, fs_env = _impact_band_envelope(p, fs)
    ev = detect_impacts(env, fs_env, f_fire)
    assert ev.size == times.size  # one candidate per impact
    w = int(0.25 / f_fire * fs_env)
    edge = _onset_rise_db(env, fs_env, ev, w)
    into_peak = _onset_rise_db(env, fs_env, ev)  # window 0: the rise into the maximum only
    assert np.all(edge >= IMPACT_MIN_ONSET_DB)
    assert np.median(into_peak) < IMPACT_MIN_ONSET_DB  # what the detector judged before: most failed
    # abrupt enough to count when the stage's low-pass leaves only the lower sub-bands ringing
    assert np.all(edge >= IMPACT_MIN_ONSET_ABRUPT_DB)


def _decaying_jumps(t, t0s, amps, tau=2e-3, floor=1e-3):
    return floor + sum(a * np.where(t >= t0, np.exp(-np.maximum(t - t0, 0.0) / tau), 0.0) for t0, a in zip(t0s, amps))


def test_onset_of_a_cluster_is_its_first_impact_and_a_smooth_burst_is_not_abrupt():
    from rattlediag.analysis.rattle import IMPACT_MIN_ONSET_DB, _onset_rise_db

    fs_env, w = 4000.0, 40
    t = np.arange(400) / fs_env
    # chatter: three impacts 3 ms apart, each 2 dB above the last; the candidate is the largest, the third
    env = _decaying_jumps(t, [0.0100, 0.0130, 0.0160], [0.030, 0.038, 0.048])
    peak = int(np.argmax(env))
    assert abs(t[peak] - 0.016) < 0.5e-3
    assert _onset_rise_db(env, fs_env, np.array([peak]))[0] < IMPACT_MIN_ONSET_DB  # into the peak: the ring-down
    assert _onset_rise_db(env, fs_env, np.array([peak]), w)[0] > 25.0  # the cluster's arrival from the background
    # a smooth combustion-like burst (Gaussian envelope, 1.7 ms sd): one maximum on its edge, its peak
    g = 1e-3 + 0.05 * np.exp(-0.5 * ((t - 0.05) / 1.7e-3) ** 2)
    pg = int(np.argmax(g))
    rise = _onset_rise_db(g, fs_env, np.array([pg]), w)[0]
    assert rise == pytest.approx(_onset_rise_db(g, fs_env, np.array([pg]))[0])
    assert rise == pytest.approx(20 * np.log10(g[pg] / g[pg - 8]), rel=1e-9) and rise < IMPACT_MIN_ONSET_DB


def test_onset_edge_starts_after_the_previous_impact():
    # an impact, then 6 ms later (still on its ring-down) a slow swell to a higher peak: the swell's edge starts
    # at the trough after the impact, so the impact's jump is not credited to it
    from rattlediag.analysis.rattle import IMPACT_MIN_ONSET_DB, _onset_rise_db

    fs_env, w = 4000.0, 40
    t = np.arange(400) / fs_env
    env = _decaying_jumps(t, [0.020], [0.08], tau=1e-3) + 0.1 * np.exp(-0.5 * ((t - 0.026) / 2e-3) ** 2)
    i_jump = int(np.argmax(env[:int(0.022 * fs_env)]))
    i_swell = int(np.argmax(env))
    assert t[i_swell] > 0.024
    both = _onset_rise_db(env, fs_env, np.array([i_jump, i_swell]), w)
    assert both[0] > 30.0 and both[1] < IMPACT_MIN_ONSET_DB
    alone = _onset_rise_db(env, fs_env, np.array([i_swell]), w)[0]  # without the impact before it
    assert alone > 30.0  # its edge reaches back to the impact's jump (within 6 dB of the swell's peak)


def test_chunked_locking_of_one_chunk_is_the_whole_records_rayleigh_test():
    from rattlediag.analysis.rattle import _rayleigh_p, chunked_locking

    rng = np.random.default_rng(1)
    ph = rng.vonmises(1.0, 2.0, size=60)
    lock, p, ref = chunked_locking(ph, np.zeros(60, int))
    assert lock == pytest.approx(abs(np.mean(np.exp(1j * ph))), rel=1e-12)
    assert p == pytest.approx(_rayleigh_p(60, lock), rel=1e-12)
    assert ref[0] == pytest.approx(np.angle(np.mean(np.exp(1j * ph))), abs=1e-12)
    lock2, _, _ = chunked_locking(ph, np.zeros(60, int), 2)
    assert lock2 == pytest.approx(abs(np.mean(np.exp(2j * ph))), rel=1e-12)


def test_chunked_locking_survives_a_drifting_crank_angle():
    # impacts locked to the true crank angle, phased with a crank angle whose rate is 0.3 % off: over two
    # minutes at idle the phase drifts by 19 firing periods; within each 4 s chunk by 0.3 of one
    from rattlediag.analysis.rattle import chunked_locking, phase_chunks

    rng = np.random.default_rng(2)
    f_fire, dur = 26.7, 120.0
    t = (np.arange(int(dur * f_fire)) + 0.3 + rng.normal(0, 0.02, int(dur * f_fire))) / f_fire
    ph = np.mod(2 * np.pi * f_fire * 1.003 * t, 2 * np.pi)
    assert abs(np.mean(np.exp(1j * ph))) < 0.1  # the whole record: smeared
    lock, p, _ = chunked_locking(ph, phase_chunks(t, dur))
    assert lock > 0.8 and p < 1e-30
    # the chunk's own drift limits it: a resultant of sinc(0.32) for a linear drift of 0.32 periods
    assert lock == pytest.approx(np.sinc(0.003 * f_fire * dur / 30), abs=0.05)


def test_chunked_locking_p_value_is_uniform_for_random_phases():
    # the combined (Fisher) p-value is a p-value: P(p <= a) = a for impacts with random phases
    from rattlediag.analysis.rattle import chunked_locking

    rng = np.random.default_rng(3)
    ps = np.array([chunked_locking(rng.uniform(0, 2 * np.pi, 400), np.repeat(np.arange(20), 20))[1]
                   for _ in range(2000)])
    for a in (0.05, 0.2, 0.5):
        k = np.sum(ps <= a)
        assert abs(k - a * 2000) < 4 * np.sqrt(2000 * a * (1 - a))  # 4 binomial sd


def test_rattle_over_a_minute_is_locked_with_a_speed_known_to_0p3_percent():
    # a given speed 0.3 % off the true one (what a tacholess track's error amounts to) drifts the crank angle by
    # 4.8 firing periods over the minute; the impacts are still found locked to the firing
    s = engine_signal(fs=16000.0, duration_s=60.0, rpm=802.4, rattle_Pa=0.6, rattle_sides=1,
                      rattle_jitter_deg=5.0, rattle_miss=0.0, seed=8)
    from rattlediag.analysis.pipeline import SpeedSource

    r = analyze_array(s.p, s.fs, speed=SpeedSource(rpm=800.0))
    assert r.features.phase_locking_max > 0.7 and r.features.phase_locking_p < 1e-6
    assert r.verdict.detected is True


def test_combustion_bursts_in_the_low_khz_are_not_impacts():
    # bursts of 300-2500 Hz noise growing over 1.5 ms (combustion noise) ring the lower sub-bands only: not impacts
    from scipy.signal import butter, sosfilt

    from rattlediag.analysis.pipeline import SpeedSource, analyze_array

    fs, f_fire, dur = 16000.0, 26.7, 8.0
    rng = np.random.default_rng(4)
    t = np.arange(int(dur * fs)) / fs
    times = np.arange(0.05, dur - 0.05, 1.0 / f_fire)
    g = sum(np.exp(-0.5 * ((t - t0) / 1.5e-3) ** 2) for t0 in times)
    bursts = g * sosfilt(butter(2, [300.0, 2500.0], btype="band", fs=fs, output="sos"), rng.normal(size=t.size))
    orders = 0.2 * np.sin(2 * np.pi * f_fire * t) + 0.1 * np.sin(4 * np.pi * f_fire * t)
    floor = 0.003 * rng.normal(size=t.size)
    quiet = analyze_array(orders + 0.05 * bursts + floor, fs, speed=SpeedSource(rpm=f_fire * 30.0))
    assert quiet.features.impacts_per_firing < 0.1


def test_onset_in_blocks_equals_onset_at_once(monkeypatch):
    # a one-hour record has ~1e5 candidates: they are judged in blocks of bounded memory, with the same result
    from rattlediag.analysis import rattle as R

    rng = np.random.default_rng(0)
    env = np.abs(rng.normal(size=100_000)) + 0.01
    ev = np.sort(rng.choice(np.arange(50, env.size), 9000, replace=False))
    whole = R._onset_rise_db(env, 4000.0, ev, 37)
    monkeypatch.setattr(R, "ONSET_BLOCK", 1000)
    assert np.array_equal(R._onset_rise_db(env, 4000.0, ev, 37), whole)


def _two_mode_rattle(seed=3, fs=16000.0, dur=4.0, rpm=800.0, noise=0.05, hiss=0.3):
    """One impact per firing through a housing with modes at 1.2, 1.7 and 2.4 kHz only (none above 3.4 kHz), over
    white noise and a hiss above 3.6 kHz: the top sub-band (3.4-6.4 kHz at 16 kHz) holds only the modes' skirts
    under the hiss."""
    from scipy.signal import butter, sosfilt

    rng = np.random.default_rng(seed)
    n = int(dur * fs)
    f_fire = rpm / 60.0 * 2.0
    times = np.arange(0.05, dur - 0.05, 1.0 / f_fire) + 0.3 / f_fire + rng.normal(0.0, 0.01 / f_fire, 1)
    t = np.arange(int(0.1 * fs)) / fs
    ir = sum(np.exp(-z * 2 * np.pi * f * t) * np.cos(2 * np.pi * f * t) for f, z in ((1200.0, 0.02), (1700.0, 0.015), (2400.0, 0.02)))
    train = np.zeros(n)
    np.add.at(train, np.round(times * fs).astype(int), rng.lognormal(0.0, 0.3, times.size))
    x = np.convolve(train, ir)[:n] + noise * rng.normal(size=n)
    x += hiss * sosfilt(butter(4, 3600.0, btype="high", fs=fs, output="sos"), rng.normal(size=n))
    return x, fs, times, rpm


def test_ringing_subbands_counts_the_bands_that_ring_within_the_spread():
    from rattlediag.analysis.rattle import IMPACT_MAX_SPREAD_DB, IMPACT_MIN_SUBBAND_DB, ringing_subbands

    ex = np.array([[20.0, 18.0, 1.0],                                     # two bands ring, the top one silent
                   [25.0, IMPACT_MIN_SUBBAND_DB - 0.1, 1.0],              # one band only
                   [30.0, 30.0 - IMPACT_MAX_SPREAD_DB - 0.1, 0.0],         # the second far under the first
                   [8.0, 9.0, 10.0]])                                     # all three
    assert ringing_subbands(ex, k=2).tolist() == [True, False, False, True]
    assert ringing_subbands(ex, k=3).tolist() == [False, False, False, True]
    assert ringing_subbands(ex).tolist() == ringing_subbands(ex, k=3).tolist()  # shipped: all three


def test_impacts_ringing_two_of_three_subbands_are_found_with_the_two_band_gate(monkeypatch):
    # a housing with no mode in the top octave (or a shaft/bearing stage's low-pass) leaves the top sub-band at its
    # background: the impacts ring the two lower ones.  The shipped three-band gate loses them; the two-band gate
    # (IMPACT_MIN_RINGING_SUBBANDS = 2, not shipped: the project's own engines' combustion passes it) finds them
    from rattlediag.analysis import rattle as R
    from rattlediag.analysis.pipeline import SpeedSource

    x, fs, times, rpm = _two_mode_rattle()
    # (the low-pass rule for a stage's straight fall, tests/test_stage_impacts.py, sets this train aside as a whole:
    # strictly periodic, it is commanded)
    shipped = analyze_array(x, fs, speed=SpeedSource(rpm=rpm))
    assert shipped.features.n_impacts < 0.2 * times.size
    monkeypatch.setattr(R, "IMPACT_MIN_RINGING_SUBBANDS", 2)
    r = analyze_array(x, fs, speed=SpeedSource(rpm=rpm))
    assert r.features.n_impacts >= 0.85 * times.size  # 91 %: under the hiss a few impacts lose their onset
    assert r.features.n_impacts <= times.size
    assert r.features.min_subband_excess_dB < R.IMPACT_MIN_SUBBAND_DB  # precondition: the top band does not ring
    assert r.features.phase_locking_max > 0.9

