"""The verdict's calibration (analysis/calibration.py, testing/training.py rule_calibration / fit_sharpness):
a stated probability is the rate it claims, measured on known rates; it never claims more than its cases hold."""

from types import SimpleNamespace

import numpy as np
import pytest

from rattlediag.analysis import calibration as C
from rattlediag.analysis import rattle as R
from rattlediag.testing import training as T


def _cases(rates_per_bin, n_per_bin, reason="sparse", seed=0):
    """Verdict stand-ins whose model probability lies in each bin of MODEL_P_EDGES, rattle with the bin's rate."""
    rng = np.random.default_rng(seed)
    e = C.MODEL_P_EDGES
    v, y = [], []
    for j, r in enumerate(rates_per_bin):
        pm = rng.uniform(e[j], e[j + 1], n_per_bin)
        v += [SimpleNamespace(reason=reason, model_probability=float(p), probability=0.1) for p in pm]
        y += list(rng.random(n_per_bin) < r)
    return v, np.array(y)


def test_binned_rule_rate_recovers_known_rates():
    # rattle at a known rate per bin of the model probability: with many cases per bin the shrinkage is negligible
    # and the fitted rate is the binomial estimate, within 4 standard errors of the truth
    truth = [0.05, 0.10, 0.20, 0.30, 0.40]
    n = 4000
    v, y = _cases(truth, n)
    cal = T.rule_calibration(y, v)["sparse"]
    assert cal["n"] == [n] * 5 and cal["edges"] == list(C.MODEL_P_EDGES)
    for r_fit, r in zip(cal["rate"], truth):
        assert abs(r_fit - r) < 4 * np.sqrt(r * (1 - r) / n) + 1e-3
    # the verdict states the rate of the record's bin (and a probability at a bin edge takes the upper bin)
    for j, r in enumerate(cal["rate"]):
        mid = 0.5 * (C.MODEL_P_EDGES[j] + C.MODEL_P_EDGES[j + 1])
        assert R.rule_probability("sparse", 0.1, {"sparse": cal}, p_model=mid) == pytest.approx(min(r, C.RULE_PROB_CEILING))
    assert C.bin_index(0.2) == 1 and C.bin_index(1.0) == 4 and C.bin_index(0.0) == 0


def test_a_bin_cannot_claim_more_than_its_pseudo_counts_allow():
    # every case in the top bin is rattle, the rest none: the top bin's rate is (k + A r) / (n + A) with r the
    # rule's pooled Laplace rate, below 1 by the pseudo-cases; a lone case moves its bin little from the pool
    A = C.RULE_PSEUDO_CASES
    m = T.RULE_RATE_MIN_CASES
    for n_top in (1, 3, 30):
        v, y = _cases([0.0, 0.0, 0.0, 0.0, 1.0], 1)
        v, y = v[:4] * (3 * m) + v[4:] * n_top, np.r_[np.zeros(12 * m, bool), np.ones(n_top, bool)]
        cal = T.rule_calibration(y, v)["sparse"]
        pooled = (n_top + 1) / (12 * m + n_top + 2)
        assert cal["pooled"] == pytest.approx(pooled, abs=1e-3)
        top = (n_top + A * pooled) / (n_top + A)
        assert cal["rate"][4] == pytest.approx(top, abs=1e-3) and cal["rate"][4] < 1.0
        assert max(cal["rate"]) <= top + 1e-3
        # the stated probability: the bin's rate, and never over the ceiling (a rule says "not detected")
        p = R.rule_probability("sparse", 0.1, {"sparse": cal}, p_model=0.95)
        assert p == pytest.approx(min(top, C.RULE_PROB_CEILING), abs=1e-3) and p < 0.5
    # too few cases of a rule: no calibration, its cap applies
    v, y = _cases([0.5] * 5, 1)
    assert len(v) < m and "sparse" not in T.rule_calibration(y, v)
    assert R.rule_probability("sparse", R.SPARSE_PROB_CAP, {}, p_model=0.9) == R.SPARSE_PROB_CAP


def test_bins_are_non_decreasing_and_keep_the_mean():
    # pool adjacent violators: non-decreasing, each weighted block mean kept (so the total is), within the range
    vals, w = [0.3, 0.1, 0.2, 0.5, 0.4], [2.0, 1.0, 3.0, 1.0, 4.0]
    out = C.pool_adjacent_violators(vals, w)
    assert all(b >= a - 1e-12 for a, b in zip(out, out[1:]))
    assert np.dot(out, w) == pytest.approx(np.dot(vals, w))
    assert min(vals) <= min(out) and max(out) <= max(vals)
    assert out[:3] == pytest.approx([1.3 / 6] * 3) and out[3:] == pytest.approx([2.1 / 5] * 2)  # by hand
    # a rule whose cases are rattle less often as the model rates them higher gets one pooled rate, not an inversion
    v, y = _cases([0.4, 0.3, 0.2, 0.1, 0.05], 2000, seed=1)
    r = T.rule_calibration(y, v)["sparse"]["rate"]
    assert max(r) - min(r) < 1e-9


def test_sharpness_recovers_a_known_under_confidence():
    # labels drawn with probability q; the model states p = sigmoid(logit(q) / 2) (too timid by 2 on the logit):
    # the fitted factor is 2, and sharpening keeps the decision at 1/2
    rng = np.random.default_rng(3)
    z = rng.normal(0.0, 2.0, 40000)
    q = 1 / (1 + np.exp(-z))
    y = rng.random(z.size) < q
    p = 1 / (1 + np.exp(-z / 2))
    b = T.fit_sharpness(p, y)
    assert b == pytest.approx(2.0, rel=0.05)
    assert T.fit_sharpness(q, y) == pytest.approx(1.0, rel=0.05)  # calibrated already: left as it is
    for pp in (0.02, 0.3, 0.5, 0.7, 0.98):
        s = C.sharpen(pp, b)
        assert (s >= 0.5) == (pp >= 0.5) and (s - 0.5) * (pp - 0.5) >= 0 and abs(s - 0.5) >= abs(pp - 0.5) - 1e-12
    assert C.sharpen(0.0, b) == 0.0 and C.sharpen(1.0, b) == 1.0
    # in the calibration table: only for the model's reasons, only with enough cases
    v = [SimpleNamespace(reason="model", probability=float(pp), model_probability=float(pp)) for pp in p[:500]]
    tab = T.calibration_table(y[:500], v)
    assert tab["model"]["n"] == 500 and tab["model"]["sharpness"] > 1.3 and "speed_free" not in tab
    assert R.rule_probability("model", 0.8, tab) == pytest.approx(C.sharpen(0.8, tab["model"]["sharpness"]))
    assert R.rule_probability("not_locked", 0.3, tab, p_model=0.9) == 0.3  # a contradiction keeps its cap


def test_shipped_calibration_is_what_its_own_counts_give():
    # the shipped table (written by training) re-derived from its counts: shrunk, pooled, non-decreasing; every rule
    # it calibrates states less than 1/2 at every model probability; the model's factor keeps the decision
    from rattlediag.analysis import _rattle_model

    cal = getattr(_rattle_model, "CALIBRATION", None)
    if cal is None:
        pytest.skip("no CALIBRATION shipped")
    for reason, e in cal.items():
        if reason in R.MODEL_REASONS:
            lo, hi = C.SHARPNESS_RANGE
            assert lo <= e["sharpness"] <= hi
            continue
        assert reason in R.CALIBRATED_RULES
        n, k = e["n"], e["k"]
        assert e["pooled"] == pytest.approx((sum(k) + 1) / (sum(n) + 2), abs=1e-3)
        assert e["rate"] == pytest.approx(C.shrunk_bin_rates(k, n, e["pooled"], e["pseudo"]), abs=2e-3)
        stated = [R.rule_probability(reason, 0.0, cal, p_model=p) for p in np.linspace(0, 1, 41)]
        assert all(0.0 < s < 0.5 for s in stated)
        assert all(b >= a for a, b in zip(stated, stated[1:]))


def test_classify_states_the_calibrated_rule_rate_and_keeps_its_decision():
    # a sparse record (few impacts per second) with a confident model: the verdict is "not detected", states the
    # sparse rule's rate in the model's bin (below 1/2), and its model probability is reported as it was
    from dataclasses import replace

    from rattlediag.analysis.rattle import RattleFeatures

    feat = RattleFeatures(
        min_subband_excess_dB=15.0, firing_occupancy=0.05, log_min_subband_kurtosis=1.5, min_subband_fraction_dB=-3.0,
        log_band_kurtosis=3.0, band_to_low_dB=0.0, upper_band_fraction_dB=-3.0, envelope_modulation=0.3,
        impacts_per_firing=0.05, phase_locking=0.9, peak_prominence_dB=25.0, impacts_per_s=1.0, impacts_per_cycle=0.1,
        n_impacts=10, phase_locking_p=1e-6, phase_locking_2=0.1, phase_hist_deg=(0.0,), phase_hist=(10,),
        sides="single_sided", phase_locking_max=0.9, resonances=5.0, timing_scatter=0.03, timing_triples=5)
    v, y = _cases([0.05, 0.1, 0.2, 0.3, 0.4], 400, seed=4)
    cal = T.rule_calibration(y, v)
    out = R.classify(feat, rule_rates=cal)
    assert out.reason == "sparse" and not out.detected
    assert out.probability == pytest.approx(min(C.rule_rate(cal["sparse"], out.model_probability), C.RULE_PROB_CEILING))
    assert out.confidence == pytest.approx(1 - out.probability)
    # the same record with the pooled constant rate of older model files
    old = R.classify(replace(feat), rule_rates={"sparse": 0.205})
    assert old.probability == pytest.approx(0.205) and old.detected == out.detected


def test_no_impacts_says_its_probability_is_not_evidence():
    # fewer than 3 impacts: the verdict's number is the training's rate of such records that were rattle; the note
    # says so ("unknown"), on the speed and on the speed-free path, and states the number the verdict states
    from dataclasses import replace

    from rattlediag.analysis.rattle import RattleFeatures, SpeedFreeEvidence

    feat = RattleFeatures(
        min_subband_excess_dB=0.0, firing_occupancy=0.0, log_min_subband_kurtosis=1.1, min_subband_fraction_dB=-5.0,
        log_band_kurtosis=1.1, band_to_low_dB=0.0, upper_band_fraction_dB=-5.0, envelope_modulation=0.01,
        impacts_per_firing=0.0, phase_locking=0.0, peak_prominence_dB=0.0, impacts_per_s=0.0, impacts_per_cycle=0.0,
        n_impacts=1, phase_locking_p=1.0, phase_locking_2=0.0, phase_hist_deg=(0.0,), phase_hist=(1,), sides="none")
    rates = {"no_impacts": 0.134}
    v = R.classify(feat, rule_rates=rates)
    assert v.reason == "no_impacts" and not v.detected and v.probability == pytest.approx(0.134)
    (note,) = [n for n in v.notes if "unknown" in n]
    assert "1 impacts found" in note and "0.13" in note
    ev = SpeedFreeEvidence(rate_Hz=0.0, periodicity=0.0, p_value=1.0, periodic=False, firing_rpm=0.0,
                           plausible_engine=False)
    vs = R.classify_speed_free(replace(feat, n_impacts=0), ev, rule_rates=rates)
    assert vs.reason == "no_impacts" and any("unknown" in n and "0 impacts found" in n for n in vs.notes)
    # with impacts enough to judge, no such note
    assert not any("unknown: " in n for n in R.classify(replace(feat, n_impacts=50, impacts_per_s=0.5),
                                                          rule_rates=rates).notes)
