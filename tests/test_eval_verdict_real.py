"""The generators of benchmarks/eval_verdict_real.py are what they claim (not the verdict's score).

Band SNR against an independent band-power estimate (scipy's periodogram), impacts at the requested crank phases
(read back from a rendered train through a unit impulse response, against the crank angle of the speed in closed
form), bounce clusters shrinking by the restitution, one tick per firing or per cycle, sparse impulse rates, the
speed estimators on signals of known speed, the 16-bit file holding the mix, and the --quick run end to end.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.signal import periodogram


def slow(f):
    """Uses the real recordings; each case is 10-20 s of audio at 44-48 kHz (0.6 s or more per test under load)."""
    return pytest.mark.real_data(pytest.mark.slow(f))



@pytest.fixture(scope="module")
def ev(load_script):
    return load_script("benchmarks/eval_verdict_real.py")


@pytest.fixture(scope="module")
def backgrounds(ev):
    if not ev.REAL.is_dir():
        pytest.skip("../shared/data/real is absent")
    return ev.load_backgrounds(ev.REAL)


def _bg(backgrounds, name):
    return [b for b in backgrounds if b["name"] == name]


def _band_db(a, b, fs, band=(1000.0, 7000.0)):
    f, pa = periodogram(a, fs, window="boxcar", detrend=False)
    _, pb = periodogram(b, fs, window="boxcar", detrend=False)
    s = (f >= band[0]) & (f <= band[1])
    return 10 * np.log10(pa[s].sum() / pb[s].sum())


def _circ_diff(a, b):
    """Signed difference of phase fractions, wrapped to [-0.5, 0.5)."""
    return (np.asarray(a) - b + 0.5) % 1.0 - 0.5


@slow
@pytest.mark.parametrize("family", ["single", "double", "chatter", "tick_firing", "tick_cycle"])
def test_band_snr_is_the_requested_one(ev, backgrounds, family):
    for seed in (11, 12, 13):
        c = ev.make_case(family, seed, backgrounds, domain=False)
        fs = c["fs"]
        got = _band_db(c["added"], c["background"], fs)
        assert abs(got - c["params"]["band_snr_dB"]) < 0.5, (family, seed, got, c["params"])


@slow
def test_sparse_impulses_are_as_loud_each_as_a_train_at_one_per_firing(ev, backgrounds):
    """The sparse family's SNR is that of the same impulses at one per firing: measured SNR of the sparse train
    = requested + 10 log10(k / firings) within 1.5 dB (the lognormal impulses of k draws scatter)."""
    for seed in (21, 22, 23, 24):
        c = ev.make_case("sparse", seed, _bg(backgrounds, "antberg_train_1"), domain=False)
        k = c["times"].size
        n_fire = c["starts"].size
        got = _band_db(c["added"], c["background"], c["fs"])
        want = c["params"]["band_snr_dB"] + 10 * np.log10(k / n_fire)
        amp = 10 * np.log10(np.mean(c["amps"] ** 2) / np.exp(2 * 0.4 ** 2))
        assert abs(got - want - amp) < 1.0, (seed, got, want, amp)
        rate = c["params"]["rate_per_s"]
        dur = c["params"]["duration_s"]
        assert 0.1 <= rate <= 1.0
        assert abs(k - rate * dur) <= 4 * np.sqrt(rate * dur) + 1


@slow
def test_the_file_holds_the_mix(ev, backgrounds, tmp_path):
    c = ev.make_case("double", 31, backgrounds, domain=False)
    ev.write_wav(tmp_path / "x.wav", c["x"], c["fs"])
    import soundfile as sf

    y, fs = sf.read(str(tmp_path / "x.wav"))
    assert sf.info(str(tmp_path / "x.wav")).subtype == "PCM_16" and fs == c["fs"]
    want = (c["background"] + c["added"]) * c["params"]["gain"]
    assert np.max(np.abs(y - want)) < 1.0 / 32768 + 1e-12


def test_crank_angle_of_a_linear_ramp_is_the_closed_form(ev):
    fs = 1000.0
    n = 2001
    ph = ev.crank_phase(np.array([0.0, 2.0]), np.array([600.0, 1200.0]), n, fs)
    t = np.arange(n) / fs
    exact = 360.0 / 60.0 * (600.0 * t + 150.0 * t ** 2)  # rpm(t) = 600 + 300 t
    assert np.max(np.abs(ph - exact)) < 1e-6


def _render_delta(ev, c):
    """The case's impacts through a unit impulse response: sample indices and impulses, read back."""
    y = ev.render(c["times"], c["amps"], c["flanks"], (np.array([1.0]), np.array([-1.0])), c["background"].size,
                  c["fs"])
    i = np.flatnonzero(y)
    return i, y[i]


@slow
@pytest.mark.parametrize("family", ["single", "double"])
def test_impacts_sit_at_the_requested_crank_phases(ev, backgrounds, family):
    """On a constant-speed idle the crank phase of an impact is t * firing rate (mod 1): every impact read back
    from the rendered train is within 5 jitters of its requested phase, and the occupied share of the firing
    periods is the requested occupancy (binomial, 4 sd)."""
    bg = _bg(backgrounds, "antberg_train_1")
    for seed in (41, 42, 43):
        c = ev.make_case(family, seed, bg, domain=False)
        p = c["params"]
        f_fire = float(np.median(bg[0]["rpm"])) / 60.0 * 2.0
        i, a = _render_delta(ev, c)
        frac = (i / c["fs"] * f_fire) % 1.0
        want = np.where(a > 0, p["phase"], p["phase2"]) if family == "double" else p["phase"]
        d = _circ_diff(frac, want)
        assert np.max(np.abs(d)) < 5 * p["jitter"] + 1.0 / (c["fs"] / f_fire), (seed, np.max(np.abs(d)), p)
        if family == "double":
            assert 0.4 <= (p["phase2"] - p["phase"]) % 1.0 <= 0.6
            assert np.sum(a < 0) == np.sum(a > 0)  # two flanks per occupied period
        occupied = c["times"].size // (2 if family == "double" else 1)
        m = c["starts"].size
        sd = np.sqrt(m * p["occupancy"] * (1 - p["occupancy"]))
        assert abs(occupied - m * p["occupancy"]) < 4 * sd + 2, (occupied, m, p["occupancy"])


@slow
def test_impacts_follow_a_ramp(ev, backgrounds):
    """On the ansys run-up the impacts follow the file's own rpm channel: its crank angle, integrated here from the
    channel over the excerpt, puts every impact of a single pattern within 5 jitters of the requested phase."""
    import soundfile as sf

    bg = _bg(backgrounds, "ansys_runup")
    raw, fs = sf.read(str(ev.REAL / "ansys_runup" / "accel_with_rpm.wav"), always_2d=True)
    for seed in (51, 52):
        c = ev.make_case("single", seed, bg, domain=False)
        p = c["params"]
        i0 = int(round(p["start_s"] * fs))
        rpm = raw[i0:i0 + c["background"].size, 1] * 4821.4287
        theta = np.concatenate([[0.0], np.cumsum(rpm[:-1]) * 6.0 / fs])  # rpm * 360/60 deg/s, left sum
        i = np.round(c["times"] * fs).astype(int)
        frac = (theta[i] / 180.0) % 1.0
        assert np.max(np.abs(_circ_diff(frac, p["phase"]))) < 5 * p["jitter"] + 0.01, (seed, p)
        turns = theta[-1] / 180.0
        assert abs(c["times"].size - p["occupancy"] * turns) < 4 * np.sqrt(turns * 0.25) + 2


@slow
def test_chatter_bounces_shrink_by_the_restitution(ev, backgrounds):
    """Within a cluster (same flank, intervals <= the first bounce interval) the first interval is gap_s and each
    next interval and impulse is the restitution times the last (a bounce under a steady relative acceleration)."""
    bg = _bg(backgrounds, "antberg_test_1")
    checked = 0
    for seed in (61, 62, 63):
        c = ev.make_case("chatter", seed, bg, domain=False)
        e, gap = c["params"]["restitution"], c["params"]["gap_s"]
        assert 0.3 <= e <= 0.7 and 0.002 <= gap <= 0.006
        for side in (0, 1):
            ts, amps = c["times"][c["flanks"] == side], c["amps"][c["flanks"] == side]
            cuts = np.flatnonzero(np.diff(ts) > gap * 1.0001) + 1
            for ct, ca in zip(np.split(ts, cuts), np.split(amps, cuts)):
                if ct.size < 2:
                    continue
                assert np.diff(ct) == pytest.approx(gap * e ** np.arange(ct.size - 1), rel=1e-6)
                assert ca[1:] / ca[:-1] == pytest.approx(np.full(ct.size - 1, e), rel=1e-9)
                assert 2 <= ct.size <= 5
                checked += 1
    assert checked > 100


@slow
@pytest.mark.parametrize("family,per", [("tick_firing", 1), ("tick_cycle", 4)])
def test_ticks_one_narrow_resonance_once_per_firing_or_cycle(ev, backgrounds, family, per):
    bg = _bg(backgrounds, "rigsofrods_idle")
    c = ev.make_case(family, 71, bg, domain=False)
    m = c["starts"].size
    assert abs(c["times"].size - m / per) <= 1
    assert np.std(np.log(c["amps"])) < 0.08
    period = 1.0 / (float(np.median(bg[0]["rpm"])) / 60.0 * 2.0) * per
    assert np.std(np.diff(c["times"])) / period < 0.01
    # one resonance (damping <= 1 %): over 80 % of the added energy within +-5 % of it (a Lorentzian of half
    # width 1 % holds 2/pi atan(5) = 87 % there)
    f, P = periodogram(c["added"], c["fs"])
    f0 = c["params"]["modes_Hz"][0]
    near = (f > 0.95 * f0) & (f < 1.05 * f0)
    assert P[near].sum() / P.sum() > 0.8


def test_the_speed_estimators_on_signals_of_known_speed(ev):
    fs = 16000.0
    t = np.arange(int(4 * fs)) / fs
    rng = np.random.default_rng(5)
    # constant 873 rpm: firing 29.1 Hz, harmonics 1..6 with random weights and phases, noise
    f1 = 873.0 / 60 * 2
    x = sum(rng.uniform(0.3, 1) * np.sin(2 * np.pi * h * f1 * t + rng.uniform(0, 6)) for h in range(1, 7))
    x = x + 0.3 * rng.standard_normal(t.size)
    assert ev.constant_speed(x, fs, (700, 1100)) == pytest.approx(873.0, rel=0.002)
    # linear ramp 1500 -> 2500 rpm over 4 s
    rpm = 1500 + 250 * t
    phase = 2 * np.pi * np.cumsum(rpm / 60 * 2) / fs
    y = sum(np.sin(h * phase) / h for h in range(1, 5)) + 0.3 * rng.standard_normal(t.size)
    tt, rr = ev.track_firing(y, fs, (1200, 3000))
    inner = (tt > 0.3) & (tt < 3.7)
    assert np.max(np.abs(rr[inner] / (1500 + 250 * tt[inner]) - 1)) < 0.02


@slow
def test_quick_run_end_to_end(ev, backgrounds, tmp_path, capsys):
    out = tmp_path / "r.json"
    assert ev.main(["--quick", "--jobs", "1", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    fams = doc["summary"]["families"]
    assert set(fams) == set(ev.FAMILIES)
    assert all(fams[f]["n"] + fams[f]["errors"] == 3 for f in ev.FAMILIES)
    assert sum(b["n"] for b in doc["summary"]["reliability"]) == sum(fams[f]["n"] for f in ev.FAMILIES)
    assert "family" in capsys.readouterr().out


def test_skips_cleanly_without_shared(ev, monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(ev, "REAL", tmp_path / "absent")
    monkeypatch.setattr(ev, "REPO", tmp_path)
    assert ev.main(["--quick"]) == 0
    assert "skipped" in capsys.readouterr().out


def test_impact_losses_refuses_the_judges_seeds_and_measures_impulsiveness(load_script, capsys):
    # the loss analysis must never run on the independent judge's seeds; the impulsiveness measure puts a train of
    # bursts standing 20 dB out of its floor far above Gaussian noise (whose smoothed envelope spreads a few dB)
    losses = load_script("benchmarks/impact_losses.py")
    assert losses.main(["--seed", "910000", "--n", "1"]) == 2
    assert "judge" in capsys.readouterr().err
    imp = load_script("benchmarks/engine_impulsiveness.py")
    rng = np.random.default_rng(0)
    fs = 16000.0
    noise = rng.normal(size=int(4 * fs))
    t = np.arange(noise.size) / fs
    bursts = noise * (1.0 + 10.0 * (np.mod(t, 1 / 26.7) < 2e-3))
    s_noise, s_bursts = imp.spread_dB(noise, fs), imp.spread_dB(bursts, fs)
    assert s_noise[2] < 8.0 and s_bursts[2] > s_noise[2] + 10.0
