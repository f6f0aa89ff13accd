"""The impacts' lock to the firing on a speed estimate with a small scale error (rattle.speed_scale, firing_lock).

A tacholess speed is an estimate: a bias of a few tenths of a per cent (the rigsofrods diesel's strongest line reads
1014 rpm, its harmonic sum 1019) drifts the firing phase by half a period over a 4 s chunk at idle, which smears
impacts locked to the true crank angle over all phases.  The search over speed scales undoes that drift, and its
p-value pays for the scales searched.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from rattlediag.analysis import rattle as R

FO = 2.0  # four-cylinder four-stroke: two firings per revolution


def _lock(t, rpm_est, dur, eps_max=None):
    """Lock of impacts at times ``t`` [s] judged on the crank angle of a constant ``rpm_est``: (resultant without the
    search, resultant with it, corrected p-value with it, scale found, the p-value at that scale uncorrected)."""
    theta = 2 * math.pi * rpm_est / 60.0 * np.asarray(t, dtype=float)
    chunk = R.phase_chunks(t, dur)
    n_c = R.phase_chunk_count(dur)
    centre = 2 * math.pi * rpm_est / 60.0 * (np.arange(n_c) + 0.5) * dur / n_c
    f_fire = FO * rpm_est / 60.0
    phases = np.mod(FO * theta, 2 * math.pi)
    plain = max(R.chunked_locking(phases, chunk, 1)[0], R.chunked_locking(phases, chunk, 2)[0])
    th, (l1, p1, _), (l2, p2, _), m = R.firing_lock(theta, chunk, centre, FO, f_fire * dur / n_c, eps_max)
    eps = float(np.median((th - theta) / np.where(theta != centre[chunk], theta - centre[chunk], np.nan)))
    return plain, max(l1, l2), min(1.0, 2.0 * m * min(p1, p2)), eps, min(1.0, 2.0 * min(p1, p2))


def _rattle(rng, rpm, dur, sides=1, found=0.5, jitter=0.03):
    T = 60.0 / (FO * rpm)
    k = np.arange(int(dur / T) - 1)
    t = np.concatenate([(k + ph + rng.normal(0, jitter, k.size)) * T for ph in (0.2, 0.7)[:sides]])
    return np.sort(t[rng.random(t.size) < found])


@pytest.mark.parametrize("sides", [1, 2])
@pytest.mark.parametrize("bias", [-0.004, 0.004, 0.015])
def test_a_biased_speed_no_longer_smears_the_lock(rng, sides, bias):
    # rattle locked to the true crank at 1019 rpm, judged on a speed off by `bias`: the drift over a chunk (107
    # firings at idle) smears it; the search finds the scale and the lock of the true crank angle comes back
    true, dur = 1019.0, 16.0
    t = _rattle(rng, true, dur, sides)
    plain, found, p, eps, _ = _lock(t, true * (1 + bias), dur)
    _, exact, _, _, _ = _lock(t, true, dur, eps_max=0.0)
    assert plain < exact - 0.3  # what the search is for
    assert found == pytest.approx(exact, abs=0.05) and p < 1e-6
    n_fire = FO * true / 60.0 * 4.0
    assert eps == pytest.approx(-bias / (1 + bias), abs=1.0 / (4 * n_fire))


def test_beyond_the_search_the_lock_stays_smeared(rng):
    # a 5 % error is not a bias of the estimate but a wrong speed: the search does not reach it
    t = _rattle(rng, 1019.0, 16.0)
    plain, found, _, _, _ = _lock(t, 1019.0 * 1.05, 16.0)
    assert R.SPEED_SCALE_SEARCH < 0.05 and found < 0.3


def test_the_search_keeps_the_level_of_the_lock_test():
    # impacts at random times: the best of the scales searched is locked by chance more often than one scale; the
    # p-value multiplied by the independent scales keeps the test at its level (UNLOCKED_P) over many draws
    rng = np.random.default_rng(11)
    a, n = R.UNLOCKED_P, 400
    fired = naive = 0
    for _ in range(n):
        dur = float(rng.choice([8.0, 16.0]))
        t = np.sort(rng.uniform(0, dur, int(rng.integers(10, 200))))
        _, _, p, _, p_scale = _lock(t, float(rng.uniform(700, 1100)), dur)
        fired += p <= a
        naive += p_scale <= a
    bound = a + 3 * math.sqrt(a * (1 - a) / n)
    assert naive / n > bound, naive  # uncorrected, the best scale would claim a lock too often
    assert fired / n <= bound, fired


def test_the_features_lock_pays_for_the_search():
    # the lock p-value the verdict uses (rattle_features' phase_locking_p): impulses at random times in an envelope,
    # on a crank angle estimated at a constant speed.  With the search its level holds; it would not if the trials
    # were left out of that p-value (the best of the scales alone is "locked" too often)
    from rattlediag.analysis.rattle import RattleInputs

    fs, n_draws, a = 2000.0, 150, R.UNLOCKED_P
    fired = {None: 0, 0.0: 0}
    bare = 0
    orig = R.SPEED_SCALE_TRIALS
    for seed in range(n_draws):
        rng = np.random.default_rng(300 + seed)
        n = int(8.0 * fs)
        env = np.full(n, 1e-3) * (1 + 0.05 * rng.random(n))
        idx = np.sort(rng.choice(np.arange(20, n - 20), int(rng.integers(20, 120)), replace=False))
        env[idx] = 1.0
        env[idx + 1] = 0.5
        subs = tuple(env[::2].copy() for _ in range(3))
        inp = RattleInputs(env=env, fs_env=fs, band_kurtosis=10.0, band_crest=10.0, band_ms=1.0, low_ms=1.0,
                           high_ms=0.5, band_hz=(1000.0, 7000.0), subband_env=subs, fs_subband=fs / 2)
        rpm = float(rng.uniform(700, 1100))
        theta = 2 * math.pi * rpm / 60.0 * np.arange(n) / fs
        for search in fired:
            f = R.rattle_features(inp, theta, np.full(n // 64, rpm), lowpass=False, scale_search=search)
            fired[search] += f.phase_locking_p <= a
        R.SPEED_SCALE_TRIALS = 1.0 / (2.0 * R.SPEED_SCALE_SEARCH * FO * rpm / 60.0 * 4.0 + 1.0)  # no price at all
        try:
            bare += R.rattle_features(inp, theta, np.full(n // 64, rpm), lowpass=False).phase_locking_p <= a
        finally:
            R.SPEED_SCALE_TRIALS = orig
    bound = a + 3 * math.sqrt(a * (1 - a) / n_draws)
    assert fired[0.0] / n_draws <= bound and fired[None] / n_draws <= bound, fired
    assert bare / n_draws > bound, bare
