"""Analysis on real recordings in ../shared/data/real (skipped when absent; never copied here)."""

from __future__ import annotations

import numpy as np
import pytest

from rattlediag.analysis._blocks import Decimator
from rattlediag.analysis.io import read_signal
from rattlediag.analysis.rpm import estimate_rpm, rpm_from_channel

pytestmark = pytest.mark.real_data

ANSYS_SCALE = 4821.43  # PROVENANCE.md: ch1 (normalised to +-1) times 4821.43 is rpm


@pytest.fixture
def ansys(real_data):
    return real_data / "ansys_runup" / "accel_with_rpm.wav"


def test_ansys_tacholess_rpm_median_error_under_2_percent(ansys):
    x, fs = read_signal(ansys, channel=0)
    r, _ = read_signal(ansys, channel=1)
    q = 11
    xl, rl = Decimator(fs, q)(x), Decimator(fs, q)(r)
    ref = rpm_from_channel(rl, fs / q, ANSYS_SCALE)
    tr = estimate_rpm(xl, fs / q, cylinders=4, strokes=4)
    err = np.abs(tr.rpm / ref.at(tr.times_s) - 1)
    assert tr.times_s[-1] - tr.times_s[0] > 0.9 * 20.6  # the whole run-up (974 -> 4821 rpm)
    assert np.median(err) < 0.02  # the 2 %


def test_ansys_cli_orders_2_and_4_dominate(cli, ansys):
    r = cli("analyze", ansys, "--json")
    assert r.exit_code == 0, r.stderr
    doc = r.json()
    assert doc["rpm"]["source"] == "estimated"
    assert doc["rpm"]["min"] == pytest.approx(974, rel=0.05) and doc["rpm"]["max"] == pytest.approx(4821, rel=0.05)
    top2 = sorted(o["order"] for o in doc["orders"][:2])
    assert top2 == [2.0, 4.0]


def test_ansys_cli_with_rpm_channel(cli, ansys):
    r = cli("analyze", ansys, "--rpm-channel", "1", "--rpm-scale", str(ANSYS_SCALE), "--json")
    assert r.exit_code == 0, r.stderr
    doc = r.json()
    assert doc["rpm"]["source"] == "channel"
    assert doc["rpm"]["max"] == pytest.approx(4821, rel=0.01)
    assert sorted(o["order"] for o in doc["orders"][:2]) == [2.0, 4.0]


def test_ansys_audio_as_rpm_channel_is_refused(cli, ansys):
    r = cli("analyze", ansys, "--rpm-channel", "0", "--rpm-scale", str(ANSYS_SCALE))
    assert r.exit_code == 2 and "--rpm-channel 0 is not an rpm" in r.stderr


@pytest.mark.parametrize("name", ["audio_train_1_rec.wav", "audio_test_1_rec.wav"])
def test_antberg_idle_clips_near_800_rpm(cli, real_data, name):
    # PROVENANCE: lines at 26/54/80 Hz, f0 = 2 rpm/60 -> about 800 rpm (an estimate, not a label)
    r = cli("analyze", real_data / "antberg_engine" / name, "--json")
    assert r.exit_code == 0, r.stderr
    assert r.json()["rpm"]["median"] == pytest.approx(800, rel=0.05)


@pytest.mark.parametrize("name,fs", [("1797_Normal.npz", 48000), ("1797_IR_7_DE12.npz", 12000),
                                     ("1797_OR@6_7_DE12.npz", 12000), ("1797_B_7_DE12.npz", 12000)])
def test_cwru_npz_load_and_analyse(cli, real_data, name, fs):
    r = cli("analyze", real_data / "cwru_npz" / name, "--sample-rate", fs, "--channel", "DE", "--rpm", "1797",
            "--json")
    assert r.exit_code == 0, r.stderr
    doc = r.json()
    assert doc["sample_rate_Hz"] == fs and doc["rpm"]["source"] == "given"
    assert np.isfinite(doc["impulsiveness"]["kurtosis"])


@pytest.mark.parametrize("name", ["h30hz0.csv", "b30hz90.csv"])
def test_spectraquest_csv_load_and_analyse(cli, real_data, name):
    # sample rate not stated by the source; 5 kHz is assumed only to exercise the reader
    r = cli("analyze", real_data / "spectraquest_gfd" / name, "--sample-rate", "5000", "--channel", "a1", "--json")
    assert r.exit_code == 0, r.stderr
    assert r.json()["duration_s"] > 10


def test_ansys_runup_is_not_confident_rattle(cli, ansys):
    # An in-car full-throttle run-up (PROVENANCE): the drivetrain is under load, so no neutral gear
    # rattle is expected.  Its impulsive events are many (about 185) but sparse (about 8 % of the
    # firing periods) and not locked to the firing; before the firing-lock cap the classifier called
    # it rattle with confidence 1.00.  Since the impact band is prewhitened (session 7) those events are
    # no longer impacts: fewer than the count at which "not locked" is judged remain.  Bound: the rattle
    # probability stays at or below the cap for unlocked sparse impacts (0.3), so it is not reported as
    # rattle.
    from rattlediag.analysis.rattle import UNLOCKED_MIN_IMPACTS, UNLOCKED_PROB_CAP

    r = cli("analyze", ansys, "--json")
    assert r.exit_code == 0, r.stderr
    rat = r.json()["rattle"]
    assert not rat["detected"] and rat["probability"] <= UNLOCKED_PROB_CAP
    assert rat["features"]["n_impacts"] < UNLOCKED_MIN_IMPACTS and rat["features"]["firing_occupancy"] < 0.15


@pytest.mark.parametrize("name", ["audio_train_1_rec.wav", "audio_test_1_rec.wav"])
def test_antberg_idle_clips_are_not_rattle(cli, real_data, name):
    # microphone clips of a four-stroke car engine near 800 rpm (PROVENANCE estimate): engine orders and
    # combustion noise; no rattle is audible or labelled, so the classifier must not call them rattle
    r = cli("analyze", real_data / "antberg_engine" / name, "--json")
    assert r.exit_code == 0, r.stderr
    rat = r.json()["rattle"]
    assert not rat["detected"] and rat["probability"] < 0.5


@pytest.mark.parametrize("name", ["audio_train_1_rec.wav", "audio_test_1_rec.wav"])
def test_antberg_idle_clips_at_a_phones_8_khz_are_not_rattle(real_data, name):
    # the same idle clips as a phone records them (8 kHz, 16-bit): the impact band narrows to 1-3.6 kHz, where a few
    # impulses of some cylinders' combustion stand out (audio_test_1: 11 in 2 s, 10 of them in two cylinders' firing
    # periods); rattle, driven by every firing, falls in every cylinder's period, so they are no rattle
    import rattlediag
    from scipy.signal import resample_poly

    x, fs = read_signal(real_data / "antberg_engine" / name)
    y = resample_poly(x, 8000, int(fs))
    y = np.round(np.clip(y, -1.0, 1.0 - 2.0 ** -15) * 32768.0) / 32768.0
    a = rattlediag.analyze(y, 8000.0).analysis
    assert a.extra["speed_reliable"] and 740 <= np.median(a.track.rpm) <= 860
    assert not a.verdict.detected and a.verdict.probability < 0.5, a.verdict
    f = a.features
    if f.n_impacts >= 10 and f.firing_occupancy >= 0.1:  # found impulses enough to be judged on the firing
        assert a.verdict.reason == "tick" and f.cycle_slot_fraction >= 0.85, f
