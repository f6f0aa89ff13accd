"""Impacts heard through a shaft/bearing stage (a second-order low-pass in the path, docs/physics.md#transmission-stage)
and the commanded trains that are set aside among them (docs/physics.md#lowpass-impacts)."""

import math

import numpy as np
import pytest

import rattlediag.analysis.rattle as R
from rattlediag.analysis.pipeline import SpeedSource, analyze_array

FS, RPM, DUR = 16000.0, 800.0, 6.0
F_FIRE = RPM / 60.0 * 2.0
BG_CORNER_HZ = 3000.0


def _train(rng, n_periods, jitter, phase=0.3, offsets=None, occupancy=1.0):
    """Event times in firing periods: one per period at ``phase`` plus a per-cylinder offset, Gaussian jitter."""
    k = np.arange(n_periods)
    u = k + phase + rng.normal(0.0, jitter, n_periods)
    if offsets is not None:
        u = u + np.asarray(offsets)[k % len(offsets)]
    u = u[rng.random(n_periods) < occupancy]
    return np.sort(u)


def test_a_train_is_commanded_when_it_repeats_within_the_combustions_timing_scatter():
    rng = np.random.default_rng(0)
    deg = 180.0  # firing period of a four-cylinder four-stroke [deg CA]
    # combustion: 0.5-0.7 deg CA of timing scatter; a loose gear: several degrees
    for sd_deg, expect in ((0.5, True), (0.7, True), (2.0, False), (5.0, False)):
        assert R.commanded_train(_train(rng, 400, sd_deg / deg), 4, deg) is expect, sd_deg
    # judged as a whole: a train detected in part (faint events) is as commanded as a whole one
    for occupancy in (0.5, 0.3):
        assert R.commanded_train(_train(rng, 600, 0.7 / deg, occupancy=occupancy), 4, deg)
        assert not R.commanded_train(_train(rng, 600, 3.0 / deg, occupancy=occupancy), 4, deg)
    # second differences: a speed 1 % off (a constant --rpm on an engine at 808 rpm) stretches every interval alike
    u = _train(rng, 400, 0.7 / deg)
    assert R.commanded_train(u * 1.01, 4, deg) and R.commanded_train(u * 0.99, 4, deg)
    # too few events to judge
    assert not R.commanded_train(_train(rng, 8, 0.7 / deg), 4, deg)


def test_each_cylinders_own_delay_a_misfire_and_the_cylinder_count():
    rng = np.random.default_rng(1)
    deg = 180.0
    # every cylinder's combustion reaches the microphone with its own delay (0.03 periods apart): firing to firing the
    # train scatters, engine cycle to engine cycle it repeats
    u = _train(rng, 800, 0.5 / deg, offsets=[0.0, 0.03, 0.06, 0.015])
    assert R.commanded_train(u, 4, deg)
    assert not R.commanded_train(u, 1, deg)
    # cylinder 1 misfires: one firing in four missing
    k = np.arange(800)
    u = np.sort((k + 0.3 + rng.normal(0.0, 0.5 / deg, k.size))[k % 4 != 0])
    assert R.commanded_train(u, 4, deg)
    # the threshold is in crank degrees: 0.7 deg CA is 0.0058 of a six-cylinder's 120 deg firing period and
    # 0.0078 of an eight-cylinder's 90 deg, still combustion; 2 deg CA is not
    for cyl in (6, 8):
        d = 720.0 / cyl
        assert R.commanded_train(_train(rng, 600, 0.7 / d), cyl, d)
        assert not R.commanded_train(_train(rng, 600, 2.0 / d), cyl, d)


def test_the_low_pass_profile():
    # the stage's -40 dB/decade falls 11.4 dB from one of the three log-equal sub-bands of 1-7.2 kHz to the next
    step = 40.0 * math.log10((7200.0 / 1000.0) ** (1.0 / 3.0))
    assert step == pytest.approx(11.4, abs=0.05)
    ex = np.array([[30.0, 30.0 - step, 30.0 - 2 * step],  # a stage over a flat background: a straight fall
                   [45.0, 45.0 - step, 45.0 - 2 * step],  # as loud, over the cap: the uncapped rises are judged
                   [25.0, 15.0, 2.0],    # the top band silent: not an impact (combustion noise alone)
                   [10.0, 20.0, 5.0],    # rising into the middle: not a low-pass
                   [25.0, 5.0, 4.0],     # the middle band under 6 dB
                   [28.0, 24.0, 6.0],    # a 300-2500 Hz burst: falls of 4 then 18 dB, off a cliff at its band edge
                   [30.0, 14.0, 5.0],    # nearer the stage's resonance the fall flattens (falls 16, 9): a stage
                   [20.0, 20.5, 20.0]])  # within 1 dB: flat is a low-pass too (and rings three bands anyway)
    assert R.lowpass_profile(ex).tolist() == [True, True, False, False, False, False, True, True]


def test_combustion_bursts_of_the_test_generator_are_not_low_pass_impacts(monkeypatch):
    """engine_signal's combustion noise (a fresh 300-2500 Hz noise burst after each firing, 14 dB over the floor) rings
    the lower sub-bands abruptly, and its envelope peak scatters with the noise like a loose gear's impacts: what sets
    it apart is the band edge its profile falls off (:data:`rattlediag.analysis.rattle.LOWPASS_MAX_CURVATURE_DB`)."""
    from rattlediag.testing.synth import engine_signal

    for seed in range(3):
        s = engine_signal(fs=FS, duration_s=DUR, rpm=RPM, seed=seed)
        with_rule = _found(s.p)
        without = _found(s.p, monkeypatch, IMPACT_LOWPASS_TOP_DB=math.inf)
        straightness_off = _found(s.p, monkeypatch, LOWPASS_MAX_CURVATURE_DB=math.inf)
        # the bursts that ring all three sub-bands are the three-band rule's (0.08-0.11 per firing); the low-pass
        # rule adds under 0.02 per firing, and without the curvature limit 0.5-0.65 (0.61-0.75 in all)
        assert with_rule - without < 0.02 * DUR * F_FIRE
        assert straightness_off - without > 0.3 * DUR * F_FIRE


def _stage_rattle(seed, snr_db, stage=True, jitter=0.03, f_fire=F_FIRE):
    """A single-sided rattle (one impact per firing period at 0.3 of it, jitter 3 %, impulses lognormal 0.3) ringing
    four housing modes (1.3-5.1 kHz, 2 % damping), through a 450 Hz stage of damping 0.1 (T = wb^2 / (s^2 + 2 zb wb s
    + wb^2), bilinear) or directly, over noise falling at 20 dB/decade above 3 kHz, at ``snr_db`` band SNR in 1-7 kHz:
    through the stage the impacts' rises fall by about 15 dB from the lowest sub-band to the highest."""
    from scipy.signal import bilinear, butter, lfilter, sosfilt

    rng = np.random.default_rng(seed)
    n = int(FS * DUR)
    t = np.arange(int(0.03 * FS)) / FS
    ir = sum(np.exp(-2 * math.pi * f * 0.02 * t) * np.sin(2 * math.pi * f * t) for f in (1300.0, 2200.0, 3500.0, 5100.0))
    if stage:
        wb, zb = 2 * math.pi * 450.0, 0.1
        b, a = bilinear([wb**2], [1.0, 2 * zb * wb, wb**2], FS)
        ir = lfilter(b, a, np.concatenate([ir, np.zeros(ir.size)]))
    m = int(DUR * f_fire)
    times = (np.arange(m) + 0.3 + rng.normal(0.0, jitter, m)) / f_fire
    times = times[(times > 0.05) & (times < DUR - 0.1)]
    x_imp = np.zeros(n)
    for ti, amp in zip(times, rng.lognormal(0.0, 0.3, times.size)):
        i = int(ti * FS)
        x_imp[i:i + ir.size] += amp * ir[: n - i]
    bg = sosfilt(butter(1, BG_CORNER_HZ, fs=FS, output="sos"), rng.standard_normal(n))
    band = butter(4, [1000.0, 7000.0], btype="band", fs=FS, output="sos")
    g = math.sqrt(np.mean(sosfilt(band, bg) ** 2) * 10 ** (snr_db / 10) / np.mean(sosfilt(band, x_imp) ** 2))
    return bg + g * x_imp, times.size


def _found(x, monkeypatch=None, rpm=RPM, cylinders=4, **settings):
    """Impacts the analysis finds in the impact band (speed given; the lower band, which has its own tests in
    tests/test_lower_band.py, left out), with rattle-module constants set for the call."""
    import rattlediag.analysis.pipeline as P

    orig = P._low_band_inputs
    P._low_band_inputs = lambda *a, **k: None
    try:
        for k, v in settings.items():
            monkeypatch.setattr(R, k, v)
        n = analyze_array(x, FS, speed=SpeedSource(rpm=rpm), cylinders=cylinders,
                          with_orders=False).features.n_impacts
    finally:
        P._low_band_inputs = orig
        if settings:
            monkeypatch.undo()
    return n


@pytest.mark.parametrize("seed", [0, 1])
def test_impacts_through_a_stage_are_found(seed, monkeypatch):
    """Through the stage the impacts' top sub-band rises less than the spread the three-band rule allows: that rule
    alone finds few of them; the low-pass profile finds most, and no more than there are."""
    x, n_true = _stage_rattle(seed, 9.0)
    three = _found(x, monkeypatch, IMPACT_LOWPASS_TOP_DB=math.inf)
    both = _found(x)
    assert both >= 0.5 * n_true  # 100 and 106 of 156 (0 by the three-band rule)
    assert both <= 1.1 * n_true
    assert three < 0.1 * both
    # the direct path is found by the three-band rule already, and the low-pass profile adds nothing false to it
    x, n_true = _stage_rattle(seed, 9.0, stage=False)
    assert _found(x) == pytest.approx(_found(x, monkeypatch, IMPACT_LOWPASS_TOP_DB=math.inf), abs=0.05 * n_true)


@pytest.mark.parametrize("cylinders,base_rpm,rpm_error", [(4, RPM, 0.0), (4, RPM, 0.01), (6, 600.0, 0.0)])
def test_a_periodic_stage_path_train_is_set_aside_as_commanded(cylinders, base_rpm, rpm_error, monkeypatch):
    """The same stage-path impacts repeating within the combustion's timing scatter (0.3 % of the firing period: 0.54
    deg CA on a four-cylinder) are what a combustion click or an injector tick through the same structure gives: all
    of the low-pass events are set aside, those the detector found and those it missed alike, also where the given
    speed is 1 % off, and on a six-cylinder (firing order 3: the crank angle in firing periods, not revolutions)."""
    f_fire = base_rpm / 60.0 * cylinders / 2.0  # the six-cylinder at 600 rpm: 30 firings per second, as at idle
    x, n_true = _stage_rattle(0, 9.0, jitter=0.003, f_fire=f_fire)
    rpm = base_rpm * (1.0 + rpm_error)
    n_all = _found(x, monkeypatch, rpm, cylinders, COMMANDED_SCATTER_DEG=-1.0)  # nothing is commanded
    three = _found(x, monkeypatch, rpm, cylinders, IMPACT_LOWPASS_TOP_DB=math.inf)
    assert n_all > 0.4 * n_true + three  # precondition: the low-pass events are found (0.70, 0.46 of them) ...
    assert _found(x, rpm=rpm, cylinders=cylinders) == three  # ... and set aside


def test_the_speed_free_path_has_no_low_pass_impacts(monkeypatch):
    """Without a crank angle, and without three-band impacts to give the record its own period, nothing judges the
    low-pass events' repetition: the speed-free evidence counts the three-band impacts only (here none), while the
    crank-angle features count the stage-path ones."""
    x, n_true = _stage_rattle(0, 9.0)
    monkeypatch.setattr("rattlediag.analysis.pipeline._low_band_inputs", lambda *a, **k: None)
    r = analyze_array(x, FS, speed=SpeedSource(rpm=RPM), with_orders=False, speed_free=True)
    monkeypatch.undo()
    free, _ = r.extra["speed_free"]
    assert r.features.n_impacts >= 0.5 * n_true
    assert free.n_impacts == _found(x, monkeypatch, IMPACT_LOWPASS_TOP_DB=math.inf) == 0


def test_the_renders_engine_noise_alone_is_not_a_train_of_impacts(monkeypatch):
    """The render's engine noise clicks once per firing (its 2 deg CA pressure rise), abruptly, with sub-band rises that
    fall from the lowest sub-band to the highest: 140-200 such events in 6 s at 700-1000 rpm.  Two things set them
    aside, each on its own: their fall is not straight (the click's spectrum ends inside the band), and they repeat
    with the crank (a commanded train)."""
    from rattlediag import config
    from rattlediag.synthesis.engine_noise import EngineNoise, engine_noise_for

    for rpm in (700.0, 1000.0):
        x = EngineNoise(engine_noise_for(config.default(), speed_rpm=rpm), fs=FS, seed=1).block(int(DUR * FS))
        firings = DUR * rpm / 30.0
        three = _found(x, monkeypatch, rpm, IMPACT_LOWPASS_TOP_DB=math.inf)
        assert _found(x, monkeypatch, rpm, LOWPASS_MAX_CURVATURE_DB=math.inf, COMMANDED_SCATTER_DEG=-1.0) > 0.6 * firings + three
        assert _found(x, rpm=rpm) < 0.1 * firings
        assert _found(x, monkeypatch, rpm, LOWPASS_MAX_CURVATURE_DB=math.inf) < 0.1 * firings  # the repetition alone
        assert _found(x, monkeypatch, rpm, COMMANDED_SCATTER_DEG=-1.0) < 0.1 * firings  # the profile alone
