"""Tacholess speed on the real recordings in ../shared/data/real (skipped when absent; never copied here)."""

from __future__ import annotations

import numpy as np
import pytest

from rattlediag.analysis._blocks import Decimator, decimation_factor
from rattlediag.analysis.io import read_signal
from rattlediag.analysis.rpm import estimate_rpm, rpm_from_channel

pytestmark = pytest.mark.real_data

ANSYS_SCALE = 4821.4287  # PROVENANCE.md: ch1 (normalised to +-1) times 4821.4287 is rpm


def _est(x, fs, **kw):
    q = decimation_factor(fs)
    return estimate_rpm(Decimator(fs, q)(x), fs / q, **kw)


def test_runup_tacholess_error_against_the_rpm_channel(real_data):
    f = real_data / "ansys_runup" / "accel_with_rpm.wav"
    x, fs = read_signal(f, channel=0)
    r, _ = read_signal(f, channel=1)
    q = decimation_factor(fs)
    ref = rpm_from_channel(Decimator(fs, q)(r), fs / q, ANSYS_SCALE)
    tr = _est(x, fs)
    err = np.abs(tr.rpm / ref.at(tr.times_s) - 1)
    assert tr.rpm.min() < 1100 and tr.rpm.max() > 4600  # follows 974 -> 4821 rpm
    assert np.median(err) < 0.003  # the 0.3 %
    assert tr.reliable


@pytest.mark.parametrize("name", ["audio_train_1_rec.wav", "audio_test_1_rec.wav"])
def test_antberg_idle_clips(real_data, name):
    # PROVENANCE: lines at 26/54/80 Hz, idle about 800 rpm (expected.json: 740-860)
    x, fs = read_signal(real_data / "antberg_engine" / name)
    tr = _est(x, fs)
    assert 740 <= np.median(tr.rpm) <= 860


def test_rigsofrods_diesel_idle(real_data):
    x, fs = read_signal(real_data / "rigsofrods_diesel" / "default_diesel_idle.wav")
    assert 600 <= np.median(_est(x, fs).rpm) <= 1200  # expected.json


RIGS = [("cwru_npz/1797_Normal.npz", "DE", 48000), ("cwru_npz/1797_IR_7_DE12.npz", "DE", 12000),
        ("cwru_npz/1797_OR@6_7_DE12.npz", "DE", 12000), ("cwru_npz/1797_B_7_DE12.npz", "DE", 12000),
        ("spectraquest_gfd/h30hz90.csv", "a1", 16000), ("spectraquest_gfd/b30hz90.csv", "a1", 16000),
        ("spectraquest_gfd/h30hz0.csv", "a1", 16000), ("spectraquest_gfd/b30hz00.csv", "a1", 16000)]


@pytest.mark.xfail(strict=True, reason=(
    "known limit: a motor rig's shaft comb (CWRU: every multiple of 29.95 Hz) is the spectrum of a four-cylinder "
    "at 3592 rpm with strong half orders, the SpectraQuest 37 Hz comb with its 37 Hz envelope that of a "
    "firing-only four-cylinder at 1111 rpm; no order-structure or envelope cue separates them from the real "
    "engines here (the ansys run-up's in-car envelope is as weakly modulated as CWRU's), nor do the mains lines or "
    "the speed steadiness (rigs <= 7e-5 relative wander in 2 s, antberg idle 1.1e-4 and 1.9e-4; the project's "
    "own engines wander since session 7, engine_signal 5e-5..2.5e-4 per 2 s window: a margin too thin), nor the firing modulation of the line-removed envelope (rigs up to "
    "12.3 dB, the run-up 4.8-5.3 dB): benchmarks/rig_cues.py, docs/physics.md#real-recordings"))
@pytest.mark.parametrize("path,channel,fs", RIGS)
def test_rigs_without_an_engine_are_not_reliable(real_data, path, channel, fs):
    # no engine at all: no speed estimate can be right, so none may be reliable
    x, fs = read_signal(real_data / path, channel=channel, sample_rate=fs)
    assert _est(x, fs).reliable is False


@pytest.fixture(scope="module")
def calib(load_script):
    return load_script("benchmarks/calibrate_rpm.py")


@pytest.mark.parametrize("name", ["audio_train_127_rec.wav", "audio_test_42_rec.wav", "audio_test_49_rec.wav",
                                  "audio_train_78_rec.wav"])
def test_antberg_ramps_read_their_order_lines(real_data, calib, name):
    # the higher-speed clips ramp at 20-40 %/s (1500-3800 rpm); truth read from their order lines (the
    # strongest comb's fundamental, 50-125 Hz, is firing order 2: no line at half of it).  Each frame is
    # neither half nor double the speed, and the median is within 5 %
    x, fs = read_signal(real_data / "antberg_engine" / name)
    t, r = calib.order_line_speed(x, fs)
    tr = _est(x, fs)
    ratio = tr.rpm / np.interp(tr.times_s, t, r)
    assert np.median(ratio) == pytest.approx(1.0, abs=0.05)
    assert np.all((ratio > 0.7) & (ratio < 1.4)), ratio


@pytest.mark.parametrize("high_pass_Hz", [0.0, 100.0, 200.0, 300.0])
@pytest.mark.parametrize("name", ["audio_train_1_rec.wav", "audio_test_1_rec.wav"])
def test_idle_clip_through_a_phone_band_reads_the_idle(real_data, name, high_pass_Hz, rng):
    # a phone-class recording of the same idle: 16 kHz, a high-pass (small microphones lose the low
    # orders: at 300 Hz the 27 Hz firing line is 40 dB down), noise.  The order lines above the cut and
    # the combustion envelope still say 800 rpm; half or double the idle must not be read
    from scipy.signal import butter, resample_poly, sosfilt

    x, fs = read_signal(real_data / "antberg_engine" / name)
    y = resample_poly(x, 1, 3)
    if high_pass_Hz:
        y = sosfilt(butter(2, high_pass_Hz, btype="high", fs=16000.0, output="sos"), y)
    y = y + 0.05 * np.std(y) * rng.standard_normal(y.size)
    tr = _est(y, 16000.0)
    assert 740 <= np.median(tr.rpm) <= 860
    assert tr.reliable


@pytest.fixture(scope="module")
def domain(load_script):
    return load_script("benchmarks/rpm_domain.py")


@pytest.mark.parametrize("transform", ["rs8k", "rs16k", "hp200", "agc", "snr20"])
def test_fast_ramp_through_a_phone_domain_reads_its_order_lines(real_data, calib, domain, transform):
    # antberg audio_test_49 ramps at 30-45 %/s and curves (about 2950 -> 3750 -> 3250 rpm in 2 s).  Through
    # a phone's domain (8 or 16 kHz, a 200 Hz high-pass, an automatic gain's +-6 dB, 20 dB SNR) the speed
    # still follows its order lines (read at 48 kHz): the track's continuity is centred on the measured line
    # drift.  Centred on a constant speed a flat path through the smeared 1 s frames won (779 rpm, 0.24x,
    # "reliable") or a path falling while the lines rise (3690 rpm at the start)
    x, fs = read_signal(real_data / "antberg_engine" / "audio_test_49_rec.wav")
    t, r = calib.order_line_speed(x, fs)
    y, f2 = domain.transform(x, fs, transform, seed=1)
    tr = _est(y, f2)
    err = np.abs(tr.rpm / np.interp(tr.times_s, t, r) - 1)
    assert np.median(err) <= 0.05, (np.median(tr.rpm), err)
    assert np.all(err < 0.3)
