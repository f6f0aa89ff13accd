"""The speed-free verdict's cycle rule: impulses of some cylinders only, counted on the impulses' own period.

Without a reliable speed the engine cycle is placed on the impulse train's own period (rattle.own_cycle_slots), which
may be the firing period, two of them (once per revolution) or half of one (double-sided).  The trains are laid out
from what the sources do (rattle in every firing period, one or two flanks, its flight scattering by 3 %; a valve
train or some cylinders' combustion once per cycle in their firing periods), the detector's misses drawn as
independent losses, and the own phase fitted to the kept impacts by the project's own estimator (own_period_phase),
as speed_free_features does (docs/physics.md#cycle-slots-without-a-speed).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rattlediag.analysis import pipeline as P
from rattlediag.analysis import rattle as R
from rattlediag.analysis.io import read_signal

FS = 1000.0  # envelope rate of the own phase [Hz]
READ_AS = {"firing": 1.0, "half": 2.0, "double": 0.5}  # own rate / firing rate for each reading of the own period


def _own_slots(t, f_own, dur, cyl, by_parity):
    """own_cycle_slots of impacts at times ``t`` [s] on the own phase fitted to them at about ``f_own`` [Hz], chunk
    by chunk as speed_free_features counts them."""
    n = int(dur * FS)
    idx = np.clip(np.round(np.sort(t) * FS).astype(int), 0, n - 1)
    psi = R.own_period_phase(idx / FS, f_own, n, FS)
    chunk = np.searchsorted(R._chunk_edges(n, FS), idx, side="right") - 1
    return R.own_cycle_slots(psi[idx], chunk, cyl, by_parity=by_parity)


def _by_parity(f_own, cyl):
    """Whether the own period may be half a firing period (what speed_free_features decides from its rate)."""
    return R.NEUTRAL_RATTLE_RPM[0] <= 0.5 * 60.0 * f_own / (cyl / 2.0) <= R.NEUTRAL_RATTLE_RPM[1]


def _train(rng, periods, per, phase, scatter, found, cylinder=0):
    """Instants [firing periods] of an event at ``phase`` of every ``per``-th firing period (``per`` = cylinders: once
    per cycle, in ``cylinder``'s period), scattering by ``scatter`` of the period, each found with probability
    ``found``."""
    k = np.arange(cylinder, periods - 1, per)
    u = k + phase + rng.normal(0.0, scatter, k.size)
    return u[rng.random(u.size) < found]


def _null(rng, reading, flanks=(1.0, 6.0)):
    """A rattle found in part (0.3-60 % of its impacts) in every firing period of a 4- or 6-cylinder engine at
    600-1200 rpm over 2-120 s, and its own rate for ``reading``: "firing" (one flank), "half" (both flanks, the drive
    one found 1 to ``flanks`` times as often as the back one: the own rate twice the firing rate) or "double" (the
    odd firings found a third as often: a period-2 response, the own period two firings).  Returns (times [s], own
    rate [Hz], duration [s], cylinders), None below 3 impacts."""
    cyl = int(rng.choice([4, 6]))
    rpm = rng.uniform(600.0, 1200.0)
    dur = math.exp(rng.uniform(math.log(2.0), math.log(120.0)))
    f_fire = cyl / 2.0 * rpm / 60.0
    periods = int(dur * f_fire)
    found = math.exp(rng.uniform(math.log(0.003), math.log(0.6)))
    if reading == "half":
        ratio = rng.uniform(*flanks)
        u = np.r_[_train(rng, periods, 1, 0.2, 0.03, found), _train(rng, periods, 1, 0.7, 0.03, found / ratio)]
    else:
        u = _train(rng, periods, 1, 0.3, 0.03, found)
        if reading == "double":
            u = u[(np.floor(u).astype(int) % 2 == 0) | (rng.random(u.size) < 1 / 3)]
    if u.size < 3:
        return None
    # the own rate as the estimator leaves it (refined chunk by chunk within 6 %)
    return u / f_fire, READ_AS[reading] * f_fire * (1.0 + rng.normal(0.0, 0.002)), dur, cyl


def _features(n, dur, multi=0.0):
    special = {"phase_hist_deg": (), "phase_hist": (), "sides": "irregular"}
    f = R.RattleFeatures(**{f.name: special.get(f.name, 0.5) for f in dataclasses.fields(R.RattleFeatures)
                            if f.default is dataclasses.MISSING})
    return dataclasses.replace(f, n_impacts=int(n), impacts_per_s=n / dur, multi_impact_fraction=multi,
                               firing_occupancy=0.5, timing_triples=0)


def _evidence(f_own, cyl, share, p, by_parity):
    return R.SpeedFreeEvidence(rate_Hz=f_own, periodicity=0.8, firing_rpm=60.0 * f_own / (cyl / 2.0), p_value=1e-6,
                               periodic=True, plausible_engine=True, own_cycle_slot_fraction=share,
                               own_cycle_slot_p=p, own_cycle_by_parity=by_parity)


def test_own_cycle_slots_hold_under_rattle_found_in_part_on_each_reading_of_the_own_period():
    # rattle driven by every firing, found in part: whichever firing period the own period is (the firing period, two
    # of them, half of one with unequal flanks), the slot test on it is significant at UNLOCKED_P at most that often
    # (3 sd over the draws of each reading), with the parity set aside where the own period may be half a firing (as
    # speed_free_features does); the rule's share beyond chance claims it no more often
    rng = np.random.default_rng(31)
    a = R.UNLOCKED_P
    for reading in READ_AS:
        significant = claimed = n = 0
        while n < 250:
            d = _null(rng, reading)
            if d is None:
                continue
            t, f_own, dur, cyl = d
            share, p = _own_slots(t, f_own, dur, cyl, _by_parity(f_own, cyl))
            significant += p <= a
            claimed += p <= a and share >= R.CAM_TICK_MIN_SHARE
            n += 1
        bound = a + 3 * math.sqrt(a * (1 - a) / n)
        assert significant / n <= bound and claimed / n <= bound, (reading, significant, claimed, n)


def test_the_slot_test_is_not_dead_where_its_null_is_exact():
    # impacts each in any firing period with the same chance (several in one period allowed: multinomial counts), 30
    # per 4 s chunk: the statistic is then near its chi-square and the test significant in about UNLOCKED_P of the
    # draws, with and without the parity set aside (its rate under rattle found in part is lower: a found impact
    # leaves a period, so its counts vary less than multinomial ones)
    rng = np.random.default_rng(32)
    a = R.UNLOCKED_P
    for by_parity in (False, True):
        significant = 0
        for _ in range(400):
            cyl = int(rng.choice([4, 6]))
            f_fire = cyl / 2.0 * rng.uniform(600.0, 1200.0) / 60.0
            dur = float(rng.choice([4.0, 20.0, 60.0]))
            m = int(30 * dur / 4.0)
            u = np.sort(rng.integers(0, int(dur * f_fire) - 1, m) + 0.3 + rng.normal(0.0, 0.03, m))
            significant += _own_slots(u / f_fire, f_fire, dur, cyl, by_parity)[1] <= a
        assert a / 3 <= significant / 400 <= a + 3 * math.sqrt(a * (1 - a) / 400), (by_parity, significant)


def test_unequal_flanks_on_half_a_firing_need_the_parity_set_aside():
    # a double-sided rattle whose drive flank is found 3-6 times as often as its back flank, its own rate twice the
    # firing rate: counted on the own period, the even slots (drive) fill more than the odd ones (back) though every
    # cylinder is alike; compared only within the same parity it keeps the level
    rng = np.random.default_rng(33)
    a = R.UNLOCKED_P
    with_all = within = n = 0
    while n < 200:
        d = _null(rng, "half", flanks=(3.0, 6.0))
        if d is None:
            continue
        t, f_own, dur, cyl = d
        with_all += _own_slots(t, f_own, dur, cyl, False)[1] <= a
        within += _own_slots(t, f_own, dur, cyl, True)[1] <= a
        n += 1
    bound = a + 3 * math.sqrt(a * (1 - a) / n)
    assert with_all / n > 4 * bound and within / n <= bound, (with_all, within, n)


@pytest.mark.parametrize("reading", ["firing", "double"])
def test_ticks_of_some_cylinders_without_a_speed_are_a_tick_and_rattle_favouring_them_is_not(reading):
    # a valve train or some cylinders' combustion: one impulse at one phase in the periods of one, two adjacent of four
    # or three adjacent of six cylinders (2 % blur: a long ring), found in 60 % of 60 engine cycles, with a few
    # background impacts, its own period the firing period (whether or not the parity is set aside) or, for one
    # cylinder, two of them (once per revolution): the rule calls it a tick.  Rattle found in part favouring those cylinders three to one (a
    # 20-40 % stronger impact there) is uneven beyond chance but no tick
    rng = np.random.default_rng(34)
    rpm = 800.0
    sure = {"coef": [0.0] * len(R.FEATURE_NAMES), "intercept": 5.0, "mu": [0.0] * len(R.FEATURE_NAMES),
            "sd": [1.0] * len(R.FEATURE_NAMES)}
    for cyl, ticking in ((4, (1,)), (4, (0, 1)), (6, (0, 1, 2))):
        periods = 60 * cyl
        f_fire = cyl / 2.0 * rpm / 60.0
        dur = periods / f_fire
        f_own = f_fire * READ_AS[reading]
        u = np.r_[np.concatenate([_train(rng, periods, cyl, 0.4, 0.02, 0.6, cylinder=c) for c in ticking]),
                  rng.uniform(0, periods - 1, 3)]
        if reading == "double" and ticking != (1,):
            continue  # two or three adjacent cylinders are no pattern once per revolution
        # on the firing period, with the parity set aside or not; on two firings (400 rpm read, so never half of
        # one: one cylinder's tick fills alternate own periods, the parity is the evidence)
        for by_parity in (False, True) if reading == "firing" else (_by_parity(f_own, cyl),):
            share, p = _own_slots(u / f_fire, f_own, dur, cyl, by_parity)
            f, ev = _features(u.size, dur), _evidence(f_own, cyl, share, p, by_parity)
            assert R.own_cycle_tick(f, ev), (cyl, ticking, reading, by_parity, share, p)
            v = R.classify_speed_free(f, ev, model=sure, rule_rates={})
            assert v.reason == "tick" and not v.detected and "some cylinders only" in v.notes[0], v
            # the same with two impacts in many of its periods (both flanks of a rattle): no tick of one event each
            assert not R.own_cycle_tick(dataclasses.replace(f, multi_impact_fraction=0.5), ev)
        if reading == "double":
            continue
        w = np.where(np.isin(np.arange(cyl), ticking), 3.0, 1.0)
        r = _train(rng, periods, 1, 0.4, 0.03, 1.0)
        r = r[rng.random(r.size) < 0.6 * w[np.floor(r).astype(int) % cyl] / w.max()]
        for by_parity in (False, True):
            share, p = _own_slots(r / f_fire, f_fire, dur, cyl, by_parity)
            assert p <= R.UNLOCKED_P and share < R.CAM_TICK_MIN_SHARE, (cyl, ticking, by_parity, share)
            assert not R.own_cycle_tick(_features(r.size, dur), _evidence(f_fire, cyl, share, p, by_parity))


def test_two_minutes_of_rattle_favouring_two_cylinders_are_no_tick():
    # two minutes of rattle found in 5-10 % of its impacts (about 8 per 4 s chunk), favouring two adjacent cylinders of
    # four three to one: small chunks leave their fullest slots full by chance, the share beyond chance does not
    for seed in range(5):
        rng = np.random.default_rng(40 + seed)
        f_fire = 2 * 800.0 / 60.0
        r = _train(rng, 3200, 1, 0.4, 0.03, 1.0)
        w = np.where(np.isin(np.arange(4), (0, 1)), 3.0, 1.0)
        r = r[rng.random(r.size) < 0.1 * w[np.floor(r).astype(int) % 4] / w.max()]
        for by_parity in (False, True):
            share, p = _own_slots(r / f_fire, f_fire, 3200 / f_fire, 4, by_parity)
            assert share < R.CAM_TICK_MIN_SHARE, (seed, by_parity, share, p)


def test_opposite_cylinders_are_seen_only_where_the_own_period_cannot_be_half_a_firing():
    # impulses of two opposite cylinders of four (slots 0 and 2: once per revolution) on the own period read as the
    # firing period: uneven across the slots, but only in the parity, which unequal flanks of a double-sided train
    # would carry too, so set aside the evidence is not there (docs/physics.md#cycle-slots-without-a-speed)
    rng = np.random.default_rng(35)
    f_fire = 2 * 800.0 / 60.0
    u = np.concatenate([_train(rng, 240, 4, 0.4, 0.02, 0.6, cylinder=c) for c in (0, 2)])
    share, p = _own_slots(u / f_fire, f_fire, 240 / f_fire, 4, False)
    assert share >= R.CAM_TICK_MIN_SHARE and p <= R.UNLOCKED_P
    assert _own_slots(u / f_fire, f_fire, 240 / f_fire, 4, True)[1] > R.UNLOCKED_P


def test_own_cycle_slots_limits():
    # nothing to compare: fewer than 3 impacts, one slot per cycle, or two slots with the parity set aside
    assert R.own_cycle_slots(np.array([1.0, 8.0]), np.zeros(2, int), 4) == (0.5, 1.0)
    psi = 2 * math.pi * (np.arange(0, 40, 2) + 0.5)  # all in even periods
    assert R.own_cycle_slots(psi, np.zeros(psi.size, int), 1)[1] == 1.0
    assert R.own_cycle_slots(psi, np.zeros(psi.size, int), 2, by_parity=True)[1] == 1.0
    # all n in one of two slots: X = n on one degree of freedom, V^2 = (n - 1) / n beyond chance
    share, p = R.own_cycle_slots(psi, np.zeros(psi.size, int), 2, by_parity=False)
    assert share == pytest.approx((1 + math.sqrt(1 - 1 / psi.size)) / 2) and p < 1e-4


def _unreliable(monkeypatch):
    orig = P._speed_track

    def unreliable(*a, **k):
        track, _, w = orig(*a, **k)
        return track, False, w

    monkeypatch.setattr(P, "_speed_track", unreliable)


@pytest.mark.parametrize("name", ["audio_train_1_rec.wav", "audio_test_1_rec.wav"])
def test_antberg_idle_clips_at_a_phones_8_khz_without_a_speed_are_not_rattle(real_data, name, monkeypatch):
    # the idle clips as a phone records them (8 kHz), judged as if the speed were unknown: audio_test_1's impulses of
    # two cylinders (10 of 11 in two adjacent firing periods of the cycle) fill the own period's slots unevenly, within
    # each parity too, so they are a tick on the impulses' own period as on the crank angle
    # (tests/test_analysis_real.py); the speed-free model alone read it as rattle, p 0.85
    from scipy.signal import resample_poly

    x, fs = read_signal(real_data / "antberg_engine" / name)
    y = resample_poly(x, 8000, int(fs))
    y = np.round(np.clip(y, -1.0, 1.0 - 2.0 ** -15) * 32768.0) / 32768.0
    _unreliable(monkeypatch)
    r = P.analyze_array(y, 8000.0, with_orders=False)
    assert not r.extra["speed_reliable"] and r.to_dict()["rattle"]["evidence"] == "speed_free"
    # not detected: a tick, sparse, or (no periodicity to place the cycle on) unknown at its cap of 1/2
    assert not r.verdict.detected and r.verdict.probability <= R.UNRELIABLE_SPEED_PROB_CAP, r.verdict
    fr, ev = r.extra["speed_free"]
    if ev.periodic and ev.plausible_engine and fr.firing_occupancy >= R.SPARSE_OCCUPANCY and fr.n_impacts >= 10:
        assert r.verdict.reason == "tick" and R.own_cycle_tick(fr, ev), (fr, ev)
        # the parity is set aside exactly where half the own rate's firing speed is an idle speed (here 400 rpm)
        assert ev.own_cycle_by_parity == (R.NEUTRAL_RATTLE_RPM[0] <= ev.firing_rpm / 2 <= R.NEUTRAL_RATTLE_RPM[1])


def test_an_uneven_spread_not_shown_beyond_chance_is_no_tick():
    # the rule's p limit: a share over the limit whose unevenness rattle found in part would leave in 10 % of records
    # is not enough (the share alone is read from few impacts)
    f = _features(40, 4.0)
    for p, tick in ((0.04, True), (0.1, False), (0.19, False)):
        assert R.own_cycle_tick(f, _evidence(26.7, 4, 0.95, p, True)) is tick, p
