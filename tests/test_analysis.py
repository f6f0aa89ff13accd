"""Analysis library: ingest, block statistics, spectra, speed, orders, Vold-Kalman (independent truths)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rattlediag.analysis import io as aio
from rattlediag.analysis._blocks import Decimator, Moments
from rattlediag.analysis.orders import order_spectrum, strongest_orders, vold_kalman
from rattlediag.analysis.pipeline import analyze_array
from rattlediag.analysis.rpm import (
    crank_angle, estimate_rpm, rpm_constant, rpm_from_channel, rpm_from_csv, rpm_from_tacho,
)
from rattlediag.analysis.spectra import spectrogram
from rattlediag.testing.synth import engine_signal
from rattlediag.errors import AudioFormatError, DataFileError, ParameterError
from rattlediag.units import P_REF


# --------------------------------------------------------------------------- ingest
def test_float_wav_round_trip_is_exact(tmp_path, rng):
    x = rng.normal(0, 0.3, (3, 4000))
    p = aio.write_wav(tmp_path / "a.wav", x, 16000)
    for ch in range(3):
        y, fs = aio.read_signal(p, channel=ch)
        assert fs == 16000
        np.testing.assert_allclose(y, x[ch].astype(np.float32), rtol=0, atol=0)  # float32 storage


def test_pcm16_round_trip_within_one_quantisation_step(tmp_path, rng):
    x = rng.uniform(-0.9, 0.9, 5000)
    p = aio.write_wav(tmp_path / "b.wav", x, 8000, subtype="PCM_16")
    y, _ = aio.read_signal(p, pa_per_unit=2.0)
    np.testing.assert_allclose(y / 2.0, x, atol=1.0 / 32768)  # one LSB of 16-bit PCM


def test_csv_header_time_column_gives_sample_rate(tmp_path):
    t = np.arange(200) / 500.0
    body = "\n".join(f"{a},{math.sin(a)},{2 * a}" for a in t)
    (tmp_path / "v.csv").write_text("t_s,acc,other\n" + body + "\n")
    src = aio.open_signal(tmp_path / "v.csv")
    assert src.fs == pytest.approx(500.0, rel=1e-9)
    assert src.channel_names == ("acc", "other")
    assert aio.channel_index(src, "other") == 1
    y, _ = aio.read_signal(tmp_path / "v.csv", channel="acc")
    np.testing.assert_allclose(y, np.sin(t), atol=1e-12)


def test_npz_keys_are_channels_in_file_order(tmp_path):
    np.savez(tmp_path / "d.npz", DE=np.ones((100, 1)), FE=2 * np.ones((100, 1)))
    src = aio.open_signal(tmp_path / "d.npz", sample_rate=1000)
    assert src.channel_names == ("DE", "FE")
    y, _ = aio.read_signal(tmp_path / "d.npz", channel=1, sample_rate=1000)
    assert np.all(y == 2.0)


@pytest.mark.parametrize("name,content,exc,match", [
    ("missing.wav", None, DataFileError, "does not exist"),
    ("empty.wav", b"", AudioFormatError, "empty"),
    ("text.wav", b"this is not audio at all\n" * 10, AudioFormatError, "not a readable audio"),
    ("header.wav", b"RIFF\x24\x00\x00\x00WAVEfmt ", AudioFormatError, "not a readable audio"),
], ids=["missing", "empty", "text", "truncated-header"])
def test_bad_files_raise_named_errors(tmp_path, name, content, exc, match):
    p = tmp_path / name
    if content is not None:
        p.write_bytes(content)
    with pytest.raises(exc, match=match):
        aio.open_signal(p)


def test_csv_needs_sample_rate(tmp_path):
    (tmp_path / "n.csv").write_text("a,b\n1,2\n3,4\n")
    with pytest.raises(ParameterError, match="sample_rate is required"):
        aio.open_signal(tmp_path / "n.csv")


def test_channel_out_of_range_names_the_count(tmp_path, rng):
    p = aio.write_wav(tmp_path / "c.wav", rng.normal(size=(2, 100)), 8000)
    src = aio.open_signal(p)
    with pytest.raises(ParameterError, match=r"channel=5: c.wav has 2 channel\(s\)"):
        aio.channel_index(src, 5)


# --------------------------------------------------------------------------- block statistics
def test_moments_gaussian_sine_and_block_invariance(rng):
    g = rng.standard_normal(400_000)
    m = Moments()
    for part in np.array_split(g, 7):
        m.update(part)
    assert m.kurtosis == pytest.approx(3.0, abs=0.05)  # Gaussian: 3 (sampling sd ~0.008)
    whole = Moments()
    whole.update(g)
    assert m.kurtosis == pytest.approx(whole.kurtosis, rel=1e-9)
    s = Moments()
    s.update(np.sin(2 * np.pi * np.arange(100_000) / 100.0))
    assert s.kurtosis == pytest.approx(1.5, abs=1e-6)  # sine: 3/2
    assert s.crest_factor == pytest.approx(math.sqrt(2), rel=1e-6)


def test_decimator_is_block_size_invariant_and_keeps_passband(rng):
    fs = 16000.0
    t = np.arange(32000) / fs
    x = np.sin(2 * np.pi * 100 * t) + 0.1 * rng.standard_normal(t.size)
    outs = []
    for bs in (32000, 1000, 777):
        d = Decimator(fs, 4)
        outs.append(np.concatenate([d(x[i : i + bs]) for i in range(0, x.size, bs)]))
    np.testing.assert_allclose(outs[1], outs[0], atol=1e-12)
    np.testing.assert_allclose(outs[2], outs[0], atol=1e-12)
    d = Decimator(fs, 4)
    y = d(np.sin(2 * np.pi * 100 * t))[2000:]
    assert np.sqrt(2 * np.mean(y * y)) == pytest.approx(1.0, abs=0.002)  # 100 Hz in the pass band


# --------------------------------------------------------------------------- spectra and levels
def test_spectrogram_sine_peak_and_parseval():
    fs, n = 8192.0, 4096
    f0 = 64 * fs / n  # bin-centred
    x = 0.5 * np.sin(2 * np.pi * f0 * np.arange(8 * n) / fs)
    sp = spectrogram(x, fs, n_fft=n, hop=n // 2)
    k = int(round(f0 / (fs / n)))
    np.testing.assert_allclose(sp.power[k], 0.5**2 / 2, rtol=1e-9)  # peak bin = mean square A^2/2
    w = np.hanning(n + 2)[1:-1]
    ms = sp.power.sum(axis=0) * np.sum(w) ** 2 / (n * np.sum(w * w)) / 2 * 2
    np.testing.assert_allclose(ms, 0.5**2 / 2, rtol=0.01)  # Parseval, mean square of the frame


def test_level_dba_matches_levels_module(rng):
    from rattlediag.levels import leq_db

    fs = 16000.0
    x = 0.2 * rng.standard_normal(int(3 * fs)) + np.sin(2 * np.pi * 100 * np.arange(int(3 * fs)) / fs)
    r = analyze_array(x, fs, speed=None, block_frames=10000)
    assert r.level_dB == pytest.approx(leq_db(x, fs), abs=0.01)
    # blockwise frequency-domain A-weighting vs whole-record: 0.1 dB (block edges)
    assert r.level_dBA == pytest.approx(leq_db(x, fs, weighting="A"), abs=0.1)


# --------------------------------------------------------------------------- speed
def _track_errors(s, tr):
    truth = np.interp(tr.times_s, np.arange(s.p.size) / s.fs, s.rpm)
    return np.abs(tr.rpm / truth - 1)


def _low(s, q=4):
    d = Decimator(s.fs, q)
    return d(s.p), s.fs / q


@pytest.mark.parametrize("kw", [
    dict(rpm=750.0),
    dict(rpm=720.0, cylinders=3),
    dict(rpm=680.0, cylinders=6),
    dict(rpm=900.0, cylinders=2, strokes=2),
    dict(rpm=(800.0, 2400.0)),
    dict(rpm=(700.0, 1800.0), cylinders=6),
], ids=["idle-4cyl", "idle-3cyl", "idle-6cyl", "two-stroke", "runup-4cyl", "runup-6cyl"])
def test_tacholess_rpm_within_one_percent(kw):
    s = engine_signal(fs=16000.0, duration_s=6.0, seed=11, **kw)
    x, fs = _low(s)
    tr = estimate_rpm(x, fs, cylinders=kw.get("cylinders", 4), strokes=kw.get("strokes", 4))
    e = _track_errors(s, tr)
    assert np.median(e) < 0.01  # the 1 %
    assert np.percentile(e, 90) < 0.01
    assert np.median(tr.confidence) > 0.5


@pytest.mark.parametrize("misfire", [0.5, 1.0], ids=["weak-cyl", "dead-cyl"])
def test_misfire_does_not_halve_the_estimate(misfire):
    s = engine_signal(fs=16000.0, duration_s=6.0, rpm=800.0, misfire=misfire, seed=5)
    assert s.orders[0.5] > 0 and s.orders[1.0] > 0  # strong half orders present
    x, fs = _low(s)
    tr = estimate_rpm(x, fs)
    e = _track_errors(s, tr)
    assert np.median(e) < 0.01
    assert np.percentile(e, 90) < 0.015


def test_idle_firing_20_to_35_hz_range():
    # 4-cylinder idle at 600 and 1050 rpm: firing 20 and 35 Hz
    for r in (600.0, 1050.0):
        s = engine_signal(fs=16000.0, duration_s=4.0, rpm=r, seed=2)
        x, fs = _low(s)
        tr = estimate_rpm(x, fs)
        assert np.median(tr.rpm) == pytest.approx(r, rel=0.005)


def test_tacho_pulses_give_rpm():
    fs, rpm, ppr = 20000.0, 1234.0, 2
    t = np.arange(int(2 * fs)) / fs
    x = (np.mod(t * rpm / 60 * ppr, 1.0) < 0.3).astype(float) * 5.0
    tr = rpm_from_tacho(x, fs, ppr)
    assert np.median(tr.rpm) == pytest.approx(rpm, rel=1e-3)  # edge timing to 1/20 sample


def test_rpm_channel_rejects_audio():
    rng = np.random.default_rng(0)
    with pytest.raises(ParameterError, match="rpm_channel 1 is not an rpm"):
        rpm_from_channel(rng.standard_normal(40000), 4000.0, 4821.43, channel=1)
    tr = rpm_from_channel(np.full(4000, 0.2), 4000.0, 4000.0)
    assert np.allclose(tr.rpm, 800.0)


def test_rpm_csv(tmp_path):
    (tmp_path / "r.csv").write_text("t_s,rpm\n0,800\n1,900\n")
    tr = rpm_from_csv(tmp_path / "r.csv")
    assert tr.at(np.array([0.5]))[0] == pytest.approx(850.0)
    (tmp_path / "bad.csv").write_text("t_s,rpm\n0,800\n0,900\n")
    with pytest.raises(DataFileError, match="line 3: t_s must increase"):
        rpm_from_csv(tmp_path / "bad.csv")


def test_crank_angle_of_constant_speed():
    tr = rpm_constant(600.0, 10.0)
    t = np.linspace(0, 2, 2001)
    th = crank_angle(tr, t)
    assert th[-1] == pytest.approx(2 * 2 * np.pi * 10.0, rel=1e-12)  # 10 rev/s for 2 s


# --------------------------------------------------------------------------- orders
def test_order_spectrum_amplitude_at_constant_speed():
    fs, rpm = 4000.0, 900.0
    t = np.arange(int(20 * fs)) / fs
    th = 2 * np.pi * rpm / 60 * t
    x = 0.3 * np.cos(2 * th + 0.4) + 0.1 * np.cos(4.5 * th)
    sp = order_spectrum(x, fs, th, np.full(t.size, rpm))
    top = strongest_orders(sp, n=2)
    assert [d["order"] for d in top] == [2.0, 4.5]
    want = 20 * np.log10(0.3 / np.sqrt(2) / P_REF)
    assert top[0]["level_dB"] == pytest.approx(want, abs=0.1)  # 0.1 dB: linear angular interpolation


@pytest.mark.parametrize("kw", [dict(rpm=760.0), dict(rpm=(800.0, 2400.0))], ids=["idle", "runup"])
def test_vold_kalman_amplitudes_within_half_db_tacholess(kw):
    s = engine_signal(fs=16000.0, duration_s=8.0, seed=4, **kw)
    x, fs = _low(s)
    tr = estimate_rpm(x, fs)
    tl = np.arange(x.size) / fs
    th = crank_angle(tr, tl)
    for o in (2.0, 4.0, 6.0):
        vk = vold_kalman(x, fs, th, o, bandwidth_orders=0.2, rpm=tr.at(tl))
        a = np.median(vk.amplitude[int(fs) : -int(fs)])
        assert 20 * np.log10(a / s.orders[o]) == pytest.approx(0.0, abs=0.5)  # the 0.5 dB


def test_vold_kalman_half_power_bandwidth_in_hz():
    # a tone B/2 off the tracked order is attenuated by 3.01 dB (the filter's definition)
    fs, rpm, bw = 2000.0, 600.0, 4.0
    t = np.arange(int(60 * fs)) / fs
    th = 2 * np.pi * rpm / 60 * t
    f_order = 2 * rpm / 60
    x = np.cos(2 * np.pi * (f_order + bw / 2) * t)
    vk = vold_kalman(x, fs, th, 2.0, bandwidth_hz=bw)
    a = np.median(vk.amplitude[int(10 * fs) : -int(10 * fs)])
    assert 20 * np.log10(a) == pytest.approx(-3.01, abs=0.05)
    with pytest.raises(ParameterError, match="exactly one of"):
        vold_kalman(x, fs, th, 2.0)


def test_vold_kalman_segmented_equals_whole():
    s = engine_signal(fs=4000.0, duration_s=12.0, rpm=800.0, seed=1, combustion_Pa=0.0)
    vk1 = vold_kalman(s.p, s.fs, s.theta, 2.0, bandwidth_hz=3.0)
    vk2 = vold_kalman(s.p, s.fs, s.theta, 2.0, bandwidth_hz=3.0, segment_s=4.0)
    np.testing.assert_allclose(vk2.amplitude[4000:-4000], vk1.amplitude[4000:-4000], atol=1e-3 * 0.2)


# --------------------------------------------------------------------------- pipeline edge cases
def test_silence_warns_and_finds_no_rattle():
    r = analyze_array(np.zeros(16000 * 2), 16000.0)
    assert any("all zero" in w for w in r.warnings)
    assert r.verdict.detected is False
    assert r.to_dict()["rpm"]["median"] is None


def test_clipping_is_reported_with_fraction():
    s = engine_signal(fs=16000.0, duration_s=3.0, rpm=800.0, seed=0)
    x = np.clip(s.p, -0.15, 0.15)
    r = analyze_array(x, s.fs)
    frac = np.mean(np.abs(x) >= 0.15)
    msg = [w for w in r.warnings if w.startswith("clipping")]
    assert msg and f"{100 * frac:.3g}%" in msg[0]


def test_nan_sample_is_an_error():
    x = np.zeros(1000)
    x[500] = np.nan
    with pytest.raises(AudioFormatError, match=r"non-finite sample .*\(sample 500\)"):
        analyze_array(x, 8000.0)


def test_two_speed_sources_are_refused():
    with pytest.raises(ParameterError, match="give one speed source"):
        from rattlediag.analysis.pipeline import SpeedSource

        SpeedSource(rpm=800.0, rpm_csv="x.csv").kind()


def test_chunked_crank_angle_and_vk_amplitude_match_the_direct_forms():
    from rattlediag.analysis.orders import vold_kalman_amplitude
    from rattlediag.analysis.rpm import RpmTrack, crank_angle_uniform

    fs = 2000.0
    tr = RpmTrack(np.array([0.0, 10.0]), np.array([700.0, 1400.0]), np.ones(2), "csv")
    n = int(10 * fs)
    th, rp = crank_angle_uniform(tr, n, fs, chunk=777)
    np.testing.assert_allclose(th, crank_angle(tr, np.arange(n) / fs), rtol=0, atol=1e-9)  # rad
    # exact integral of a linear ramp: 2 pi/60 (700 t + 35 t^2)
    t_end = (n - 1) / fs
    assert th[-1] == pytest.approx(2 * np.pi / 60 * (700 * t_end + 35 * t_end**2), rel=1e-9)
    x = 0.3 * np.cos(2 * th)
    vk = vold_kalman(x, fs, th, 2.0, bandwidth_orders=0.3, rpm=rp, segment_s=3.0)
    amp = vold_kalman_amplitude(x, fs, th, 2.0, step=8, bandwidth_orders=0.3, rpm=rp, segment_s=3.0)
    np.testing.assert_allclose(amp, vk.amplitude[::8], rtol=1e-5)  # float32 storage


def test_crank_angle_on_samples_equals_the_array_value_for_value():
    """The lazily evaluated crank angle (what analyze holds instead of 8 bytes per sample) is the
    array of crank_angle_uniform, bit for bit, for every way the analysis reads it."""
    from rattlediag.analysis.orders import order_spectrum
    from rattlediag.analysis.rpm import CrankAngleOnSamples, RpmOnSamples, RpmTrack, crank_angle_uniform

    fs = 2000.0
    # a run-up with a flat (stopped) start, so theta has equal values across a chunk boundary
    tr = RpmTrack(np.array([0.0, 1.0, 1.2, 6.0, 9.0]), np.array([0.0, 0.0, 600.0, 2400.0, 900.0]), np.ones(5), "csv")
    n = int(9 * fs) + 5
    th, _ = crank_angle_uniform(tr, n, fs, chunk=777)
    lz = CrankAngleOnSamples(tr, n, fs, chunk=777)
    assert len(lz) == lz.size == n
    np.testing.assert_array_equal(np.asarray(lz), th)
    assert lz[0] == th[0] and lz[-1] == th[-1] and lz[5000] == th[5000]
    for a, b in [(0, 10), (770, 790), (776, 777), (777, 3000), (n - 50, n), (100, 100)]:
        np.testing.assert_array_equal(lz[a:b], th[a:b])
    np.testing.assert_array_equal(lz[3:9000:8], th[3:9000:8])
    idx = np.array([0, 1, 776, 777, 778, 12000, n - 1, 5, 5])
    np.testing.assert_array_equal(lz[idx], th[idx])
    view = lz[:10001]  # th[:m] stays lazy
    assert isinstance(view, CrankAngleOnSamples) and view.size == 10001 and view[-1] == th[10000]
    np.testing.assert_array_equal(view[idx[idx < 10001]], th[idx[idx < 10001]])
    for v in [-1.0, 0.0, th[776], th[777], th[4000] + 1e-9, 0.5 * (th[9000] + th[9001]), th[-1], th[-1] + 1.0]:
        assert lz.searchsorted(v) == np.searchsorted(th, v), v
        assert view.searchsorted(v) == np.searchsorted(th[:10001], v), v
    # the order spectrum from either is the same
    x = 0.3 * np.cos(2 * th) + 0.1 * np.cos(4.5 * th)
    r = RpmOnSamples(tr, n, fs)
    a1 = order_spectrum(x, fs, th, r, max_order=8.0)
    a2 = order_spectrum(x, fs, lz, r, max_order=8.0)
    np.testing.assert_array_equal(a1.amplitude, a2.amplitude)
    np.testing.assert_array_equal(a1.map_amplitude, a2.map_amplitude)


def test_streamed_float32_orders_and_levels_equal_a_whole_record_float64_reference():
    """analyze streams the file in blocks, keeps the 4 kHz signal in float32 and evaluates the crank
    angle chunk-wise; its order spectrum, Vold-Kalman order levels and Leq are compared with the
    same quantities computed on the whole record in float64.  The tolerances are derived, not
    chosen: float32 storage rounds each 4 kHz sample x_i by at most u|x_i| (u = 2**-24), the
    order spectrum and the Vold-Kalman envelope are linear in x, so an error bound follows from
    the magnitudes of their coefficients (computed below); the Leq is float64 throughout."""
    from rattlediag.analysis.orders import _vk_solve, _vk_weight, order_levels_vs_rpm, vold_kalman_amplitude
    from rattlediag.analysis.pipeline import SpeedSource
    from rattlediag.analysis.rpm import RpmOnSamples, crank_angle_uniform
    from rattlediag.levels import leq_db

    u = 2.0**-24  # unit roundoff of float32
    fs = 16000.0
    s = engine_signal(fs=fs, duration_s=20.0, rpm=(760.0, 980.0), rattle_Pa=0.2, seed=7)
    x = s.p
    r = analyze_array(x, fs, speed=SpeedSource(), block_frames=40000)  # 40000: blocks not a multiple of q
    assert r.track is not None and r.order_spec is not None and r.order_tracks
    q = 4
    fs_low = fs / q
    x64 = Decimator(fs, q)(x)  # the whole record in one call, float64
    n = x64.size
    th, _ = crank_angle_uniform(r.track, n, fs_low)
    rp = RpmOnSamples(r.track, n, fs_low)[0:n]  # float64, as the pipeline's
    # --- order spectrum: |segment spectrum error| <= u * (2/sum w) sum_k w_k interp(|x|)_k, which is
    # the order-0 bin of the map of |x|; the RMS over segments moves by at most the largest of them
    ref = order_spectrum(x64, fs_low, th, RpmOnSamples(r.track, n, fs_low), max_order=24.0)
    absmap = order_spectrum(np.abs(x64), fs_low, th, RpmOnSamples(r.track, n, fs_low), max_order=24.0)
    bound = u * float(np.max(absmap.map_amplitude[:, 0])) + 1e-12 * float(np.max(ref.amplitude))
    err = np.abs(r.order_spec.amplitude - ref.amplitude)
    assert np.max(err) <= bound, (np.max(err), bound)
    assert np.max(err) > 0  # float32 storage does change the values (the test is not vacuous)
    # --- Vold-Kalman: a = M^-1 (x e^{-ik theta}); |delta a_n| <= max_j sum_n |M^-1|_nj * u max|x|;
    # the amplitude 2|a| is stored in float32 by both paths (one more rounding of u each)
    bw = 0.25 * rp / 60.0
    m_inv_l1 = 0.0
    for j in np.linspace(n // 4, 3 * n // 4, 5).astype(int):  # columns of M^-1 away from the ends
        e = np.zeros(n, dtype=complex)
        e[j] = 1.0
        m_inv_l1 = max(m_inv_l1, float(np.sum(np.abs(_vk_solve(e, _vk_weight(bw, fs_low))))))
    for o, (rpm_c, lv) in r.order_tracks.items():
        amp = vold_kalman_amplitude(x64, fs_low, th, o, step=8, segment_s=60.0, bandwidth_orders=0.25, rpm=rp)
        rc, lv_ref = order_levels_vs_rpm(amp, rp[::8][: amp.size])
        np.testing.assert_array_equal(rpm_c, rc)
        d_amp = 2.0 * m_inv_l1 * u * float(np.max(np.abs(x64))) + 2 * u * float(np.max(amp))
        # per rpm bin: ms = mean(amp^2) moves by <= 2 d sqrt(ms) + d^2 (Cauchy-Schwarz)
        ms = 10 ** (lv_ref / 10) * P_REF**2
        d_lv = 10 * np.log10(1 + (2 * d_amp * np.sqrt(ms) + d_amp**2) / ms)
        assert np.all(np.abs(lv - lv_ref) <= d_lv + 1e-9), (o, np.max(np.abs(lv - lv_ref)), np.min(d_lv))
    # --- Leq: float64 block sums against the whole record (relative rounding ~ n eps)
    assert r.level_dB == pytest.approx(leq_db(x, fs), abs=1e-9)


def test_isolated_equal_peaks_of_a_periodic_float_signal_are_not_clipping():
    # a strictly periodic synthetic signal (a render of a periodic rattle) repeats its peak exactly, sample for
    # sample: many samples at the maximum, none held over two samples, so nothing is clipped
    fs = 16000.0
    n = int(3 * fs)
    x = np.zeros(n)
    t = np.arange(160) / fs
    pulse = np.exp(-t * 200) * np.sin(2 * np.pi * 500 * t) * 1.4  # peaks near 1.4 (float WAV in Pa)
    for i0 in range(0, n - 160, 600):
        x[i0:i0 + 160] += pulse
    r = analyze_array(x, fs)
    assert np.count_nonzero(np.abs(x) >= np.max(np.abs(x)) * (1 - 1e-9)) >= 50
    assert not [w for w in r.warnings if w.startswith("clipping")]
    # the same signal with its tops cut flat (runs of samples at 1.0) is clipped, the fraction that of the samples there
    y = np.clip(x, -1.0, 1.0)
    ry = analyze_array(y, fs)
    msg = [w for w in ry.warnings if w.startswith("clipping")]
    assert msg and f"{100 * np.mean(np.abs(y) >= 1.0):.3g}%" in msg[0]


def test_parabolic_offset_finds_the_vertex_of_a_sampled_parabola():
    # y = c - a (x - x0)^2 sampled at -1, 0, 1: the vertex x0 exactly for |x0| <= 1/2; 0 where the samples do not
    # bend down (flat, or a minimum), and never beyond half a sample
    from rattlediag.analysis.spectra import parabolic_offset

    x0 = np.linspace(-0.5, 0.5, 11)
    y = [3.0 - 2.0 * (k - x0) ** 2 for k in (-1, 0, 1)]
    np.testing.assert_allclose(parabolic_offset(*y), x0, atol=1e-12)
    assert parabolic_offset(1.0, 1.0, 1.0) == 0.0 and parabolic_offset(2.0, 0.0, 1.0) == 0.0
    # hardly bent: at the edge without a threshold, not located with one
    assert parabolic_offset(0.0, 1e-13, 1e-13) == 0.5
    assert parabolic_offset(0.0, 1e-13, 1e-13, curvature_max=-1e-12) == 0.0
    assert parabolic_offset(0.0, 1.0, 1.9) == 0.5  # bent down, but its vertex 9.5 samples away: clipped
