"""Independent judge of the rattle verdict on real backgrounds: firing-locked impacts added to real engine recordings.

Run:  .venv/bin/python benchmarks/eval_verdict_real.py [--seed 910000] [--n 100] [--jobs 2] [--out report.json]
      [--quick] [--keep DIR] [--compare earlier_report.json]

Every case is written as a 16-bit PCM WAV file to a temporary folder and analysed by ``rattlediag.analyze`` (the
API behind ``rattlediag analyze FILE --json``, no flags: the speed is estimated); the script reads
``rattle.detected``, ``rattle.probability``, ``rattle.features.n_impacts`` and ``rpm`` and reports, per family, the
detection rate (positives) or the false-positive rate (negatives), the same at idle, the mean probability, the rate
at which the estimated speed is right (5 %), the verdict's reasons and, for the positives, the impact recall
(impacts found over impacts added, median; chatter counts every bounce), plus a reliability table of the
probabilities over all cases (bins 0-0.1 .. 0.9-1: fraction that is rattle) and the Brier score.  ``--compare``
puts an earlier report of the same seeds beside it (rates before/after, cases gained and lost).

INDEPENDENCE.  Nothing here comes from the project's renderer or training set (``rattlediag.testing``,
``rattlediag.synthesis``): the impact timing, the impulse responses, the mixing and the domain randomisation are
written here from the physics (shared REFERENCE section 9, docs/physics.md sections 2.4, 8.1, 8.2, 8.2a, 12.4) with
their own constants.  The only project code used is ``rattlediag.analyze`` (the thing judged).  The cases this script
makes (seeds from 910000 by default) MUST NOT be used for training or tuning the verdict: they are a held-out judge.

Backgrounds: every real engine recording in ``../shared/data/real`` (the six antberg clips including the four fast
ramps, the rigsofrods diesel idle, the ansys run-up). The speed that places the impacts is the recording's own: the
ansys rpm channel, else a harmonic-sum estimate written here (one speed for the constant-speed clips, a smooth track
for the ramps), searched in a band around each file's label (PROVENANCE.md; the ramps' order-2 lines read by hand):
antberg idle 798.8 and 799.0 rpm, rigsofrods 1019 rpm (PROVENANCE: about 1010). The ansys run-up is cut into 10-20 s
excerpts; the constant-speed clips (antberg idle, 2 s; rigsofrods, 4 s) are tiled from random segments with 40 ms
equal-power cross-fades to 10-20 s; the 2 s ramps are used whole (tiling a ramp would make a saw-tooth speed).

Families (y = 1 rattle, y = 0 not):
  single   (1) one impact per firing period at one crank phase (single-sided neutral rattle)
  double   (1) two per firing period, on opposite flanks about half a period apart (double-sided)
  chatter  (1) clusters of 2-5 decaying impacts per firing period (bounce on a flank: restitution 0.3-0.7, the
               intervals and the impulses shrink by it), one or two clusters (flanks) per period
  raw      (0) the excerpt itself
  tick_firing (0) injector-like ticks, one per firing period, ONE narrow resonance, level and timing near-constant
               (lognormal sd 0.03-0.06, jitter 0.1-0.4 % of the period)
  tick_cycle  (0) the same, one per engine cycle (one cylinder's injector or valve: order 0.5 of a four-stroke)
  sparse   (0) broadband impacts (the same housing as the rattle) at random times, 0.1-1 per second
  real     (0) the real non-rattle files of expected.json (CWRU bearings, SpectraQuest gearbox at load, the engine
               files whole), with the arguments expected.json gives (not part of --quick)
Rattle: occupancy 60-100 % of the firing periods, timing jitter 1-5 % of the period, impulse scatter lognormal
sd 0.2-0.6, 3-8 housing modes 0.8-7 kHz with damping 0.5-3 % excited by a 40-150 us half-sine contact pulse,
half of the cases through a 300-700 Hz shaft/bearing stage (a low-pass of second order, docs/physics.md 8.2a).
Level: band SNR -3..+9 dB, the impact signal's power over the background's in 1-7 kHz (FFT band power; for sparse
impacts, the SNR a train of the same impulses at one per firing would have).  Domain: 20 % resampled to 16 kHz,
20 % to 8 kHz, 15 % clipped (peak 2-6 dB over full scale), peak level -20..-1 dBFS otherwise.

Default size (100 cases per family, 7 families, plus the 14 real files): 445 s with --jobs 2 on the shared 2-core
machine under load (--quick: 21 cases, about 16 s).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
REAL = REPO.parent / "shared" / "data" / "real"

CYLINDERS, STROKES = 4, 4
FIRING_DEG = 720.0 / CYLINDERS if STROKES == 4 else 360.0 / CYLINDERS
BAND_HZ = (1000.0, 7000.0)
POSITIVE = ("single", "double", "chatter")
NEGATIVE = ("raw", "tick_firing", "tick_cycle", "sparse")
FAMILIES = POSITIVE + NEGATIVE
IDLE_RPM = 1200.0
"""Cases whose true median speed is at most this [rpm] count as idle (neutral rattle is an idle phenomenon)."""

# Engine backgrounds: path, channel, how the speed is known.  "band": the firing line is searched between these
# speeds [rpm] (PROVENANCE.md labels for the idle clips and the diesel; the ramps' order-2 lines read by hand).
BACKGROUNDS = (
    dict(name="antberg_train_1", path="antberg_engine/audio_train_1_rec.wav", band=(700, 900), tile=True),
    dict(name="antberg_test_1", path="antberg_engine/audio_test_1_rec.wav", band=(700, 900), tile=True),
    dict(name="antberg_test_42", path="antberg_engine/audio_test_42_rec.wav", band=(1300, 2600), tile=False),
    dict(name="antberg_train_127", path="antberg_engine/audio_train_127_rec.wav", band=(1200, 2300), tile=False),
    dict(name="antberg_train_78", path="antberg_engine/audio_train_78_rec.wav", band=(1700, 4000), tile=False),
    dict(name="antberg_test_49", path="antberg_engine/audio_test_49_rec.wav", band=(2400, 4400), tile=False),
    dict(name="rigsofrods_idle", path="rigsofrods_diesel/default_diesel_idle.wav", band=(850, 1200), tile=True),
    dict(name="ansys_runup", path="ansys_runup/accel_with_rpm.wav", channel=0, rpm_channel=1,
         rpm_scale=4821.4287, tile=False),
)


# ---------------------------------------------------------------- backgrounds and their speed

def _read(path: Path, channel: int = 0):
    import soundfile as sf

    x, fs = sf.read(str(path), always_2d=True, dtype="float64")
    return x, float(fs)


def track_firing(x: np.ndarray, fs: float, band: tuple[float, float], hop_s: float = 0.05):
    """Speed [rpm] along ``x`` from its firing line: harmonic sum over the firing harmonics, best smooth path.

    The firing frequency f = rpm/60 * cylinders/2 (four-stroke) is searched between ``band`` [rpm]; each frame
    scores a candidate by the mean log-magnitude (over the frame's median) at f, 2f, 3f, 4f; a dynamic programme
    keeps the path that changes by at most 2 % per hop.  Returns (times_s, rpm).
    """
    from scipy.signal import resample_poly, stft

    q = max(1, int(fs // 4000))
    y = resample_poly(x, 1, q) if q > 1 else x
    f2 = fs / q
    nper = int(round(0.25 * f2))
    hop = int(round(hop_s * f2))
    nfft = 1 << int(math.ceil(math.log2(nper * 8)))
    f, t, Z = stft(y, f2, nperseg=nper, noverlap=nper - hop, nfft=nfft, boundary=None, padded=False)
    S = np.log(np.abs(Z) + 1e-12)
    S -= np.median(S, axis=0, keepdims=True)
    grid = np.geomspace(band[0], band[1], 300)
    fire = grid / 60.0 * (CYLINDERS / (STROKES / 2.0))
    score = np.zeros((grid.size, t.size))
    for h in (1, 2, 3, 4):
        idx = np.clip(np.round(h * fire / (f[1] - f[0])).astype(int), 0, f.size - 1)
        score += S[idx, :] / 4.0
    step = np.log(grid[1] / grid[0])
    w = max(1, int(round(np.log(1.02) / step)))
    acc = score[:, 0].copy()
    back = np.zeros((grid.size, t.size), dtype=int)
    for k in range(1, t.size):
        best = np.full(grid.size, -np.inf)
        arg = np.zeros(grid.size, dtype=int)
        for d in range(-w, w + 1):
            sh = np.roll(acc, d)
            if d > 0:
                sh[:d] = -np.inf
            elif d < 0:
                sh[d:] = -np.inf
            better = sh > best
            best[better] = sh[better]
            arg[better] = (np.arange(grid.size) - d)[better]
        acc = best + score[:, k]
        back[:, k] = arg
    path = np.zeros(t.size, dtype=int)
    path[-1] = int(np.argmax(acc))
    for k in range(t.size - 1, 0, -1):
        path[k - 1] = back[path[k], k]
    return t, grid[path]


def constant_speed(x: np.ndarray, fs: float, band: tuple[float, float]) -> float:
    """Speed [rpm] of a constant-speed clip: the harmonic sum of the log spectrum of the whole clip (Hann,
    16x zero-padded) at the first four firing harmonics, best of a 0.03 % grid over ``band`` [rpm]."""
    from scipy.signal import resample_poly

    q = max(1, int(fs // 4000))
    y = resample_poly(x, 1, q) if q > 1 else x
    nfft = 1 << int(math.ceil(math.log2(y.size * 16)))
    L = np.log(np.abs(np.fft.rfft(y * np.hanning(y.size), nfft)) + 1e-12)
    f = np.fft.rfftfreq(nfft, q / fs)
    grid = np.geomspace(band[0], band[1], 2000)
    fire = grid / 60.0 * (CYLINDERS / (STROKES / 2.0))
    score = sum(np.interp(h * fire, f, L) for h in (1, 2, 3, 4))
    return float(grid[int(np.argmax(score))])


def load_backgrounds(real: Path = REAL) -> list[dict]:
    """Each engine background with its samples, rate and speed track (times_s, rpm)."""
    out = []
    for spec in BACKGROUNDS:
        x, fs = _read(real / spec["path"])
        sig = x[:, spec.get("channel", 0)]
        if "rpm_channel" in spec:
            r = x[:, spec["rpm_channel"]] * spec["rpm_scale"]
            step = max(1, int(fs * 0.01))
            t, rpm = np.arange(0, r.size, step) / fs, r[::step]
        elif spec.get("tile"):
            t, rpm = np.array([0.0, sig.size / fs]), np.repeat(constant_speed(sig, fs, spec["band"]), 2)
        else:
            t, rpm = track_firing(sig, fs, spec["band"])
        out.append(dict(spec, x=sig, fs=fs, t=t, rpm=rpm))
    return out


def crank_phase(t_track: np.ndarray, rpm_track: np.ndarray, n: int, fs: float) -> np.ndarray:
    """Crank angle [deg] at every sample, the integral of the speed (0 at the first sample)."""
    ts = np.arange(n) / fs
    r = np.interp(ts, t_track, rpm_track)
    return np.concatenate([[0.0], np.cumsum(0.5 * (r[1:] + r[:-1]) / 60.0 * 360.0 / fs)])


def excerpt(bg: dict, rng: np.random.Generator, duration_s: float):
    """(samples, fs, crank angle [deg] per sample, start [s] in the file or None if tiled) of a 10-20 s excerpt
    (or the whole ramp)."""
    x, fs = bg["x"], bg["fs"]
    if bg.get("tile"):
        n = int(duration_s * fs)
        fade = int(0.04 * fs)
        out = np.zeros(n + fade)
        pos = 0
        up = np.sin(0.5 * np.pi * np.arange(fade) / fade)
        down = np.cos(0.5 * np.pi * np.arange(fade) / fade)
        while pos < n:
            m = int(rng.uniform(0.6, 0.95) * x.size)
            s = int(rng.integers(0, x.size - m + 1))
            seg = x[s:s + m].copy()
            if pos > 0:
                seg[:fade] *= up
            seg[-fade:] *= down
            end = min(pos + m, out.size)
            out[pos:end] += seg[:end - pos]
            pos += m - fade
        y = out[:n]
        phase = crank_phase(np.array([0.0, 1.0]), np.repeat(np.median(bg["rpm"]), 2), n, fs)
        return y, fs, phase, None
    if x.size / fs > duration_s:
        n = int(duration_s * fs)
        s = int(rng.integers(0, x.size - n + 1))
        return x[s:s + n].copy(), fs, crank_phase(bg["t"] - s / fs, bg["rpm"], n, fs), s / fs
    return x.copy(), fs, crank_phase(bg["t"], bg["rpm"], x.size, fs), 0.0


# ---------------------------------------------------------------- impact timing (crank-angle locked)

def firing_starts(phase_deg: np.ndarray, fs: float):
    """Times [s] at which each firing period starts and its length [s] (from the crank angle per sample)."""
    k = np.arange(int(phase_deg[-1] // FIRING_DEG) + 1)
    ts = np.arange(phase_deg.size) / fs
    starts = np.interp(k * FIRING_DEG, phase_deg, ts)
    ends = np.interp((k + 1) * FIRING_DEG, phase_deg, ts, right=np.nan)
    ok = np.isfinite(ends)
    return starts[ok], (ends - starts)[ok]


def rattle_events(pattern: str, starts: np.ndarray, periods: np.ndarray, rng: np.random.Generator, p: dict):
    """Impact times [s], impulses [relative] and flanks (0/1) of a firing-locked rattle pattern.

    ``p``: occupancy, jitter (fraction of the period), sd (lognormal impulse scatter), phase (fraction of the
    period), and for "double" phase2; for "chatter" restitution, gap_s (first bounce interval), sides (1 or 2).
    """
    T, A, F = [], [], []
    occupied = rng.random(starts.size) < p["occupancy"]
    for s, per, occ in zip(starts, periods, occupied):
        if not occ:
            continue
        if pattern == "single":
            hits = [(p["phase"], 0)]
        elif pattern == "double":
            hits = [(p["phase"], 0), (p["phase2"], 1)]
        else:
            hits = [(p["phase"], 0)] + ([(p["phase2"], 1)] if p["sides"] == 2 else [])
        for ph, flank in hits:
            t0 = s + (ph + rng.normal(0.0, p["jitter"])) * per
            a0 = rng.lognormal(0.0, p["sd"])
            if pattern != "chatter":
                T.append(t0), A.append(a0), F.append(flank)
                continue
            # bounce on a flank under a steady relative acceleration: each rebound leaves with e times the
            # approach speed, so the next flight (and the next impulse) is e times the last one
            m = int(rng.integers(2, 6))
            e = p["restitution"]
            gap, tt, aa = p["gap_s"], t0, a0
            for j in range(m):
                if tt - t0 > 0.6 * per:
                    break
                T.append(tt), A.append(aa), F.append(flank)
                tt += gap
                gap *= e
                aa *= e
                if gap < 2e-4:
                    break
    return np.array(T), np.array(A), np.array(F, dtype=int)


# ---------------------------------------------------------------- impulse responses (from the physics)

def housing_ir(rng: np.random.Generator, fs: float, n_modes: int | None = None, f_lo: float = 800.0,
               f_hi: float = 7000.0, zeta: tuple[float, float] = (0.005, 0.03), pulse_s=None, stage=None,
               length_s: float = 0.25):
    """Sound pressure per impulse: velocity of 3-8 housing modes (random f, damping, weight, sign) driven by a
    half-sine contact pulse, optionally through the shaft/bearing stage T(s) = wb^2/(s^2 + 2 zb wb s + wb^2).

    Each mode: x'' + 2 z w x' + w^2 x = F/M; its velocity response to a unit impulse is
    exp(-z w t) (cos wd t - z/sqrt(1-z^2) sin wd t).  Returns (ir, info).
    """
    from scipy.signal import bilinear, lfilter

    k = int(rng.integers(3, 9)) if n_modes is None else n_modes
    top = min(f_hi, 0.45 * fs)
    f = np.exp(rng.uniform(np.log(f_lo), np.log(top), k))
    z = rng.uniform(*zeta, k)
    w = rng.lognormal(0.0, 0.5, k) * rng.choice([-1.0, 1.0], k)
    n = int(length_s * fs)
    t = np.arange(n) / fs
    ir = np.zeros(n)
    for fk, zk, wk in zip(f, z, w):
        om = 2 * np.pi * fk
        wd = om * np.sqrt(1 - zk * zk)
        ir += wk * np.exp(-zk * om * t) * (np.cos(wd * t) - zk / np.sqrt(1 - zk * zk) * np.sin(wd * t))
    tau = rng.uniform(40e-6, 150e-6) if pulse_s is None else pulse_s
    m = max(1, int(round(tau * fs)))
    pulse = np.sin(np.pi * (np.arange(m) + 0.5) / m)
    ir = np.convolve(ir, pulse / pulse.sum())[:n]
    info = dict(modes_Hz=f.round(1).tolist(), damping=z.round(4).tolist(), pulse_us=round(tau * 1e6, 1))
    if stage is not None:
        fb, zb = stage
        wb = 2 * np.pi * fb
        b, a = bilinear([wb * wb], [1.0, 2 * zb * wb, wb * wb], fs)
        ir = lfilter(b, a, ir)
        info["stage_Hz"], info["stage_damping"] = round(fb, 1), round(zb, 3)
    return ir, info


def tick_ir(rng: np.random.Generator, fs: float, length_s: float = 0.1):
    """ONE narrow resonance (an injector or valve tick): a single mode 1.5-6 kHz, damping 0.3-1 %."""
    f = float(np.exp(rng.uniform(np.log(1500.0), np.log(min(6000.0, 0.4 * fs)))))
    z = float(rng.uniform(0.003, 0.01))
    t = np.arange(int(length_s * fs)) / fs
    om = 2 * np.pi * f
    return np.exp(-z * om * t) * np.sin(om * np.sqrt(1 - z * z) * t), dict(modes_Hz=[round(f, 1)], damping=[z])


def render(times: np.ndarray, amps: np.ndarray, flanks: np.ndarray, irs, n: int, fs: float) -> np.ndarray:
    """Sum of impulse responses at the impact times (nearest sample); ``irs[flank]`` per flank."""
    from scipy.signal import oaconvolve

    y = np.zeros(n)
    for fl, ir in enumerate(irs):
        sel = flanks == fl
        if not np.any(sel):
            continue
        train = np.zeros(n)
        i = np.round(times[sel] * fs).astype(int)
        ok = (i >= 0) & (i < n)
        np.add.at(train, i[ok], amps[sel][ok])
        y += oaconvolve(train, ir)[:n]
    return y


def band_power(x: np.ndarray, fs: float, band=BAND_HZ) -> float:
    """Mean-square of ``x`` in the band [Hz] (FFT band power, Parseval)."""
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(x.size, 1.0 / fs)
    sel = (f >= band[0]) & (f <= min(band[1], 0.5 * fs))
    return float(2.0 * np.sum(np.abs(X[sel]) ** 2) / x.size ** 2)


# ---------------------------------------------------------------- one case

def make_case(family: str, seed: int, backgrounds: list[dict], domain: bool = True) -> dict:
    """A case: background excerpt, the added signal, the mix at its band SNR, and what was drawn.

    Returns dict(x=mix, fs, background, added, times, amps, flanks, phase (crank angle per sample), params).
    """
    rng = np.random.default_rng(seed)
    bg = backgrounds[int(rng.integers(0, len(backgrounds)))]
    dur = float(rng.uniform(10.0, 20.0))
    x, fs, phase, start = excerpt(bg, rng, dur)
    n = x.size
    starts, periods = firing_starts(phase, fs)
    snr = float(rng.uniform(-3.0, 9.0))
    prm: dict = dict(family=family, background=bg["name"], duration_s=round(n / fs, 2), start_s=start, seed=seed,
                     rpm_true=float(np.median(np.diff(phase)) * fs / 6.0))
    times = amps = flanks = np.zeros(0)
    added = np.zeros(n)
    if family in POSITIVE:
        p = dict(occupancy=rng.uniform(0.6, 1.0), jitter=rng.uniform(0.01, 0.05), sd=rng.uniform(0.2, 0.6),
                 phase=rng.uniform(0.0, 1.0))
        p["phase2"] = (p["phase"] + 0.5 + rng.uniform(-0.1, 0.1)) % 1.0
        p["restitution"] = rng.uniform(0.3, 0.7)
        p["gap_s"] = rng.uniform(0.002, 0.006)
        p["sides"] = int(rng.integers(1, 3))
        stage = (rng.uniform(300, 700), rng.uniform(0.05, 0.2)) if rng.random() < 0.5 else None
        ir_a, info = housing_ir(rng, fs, stage=stage)
        ir_b = -ir_a * rng.lognormal(0.0, 0.2)  # the opposite flank: the force reverses
        times, amps, flanks = rattle_events(family, starts, periods, rng, p)
        added = render(times, amps, flanks, (ir_a, ir_b), n, fs)
        prm.update({k: float(v) if isinstance(v, float) else v for k, v in p.items()}, **info)
    elif family in ("tick_firing", "tick_cycle"):
        per_cycle = family == "tick_cycle"
        ph = rng.uniform(0.0, 1.0)
        jit = rng.uniform(0.001, 0.004)
        sd = rng.uniform(0.03, 0.06)
        step = CYLINDERS if per_cycle else 1
        s0 = int(rng.integers(0, step))
        st, pe = starts[s0::step], periods[s0::step] * step
        times = st + (ph + rng.normal(0, jit, st.size)) * pe / step
        amps = rng.lognormal(0.0, sd, st.size)
        flanks = np.zeros(st.size, dtype=int)
        ir, info = tick_ir(rng, fs)
        added = render(times, amps, flanks, (ir,), n, fs)
        prm.update(per="cycle" if per_cycle else "firing", phase=float(ph), jitter=float(jit), sd=float(sd), **info)
    elif family == "sparse":
        rate = rng.uniform(0.1, 1.0)
        k = max(1, rng.poisson(rate * n / fs))
        times = np.sort(rng.uniform(0.05, n / fs - 0.3, k))
        amps = rng.lognormal(0.0, 0.4, k)
        flanks = np.zeros(k, dtype=int)
        stage = (rng.uniform(300, 700), rng.uniform(0.05, 0.2)) if rng.random() < 0.5 else None
        ir, info = housing_ir(rng, fs, stage=stage)
        added = render(times, amps, flanks, (ir,), n, fs)
        prm.update(rate_per_s=float(rate), n_impulses=int(k), **info)
    pb = band_power(x, fs)
    if family == "sparse":
        # as loud per impulse as a one-per-firing train of them at this band SNR
        e_ir = band_power(np.concatenate([ir, np.zeros(max(0, n - ir.size))])[:n], fs) * n / fs
        f_fire = 1.0 / float(np.median(periods))
        g = math.sqrt(pb * 10 ** (snr / 10) / (e_ir * math.exp(2 * 0.4 ** 2) * f_fire))
    elif family != "raw":
        g = math.sqrt(pb * 10 ** (snr / 10) / band_power(added, fs))
    else:
        g = 0.0
    added = added * g
    prm["band_snr_dB"] = snr if family != "raw" else None
    prm["n_impacts"] = int(times.size)
    mix = x + added
    prm["fs_out"], prm["clipped"] = int(fs), False
    if domain:
        u = rng.random()
        if u < 0.2 or u < 0.4:
            from scipy.signal import resample_poly

            target = 16000 if u < 0.2 else 8000
            g_ = math.gcd(int(fs), target)
            mix = resample_poly(mix, target // g_, int(fs) // g_)
            prm["fs_out"] = target
        peak = float(np.max(np.abs(mix))) or 1.0
        if rng.random() < 0.15:
            mix = np.clip(mix * 10 ** (rng.uniform(2, 6) / 20) / peak, -1.0, 1.0)
            prm["clipped"] = True
        else:
            mix = mix * 10 ** (rng.uniform(-20, -1) / 20) / peak
    else:
        prm["gain"] = 0.5 / (float(np.max(np.abs(mix))) or 1.0)
        mix = mix * prm["gain"]
    return dict(x=mix, fs=prm["fs_out"], background=x, added=added, times=times, amps=amps, flanks=flanks,
                phase=phase, starts=starts, periods=periods, params=prm, y=int(family in POSITIVE))


def write_wav(path: Path, x: np.ndarray, fs: float) -> None:
    """16-bit PCM WAV (values are in full scale units, |x| <= 1)."""
    import soundfile as sf

    sf.write(str(path), np.clip(x, -1.0, 1.0 - 1.0 / 32768), int(fs), subtype="PCM_16")


# ---------------------------------------------------------------- analysis

def _verdict(path: Path, args: list | None = None) -> dict:
    import warnings

    import rattlediag

    kw: dict = {}
    a = list(args or [])
    while a:
        flag, val = a.pop(0), a.pop(0)
        key = flag.lstrip("-").replace("-", "_")
        if key == "sample_rate":
            kw["fs"] = float(val)
        elif key == "channel":
            kw["channel"] = int(val) if val.isdigit() else val
        else:
            kw[key] = val
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            d = rattlediag.analyze(str(path), **kw).to_dict()
        except Exception as exc:  # noqa: BLE001 - a failure is a result of the judged code, reported as such
            return dict(error=f"{type(exc).__name__}: {exc}")
    r, rat = d["rpm"], d["rattle"]
    feats = rat.get("features") or {}
    return dict(detected=bool(rat["detected"]), probability=float(rat["probability"]), reason=rat.get("reason"),
                impacts_found=feats.get("n_impacts"),
                evidence=rat.get("evidence"), locked=rat.get("locked"), rpm=r.get("median"),
                rpm_reliable=r.get("reliable"), impacts_per_s=rat.get("impacts_per_s"))


def run_case(family: str, seed: int, folder: str, keep: bool = False) -> dict:
    """Generate, write and analyse one case (a worker's job)."""
    bgs = _backgrounds_cached()
    c = make_case(family, seed, bgs)
    path = Path(folder) / f"{family}_{seed}.wav"
    write_wav(path, c["x"], c["fs"])
    v = _verdict(path)
    if not keep:
        path.unlink()
    return dict(c["params"], y=c["y"], **v)


def run_real(entry: dict, real: str) -> dict:
    """Analyse one real file of expected.json with its arguments."""
    v = _verdict(Path(real) / entry["path"], entry.get("args", []))
    return dict(family="real", background=entry["path"], y=0, **v)


_BG = None


def _backgrounds_cached():
    global _BG
    if _BG is None:
        _BG = load_backgrounds(REAL)
    return _BG


# ---------------------------------------------------------------- report

def _median(v: list) -> float | None:
    return float(np.median(v)) if v else None


def _snr_bin(snr: float) -> str:
    lo = 3 * math.floor(snr / 3)
    return f"{lo:+d}..{lo + 3:+d}"


def summarise(rows: list[dict]) -> dict:
    """Per-family rates, reliability table over all cases, breakdowns of the positives."""
    ok = [r for r in rows if "error" not in r]
    fam = {}
    for f in FAMILIES + ("real",):
        rs = [r for r in ok if r["family"] == f]
        if not rs:
            continue
        det = [r["detected"] for r in rs]
        pr = [r["probability"] for r in rs]
        right = [r for r in rs if r.get("rpm_true") and r.get("rpm")
                 and abs(r["rpm"] / r["rpm_true"] - 1) <= 0.05]
        idle = [r["detected"] for r in rs if r.get("rpm_true") and r["rpm_true"] <= IDLE_RPM]
        reasons: dict = {}
        for r in rs:
            reasons[str(r.get("reason"))] = reasons.get(str(r.get("reason")), 0) + 1
        fam[f] = dict(n=len(rs), y=int(f in POSITIVE), detected=int(sum(det)), rate=float(np.mean(det)),
                      n_idle=len(idle), rate_idle=float(np.mean(idle)) if idle else None,
                      reasons=dict(sorted(reasons.items(), key=lambda kv: -kv[1])),
                      mean_p=float(np.mean(pr)), median_p=float(np.median(pr)),
                      rpm_right=len(right) / len(rs) if f != "real" else None,
                      rpm_reliable=float(np.mean([bool(r.get("rpm_reliable")) for r in rs])),
                      impact_recall=_median([r["impacts_found"] / r["n_impacts"] for r in rs
                                             if r.get("n_impacts") and r.get("impacts_found") is not None])
                      if f in POSITIVE else None,
                      errors=sum(1 for r in rows if r["family"] == f and "error" in r))
    bins = np.linspace(0, 1, 11)
    rel = []
    p = np.array([r["probability"] for r in ok])
    y = np.array([r["y"] for r in ok])
    for lo, hi in zip(bins[:-1], bins[1:]):
        sel = (p >= lo) & ((p < hi) | (hi == 1.0))
        rel.append(dict(bin=f"{lo:.1f}-{hi:.1f}", n=int(sel.sum()), fraction_true=float(y[sel].mean()) if sel.any()
                        else None, mean_p=float(p[sel].mean()) if sel.any() else None))
    ece = sum(b["n"] * abs(b["fraction_true"] - b["mean_p"]) for b in rel if b["n"]) / max(1, len(ok))
    pos = [r for r in ok if r["y"] == 1]
    brk = {}
    for key, fn in (("background", lambda r: r["background"]),
                    ("band_snr_dB", lambda r: _snr_bin(r["band_snr_dB"])),
                    ("stage", lambda r: "stage" if "stage_Hz" in r else "direct"),
                    ("fs_out", lambda r: str(int(r["fs_out"]))),
                    ("clipped", lambda r: str(r["clipped"]))):
        d: dict = {}
        for r in pos:
            d.setdefault(fn(r), []).append(r["detected"])
        brk[key] = {k: dict(n=len(v), rate=float(np.mean(v))) for k, v in sorted(d.items())}
    neg = [r for r in ok if r["y"] == 0 and r["family"] != "real"]
    dn: dict = {}
    for r in neg:
        dn.setdefault(r["background"], []).append(r["detected"])
    tp = sum(r["detected"] for r in pos)
    fp = sum(r["detected"] for r in ok if r["y"] == 0)
    return dict(families=fam, reliability=rel, brier=float(np.mean((p - y) ** 2)) if ok else None, ece=ece,
                recall=tp / max(1, len(pos)), precision=tp / max(1, tp + fp) if tp + fp else None,
                positives_by=brk, negatives_fp_by_background={k: dict(n=len(v), rate=float(np.mean(v)))
                                                              for k, v in sorted(dn.items())})


def format_table(s: dict) -> str:
    """The per-family table and the reliability table as text."""
    lines = ["family       y    n  detected  rate   idle (n)    mean p  median p  rpm right  rpm reliable"]
    for f, d in s["families"].items():
        rr = "-" if d["rpm_right"] is None else f"{d['rpm_right']:.2f}"
        ri = "   -     " if d.get("rate_idle") is None else f"{d['rate_idle']:.2f} ({d['n_idle']:>3})"
        lines.append(f"{f:<11} {d['y']:>2} {d['n']:>4}  {d['detected']:>8}  {d['rate']:.2f}   {ri}  {d['mean_p']:.3f}"
                     f"   {d['median_p']:.3f}     {rr:>5}      {d['rpm_reliable']:.2f}")
    lines.append(f"recall {s['recall']:.2f}, precision "
                 f"{'-' if s['precision'] is None else format(s['precision'], '.2f')}, Brier {s['brier']:.3f}, "
                 f"ECE {s['ece']:.3f}")
    lines.append("reliability: bin  n  fraction true")
    for b in s["reliability"]:
        ft = "-" if b["fraction_true"] is None else f"{b['fraction_true']:.2f}"
        lines.append(f"  {b['bin']}  {b['n']:>4}  {ft}")
    for key, d in s["positives_by"].items():
        lines.append(f"positives by {key}: " + ", ".join(f"{k} {v['rate']:.2f} ({v['n']})" for k, v in d.items()))
    lines.append("impact recall (median found/true impacts): " + ", ".join(
        f"{f} {d['impact_recall']:.2f}" for f, d in s["families"].items() if d.get("impact_recall") is not None))
    for f, d in s["families"].items():
        lines.append(f"reasons {f}: " + ", ".join(f"{k} {v}" for k, v in d.get("reasons", {}).items()))
    lines.append("negatives' false positives by background: " + ", ".join(
        f"{k} {v['rate']:.2f} ({v['n']})" for k, v in s["negatives_fp_by_background"].items()))
    return "\n".join(lines)


def format_compare(old: list[dict], new: list[dict]) -> str:
    """Per family: detection rate before and after on the cases both runs share (family, seed or file), and how
    many cases turned detected (gained) or not detected (lost)."""
    key = lambda r: (r["family"], r.get("seed", r.get("background")))  # noqa: E731
    before = {key(r): r for r in old if "error" not in r}
    lines = ["family       y  shared  before  after  gained  lost  mean p before -> after"]
    for f in FAMILIES + ("real",):
        pairs = [(before[key(r)], r) for r in new if r["family"] == f and "error" not in r and key(r) in before]
        if not pairs:
            continue
        b = [a["detected"] for a, _ in pairs]
        a_ = [c["detected"] for _, c in pairs]
        gained = sum(1 for x, y in zip(b, a_) if y and not x)
        lost = sum(1 for x, y in zip(b, a_) if x and not y)
        lines.append(f"{f:<11} {int(f in POSITIVE):>2} {len(pairs):>6}  {np.mean(b):.2f}    {np.mean(a_):.2f}  "
                     f"{gained:>6}  {lost:>4}"
                     f"  {np.mean([p['probability'] for p, _ in pairs]):.3f} -> "
                     f"{np.mean([c['probability'] for _, c in pairs]):.3f}")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=910000, help="first seed (cases: seed + 1000 * family + i)")
    ap.add_argument("--n", type=int, default=100, help="cases per family")
    ap.add_argument("--jobs", type=int, default=2, help="joblib workers")
    ap.add_argument("--out", type=Path, default=None, help="write the report (JSON) here")
    ap.add_argument("--quick", action="store_true", help="3 cases per family, no real files (a smoke run)")
    ap.add_argument("--keep", type=Path, default=None, help="keep the WAV files in this folder")
    ap.add_argument("--compare", type=Path, default=None,
                    help="an earlier --out report of the same seeds: per-family rates before/after, flips")
    args = ap.parse_args(argv)
    if not REAL.is_dir():
        print(f"skipped: {REAL.relative_to(REPO.parent)} is absent (the real recordings are needed)")
        return 0
    n = 3 if args.quick else args.n
    from joblib import Parallel, delayed

    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="eval_verdict_real_") as tmp:
        folder = str(args.keep) if args.keep else tmp
        os.makedirs(folder, exist_ok=True)
        jobs = [delayed(run_case)(f, args.seed + 1000 * i + k, folder, args.keep is not None)
                for k in range(n) for i, f in enumerate(FAMILIES)]
        if not args.quick:
            exp = json.loads((REAL / "expected.json").read_text())
            jobs += [delayed(run_real)(e, str(REAL)) for e in exp["files"]]
        rows = Parallel(n_jobs=args.jobs, batch_size=1)(jobs)
    s = summarise(rows)
    wall = time.perf_counter() - t0
    print(f"== rattle verdict on real backgrounds: {n} cases per family, seeds {args.seed}.., {args.jobs} jobs, "
          f"{wall:.0f} s ==")
    print(format_table(s))
    reals = [r for r in rows if r["family"] == "real"]
    if reals:
        print("real non-rattle files: " + ", ".join(
            f"{Path(r['background']).name} {'DETECTED' if r.get('detected') else 'no'} "
            f"p={r.get('probability', float('nan')):.2f}" for r in reals))
    if args.compare:
        print(format_compare(json.loads(args.compare.read_text())["cases"], rows))
    errs = [r for r in rows if "error" in r]
    for r in errs:
        print(f"error: {r['family']} {r.get('seed')}: {r['error']}")
    if args.out:
        doc = dict(args=dict(seed=args.seed, n=n, jobs=args.jobs, quick=args.quick), wall_s=wall, summary=s,
                   cases=rows)
        tmp_out = args.out.with_suffix(args.out.suffix + ".tmp")
        tmp_out.write_text(json.dumps(doc, indent=1, default=float))
        os.replace(tmp_out, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
