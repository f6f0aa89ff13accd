"""The verdict's rules on impulse trains whose detected impacts are built from their physics.

Each train is laid out in time and crank angle from what the source does (rattle: once or twice per firing period,
its flight scattering by a few per cent; a bearing defect: evenly spaced at its defect rate, with slip), the
detector's misses are drawn as independent losses, and the features the rules read are computed from the kept
impacts by the project's own estimators (impact_periodicity, chunked_locking), as rattle_features does.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from rattlediag.analysis import rattle as R

CYL, STROKES = 4, 4
FO = CYL / (STROKES / 2.0)  # firing order of a four-cylinder four-stroke


def _base():
    special = {"phase_hist_deg": (), "phase_hist": (), "sides": "irregular"}
    return R.RattleFeatures(**{f.name: special.get(f.name, 0.5) for f in dataclasses.fields(R.RattleFeatures)
                               if f.default is dataclasses.MISSING})


def _features(t, rpm, dur, periodicity=True, **kw):
    """The rule features of impacts at times ``t`` [s] on an engine at constant ``rpm`` over ``dur`` [s] (the
    impacts' own periodicity only with ``periodicity``: the search over rates is the costly part)."""
    t = np.sort(np.asarray(t, dtype=float))
    theta = 2 * math.pi * rpm / 60.0 * t  # crank angle [rad]
    n_fire = FO * rpm / 60.0 * dur
    per, counts = np.unique(np.floor(FO * theta / (2 * math.pi)).astype(int), return_counts=True)
    phases = np.mod(FO * theta, 2 * math.pi)
    chunk = R.phase_chunks(t, dur)
    lock1, p1, _ = R.chunked_locking(phases, chunk, 1)
    lock2, p2, _ = R.chunked_locking(phases, chunk, 2)
    f_imp, r_imp = R.impact_periodicity(t) if periodicity else (0.0, 0.0)
    f = dataclasses.replace(
        _base(), n_impacts=int(t.size), impacts_per_s=t.size / dur, impacts_per_firing=t.size / n_fire,
        firing_occupancy=per.size / math.floor(n_fire), multi_impact_fraction=float(np.mean(counts >= 2)),
        phase_locking_max=max(lock1, lock2), phase_locking_p=min(1.0, 2 * min(p1, p2)),
        impact_rate_Hz=f_imp, impact_rate_locking=r_imp, impact_rate_order=f_imp / (rpm / 60.0))
    return dataclasses.replace(f, **kw)


def _rattle(rng, rpm, dur, sides, found, jitter=0.03):
    """Impact times of a rattle at ``rpm``: ``sides`` impacts per firing period (the back flank half a period
    after the drive flank), each scattered by ``jitter`` of the period and found with probability ``found``."""
    T = 60.0 / (FO * rpm)
    k = np.arange(int(dur / T) - 1)
    t = np.concatenate([(k + ph + rng.normal(0, jitter, k.size)) * T for ph in (0.2, 0.7)[:sides]])
    return t[rng.random(t.size) < found]


def test_two_impulses_per_period_found_in_part_are_not_read_as_one():
    # a double-sided rattle (two impacts per firing period) found in part leaves few periods with both: with each
    # found with probability q, q / (2 - q) of the occupied periods.  The rule claims "one impulse per period" at
    # level TICK_TRAIN_P, so over many such trains it may claim it in at most that fraction (a binomial's sampling
    # error on top: 3 sd over 300 draws)
    rng = np.random.default_rng(1)
    claimed = n = 0
    for q in (0.05, 0.1, 0.2, 0.4):
        for _ in range(75):
            f = _features(_rattle(rng, 3400.0, 12.0, 2, q), 3400.0, 12.0, periodicity=False)
            claimed += R.one_impulse_per_period(f)
            n += 1
    a = R.TICK_TRAIN_P
    assert claimed / n <= a + 3 * math.sqrt(a * (1 - a) / n), claimed


def test_one_impulse_per_period_found_in_part_is_one_per_period():
    # a train with one impulse per firing period (a bearing's rate read as the firing, or a single-flank train) found
    # in a third of its periods: no period holds two, and 400 occupied periods are evidence against two per period
    rng = np.random.default_rng(2)
    for _ in range(20):
        f = _features(_rattle(rng, 3400.0, 12.0, 1, 0.3), 3400.0, 12.0, periodicity=False)
        assert f.multi_impact_fraction == 0.0 and R.one_impulse_per_period(f)
    # ... but ten occupied periods of 1300 are not (two per period found that rarely would leave no pair either)
    t = rng.choice(_rattle(rng, 3400.0, 12.0, 1, 1.0), 10, replace=False)
    f = _features(t, 3400.0, 12.0, periodicity=False)
    assert f.n_impacts == 10 and f.multi_impact_fraction == 0.0 and not R.one_impulse_per_period(f)


def test_fast_engine_tick_train_rule_spares_a_double_sided_rattle_found_in_part():
    # at an estimated 3400 rpm the train rule caps a train of one impulse per firing period (the estimate may be the
    # impulses' own rate); a double-sided rattle found in a fifth of its impacts is left to the model
    rng = np.random.default_rng(3)
    double = _features(_rattle(rng, 3400.0, 15.0, 2, 0.2), 3400.0, 15.0, periodicity=False)
    single = _features(_rattle(rng, 3400.0, 15.0, 1, 0.4), 3400.0, 15.0, periodicity=False)
    assert double.firing_occupancy >= R.SPARSE_OCCUPANCY and double.multi_impact_fraction < R.TICK_TRAIN_MAX_MULTI
    assert double.phase_locking_p <= R.UNLOCKED_P and single.phase_locking_p <= R.UNLOCKED_P
    sure = {"coef": [0.0] * len(R.FEATURE_NAMES), "intercept": 5.0, "mu": [0.0] * len(R.FEATURE_NAMES),
            "sd": [1.0] * len(R.FEATURE_NAMES)}  # a model sure of rattle: only the rules can cap it
    kw = dict(model=sure, speed_reliable=True, estimated_rpm=3400.0, rule_rates={})
    vd = R.classify(double, **kw)
    assert vd.reason == "model" and vd.detected, vd
    vs = R.classify(single, **kw)
    assert vs.reason == "periodic_non_engine" and vs.probability <= R.TICK_TRAIN_PROB_CAP and not vs.detected
    # at an idle speed the rule does not apply
    assert R.classify(single, **{**kw, "estimated_rpm": 800.0}).reason == "model"


def test_impacts_at_random_times_are_not_periodic_at_a_non_engine_rate():
    # a few impacts at random times have a large resultant at some rate of the thousands searched by chance; the
    # periodicity p-value corrects for them, so over many such sets the rule calls them periodic at most at UNLOCKED_P
    rng = np.random.default_rng(4)
    fired = chance = 0
    n = 200
    for _ in range(n):
        k = int(rng.integers(8, 60))
        f = _features(rng.uniform(0, 12.0, k), 800.0, 12.0)
        chance += f.impact_rate_locking >= R.NON_ENGINE_MIN_LOCKING
        fired += R.non_engine_periodic(f)
    a = R.UNLOCKED_P
    assert chance >= 20  # what the p-value is for: the resultant alone passes often
    assert fired / n <= a + 3 * math.sqrt(a * (1 - a) / n), fired


def test_double_sided_rattle_found_in_part_is_periodic_at_an_engine_order():
    # both flanks once per firing period: the impacts repeat at twice the firing rate (order 4 of a four-cylinder),
    # an engine order, found in any part of the periods; never "periodic at a non-engine rate"
    rng = np.random.default_rng(5)
    for rpm in (700.0, 800.0, 1000.0):
        for found in (0.15, 0.4, 0.9):
            f = _features(_rattle(rng, rpm, 15.0, 2, found, jitter=0.02), rpm, 15.0)
            assert not R.non_engine_periodic(f), (rpm, found, f.impact_rate_order, f.impact_rate_locking)


def test_bearing_defect_train_at_a_non_order_rate_is_periodic_non_engine():
    # a bearing inner-race defect (CWRU, 1797 rpm shaft: 5.415 shaft orders, 162 Hz) with 1 % slip, found in part:
    # periodic at a rate that is no half order of the shaft speed, not locked to a firing of it
    rng = np.random.default_rng(6)
    rpm = 1797.0
    f_d = 5.415 * rpm / 60.0
    for found in (0.2, 0.5, 0.9):
        t = np.cumsum(rng.normal(1.0, 0.01, int(10.0 * f_d) - 2)) / f_d
        f = _features(t[rng.random(t.size) < found], rpm, 10.0)
        assert R.impact_rate_p(f) <= R.UNLOCKED_P and R.non_engine_periodic(f), (found, f.impact_rate_Hz)


# --------------------------------------------------------------------------- ticks once per firing / per cycle

def _train(rng, periods, per, phase, scatter, found, k_cyl=1, cylinder=0):
    """Instants [firing periods] of an event at ``phase`` of every ``per``-th firing period (``per`` = cylinders: once
    per engine cycle, in the firing period of ``cylinder``), scattering by ``scatter`` of the firing period, each
    found with probability ``found``."""
    k = np.arange(cylinder, periods - 1, per)
    u = k + phase + rng.normal(0.0, scatter, k.size)
    return u[rng.random(u.size) < found]


def _timed(u, rpm, dur, cyl=CYL, level_sd=0.08, resonances=4.0, **kw):
    """Rule features of impacts at crank angles ``u`` [firing periods] of a ``cyl``-cylinder four-stroke at ``rpm``:
    those of :func:`_features` and, as rattle_features computes them, the timing scatter, the cycle locking (the
    phases over the engine cycle, chunk by chunk) and the impacts per cycle."""
    fo = cyl / (STROKES / 2.0)
    u = np.sort(u)
    t = u / (fo * rpm / 60.0)
    f = _features(t, rpm * fo / FO, dur, periodicity=False)  # the same firing periods on _features' layout
    s, n = R.timing_scatter(u)
    cyc = 2 * math.pi * np.mod(u, cyl) / cyl
    lock_c = R.chunked_locking(cyc, R.phase_chunks(t, dur))[0] if u.size else 0.0
    cycles = rpm / 60.0 * dur / (STROKES / 2.0)
    chunk = R.phase_chunks(t, dur)
    ref = R.chunked_locking(2 * math.pi * np.mod(u, 1.0), chunk)[2] if u.size else np.zeros(0)
    share, slot_p = R.cycle_slots(2 * math.pi / fo * u, chunk, ref, fo, STROKES) if u.size else (0.0, 1.0)
    return dataclasses.replace(f, timing_scatter=s, timing_triples=n, cycle_locking=lock_c,
                               impacts_per_cycle=u.size / cycles, log_amplitude_sd=level_sd,
                               resonances=resonances, cycle_slot_fraction=share, cycle_slot_p=slot_p, **kw)


def test_timing_scatter_p_holds_under_a_free_flight_found_in_part():
    # instants scattering by TICK_MAX_SCATTER (a free flight at the rattle's least), found in 5-100 % of the periods
    # of 30-600 periods: the test claims "closer than that" at most at its level (3 sd over 800 draws); the
    # triples share impacts, so counting them as independent claims it about twice as often
    rng = np.random.default_rng(11)
    claimed = n = 0
    for _ in range(800):
        u = _train(rng, int(rng.integers(30, 600)), 1, 0.3, R.TICK_MAX_SCATTER, rng.uniform(0.05, 1.0))
        s, m = R.timing_scatter(u)
        if m < 3:
            continue
        f = dataclasses.replace(_base(), timing_scatter=s, timing_triples=m)
        claimed += R.timing_scatter_p(f) <= R.TICK_SCATTER_P
        n += 1
    a = R.TICK_SCATTER_P
    assert n >= 600 and claimed / n <= a + 3 * math.sqrt(a * (1 - a) / n), (claimed, n)
    # a commanded event (0.3 % of the period) found in a fifth of 400 periods is shown to repeat closer
    for _ in range(20):
        s, m = R.timing_scatter(_train(rng, 400, 1, 0.3, 0.003, 0.2))
        assert R.timing_scatter_p(dataclasses.replace(_base(), timing_scatter=s, timing_triples=m)) <= R.TICK_SCATTER_P


def test_a_tick_through_several_modes_is_a_tick_and_rattle_found_alike_is_not():
    # an injector tick once per firing (0.3 % of the period, its level repeating) through a housing of several modes,
    # found in 80 % of 300 periods, with impacts of the background at random instants sharing some of its periods
    # (more than TICK_MAX_MULTI of them hold two): a tick, whatever its resonances
    rng = np.random.default_rng(12)
    rpm, dur = 800.0, 300 / (FO * 800.0 / 60.0)
    sure = {"coef": [0.0] * len(R.FEATURE_NAMES), "intercept": 5.0, "mu": [0.0] * len(R.FEATURE_NAMES),
            "sd": [1.0] * len(R.FEATURE_NAMES)}  # a model sure of rattle: only the rules can cap it
    kw = dict(model=sure, speed_reliable=True, estimated_rpm=rpm, rule_rates={})
    for _ in range(10):
        tick = np.r_[_train(rng, 300, 1, 0.3, 0.003, 0.8), rng.uniform(0, 299, 40)]
        f = _timed(tick, rpm, dur)
        assert f.multi_impact_fraction > R.TICK_MAX_MULTI and f.resonances > R.TICK_MAX_RESONANCES  # precondition
        assert R.repeating_tick(f)
        v = R.classify(f, **kw)
        assert v.reason == "tick" and not v.detected and v.probability <= R.TICK_PROB_CAP
    for _ in range(10):
        # the same found in part, but a free flight's scatter (2 %): rattle
        assert not R.repeating_tick(_timed(np.r_[_train(rng, 300, 1, 0.3, 0.02, 0.35), rng.uniform(0, 299, 12)],
                                           rpm, dur))
        # repeating as closely, but its level scattering as a loose gear's impact speed: not called a tick
        assert not R.repeating_tick(_timed(_train(rng, 300, 1, 0.3, 0.003, 0.35), rpm, dur, level_sd=0.3))
        # two events per period (drive and back flank of a period-1 double-sided rattle) found in 60 %: not one
        both = np.r_[_train(rng, 300, 1, 0.2, 0.003, 0.6), _train(rng, 300, 1, 0.7, 0.003, 0.6)]
        assert not R.repeating_tick(_timed(both, rpm, dur))


def _sure_rattle(rpm):
    """classify's arguments with a model sure of rattle (what only a rule can veto), the speed reliable, the rules'
    own caps (no calibration)."""
    sure = {"coef": [0.0] * len(R.FEATURE_NAMES), "intercept": 5.0, "mu": [0.0] * len(R.FEATURE_NAMES),
            "sd": [1.0] * len(R.FEATURE_NAMES)}
    return dict(model=sure, speed_reliable=True, estimated_rpm=rpm, rule_rates={})


def _rattle_found_in_part(rng, draws, cylinders, periods):
    """Rule features of ``draws`` rattles in every firing period (one or two flanks, 3 % scatter) found in 0.3-60 % of
    their impacts, on engines of ``cylinders`` (drawn) at 600-1200 rpm over ``periods`` (low, high) firing periods;
    draws leaving fewer than 3 impacts are skipped."""
    for _ in range(draws):
        cyl = int(rng.choice(cylinders))
        rpm = rng.uniform(600, 1200)
        n_periods = int(rng.integers(*periods))
        dur = n_periods / (cyl / 2.0 * rpm / 60.0)
        found = math.exp(rng.uniform(math.log(0.003), math.log(0.6)))
        u = np.concatenate([_train(rng, n_periods, 1, ph, 0.03, found)
                            for ph in (0.2, 0.7)[:int(rng.integers(1, 3))]])
        if u.size >= 3:
            yield _timed(u, rpm, dur, cyl=cyl)


def test_once_per_cycle_holds_under_rattle_found_in_part():
    # rattle in every firing period (one or two flanks, 3 % scatter), found in 0.3-60 % of its impacts, on 2-, 4- and
    # 6-cylinder engines: the impacts fall in any firing period of the cycle with the same chance, and the cycle
    # tick rule claims one per cycle at most at UNLOCKED_P (3 sd over 600 draws); without the test of the
    # clustering, a few impacts cluster by chance
    rng = np.random.default_rng(13)
    claimed = chance = n = 0
    for f in _rattle_found_in_part(rng, 600, [2, 4, 6], (100, 600)):
        chance += f.cycle_locking >= R.CYCLE_TICK_MIN_LOCKING
        claimed += R.once_per_cycle_tick(f)
        n += 1
    a = R.UNLOCKED_P
    bound = a + 3 * math.sqrt(a * (1 - a) / n)
    assert chance / n > bound  # what the p-value is for: the resultant alone would claim it more often
    assert claimed / n <= bound, (claimed, n)


def test_a_tick_once_per_cycle_found_in_part_is_a_tick_and_rattle_favouring_one_firing_is_not():
    rng = np.random.default_rng(14)
    rpm = 800.0
    kw = _sure_rattle(rpm)
    for cyl in (2, 4, 6):
        periods = 100 * cyl  # 100 engine cycles
        dur = periods / (cyl / 2.0 * rpm / 60.0)
        # one cylinder's tick (its instant blurred by 2 % of the period: a long ring), found in 70 % of the cycles,
        # with a few background impacts at random instants
        u = np.r_[_train(rng, periods, cyl, 0.4, 0.02, 0.7, cylinder=1), rng.uniform(0, periods - 1, 5)]
        f = _timed(u, rpm, dur, cyl=cyl, level_sd=0.3)
        assert not R.repeating_tick(f) and R.once_per_cycle_tick(f), (cyl, f.cycle_locking, R.cycle_locking_p(f))
        v = R.classify(f, **kw)
        assert v.reason == "tick" and not v.detected and any("per engine cycle" in x for x in v.notes)
        # rattle found in part whose detection favours one firing of the cycle four to one (a stronger cylinder):
        # clustered beyond chance, but spread over the firings: not one per cycle
        w = np.where(np.arange(cyl) == 1, 4.0, 1.0)
        r = _train(rng, periods, 1, 0.4, 0.03, 1.0)
        r = r[rng.random(r.size) < 0.5 * w[np.floor(r).astype(int) % cyl] / w.max()]
        fr = _timed(r, rpm, dur, cyl=cyl, level_sd=0.3)
        assert R.cycle_locking_p(fr) <= R.UNLOCKED_P and not R.once_per_cycle_tick(fr), (cyl, fr.cycle_locking)
    # one cylinder: the firing period is the cycle, a rattle at one phase of it is no cycle tick
    u = _train(rng, 300, 1, 0.4, 0.03, 0.3)
    f1 = _timed(u, rpm, 300 / (0.5 * rpm / 60.0), cyl=1)
    assert f1.cycle_locking >= R.CYCLE_TICK_MIN_LOCKING and not R.once_per_cycle_tick(f1)


def test_cycle_locking_p_against_the_exact_tails():
    # n impacts in one chunk, k of them in one firing period of the cycle and the rest in the other(s): the exact
    # tail of impacts falling in each firing period with the same chance.  Two firings: two-sided binomial,
    # P(|2k - n| >= d); the continuity-corrected chi-square(1) form is never below it by more than a factor 1.3
    # (uncorrected: 1.9; Exp(1), right for three firings or more: 5 to 1e6), and significant where it is.  Four
    # firings, all in one: 4 (1/4)^n; Gamma(1, 1) is larger (conservative)
    from scipy.stats import binom

    def feats(n, k, cyl):
        lock = abs(2 * k - n) / n if cyl == 2 else 1.0
        return dataclasses.replace(_base(), n_impacts=n, impacts_per_s=n / 3.0, impacts_per_firing=0.1,
                                   impacts_per_cycle=0.1 * cyl, cycle_locking=lock)

    for n in (10, 16, 24):
        for k in (n, n - 1, n - 2):
            d = 2 * k - n
            exact = min(1.0, 2 * binom.sf((n + d) / 2 - 1, n, 0.5))
            p = R.cycle_locking_p(feats(n, k, 2))
            assert p >= exact / 1.3 and (p <= R.UNLOCKED_P or exact > R.UNLOCKED_P / 10), (n, k, p, exact)
        assert R.cycle_locking_p(feats(n, n, 4)) >= 4 * 0.25 ** n
    assert R.cycle_locking_p(feats(10, 10, 1)) == 1.0  # one firing per cycle: nothing to compare


def test_cycle_slots_hold_under_rattle_found_in_part():
    # rattle in every firing period (one or two flanks, 3 % scatter), found in 0.3-60 % of its impacts, on 4- and
    # 6-cylinder engines, short and long records (several phase chunks): each impact falls in any cylinder's period
    # with the same chance, so the slot test is significant at UNLOCKED_P at most that often (3 sd over 600 draws)
    # and the rule claims it no more often; the share, read from the unevenness beyond chance, is not fooled by
    # small samples either (the fullest two slots' own count would be: 3 impacts fill at most three of four slots;
    # see the two-minute case of the next test), and it is 1/2 in most draws
    rng = np.random.default_rng(21)
    claimed = significant = by_share = n = 0
    shares = []
    for f in _rattle_found_in_part(rng, 600, [4, 6], (60, 2400)):
        significant += f.cycle_slot_p <= R.UNLOCKED_P
        by_share += f.cycle_slot_fraction >= R.CAM_TICK_MIN_SHARE
        shares.append(f.cycle_slot_fraction)
        claimed += R.camshaft_tick(f)
        n += 1
    a = R.UNLOCKED_P
    bound = a + 3 * math.sqrt(a * (1 - a) / n)
    assert significant / n <= bound, (significant, n)
    assert claimed / n <= bound, (claimed, n)
    assert by_share / n <= bound, (by_share, n)
    assert np.median(shares) == 0.5  # no unevenness beyond chance in most draws (the median of chi-square(d) < d)


def test_ticks_of_some_cylinders_are_a_tick_and_rattle_favouring_them_is_not():
    # a valve train or two cylinders' combustion: one impulse at one phase in the periods of two of four cylinders
    # (adjacent: the cycle's first harmonic reads 0.71; opposite: 0), or three of six, found in 60 % of the cycles,
    # with a few background impacts at random instants: the cycle tick rule misses them (below its resultant), the
    # slot rule does not.  Rattle found in part whose detection favours those cylinders three to one (a 20-40 %
    # stronger impact there) is uneven beyond chance but not a tick
    rng = np.random.default_rng(22)
    rpm = 800.0
    kw = _sure_rattle(rpm)
    for cyl, ticking in ((4, (0, 1)), (4, (0, 2)), (6, (0, 2, 4)), (6, (0, 1, 2))):
        periods = 60 * cyl  # 60 engine cycles
        dur = periods / (cyl / 2.0 * rpm / 60.0)
        u = np.r_[np.concatenate([_train(rng, periods, cyl, 0.4, 0.02, 0.6, cylinder=c) for c in ticking]),
                  rng.uniform(0, periods - 1, 3)]
        f = _timed(u, rpm, dur, cyl=cyl, level_sd=0.3)
        assert not R.repeating_tick(f) and not R.once_per_cycle_tick(f), (cyl, ticking, f.cycle_locking)
        assert R.camshaft_tick(f), (cyl, ticking, f.cycle_slot_fraction, f.cycle_slot_p)
        v = R.classify(f, **kw)
        assert v.reason == "tick" and not v.detected and any("some cylinders only" in x for x in v.notes)
        w = np.where(np.isin(np.arange(cyl), ticking), 3.0, 1.0)
        r = _train(rng, periods, 1, 0.4, 0.03, 1.0)
        r = r[rng.random(r.size) < 0.6 * w[np.floor(r).astype(int) % cyl] / w.max()]
        fr = _timed(r, rpm, dur, cyl=cyl, level_sd=0.3)
        assert fr.cycle_slot_p <= R.UNLOCKED_P and not R.camshaft_tick(fr), (cyl, ticking, fr.cycle_slot_fraction)
        assert R.classify(fr, **kw).detected
    # two minutes of rattle found in 5-10 % of its impacts (about 8 per 4 s chunk), favouring two of four cylinders three
    # to one: the fullest slots of each small chunk hold most of its impacts by chance, the share beyond chance does
    # not read it as a tick
    for seed in range(5):
        r = _train(np.random.default_rng(40 + seed), 3200, 1, 0.4, 0.03, 1.0)
        w = np.where(np.isin(np.arange(4), (0, 1)), 3.0, 1.0)
        r = r[np.random.default_rng(50 + seed).random(r.size) < 0.1 * w[np.floor(r).astype(int) % 4] / w.max()]
        fr = _timed(r, rpm, 3200 / (2 * rpm / 60.0), level_sd=0.3)
        assert fr.cycle_slot_fraction < R.CAM_TICK_MIN_SHARE and not R.camshaft_tick(fr), (seed, fr.cycle_slot_fraction)
    # a tick in every cylinder's period is no slot tick (it is the firing's own tick rule's case)
    u = _train(rng, 240, 1, 0.4, 0.02, 0.6)
    assert not R.camshaft_tick(_timed(u, rpm, 240 / (2 * rpm / 60.0), level_sd=0.3))
