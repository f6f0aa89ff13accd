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
