"""Timing scatter of the impacts: a tick at a commanded crank angle repeats, a loose gear's free flight does not.

The oracle is the generator's own jitter: instants drawn as ``k + N(0, s)`` firing periods have a second difference of
variance ``6 s^2`` (three consecutive periods), so :func:`timing_scatter` must give ``s`` back (times its shrinkage
towards the reference, which is known in closed form), whatever the speed error, the impacts missing and a second flank
half a period away.  Through the whole analysis, a one-resonance tick train reads far below the reference and a
broadband multi-mode impact train with a few per cent of jitter reads its jitter, at any level over the background.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rattlediag.analysis import rattle as R
from rattlediag.analysis.calibration import RULE_PROB_CEILING
from rattlediag.analysis.pipeline import SpeedSource, analyze_array


def _shrunk(s_hat: float, n: int) -> float:
    w = R.TIMING_SCATTER_PRIOR_TRIPLES
    return math.exp((n * math.log(s_hat) + w * math.log(R.TIMING_SCATTER_REF)) / (n + w))


@pytest.mark.parametrize("s", [0.002, 0.01, 0.03])
def test_scatter_of_jittered_instants_is_the_jitter(s):
    rng = np.random.default_rng(0)
    u = np.arange(2000) + rng.normal(0.0, s, 2000)
    got, n = R.timing_scatter(u)
    assert n == 1998  # every impact but the last two starts a triple of consecutive periods
    # the robust estimate of s from 1998 triples: within 5 % (its standard error is about 2.5 %)
    assert got == pytest.approx(_shrunk(s, n), rel=0.05)


def test_scatter_ignores_speed_error_missing_impacts_and_the_other_flank():
    # the crank angle read 0.5 % fast (a tacholess estimate): the phases of a long record drift over all angles, so
    # the phase resultant is lost, but the second difference of the instants scales with the speed error only
    rng = np.random.default_rng(1)
    s = 0.02
    u = np.arange(3000) + rng.normal(0.0, s, 3000)
    ref, _ = R.timing_scatter(u)
    fast = 1.005 * u
    assert abs(np.mean(np.exp(2j * np.pi * fast))) < 0.1  # the phases no longer cluster
    assert R.timing_scatter(fast)[0] == pytest.approx(ref, rel=0.01)
    # half of the impacts missing (gaps of 2-4 periods bridged), and a back-flank impact half a period after each
    kept = u[rng.random(u.size) < 0.5]
    both = np.sort(np.r_[kept, kept + 0.5 + rng.normal(0.0, s, kept.size)])
    got, n = R.timing_scatter(both)
    assert n > 0.5 * both.size
    assert got == pytest.approx(s, rel=0.1)


def test_no_repeating_event_gives_the_reference():
    # fewer than three impacts, or impacts at random times sparse enough that no whole number of periods links them:
    # the scatter is unmeasured and the feature sits at the tick/rattle boundary (evidence for neither)
    assert R.timing_scatter(np.zeros(0)) == (R.TIMING_SCATTER_REF, 0)
    assert R.timing_scatter(np.array([0.0, 1.0])) == (R.TIMING_SCATTER_REF, 0)
    rng = np.random.default_rng(2)
    u = np.sort(rng.uniform(0, 4000, 40))  # 0.01 impacts per period
    got, n = R.timing_scatter(u)
    assert n <= 1 and got == pytest.approx(R.TIMING_SCATTER_REF, rel=0.5)
    # features made before the field existed (a training cache) read the same unmeasured value
    import dataclasses

    assert {f.name: f.default for f in dataclasses.fields(R.RattleFeatures)}["timing_scatter"] == R.TIMING_SCATTER_REF


def _train(fs, n, times, amps, modes):
    t = np.arange(int(0.06 * fs)) / fs
    h = sum(w * np.exp(-z * 2 * np.pi * f * t) * np.sin(2 * np.pi * f * t) for f, z, w in modes)
    x = np.zeros(n)
    for t0, a in zip(times, amps):
        i = int(round(t0 * fs))
        m = max(0, min(h.size, n - i))
        x[i:i + m] += a * h[:m]
    return x


RPM, FS, DUR = 800.0, 16000.0, 8.0
F_FIRE = RPM / 60.0 * 2.0  # four-cylinder four-stroke


def _case(kind: str, snr_db: float, seed: int):
    """An injector-like tick (ONE narrow resonance, one per firing at a fixed phase, jitter 0.2 % of the period,
    level scatter 3 %) or a single-sided neutral rattle (three housing modes, jitter 3 %, impulses lognormal 0.3),
    over white noise, the train's peak ``snr_db`` over the noise RMS."""
    rng = np.random.default_rng(seed)
    n = int(FS * DUR)
    k = np.arange(1, int(DUR * F_FIRE) - 1)
    if kind == "tick":
        jit, amps, modes = 0.002, rng.lognormal(0.0, 0.03, k.size), [(3200.0, 0.005, 1.0)]
    else:
        jit, amps, modes = 0.03, rng.lognormal(0.0, 0.3, k.size), [(1300.0, 0.02, 1.0), (2500.0, 0.015, 0.8),
                                                                     (4200.0, 0.01, 0.6)]
    times = (k + 0.3 + rng.normal(0.0, jit, k.size)) / F_FIRE
    y = _train(FS, n, times, amps, modes)
    y *= 10 ** (snr_db / 20) / np.max(np.abs(y))
    return y + rng.normal(0.0, 1.0, n), jit


@pytest.mark.parametrize("snr_db", [25.0, 40.0])
def test_tick_train_reads_repeating_and_rattle_reads_its_scatter_at_any_level(snr_db):
    # the estimator is under test, not the detector's input: no prewhitening (over white noise a rattle that fills
    # the record is partly whitened away at 25 dB: tests/test_prewhiten.py measures that cost)
    from rattlediag import config

    acfg = config.replace(config.default(), "analysis.prewhiten_ms", 0.0).analysis
    tick, _ = _case("tick", snr_db, 3)
    rattle, jit = _case("rattle", snr_db, 4)
    ft = analyze_array(tick, FS, speed=SpeedSource(rpm=RPM), with_orders=False, acfg=acfg).features
    fr = analyze_array(rattle, FS, speed=SpeedSource(rpm=RPM), with_orders=False, acfg=acfg).features
    # preconditions: most of the events are found, so the triples measure the scatter
    assert ft.n_impacts > 0.5 * DUR * F_FIRE and fr.n_impacts > 0.5 * DUR * F_FIRE
    assert ft.timing_triples > 50 and fr.timing_triples > 50
    # the tick repeats within a fraction of the boundary (its 0.2 % plus the envelope's timing noise), the rattle
    # reads its 3 % jitter back within 20 % (the shrinkage and the envelope peak's own timing noise)
    assert ft.timing_scatter < 0.5 * R.TIMING_SCATTER_REF
    assert fr.timing_scatter == pytest.approx(_shrunk(jit, fr.timing_triples), rel=0.2)


def test_shipped_model_reads_its_own_inputs():
    # the shipped model may predate features appended to FEATURE_NAMES: it reads the ones it was fitted on, so its
    # probability does not depend on a feature it never saw
    import dataclasses

    from rattlediag.analysis.rattle import _model

    m = _model()
    special = {"phase_hist_deg": (), "phase_hist": (), "sides": "none", "n_impacts": 0}
    base = R.RattleFeatures(**{f.name: special.get(f.name, 0.5) for f in dataclasses.fields(R.RattleFeatures)
                               if f.default is dataclasses.MISSING})
    names = m.get("features") or R.FEATURE_NAMES[:len(m["coef"])]
    assert list(R.model_inputs(base, m)) == [getattr(base, k) for k in names]
    unseen = [k for k in R.FEATURE_NAMES if k not in names]
    for k in unseen:
        moved = dataclasses.replace(base, **{k: 123.0})
        assert R.rattle_probability(moved, model=m) == R.rattle_probability(base, model=m)
    # and a model fitted on every feature does weigh the new one
    if "timing_scatter" in R.FEATURE_NAMES:
        full = dict(m, coef=list(m["coef"]) + [1.0] * (len(R.FEATURE_NAMES) - len(m["coef"])),
                    mu=list(m["mu"]) + [0.0] * (len(R.FEATURE_NAMES) - len(m["mu"])),
                    sd=list(m["sd"]) + [1.0] * (len(R.FEATURE_NAMES) - len(m["sd"])),
                    lo=list(m["lo"]) + [-1e9] * (len(R.FEATURE_NAMES) - len(m["lo"])),
                    hi=list(m["hi"]) + [1e9] * (len(R.FEATURE_NAMES) - len(m["hi"])),
                    features=list(R.FEATURE_NAMES))
        hi = dataclasses.replace(base, timing_scatter=0.04)
        lo = dataclasses.replace(base, timing_scatter=0.004)
        assert R.rattle_probability(hi, model=full) > R.rattle_probability(lo, model=full)


def _train_case(modes, jit, amp_sd, snr_db, seed):
    rng = np.random.default_rng(seed)
    n = int(FS * DUR)
    k = np.arange(1, int(DUR * F_FIRE) - 1)
    times = (k + 0.3 + rng.normal(0.0, jit, k.size)) / F_FIRE
    y = _train(FS, n, times, rng.lognormal(0.0, amp_sd, k.size), modes)
    y *= 10 ** (snr_db / 20) / np.max(np.abs(y))
    return y + rng.normal(0.0, 1.0, n)


ONE_LINE = [(3200.0, 0.005, 1.0)]
HOUSING = [(1300.0, 0.02, 1.0), (2500.0, 0.015, 0.8), (4200.0, 0.01, 0.6)]


@pytest.mark.parametrize("modes,jit,expect_tick", [
    (ONE_LINE, 0.002, True),    # an injector tick: one line, at a commanded crank angle
    (ONE_LINE, 0.03, False),    # one line but a free flight's scatter (a rattle through a stage that leaves one mode)
    (HOUSING, 0.0, False),      # strictly periodic but ringing three housing modes (the impact model's period-1 regime)
    (HOUSING, 0.03, False),     # neutral rattle: several modes and scatter
])
def test_only_a_repeating_one_line_train_is_called_a_tick(modes, jit, expect_tick):
    # every train is one impulse per firing at one phase, locked, in every period, 35 dB over the noise: what tells a
    # tick from rattle is that it repeats AND rings one line, either alone is no tick
    x = _train_case(modes, jit, 0.03 if expect_tick else 0.3, 35.0, 5)
    r = analyze_array(x, FS, speed=SpeedSource(rpm=RPM), with_orders=False)
    f, v = r.features, r.verdict
    assert f.n_impacts > 0.8 * DUR * F_FIRE and v.locked is True  # precondition: found and locked
    assert R.repeating_tick(f) is expect_tick
    if expect_tick:
        assert v.reason == "tick" and not v.detected and v.probability <= R.TICK_PROB_CAP
        assert any("tick" in n for n in v.notes)
    else:
        assert v.reason != "tick" and not any("commanded crank angle" in n for n in v.notes)


def test_an_unlocked_tick_train_is_not_locked_and_no_tick():
    # a speed 5 % off (beyond the scale search, R.SPEED_SCALE_SEARCH) smears the crank-angle phases (not locked) but
    # leaves the second difference small: the verdict says what contradicts rattle on that speed (here the impulses
    # repeat at 0.95 of the firing order: not an engine order) and does not also call it a tick at a commanded angle
    assert R.SPEED_SCALE_SEARCH < 0.05
    x = _train_case(ONE_LINE, 0.002, 0.03, 35.0, 5)
    r = analyze_array(x, FS, speed=SpeedSource(rpm=RPM * 1.05), with_orders=False)
    f, v = r.features, r.verdict
    assert f.n_impacts > 0.8 * DUR * F_FIRE and v.locked is False  # precondition: found, not locked
    assert v.reason in ("not_locked", "periodic_non_engine") and not v.detected
    assert R.repeating_tick(f) and not any("commanded crank angle" in n for n in v.notes)


def _as_estimated(monkeypatch):
    """The given speed passed off as estimated from the sound (a biased estimate: the scale search applies)."""
    import dataclasses

    from rattlediag.analysis import pipeline as P

    orig = P._speed_track

    def track(*a, **k):
        tr, rel, warn = orig(*a, **k)
        return dataclasses.replace(tr, source="estimated"), rel, warn

    monkeypatch.setattr(P, "_speed_track", track)


@pytest.mark.parametrize("off", [0.995, 1.004, 1.02])
def test_a_tick_train_on_a_speed_estimate_a_little_off_is_locked_and_a_tick(off, monkeypatch):
    # within the scale search a small bias of the speed estimate (0.4 % between a real diesel's strongest line and
    # its harmonic sum, 1-2 % on a ramp) no longer smears the phases: the same train is locked and judged a tick
    _as_estimated(monkeypatch)
    x = _train_case(ONE_LINE, 0.002, 0.03, 35.0, 5)
    r = analyze_array(x, FS, speed=SpeedSource(rpm=RPM * off), with_orders=False)
    f, v = r.features, r.verdict
    assert v.locked is True and f.phase_locking_max > 0.9, f.phase_locking_max
    assert v.reason == "tick" and not v.detected


def test_on_a_given_speed_a_train_one_per_cent_off_is_not_locked():
    # a given rpm (as a tacho or an rpm channel) is the crank's own: no scale is searched, so impulses of another
    # source 1 % off the firing are not locked to it (review 11: 3 -> 12 of 36 such sources read rattle with the search)
    x = _train_case(ONE_LINE, 0.002, 0.03, 35.0, 5)
    r = analyze_array(x, FS, speed=SpeedSource(rpm=RPM * 1.01), with_orders=False)
    assert r.verdict.locked is False and r.features.phase_locking_max < 0.3, r.features.phase_locking_max


def test_rule_rates_need_enough_cases():
    # Laplace's (k + 1) / (n + 2) is 1/2 for a rule that decided nothing: such a rule gets no rate (its cap applies)
    from types import SimpleNamespace

    from rattlediag.testing.training import RULE_RATE_MIN_CASES, rule_rates

    n = RULE_RATE_MIN_CASES
    verdicts = [SimpleNamespace(reason="sparse")] * n + [SimpleNamespace(reason="tick")] * (n - 1)
    y = [True] + [False] * (n - 1) + [False] * (n - 1)
    rates = rule_rates(y, verdicts)
    assert rates["sparse"] == pytest.approx(round(2 / (n + 2), 3))
    assert "tick" not in rates and "no_impacts" not in rates
    # the verdict keeps the rule's cap instead of a rate of 1/2 from no evidence
    assert R.rule_probability("tick", R.TICK_PROB_CAP, rates) == R.TICK_PROB_CAP
    assert R.rule_probability("sparse", R.SPARSE_PROB_CAP, rates) == rates["sparse"]


def _tick_features(**kw):
    """A locked, one-line, strictly repeating train of impulses, one per firing period (the rule's every condition)."""
    import dataclasses

    special = {"phase_hist_deg": (), "phase_hist": (), "sides": "single"}
    base = {f.name: special.get(f.name, 0.5) for f in dataclasses.fields(R.RattleFeatures)
            if f.default is dataclasses.MISSING}
    base.update(n_impacts=200, impacts_per_s=25.0, firing_occupancy=0.95, phase_locking_max=0.99,
                phase_locking_p=1e-30, multi_impact_fraction=0.0)
    f = R.RattleFeatures(**base)
    return dataclasses.replace(f, **{"timing_scatter": 0.002, "timing_triples": 150, "resonances": 1.0, **kw})


def test_the_tick_rule_decides_only_what_the_earlier_rules_leave():
    # the rule names a tick only where the classifier would have decided; the rules before it (sparse impulses, not
    # locked, speed unknown) keep their reasons, and at its limits (19 triples, 6 % double periods, three resonances)
    # it does not fire
    # the rule's cap (uncalibrated), and with the shipped calibration the training rate of its bin, which may pass the
    # cap but stays under RULE_PROB_CEILING: never detected
    v = R.classify(_tick_features(), speed_reliable=True, estimated_rpm=800.0, rule_rates={})
    assert v.reason == "tick" and not v.detected and v.probability <= R.TICK_PROB_CAP
    v = R.classify(_tick_features(), speed_reliable=True, estimated_rpm=800.0)
    assert v.reason == "tick" and not v.detected and v.probability <= RULE_PROB_CEILING
    assert R.classify(_tick_features(firing_occupancy=0.05), speed_reliable=True).reason == "sparse"
    assert R.classify(_tick_features(impacts_per_s=1.0), speed_reliable=True).reason == "sparse"
    unlocked = R.classify(_tick_features(phase_locking_p=0.5, phase_locking_max=0.05), speed_reliable=True)
    assert unlocked.reason == "not_locked" and not any("commanded crank angle" in n for n in unlocked.notes)
    assert R.classify(_tick_features(), speed_reliable=False).reason != "tick"
    # the one-line branch's limits, on a level that scatters (so that the branch without the one-line cue, which asks
    # a repeating level, does not apply)
    for edge in ({"timing_triples": R.TICK_MIN_TRIPLES - 1}, {"multi_impact_fraction": R.TICK_MAX_MULTI + 0.01},
                 {"resonances": float(R.TICK_MAX_RESONANCES + 1)}, {"timing_scatter": R.TICK_MAX_SCATTER * 1.2}):
        assert not R.repeating_tick(_tick_features(log_amplitude_sd=0.3, **edge)), edge
    assert R.repeating_tick(_tick_features(timing_triples=R.TICK_MIN_TRIPLES))
    # at a repeating level: three resonances and 6 % double periods at 95 % occupancy (background impacts sharing
    # them; two_per_period_p rules out two per period) are a tick; 19 triples or a scatter not below 1 % are not
    assert R.repeating_tick(_tick_features(resonances=3.0, multi_impact_fraction=R.TICK_MAX_MULTI + 0.01))
    for edge in ({"timing_triples": R.TICK_MIN_TRIPLES - 1}, {"timing_scatter": R.TICK_MAX_SCATTER * 1.2}):
        assert not R.repeating_tick(_tick_features(resonances=3.0, **edge)), edge


def test_without_a_reliable_speed_a_periodic_tick_train_is_a_tick():
    # the speed-free verdict (the impulses' own period, an idle-like firing rate): a one-line train repeating at a
    # commanded crank angle is a tick there too, after the rules that come first (sparse, no periodicity)
    ev = R.SpeedFreeEvidence(rate_Hz=26.7, periodicity=0.99, firing_rpm=800.0, p_value=1e-30, periodic=True,
                             plausible_engine=True)
    v = R.classify_speed_free(_tick_features(), ev, rule_rates={})
    assert v.reason == "tick" and not v.detected and v.probability <= R.TICK_PROB_CAP
    v = R.classify_speed_free(_tick_features(), ev)
    assert v.reason == "tick" and not v.detected and v.probability <= RULE_PROB_CEILING
    assert R.classify_speed_free(_tick_features(impacts_per_s=1.0), ev).reason == "sparse"
    import dataclasses

    aperiodic = dataclasses.replace(ev, periodic=False)
    assert R.classify_speed_free(_tick_features(), aperiodic).reason == "speed_unreliable"
    rattle = R.classify_speed_free(_tick_features(timing_scatter=0.03, resonances=4.0), ev)
    assert rattle.reason != "tick"


def test_training_refuses_features_computed_before_a_field_existed():
    # a cached case from before a feature was added reads the class default as if it were measured: refused
    import pickle

    from rattlediag.testing.training import _check_fresh

    fresh = _tick_features()
    _check_fresh([fresh], "cache")  # every field measured: accepted
    old = pickle.loads(pickle.dumps(fresh))
    del old.__dict__["timing_triples"]  # as unpickled from before the field (the default fills the attribute)
    assert old.timing_triples == 0
    with pytest.raises(SystemExit, match="timing_triples"):
        _check_fresh([fresh, old], "cache")
