"""The impact detector against known impact trains over known noise: where its threshold lies, its false alarms, and
how a dense fast train lifts the floor it measures against (docs/physics.md#detection-limits).

The truth is computed here, independently of the pipeline: each train's lone impact envelope and the noise's own
envelope (the impact band squared, 400 Hz low-pass, root, as docs/physics.md describes it), over white noise, which
the prewhitening leaves as it is (tests/test_prewhiten.py)."""

import math

import numpy as np
import pytest
from scipy.signal import butter, sosfilt

from rattlediag.analysis import rattle
from rattlediag.analysis.pipeline import SpeedSource, analyze_array

FS = 16000.0
MODES_HZ = (1400.0, 2900.0, 5300.0)  # one housing mode in each octave sub-band of the impact band
ZETA = 0.02


def _envelope(x: np.ndarray) -> np.ndarray:
    b = sosfilt(butter(4, [1000.0, 7900.0], btype="band", fs=FS, output="sos"), x)
    return np.sqrt(np.maximum(sosfilt(butter(2, 400.0, fs=FS, output="sos"), b * b), 0.0))


def _train(seed: int, margin_db: float, rpm: float, dur: float = 8.0):
    """Equal impacts, one per firing period (3 % jitter), ringing three modes, over unit white noise, scaled so that a
    lone impact's envelope peak stands ``margin_db`` over the noise envelope's 10th percentile.  Returns
    (mix, noise, impact times [s])."""
    rng = np.random.default_rng(seed)
    n = int(FS * dur)
    t = np.arange(int(0.03 * FS)) / FS
    ir = sum(np.exp(-ZETA * 2 * math.pi * f * t) * np.sin(2 * math.pi * f * t) for f in MODES_HZ)
    f_fire = rpm / 60.0 * 2.0
    k = int(dur * f_fire)
    times = (np.arange(k) + 0.2 + rng.normal(0.0, 0.03, k)) / f_fire
    times = times[(times > 0.1) & (times < dur - 0.05)]
    imp = np.zeros(n)
    for ti in times:
        i = int(ti * FS)
        imp[i:i + ir.size] += ir[: n - i]
    noise = rng.standard_normal(n)
    lone = _envelope(np.concatenate([ir, np.zeros(int(0.05 * FS))])).max()
    floor = np.percentile(_envelope(noise)[int(0.1 * FS):], 10)
    return noise + imp * floor / lone * 10 ** (margin_db / 20), noise, times


@pytest.fixture
def found(monkeypatch):
    """The impact band's impacts of an analysis with the speed given [s] (the verdict's, with the crank angle)."""
    kept = {}
    impacts = rattle.impacts

    def spy(inp, f, theta_env=None, **kw):
        out = impacts(inp, f, theta_env, **kw)
        if theta_env is not None and not kw.get("lower_band"):
            kept["t"] = np.sort(out / inp.fs_env)
        return out

    monkeypatch.setattr(rattle, "impacts", spy)

    def run(x, rpm):
        analyze_array(x, FS, speed=SpeedSource(rpm=rpm))
        return kept["t"]

    return run


def _recall(t_found: np.ndarray, t_true: np.ndarray) -> float:
    """Fraction of the true impacts with a detection 1 ms before to 4 ms after them (the envelope peaks after)."""
    if t_found.size == 0:
        return 0.0
    j = np.searchsorted(t_found, t_true - 1e-3)
    return float(np.mean((j < t_found.size) & (t_found[np.minimum(j, t_found.size - 1)] <= t_true + 4e-3)))


def test_impacts_are_found_above_the_threshold_and_not_below_it(found):
    # At 800 rpm the ring-downs (tau = 1/(zeta w) = 5.7 ms at the lowest mode) die out within the 37.5 ms firing
    # period: the floor is the noise's.  An impact whose envelope peak stands IMPACT_MIN_RISE_DB over it passes the
    # height test when the noise adds to it (about half the time, less after the onset test); 4 dB over, always;
    # 3 dB under, never (the noise envelope rarely adds 3 dB at a given instant).  The detection probability rises
    # with the margin.
    th = rattle.IMPACT_MIN_RISE_DB
    r = {m: np.mean([_recall(found(x, 800.0), t) for x, _, t in (_train(s, th + m, 800.0) for s in (0, 1))])
         for m in (-3.0, 0.0, 2.0, 4.0)}
    assert r[-3.0] <= 0.05
    assert 0.05 < r[0.0] < 0.75
    assert r[-3.0] <= r[0.0] <= r[2.0] <= r[4.0]
    assert r[4.0] >= 0.95


@pytest.mark.parametrize("rpm", [800.0, 3000.0])
def test_noise_alone_gives_too_few_false_impacts_to_move_the_sparse_rule(found, rpm):
    # False impacts at random times occupy 1 - exp(-rate / f_fire) of the firing periods by chance; the detector's
    # false alarms on noise must stay far below the occupancy that makes impacts rattle evidence (SPARSE_OCCUPANCY)
    _, noise, _ = _train(3, 0.0, rpm, dur=20.0)
    rate = found(noise, rpm).size / 20.0
    chance = 1.0 - math.exp(-rate / (rpm / 60.0 * 2.0))
    assert chance < rattle.SPARSE_OCCUPANCY / 10


def test_a_dense_fast_train_lifts_the_floor_by_its_own_ring_down_tails():
    # At 3000 rpm (10 ms firing period) the lowest mode's ring-down (5.7 ms) has not died out when the next impact
    # comes: the envelope's 10th percentile, the detector's floor, is the noise's plus the train's own tail (powers
    # add), and it rises with the train's level.  At 800 rpm the tails are gone within the period.
    sl = slice(int(0.1 * FS), None)
    for rpm, lifts in ((800.0, (0.0, 1.5)), (3000.0, None)):
        for margin in (4.0, 16.0):
            x, noise, _ = _train(0, rattle.IMPACT_MIN_RISE_DB + margin, rpm)
            em, en, et = (np.percentile(_envelope(y)[sl], 10) for y in (x, noise, x - noise))
            lift = 20 * math.log10(em / en)
            predicted = 10 * math.log10(1.0 + (et / en) ** 2)
            if lifts is not None:
                assert lifts[0] <= lift <= lifts[1]
            else:
                assert lift == pytest.approx(predicted, abs=1.0)
                assert lift >= 3.0

