"""Candidate cues that could tell a running engine from a machine rig, measured on every real file.

Run:  .venv/bin/python benchmarks/rig_cues.py [--no-synth]

The tacholess speed estimator (rattlediag.analysis.speed) reads the CWRU bearing rig (motor at 1797 rpm)
as a four-cylinder at 3592 rpm and the SpectraQuest gearbox as one at 1111 rpm, both ``reliable``
(tests/test_rpm_real.py::test_rigs_without_an_engine_are_not_reliable, strict xfail).  This script
measures, per file, the physical cues that could separate an engine from a rig, so that a cue is
judged on numbers and not adopted on a score.  Measurement only: nothing here changes the estimator.

Columns (the speed is the estimator's track; "h" is its rotation frequency):

  range      p95/p5 - 1 of the track: a ramp is no steady machine.
  wander     (a) coherent speed wander: in 2 s windows (the antberg clips' length) the phases of the 8
             strongest order lines (> 6 dB in a 1.5 Hz band around each order, demodulated at the median
             speed) are divided by their order (crank angle), linearly detrended, averaged in two
             disjoint groups; the rms of the part common to both groups over (2 pi h T) is the relative
             speed wander that moves every order by the same factor (interference between unrelated
             lines is not common).  min/median/max over windows, and the groups' correlation.
  width      (a) whole-record -3 dB width of the comb lines above a quarter of the band, over the Hann
             window's own width (1.0: no broadening; a wander sigma_y broadens a line at f by ~f sigma_y).
  mains      (b) share of the 20-1000 Hz power within 0.15 Hz of a multiple of 50 or 60 Hz, and the
             track confidence after those bins are removed (whole-record FFT).
  env        (c) envelope of the estimator's mid band (0.1-0.45 fs of the ~4 kHz signal) folded at the
             firing period of the track: the periodic share of its variance and the cycle-to-cycle
             scatter (COV) of the event peak.
  orders     (d, e) order spectrum of the whole record resampled at uniform crank angle along the
             track: the strongest firing order and the strongest other (sub-firing) order below
             order 8, in dB over the local median.
  AM         (g) amplitude scatter of the 8 strongest order lines in excess of the additive noise
             (line_am_excess: each line demodulated in 0.7 Hz, the noise read 0.2 orders beside it; an
             rms fraction; steady files only): an engine's cycle-to-cycle combustion scatter.
  env line   (f) the line at the track's firing frequency in the envelope spectrum of the 1-2 and 2-4 kHz
             bands (envelope_line_db: 1 s frames, dB over the +-30 % neighbourhood, median over frames),
             of the signal as recorded -> after its spectral lines are taken down to the local floor
             (remove_lines).  Combustion noise is a random carrier whose power the firings modulate: that
             modulation survives the line removal; a machine comb's beating modulates the envelope too,
             but goes with the lines.

What it showed (2026-12-16, session-4 note of rigspeed): no column separates all rigs from all real
engines.
  (a) Both rigs are as steady as a motor (wander <= 7e-5 in every 2 s window, lines at the window's own
      width up to 900 Hz: 1.04-1.09; so are the 2 s antberg clips', too short to show it), the two antberg idle clips wander 1.1e-4 and 1.9e-4 with all lines moving
      together (correlation 0.97-1.00): a margin of 1.6 over SpectraQuest b30hz90's worst window, and a
      domain-randomised synthetic idle of benchmarks/calibrate_rpm.py reaches 7.8e-5 in one window.  And
      every engine the project synthesises (testing.synth, the render chain, the verdict's training
      cases) is perfectly steady (<= 5.4e-5 here, measurement floor): a steadiness cue would make them
      all unreliable.
  (b) Mains lines carry 1.6-14.5 % of CWRU's 20-1000 Hz power; without them its track confidence is
      unchanged (0.92-0.99): the shaft comb alone is the engine-like comb.  SpectraQuest has none.
  (c) SpectraQuest's envelope is about as periodic at the "firing" rate as the antberg idle
      (periodic share 0.22-0.35 against 0.37-0.44, event COV 0.31-0.35 against 0.28-0.33); CWRU's
      (0.01-0.03) is as weak as the in-car run-up's (0.00) and the antberg ramps' (0.02-0.10).
  (d, e) CWRU's comb is flat (other orders within -9..+6 dB of the firing orders), which REFERENCE
      section 9 calls common at the microphone (the run-up: -4.9 dB; synthetic dominant-order-1 and
      missing-cylinder idles: +12 dB); SpectraQuest's is as balanced as the antberg idle (other orders
      7.7-10.4 dB over the floor against 9.4-18.3).

Session 6 (2026-12-16, rigs; this script, 43 s) added (f) and (g), and the render's EngineNoise, the legacy
masker and random_case 0..3 to the synthetic rows.  Neither separates the rigs from the real engines:
  (f) After the line removal the rigs keep 2.7-12.3 dB at their "firing" rate: CWRU Normal 20.4 / 18.6 ->
      5.9 / 4.7 dB (its envelope line was the comb's beating), the bearing faults 10.1-12.3 dB at 1-2 kHz
      (their impacts, modulated by the shaft), SpectraQuest 3.4-8.9 dB.  The idle clips keep 11.3-19.7 dB,
      but the higher-speed antberg clips 4.1-11.3, the in-car run-up 5.3 / 4.8, the domain-randomised
      calibrate idles 2 and 4 2.7-5.3 and random_case 3 7.1 / 6.3: a threshold that flags every rig (12.3 dB)
      flags the run-up and all four real ramps (<= 11.3 dB) too.  (On the raw signal the same line is
      3.6-20.4 dB on CWRU: a rig's comb modulates its envelope at the hypothesised firing rate.)
  (g) The rigs' lines scatter in amplitude 6.9-28.4 % (CWRU 24-28 %, and 23-26 % with its mains lines
      removed: not their beating), the synthetic engines' 0-2.3 % (pure cosines; calibrate idle 4
      9.1 %: its speed wander moves the lines within a band centred on the median speed); the 2 s idle
      clips are too short to measure it (1 s after the trims: 0.0 %).  The wrong way round for an engine
      cue, and not combustion scatter.
  Every synthetic engine is still exactly steady (wander <= 6.4e-5; one random_case 1 window reads 1.3e-4,
  the measurement's own scatter, above the idle clip train_1's 1.1e-4), with identical
  cylinders (EngineNoise tabulates one cycle; engine_signal's lines are pure cosines): the physical marks
  of a combustion engine (speed wander, cycle-to-cycle scatter, cylinder imbalance) cannot be adopted as a
  reliability cue before the synthetic engines carry them.
Session 7 (noise): they carry them now (docs/physics.md#engine-noise-scatter; governor wander of sd 1e-3 in
  0.1-1 Hz by default).  coherent_wander in 2 s windows (8 s, 800 rpm, 16 kHz, half-overlapping): engine_signal
  5.5e-5 / 1.25e-4 / 2.5e-4 (min / median / max; 0 / 0 / 1.5e-5 with the scatter off), the render's EngineNoise
  0 / 3.9e-5 / 3.0e-4 and 3.9e-5 / 8.0e-5 / 1.7e-4 (seeds 3, 4; periodic 0 / 0 / 3.0e-5 and 0 / 3.2e-5 / 2.5e-4:
  its few strong low lines make the measure noisy), against the antberg idles' 1.1e-4 and 1.9e-4 and the rigs'
  <= 7e-5: the default wander reads as the real idles do, but the margin over the rigs stays too thin for a cue.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
REAL = REPO.parent / "shared" / "data" / "real"
ENV_BANDS = ((1000.0, 2000.0), (2000.0, 4000.0))  # bands of the envelope-line column (f) [Hz]


def _low(x, fs):
    from rattlediag.analysis._blocks import Decimator, decimation_factor

    q = decimation_factor(fs)
    return Decimator(fs, q)(x), fs / q


def real_files():
    """(name, x, fs) of every real file (whole records; the rigs at their stated rates)."""
    from rattlediag.analysis.io import read_signal

    out = []
    if not REAL.is_dir():
        return out
    x, fs = read_signal(REAL / "ansys_runup" / "accel_with_rpm.wav", channel=0)
    out.append(("ansys run-up", x, fs))
    for nm in ("audio_train_1", "audio_test_1", "audio_train_127", "audio_test_42", "audio_test_49", "audio_train_78"):
        x, fs = read_signal(REAL / "antberg_engine" / f"{nm}_rec.wav")
        out.append((f"antberg {nm}", x, fs))
    x, fs = read_signal(REAL / "rigsofrods_diesel" / "default_diesel_idle.wav")
    out.append(("rigsofrods idle", x, fs))
    for nm, fsr in (("1797_Normal", 48000), ("1797_IR_7_DE12", 12000), ("1797_OR@6_7_DE12", 12000),
                    ("1797_B_7_DE12", 12000)):
        x, fs = read_signal(REAL / "cwru_npz" / f"{nm}.npz", channel="DE", sample_rate=fsr)
        out.append((f"CWRU {nm}", x, fs))
    for nm in ("h30hz90", "b30hz90", "h30hz0", "b30hz00"):
        x, fs = read_signal(REAL / "spectraquest_gfd" / f"{nm}.csv", channel="a1", sample_rate=16000)
        out.append((f"SpectraQuest {nm}", x, fs))
    return out


def synthetic_files():
    """Render-like steady engine, domain-randomised idles with speed wander, steady motor combs."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    import calibrate_rpm as C

    from rattlediag.testing.synth import engine_signal

    out = [("synth engine_signal 800 (steady)", engine_signal(rpm=800.0, duration_s=8.0, seed=1).p, 16000.0)]
    for s in (0, 2, 4):
        x, fs, _, _, info = C.engine_case(s, profile="idle", duration_s=8.0)
        out.append((f"calibrate idle {s} ({info['scenario']})", x, fs))
    for s in (1, 2):
        x, fs, *_ = C.negative_case(s, kind="motor", duration_s=8.0)
        out.append((f"calibrate motor {s}", x, fs))
    from rattlediag.config import EngineConfig
    from rattlediag.synthesis.engine_noise import engine_noise
    from rattlediag.testing.synth import random_case

    out.append(("render EngineNoise 800 (model)",
                engine_noise(speed_rpm=800.0, fs=16000.0, duration_s=8.0, engine=EngineConfig(), seed=3), 16000.0))
    out.append(("legacy masker 800", engine_noise(speed_rpm=800.0, fs=16000.0, duration_s=8.0, level_dBA=70.0, seed=3),
                16000.0))
    for s in range(4):
        c = random_case(s, rattle=False)
        out.append((f"random_case {s} (no rattle)", c.p, c.fs))
    return out


def _order_baseband(x, fs, rpm, *, bw_hz, bw_max_orders, trim_s):
    """The half orders of ``rpm`` between 10 Hz and 1 kHz (below 0.45 fs), and a demodulator ``base(o)``: order ``o``
    shifted to 0 Hz, low-passed (2nd order, ``min(bw_hz, bw_max_orders * f_rot)``, zero phase), ``trim_s`` dropped at
    each end, at about 20 Hz; with the kept times ``t``."""
    from scipy.signal import butter, sosfiltfilt

    t = np.arange(x.size) / fs
    h = float(rpm) / 60.0
    theta = 2 * np.pi * h * t
    orders = np.arange(1, 49) * 0.5
    orders = orders[(orders * h * 1.05 < min(0.45 * fs, 1000.0)) & (orders * h > 10.0)]
    sos = butter(2, min(bw_hz, bw_max_orders * h), fs=fs, output="sos")
    trim, step = int(trim_s * fs), max(1, int(fs / 20))

    def base(o):
        z = x * np.exp(-1j * o * theta)
        return (sosfiltfilt(sos, z.real) + 1j * sosfiltfilt(sos, z.imag))[trim:-trim:step]

    return orders, base, t[trim:-trim:step]


def coherent_wander(x, fs, rpm, *, n_lines=8, bw_hz=1.5, min_snr_db=6.0):
    """Relative speed wander common to the order lines of one window (see the module docstring)."""
    h = float(rpm) / 60.0
    orders, base, tt = _order_baseband(x, fs, rpm, bw_hz=bw_hz, bw_max_orders=0.2, trim_s=0.3)
    lines = []
    for o in orders:
        zb, zn = base(o), base(o + 0.25)
        snr = np.mean(np.abs(zb) ** 2) / (np.mean(np.abs(zn) ** 2) + 1e-300)
        lines.append((snr, o, zb))
    lines.sort(key=lambda v: -v[0])
    lines = [v for v in lines if v[0] > 10 ** (min_snr_db / 10)][:n_lines]
    if len(lines) < 2:
        return None
    R, W = [], []
    for snr, o, zb in lines:
        ph = np.unwrap(np.angle(zb)) / o
        R.append(ph - np.polyval(np.polyfit(tt, ph, 1), tt))
        W.append(snr * o * o)
    R, W = np.array(R), np.array(W)
    a = np.average(R[0::2], axis=0, weights=W[0::2])
    b = np.average(R[1::2], axis=0, weights=W[1::2])
    cov = float(np.mean(a * b))
    T = tt[-1] - tt[0]
    return math.sqrt(max(cov, 0.0)) / (2 * np.pi * h * T), cov / math.sqrt(np.mean(a * a) * np.mean(b * b))


def line_width_ratio(x, fs, h, f_hi):
    """Median -3 dB width of the half-order lines of ``h`` above a quarter of the band (10 dB over their
    neighbourhood), over the window's own width."""
    n = x.size
    pad = 16
    P = np.abs(np.fft.rfft((x - x.mean()) * np.hanning(n), pad * n)) ** 2
    f = np.fft.rfftfreq(pad * n, 1 / fs)
    df = f[1] - f[0]
    ref = 1.44 * fs / n
    out = []
    for o in np.arange(1, 49) * 0.5:
        fc = o * h
        if not (0.25 * f_hi < fc < f_hi):
            continue
        m = np.abs(f - fc) < 0.01 * fc + 2 * ref
        i = np.flatnonzero(m)[np.argmax(P[m])]
        nb = P[np.abs(f - fc) < 0.05 * fc]
        if P[i] < 10 * np.median(nb):  # a line 10 dB over its neighbourhood only
            continue
        lo, hi = i, i
        while lo > 0 and P[lo] > P[i] / 2:
            lo -= 1
        while hi < P.size - 1 and P[hi] > P[i] / 2:
            hi += 1
        out.append((hi - lo) * df / ref)
    return float(np.median(out)) if out else float("nan"), len(out)


def mains(x, fs):
    """Share of the 20-1000 Hz power on multiples of 50 or 60 Hz (+-0.15 Hz) and the signal without them."""
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1 / fs)
    m = np.zeros(f.size, bool)
    for fl in (50.0, 60.0):
        k = np.round(f / fl)
        m |= (k >= 1) & (np.abs(f - k * fl) < 0.15)
    P = np.abs(X) ** 2
    band = (f > 20) & (f < 1000)
    Y = X.copy()
    Y[m] = 0
    return float(P[m & band].sum() / P[band].sum()), np.fft.irfft(Y, x.size)


def envelope_periodicity(x, fs, times, rpm, cylinders=4):
    """Periodic share of the mid-band envelope at the firing period and the event-peak COV."""
    from scipy.signal import butter, sosfiltfilt

    e = np.abs(sosfiltfilt(butter(4, [0.1 * fs, 0.45 * fs], btype="band", fs=fs, output="sos"), x))
    t = np.arange(x.size) / fs
    ph = np.cumsum(np.interp(t, times, rpm) / 60.0 * cylinders / 2) / fs
    k = np.floor(ph).astype(int)
    nb = 16
    bins = np.minimum(((ph - k) * nb).astype(int), nb - 1)
    K = int(k.max())
    M, C = np.zeros((K, nb)), np.zeros((K, nb))
    ok = k < K
    np.add.at(M, (k[ok], bins[ok]), e[ok])
    np.add.at(C, (k[ok], bins[ok]), 1)
    M = M[1:] / np.maximum(C[1:], 1)
    sync = M.mean(axis=0)
    share = np.var(sync) / (np.var(sync) + np.mean(np.var(M - sync, axis=0)))
    pk = M[:, np.argmax(sync)]
    return float(share), float(np.std(pk) / np.mean(pk))


def order_structure(xs, fs, times, rpm, f_hi, per_rev=64):
    """Strongest firing order and strongest other order below order 8 [dB over the local median]."""
    from scipy.ndimage import percentile_filter

    t = np.arange(xs.size) / fs
    th = np.cumsum(np.interp(t, times, rpm) / 60.0) / fs
    u = np.arange(0, th[-1], 1.0 / per_rev)
    y = np.interp(u, th, xs)
    y = (y - y.mean()) * np.hanning(y.size)
    pdb = 10 * np.log10(np.abs(np.fft.rfft(y, 4 * y.size)) ** 2 + 1e-30)
    o = np.fft.rfftfreq(4 * y.size, 1.0 / per_rev)
    do = o[1] - o[0]
    fl = percentile_filter(pdb, 50, size=int(round(0.5 / do)) | 1)
    w = max(1, int(round(1.5 / th[-1] / do)))
    h = float(np.median(rpm)) / 60.0
    pr = {}
    for q in np.arange(1, 17) * 0.5:
        if q * h < f_hi:
            i = int(round(q / do))
            pr[q] = float(np.max(pdb[i - w:i + w + 1] - fl[i - w:i + w + 1]))
    fire = max(v for q, v in pr.items() if q % 2 == 0)
    other = max(v for q, v in pr.items() if q % 2 != 0)
    return fire, other


def remove_lines(x, fs, *, win_s=0.5, over=10.0):
    """The signal with its spectral lines taken down to the local floor, and the share of power removed.

    STFT of ``win_s`` frames (75 % overlap); a bin more than ``over`` times the median of the 31 bins around it
    (a line) is scaled to that median, phase kept; inverse STFT.  What is left is the continuous
    (random) part: a deterministic comb (shaft and mesh harmonics, an engine's order lines) is gone, combustion
    noise bursts (a random carrier) stay.  A comb denser than the median's span (about 60 Hz at 0.5 s) is kept."""
    from scipy.ndimage import median_filter
    from scipy.signal import istft, stft

    n = max(64, int(win_s * fs))
    _, _, Z = stft(x, fs, nperseg=n, noverlap=3 * n // 4)
    P = np.abs(Z) ** 2
    med = median_filter(P, size=(31, 1), mode="nearest")
    line = P > over * med
    Z = np.where(line, Z * np.sqrt(med / np.maximum(P, 1e-300)), Z)
    _, y = istft(Z, fs, nperseg=n, noverlap=3 * n // 4)
    return y[: x.size], float(P[line].sum() / P.sum())


def envelope_line_db(x, fs, times, rpm, band, *, cylinders=4, frame_s=1.0):
    """Line at the firing frequency in the envelope spectrum of a band [dB over its +-30 % neighbourhood].

    The band (``band`` [Hz], at the file's own rate) is rectified, decimated to about 2 kHz and cut into
    ``frame_s`` frames; per frame the highest bin within +-2 % (at least +-1.5 bins of 1/(4 frame_s)) of the
    track's firing frequency is compared with the median of the bins within +-30 % of it; the median over frames.
    Frame by frame, so that a track error of a few per cent does not smear it (a fold over the whole record
    does).  None when the band does not fit under 0.45 fs."""
    from scipy.signal import butter, resample_poly, sosfiltfilt

    lo, hi = band
    if hi > 0.45 * fs:
        return None
    e = np.abs(sosfiltfilt(butter(4, [lo, hi], btype="band", fs=fs, output="sos"), x))
    q = max(1, int(fs // 2000))
    e = resample_poly(e, 1, q) if q > 1 else e
    fe = fs / q
    n = int(frame_s * fe)
    f = np.fft.rfftfreq(4 * n, 1 / fe)
    out = []
    for a in range(0, e.size - n + 1, n // 2):
        seg = (e[a : a + n] - e[a : a + n].mean()) * np.hanning(n)
        P = np.abs(np.fft.rfft(seg, 4 * n)) ** 2
        ff = float(np.interp((a + n / 2) / fe, times, rpm)) / 60.0 * cylinders / 2
        m = np.abs(f - ff) < max(0.02 * ff, 1.5 / frame_s)
        nb = (np.abs(f - ff) < 0.3 * ff) & ~m
        out.append(10 * np.log10(P[m].max() / np.median(P[nb])))
    return float(np.median(out)) if out else None


def line_am_excess(x, fs, rpm, *, bw_hz=0.7, n_lines=8, min_snr_db=10.0):
    """Amplitude scatter of the strongest order lines in excess of the additive noise [fraction].

    Each half order of ``rpm`` up to 1 kHz is demodulated and low-passed (``bw_hz``, 0.5 s trimmed at each end);
    the noise power in that bandwidth is read at +-0.2 orders beside it.  For a steady line plus noise of power
    s2 the amplitude variance is s2/2; the excess over it, over the mean square amplitude, is the line's own
    amplitude modulation (an engine's cycle-to-cycle combustion scatter; beating with a near line).  The median over
    the ``n_lines`` strongest lines > ``min_snr_db``, as an rms fraction; None when no line qualifies."""
    if x.size <= 2 * int(0.5 * fs) + 4 * max(1, int(fs / 20)):  # nothing left after the trim
        return None
    orders, base, _ = _order_baseband(x, fs, rpm, bw_hz=bw_hz, bw_max_orders=0.1, trim_s=0.5)
    rows = []
    for o in orders:
        a = np.abs(base(o))
        s2 = float(np.mean(np.abs(np.concatenate([base(o + 0.2), base(o - 0.2)])) ** 2))
        snr = float(np.mean(a * a)) / (s2 + 1e-300)
        if snr > 10 ** (min_snr_db / 10):
            rows.append((snr, (float(np.var(a)) - s2 / 2) / float(np.mean(a)) ** 2))
    if not rows:
        return None
    rows.sort(key=lambda v: -v[0])
    return math.sqrt(max(float(np.median([v[1] for v in rows[:n_lines]])), 0.0))


def measure(name, x, fs):
    from rattlediag.analysis.rpm import estimate_rpm
    from rattlediag.analysis.speed import prepare

    xl, fl = _low(x, fs)
    tr = estimate_rpm(xl, fl)
    rng = float(np.percentile(tr.rpm, 95) / np.percentile(tr.rpm, 5) - 1)
    med = float(np.median(tr.rpm))
    P = prepare(xl, fl)
    row = {"name": name, "rpm": med, "conf": float(np.median(tr.confidence)), "reliable": tr.reliable, "range": rng}
    if rng < 0.02:  # steady: wander, line widths and mains (a ramp is no steady machine)
        n2 = int(2.0 * fl)
        ws = [coherent_wander(xl[a:a + n2], fl, med) for a in range(0, xl.size - n2 + 1, n2 // 2)]
        ws = [w for w in ws if w]
        if ws:
            v = np.array([w[0] for w in ws])
            row["wander"] = (float(v.min()), float(np.median(v)), float(v.max()), float(np.median([w[1] for w in ws])))
        row["width"] = line_width_ratio(xl, fl, med / 60.0, P["f_hi"])
        share, y = mains(xl, fl)
        row["mains"] = (share, float(np.median(estimate_rpm(y, fl).confidence)))
        row["am"] = line_am_excess(xl, fl, med)
    row["env"] = envelope_periodicity(xl, fl, tr.times_s, tr.rpm)
    xf = np.asarray(x, dtype=float)
    y, _ = remove_lines(xf, fs)
    row["envline"] = [(envelope_line_db(xf, fs, tr.times_s, tr.rpm, b), envelope_line_db(y, fs, tr.times_s, tr.rpm, b))
                      for b in ENV_BANDS]
    row["orders"] = order_structure(P["xs"], P["fs_s"], tr.times_s, tr.rpm, P["f_hi"])
    return row


def fmt(r):
    s = f"{r['name']:34s} {r['rpm']:7.1f} rpm conf {r['conf']:.2f} {'reliable' if r['reliable'] else 'unreliable':10s} range {100 * r['range']:6.2f} %"
    if "wander" in r:
        a, b, c, k = r["wander"]
        s += f" | wander {a:.1e}/{b:.1e}/{c:.1e} corr {k:+.2f}"
    elif "width" in r:
        s += " | wander -"
    if "width" in r:
        s += f" | width {r['width'][0]:.2f} ({r['width'][1]} lines) | mains {100 * r['mains'][0]:4.1f} % -> conf {r['mains'][1]:.2f}"
    if "am" in r:
        s += " | AM " + ("-" if r["am"] is None else f"{100 * r['am']:4.1f} %")
    e, c = r["env"]
    f, o = r["orders"]
    s += f" | env periodic {e:.2f} COV {c:.2f} | orders firing {f:4.1f} other {o:4.1f} dB"
    for (lo, hi), (a, b) in zip(ENV_BANDS, r["envline"]):
        s += f" | env line {lo / 1000:g}-{hi / 1000:g} kHz " + ("-" if a is None else f"{a:4.1f} -> {b:4.1f} dB")
    return s


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-synth", action="store_true", help="real files only")
    args = ap.parse_args(argv)
    files = real_files() + ([] if args.no_synth else synthetic_files())
    if not files:
        print("no files (../shared/data/real is absent and --no-synth)")
        return 0
    for name, x, fs in files:
        print(fmt(measure(name, x, fs)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
