"""Impacts heard through a shaft/bearing stage (a second-order low-pass in the path, docs/physics.md#transmission-stage)
and the commanded trains that are set aside among them (docs/physics.md#rattle-features)."""

import math

import numpy as np
import pytest
from scipy.special import erf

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


def test_a_combustion_train_is_commanded_and_a_rattle_train_is_not_as_the_binomial_says():
    rng = np.random.default_rng(0)
    # combustion: 0.7 deg CA of timing scatter is 0.0039 firing periods of a four-cylinder four-stroke
    assert np.mean(R.commanded_train(_train(rng, 4000, 0.7 / 180.0), 4)) > 0.97
    # a loose gear's impacts, timing scatter s: a link one lag away within tol has probability erf(tol / (2 s))
    # (the difference of two independent jitters has sd s sqrt 2), and an event is set aside with at least 3 of 4
    # links, in either of the two lag units (firings or cycles: nearly independent)
    for s in (0.01, 0.03):
        p = erf(R.COMMANDED_TOLERANCE / (2.0 * s))
        one = 4 * p**3 * (1 - p) + p**4
        expect = 1 - (1 - one) ** 2
        got = np.mean(R.commanded_train(_train(rng, 20000, s), 4))
        assert got == pytest.approx(expect, abs=0.03), (s, got, expect)


def test_each_cylinder_its_own_delay_and_a_misfire_keep_a_train_commanded():
    rng = np.random.default_rng(1)
    # every cylinder's combustion reaches the microphone with its own delay (0.03 periods apart): no firing-lag links,
    # the engine-cycle lags link them
    offs = [0.0, 0.03, 0.06, 0.015]
    u = _train(rng, 4000, 0.003, offsets=offs)
    assert np.mean(R.commanded_train(u, 4)) > 0.97
    assert np.mean(R.commanded_train(u, 1)) < 0.05  # without the cycle lags they would pass as rattle
    # cylinder 1 misfires: one firing in four missing, the others keep 3 of their 4 links
    k = np.arange(4000)
    u = np.sort((k + 0.3 + rng.normal(0.0, 0.003, k.size))[k % 4 != 0])
    assert np.mean(R.commanded_train(u, 4)) > 0.97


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


def test_combustion_bursts_of_the_test_generator_are_not_low_pass_impacts():
    """engine_signal's combustion noise (a fresh 300-2500 Hz noise burst after each firing, 14 dB over the floor) rings
    the lower sub-bands abruptly, and its envelope peak scatters with the noise like a loose gear's impacts: what sets
    it apart is the band edge its profile falls off (:data:`rattlediag.analysis.rattle.LOWPASS_MAX_CURVATURE_DB`)."""
    from rattlediag.testing.synth import engine_signal

    for seed in range(3):
        s = engine_signal(fs=FS, duration_s=DUR, rpm=RPM, seed=seed)
        with_rule = _found(s.p)
        without = _found(s.p, _MP(), IMPACT_LOWPASS_TOP_DB=math.inf)
        straightness_off = _found(s.p, _MP(), LOWPASS_MAX_CURVATURE_DB=math.inf)
        # the bursts that ring all three sub-bands are the three-band rule's (0.08-0.11 per firing); the low-pass
        # rule adds under 0.02 per firing, and without the curvature limit 0.5-0.65 (0.61-0.75 in all)
        assert with_rule - without < 0.02 * DUR * F_FIRE
        assert straightness_off - without > 0.3 * DUR * F_FIRE


def _stage_rattle(seed, snr_db, stage=True, jitter=0.03):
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
    m = int(DUR * F_FIRE)
    times = (np.arange(m) + 0.3 + rng.normal(0.0, jitter, m)) / F_FIRE
    times = times[(times > 0.05) & (times < DUR - 0.1)]
    x_imp = np.zeros(n)
    for ti, amp in zip(times, rng.lognormal(0.0, 0.3, times.size)):
        i = int(ti * FS)
        x_imp[i:i + ir.size] += amp * ir[: n - i]
    bg = sosfilt(butter(1, BG_CORNER_HZ, fs=FS, output="sos"), rng.standard_normal(n))
    band = butter(4, [1000.0, 7000.0], btype="band", fs=FS, output="sos")
    g = math.sqrt(np.mean(sosfilt(band, bg) ** 2) * 10 ** (snr_db / 10) / np.mean(sosfilt(band, x_imp) ** 2))
    return bg + g * x_imp, times.size


class _MP:
    """A minimal monkeypatch for use outside a test's own fixture (set, then undo)."""

    def __init__(self):
        self._saved = []

    def setattr(self, obj, name, value):
        self._saved.append((obj, name, getattr(obj, name)))
        setattr(obj, name, value)

    def undo(self):
        while self._saved:
            obj, name, value = self._saved.pop()
            setattr(obj, name, value)


def _found(x, monkeypatch=None, rpm=RPM, **settings):
    """Impacts the analysis finds (speed given), with rattle-module constants set for the call."""
    for k, v in settings.items():
        monkeypatch.setattr(R, k, v)
    n = analyze_array(x, FS, speed=SpeedSource(rpm=rpm), with_orders=False).features.n_impacts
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


def test_a_periodic_stage_path_train_is_set_aside_as_commanded(monkeypatch):
    """The same stage-path impacts repeating within the combustion's timing scatter (0.3 % of the period) are what a
    combustion click or injector tick through the same structure gives: set aside, but for those of the train's events
    whose neighbours the detector missed.  With a fraction q of the train detected (the set-aside off), an event keeps
    3 of its 4 links in one lag unit with probability b = 4 q^3 (1 - q) + q^4, so about (1 - b)^2 of the detected remain."""
    x, n_true = _stage_rattle(0, 9.0, jitter=0.003)
    n_all = _found(x, monkeypatch, COMMANDED_MIN_LINKS=99)
    q = n_all / n_true
    b = 4 * q**3 * (1 - q) + q**4
    expect = n_all * (1 - b) ** 2
    kept = _found(x)
    assert q > 0.5  # the low-pass events are found ...
    assert kept <= expect + 3 * math.sqrt(expect)  # ... and set aside as the binomial says
    assert kept < 0.3 * n_all


def test_the_renders_engine_noise_alone_is_not_a_train_of_impacts():
    """The render's engine noise clicks once per firing (its 2 deg CA pressure rise), abruptly, with sub-band rises that
    fall from the lowest sub-band to the highest: 140-200 such events in 6 s at 700-1000 rpm.  Two things set them
    aside, each on its own: their fall is not straight (the click's spectrum ends inside the band), and they repeat
    with the crank (a commanded train)."""
    from rattlediag import config
    from rattlediag.synthesis.engine_noise import EngineNoise, engine_noise_for

    mp = _MP()
    for rpm in (700.0, 1000.0):
        x = EngineNoise(engine_noise_for(config.default(), speed_rpm=rpm), fs=FS, seed=1).block(int(DUR * FS))
        firings = DUR * rpm / 30.0
        three = _found(x, mp, rpm, IMPACT_LOWPASS_TOP_DB=math.inf)
        assert _found(x, mp, rpm, LOWPASS_MAX_CURVATURE_DB=math.inf, COMMANDED_MIN_LINKS=99) > 0.6 * firings + three
        assert _found(x, rpm=rpm) < 0.1 * firings
        assert _found(x, mp, rpm, LOWPASS_MAX_CURVATURE_DB=math.inf) < 0.15 * firings  # the repetition alone
        assert _found(x, mp, rpm, COMMANDED_MIN_LINKS=99) < 0.1 * firings  # the profile alone
