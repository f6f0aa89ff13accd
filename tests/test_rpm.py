"""Tacholess speed (analysis/speed.py): the hypothesis test reads the true speed, not rpm/2 or 2 rpm.

Signals come from the domain-randomised generators of benchmarks/calibrate_rpm.py (known
truth); every assertion is against that truth or a stated physical expectation.
"""

from __future__ import annotations


import numpy as np
import pytest

from rattlediag.analysis._blocks import Decimator, decimation_factor
from rattlediag.analysis.rpm import estimate_rpm
from rattlediag.errors import ParameterError



@pytest.fixture(scope="module")
def gen(load_script):
    return load_script("benchmarks/calibrate_rpm.py")


def _est(x, fs, **kw):
    q = decimation_factor(fs)
    return estimate_rpm(Decimator(fs, q)(x), fs / q, **kw)


@pytest.mark.parametrize("scenario", ["order1", "missing", "imbalance", "balanced"])
@pytest.mark.parametrize("seed", [1, 2, 5])
def test_idle_reads_the_true_speed_not_half_or_double(gen, scenario, seed):
    # four-cylinder idle (600-1000 rpm): dominant order 1, a missing cylinder (strong half
    # orders), imbalance, balanced; phone-like band limits, noise, clipping drawn at random
    x, fs, t, rpm, info = gen.engine_case(seed, scenario=scenario, duration_s=8.0, fs=16000.0, cylinders=4,
                                          profile="idle")
    tr = _est(x, fs, cylinders=4)
    ratio = np.median(tr.rpm) / np.median(rpm)
    assert ratio == pytest.approx(1.0, abs=0.03), (info, ratio)


def test_white_noise_is_not_a_reliable_speed(rng):
    fs = 16000.0
    tr = _est(rng.standard_normal(int(10 * fs)), fs)
    assert tr.reliable is False
    assert np.median(tr.confidence) < 0.5


def test_rpm_range_is_honoured(gen):
    x, fs, t, rpm, info = gen.engine_case(2, scenario="imbalance", duration_s=6.0, fs=16000.0, cylinders=4)
    true = float(np.median(rpm))
    tr = _est(x, fs, rpm_range=(0.8 * true, 1.25 * true))
    assert np.all((tr.rpm >= 0.8 * true) & (tr.rpm <= 1.25 * true))
    assert np.median(tr.rpm) == pytest.approx(true, rel=0.02)
    assert tr.rpm_range == pytest.approx((0.8 * true, 1.25 * true))
    # a range that excludes the truth: every frame stays inside it
    tr = _est(x, fs, rpm_range=(2.5 * true, 3.5 * true))
    assert np.all((tr.rpm >= 2.5 * true) & (tr.rpm <= 3.5 * true))
    with pytest.raises(ParameterError, match="rpm_range"):
        _est(x, fs, rpm_range=(1000.0, 900.0))


def test_summary_fields(gen):
    x, fs, *_ = gen.engine_case(3, scenario="balanced", duration_s=4.0, fs=8000.0, cylinders=6)
    s = _est(x, fs, cylinders=6).summary()
    assert {"source", "median", "min", "max", "confidence", "reliable", "cylinders", "strokes"} <= set(s)
    assert s["source"] == "estimated" and s["cylinders"] == 6 and s["strokes"] == 4
    assert 0.0 <= s["confidence"] <= 1.0 and isinstance(s["reliable"], bool)


def test_confidence_is_calibrated_on_held_out_seeds(gen):
    # seeds the calibration fit never saw (it uses 0..n_fit-1): frames with confidence c are right
    # about c of the time; stated tolerance: expected calibration error below 0.12, and frames
    # with confidence >= 0.9 right at least 85 % of the time
    rows = gen.labelled(range(gen.HELDOUT0 + 500, gen.HELDOUT0 + 524))
    from rattlediag.analysis import speed

    conf = np.concatenate([speed._calibrated(*f.T) for _, f, _, _ in rows])
    right = np.concatenate([r for _, _, r, _ in rows])
    _, ece = gen.reliability_table(conf, right)
    assert ece < 0.12
    hi = conf >= 0.9
    assert hi.sum() > 100 and right[hi].mean() >= 0.85


def test_distance_transform_viterbi_is_the_banded_scan():
    # oracle: the brute-force banded scan (every predecessor within max_step); the O(states) kernel
    # must return the same path on random score matrices of every shape, band and penalty
    from rattlediag.analysis._kernels import viterbi_path, viterbi_path_dt

    g = np.random.default_rng(3)
    for _ in range(40):
        n, m = int(g.integers(2, 200)), int(g.integers(3, 600))
        s = (g.standard_normal((n, m)) * g.uniform(0.01, 1.0)).astype(np.float32)
        step, pen = int(g.integers(1, 120)), float(10 ** g.uniform(-5, -1))
        assert np.array_equal(viterbi_path(s, step, pen), viterbi_path_dt(s, step, pen))


def _drift_dp(score, max_step, pen, drift):
    # oracle: the plain dynamic programme over the real states only, a move of d states from frame i to
    # i + 1 costing pen * (d - D_i)**2 (|d - D_i| <= max_step), D_i the whole-state increments of the
    # rounded cumulative drift
    n, m = score.shape
    S = np.round(np.concatenate([[0.0], np.cumsum(drift)])).astype(int)
    acc = score[0].astype(float)
    back = np.zeros((n, m), int)
    for i in range(1, n):
        dd = np.arange(m)[:, None] - np.arange(m)[None, :] - (S[i] - S[i - 1])  # [to, from]
        cand = acc[None, :] - pen * dd.astype(float) ** 2
        cand[np.abs(dd) > max_step] = -np.inf
        back[i] = np.argmax(cand, axis=1)
        acc = cand[np.arange(m), back[i]] + score[i]
    path = np.empty(n, int)
    path[-1] = int(np.argmax(acc))
    for i in range(n - 1, 0, -1):
        path[i - 1] = back[i, path[i]]
    return path


def test_drift_centred_viterbi_is_the_dynamic_programme_centred_on_the_drift():
    # the step cost of the speed track is centred on the measured line drift (speed._viterbi_drift, done by
    # shifting rows); it must be the plain DP with the cost centred there, on random scores and drifts
    from rattlediag.analysis.speed import _viterbi_drift

    g = np.random.default_rng(7)
    for _ in range(30):
        n, m = int(g.integers(2, 40)), int(g.integers(5, 120))
        s = (g.standard_normal((n, m)) * g.uniform(0.05, 1.0)).astype(np.float32)
        step, pen = int(g.integers(2, 20)), float(10 ** g.uniform(-4, -1))
        drift = g.uniform(-1, 1) * g.uniform(0, 6) + g.standard_normal(n - 1)
        assert np.array_equal(_viterbi_drift(s, step, pen, drift), _drift_dp(s, step, pen, drift))


def test_a_path_that_moves_with_the_lines_is_not_charged_for_it():
    # physics: a speed change moves every order line, hence every hypothesis, by the same factor, so the
    # track's continuity is measured against that drift.  A ridge following a 30 %/s ramp (the truth) and a
    # flat ridge 0.1 lower: centred on a constant speed the flat one wins (the ramp pays ~0.15 per frame),
    # centred on the drift the ramp is free and wins
    from rattlediag.analysis.speed import PENALTY_PER_PERCENT, _viterbi, _viterbi_drift

    grid, hop, n, m = 0.003, 0.2, 10, 600
    steps = 0.3 * hop / np.log1p(grid)  # 30 %/s in grid states per frame
    pen = PENALTY_PER_PERCENT * (np.log1p(grid) / np.log(1.01)) ** 2 * (0.1 / hop)
    s = np.zeros((n, m), np.float32)
    ramp = np.round(100 + steps * np.arange(n)).astype(int)
    s[np.arange(n), ramp] = 1.0
    s[:, 50] = 1.1
    assert np.all(_viterbi(s, 60, pen) == 50)
    assert np.array_equal(_viterbi_drift(s, 60, pen, np.full(n - 1, steps)), ramp)
