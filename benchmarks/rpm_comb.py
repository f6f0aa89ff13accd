"""The tacholess speed under a strong, coherent combustion comb (a repeated burst per firing).

A diesel's combustion clatter repeats from firing to firing: each cylinder's burst is nearly the same waveform every
cycle, shifted by the firing's own timing scatter (0.5-1 deg CA) and scaled by a few per cent.  The sum is nearly
periodic, so its spectrum is a dense comb of harmonics of the firing frequency (of the cycle frequency where the
cylinders' bursts differ) inside the burst's band.  This script builds such engines from that physics
(:func:`comb_case`), runs the tacholess estimator on them and reports how often the median speed is wrong (not within
5 %) and what ratio it reads.

Run:  .venv/bin/python benchmarks/rpm_comb.py                      (the grid: 600-1000 rpm, 3/4/6 cylinders,
                                                                    16/48 kHz, bands 300-900 and 300-2500 Hz)
      .venv/bin/python benchmarks/rpm_comb.py --seeds 2 --quick    (a smaller grid)
"""

from __future__ import annotations

import argparse
import math
import sys
import time

import numpy as np


def comb_case(seed: int, *, rpm: float = 800.0, cylinders: int = 4, strokes: int = 4, fs: float = 16000.0,
              duration_s: float = 8.0, band_Hz: tuple[float, float] = (300.0, 900.0), comb_db: float = 6.0,
              timing_sd_deg: float = 0.7, amp_sd: float = 0.03, per_cylinder: bool = True,
              half_orders: float = 0.3, noise_db: float = -20.0, coherent: bool = True,
              speed_wander_sd: float = 1e-3, cylinder_factors=None):
    """An engine whose combustion is one repeated band-limited burst per cylinder.

    Parameters
    ----------
    seed : int
        Random seed (order phases and weights, the bursts' waveforms, the scatter, the noise).
    rpm : float
        Mean engine speed [rpm] (the crank follows a governor's wander of ``speed_wander_sd``, 0.1-1 Hz).
    cylinders, strokes : int
        Engine layout.
    fs : float
        Sample rate [Hz].
    duration_s : float
        Length [s].
    band_Hz : (float, float)
        Band of the burst waveform [Hz] (4th-order Butterworth band-pass of white noise).
    comb_db : float
        RMS of the combustion bursts relative to the RMS of the order lines [dB].
    timing_sd_deg : float
        Per-firing combustion timing scatter [deg CA] (a Gaussian clipped at 4 sd).
    amp_sd : float
        Per-firing relative amplitude scatter [-].
    per_cylinder : bool
        Each cylinder has its own waveform (else one waveform for every cylinder).
    half_orders : float
        Scale of the non-firing orders (half and integer orders from imbalance, order 1) relative to the firing
        harmonics [-]; 0 gives a firing-only line spectrum.
    noise_db : float
        Broadband noise RMS relative to the total engine RMS [dB].
    coherent : bool
        False: a fresh noise burst every firing (the generators' combustion as it was), for comparison.
    speed_wander_sd : float
        Relative speed wander [-].
    cylinder_factors : sequence of float, optional
        Strength of each cylinder's burst (e.g. 0 for a dead cylinder); default 1 + 5 % scatter.

    Returns
    -------
    x, fs, t, rpm_t : signal, rate, times [s], true speed per sample [rpm]
    """
    from scipy.signal import butter, sosfilt

    from rattlediag.testing.synth import _wander_lag, firing_times

    rng = np.random.default_rng(seed)
    n = int(round(duration_s * fs))
    t = np.arange(n) / fs
    eps, lag = _wander_lag(t, speed_wander_sd, (0.1, 1.0), rng) if speed_wander_sd > 0 else (np.zeros(n), np.zeros(n))
    tw = t + lag
    rpm_t = rpm * (1.0 + eps)
    theta = 2 * math.pi / 60 * rpm * tw
    fo = cylinders / (strokes / 2.0)
    step = 0.5 if strokes == 4 else 1.0
    # order lines: the firing harmonics falling with order, other integer and half orders weaker (imbalance,
    # order 1 from the valve train / exhaust)
    lines = np.zeros(n)
    for k in range(1, int(round(12 / step)) + 1):
        o = k * step
        r = o / fo
        if abs(r - round(r)) < 1e-9:
            a = rng.uniform(0.5, 1.0) * r ** -rng.uniform(0.5, 1.2)
        else:
            a = half_orders * rng.uniform(0.2, 1.0) * o ** -rng.uniform(0.3, 1.0)
        lines += a * np.cos(o * theta + rng.uniform(0, 2 * math.pi))
    # combustion: one burst per firing at its own (scattered) timing
    fire = firing_times(theta, fs, fo, 0.0)
    dz = np.clip(rng.standard_normal(fire.size), -4, 4) * timing_sd_deg
    fire = fire + dz / (6.0 * rpm)
    cyl = np.arange(fire.size) % cylinders
    n_w = int(0.03 * fs)
    tk = np.arange(n_w) / fs
    env = (1 - np.exp(-tk / 5e-4)) * np.exp(-tk / 3e-3)
    sos = butter(4, [band_Hz[0], min(band_Hz[1], 0.45 * fs)], btype="band", fs=fs, output="sos")
    n_pad = 1 << int(math.ceil(math.log2(n_w + 64)))
    freqs = np.fft.rfftfreq(n_pad, 1 / fs)

    def waveform():
        w = sosfilt(sos, rng.standard_normal(n_w + 2000))[2000:] * env
        return np.fft.rfft(w, n_pad)

    W = [waveform() for _ in range(cylinders if per_cylinder else 1)]
    fac = (1.0 + 0.05 * rng.standard_normal(cylinders)) if cylinder_factors is None else np.asarray(cylinder_factors, float)
    amp = (1.0 + amp_sd * rng.standard_normal(fire.size)) * fac[cyl]
    c = np.zeros(n + n_pad)
    for i, tf in enumerate(fire):
        k0 = int(math.floor(tf * fs))
        if not 0 <= k0 < n:
            continue
        frac = tf * fs - k0
        Wi = W[cyl[i] % len(W)] if coherent else waveform()
        c[k0 : k0 + n_pad] += amp[i] * np.fft.irfft(Wi * np.exp(-2j * math.pi * freqs * frac / fs), n_pad)
    c = c[:n]
    rl = np.sqrt(np.mean(lines**2))
    x = lines + c / (np.sqrt(np.mean(c**2)) + 1e-30) * rl * 10 ** (comb_db / 20)
    x = x + rng.standard_normal(n) * np.sqrt(np.mean(x**2)) * 10 ** (noise_db / 20)
    return x, fs, t, rpm_t


def estimate(x, fs, cylinders, strokes, **kw):
    """The estimator as ``analyze`` calls it (decimated to the analysis rate first)."""
    from rattlediag.analysis._blocks import Decimator, decimation_factor
    from rattlediag.analysis.rpm import estimate_rpm

    q = decimation_factor(fs)
    return estimate_rpm(Decimator(fs, q)(x), fs / q, cylinders=cylinders, strokes=strokes, **kw)


def grid(quick: bool = False):
    speeds = (600.0, 800.0, 1000.0) if quick else (600.0, 700.0, 800.0, 900.0, 1000.0)
    layouts = ((3, 4), (4, 4), (6, 4), (2, 2))
    rates = (16000.0,) if quick else (16000.0, 48000.0)
    bands = ((300.0, 900.0), (300.0, 2500.0))
    for rpm in speeds:
        for cyl, st in layouts:
            for fs in rates:
                for band in bands:
                    yield dict(rpm=rpm, cylinders=cyl, strokes=st, fs=fs, band_Hz=band)


def run(seeds: int, quick: bool, coherent: bool = True, comb_db=(0.0, 10.0), verbose=False):
    rows = []
    for i, g in enumerate(grid(quick)):
        for s in range(seeds):
            seed = 1000 * i + s
            rng = np.random.default_rng([seed, 77])
            kw = dict(g, comb_db=float(rng.uniform(*comb_db)), timing_sd_deg=float(rng.uniform(0.5, 1.0)),
                      amp_sd=float(rng.uniform(0.02, 0.05)), per_cylinder=bool(rng.random() < 0.5),
                      half_orders=float(rng.choice([0.0, 0.3, 0.6])), coherent=coherent)
            x, fs, t, r = comb_case(seed, duration_s=8.0, **kw)
            tr = estimate(x, fs, g["cylinders"], g["strokes"])
            ratio = float(np.median(tr.rpm) / np.median(r))
            conf = float(np.median(tr.confidence))
            rows.append((kw, ratio, conf, tr.reliable))
            if verbose:
                print(f"seed {seed:6d} {g['rpm']:6.0f} {g['cylinders']}c/{g['strokes']}s {g['fs'] / 1000:4.0f}k "
                      f"{g['band_Hz'][0]:.0f}-{g['band_Hz'][1]:.0f} comb {kw['comb_db']:+5.1f} dB "
                      f"sd {kw['timing_sd_deg']:.2f} half {kw['half_orders']:.1f} percyl {int(kw['per_cylinder'])}: "
                      f"ratio {ratio:6.3f} conf {conf:.2f} rel {tr.reliable}", flush=True)
    return rows


def report(rows, label):
    wrong = [r for r in rows if abs(r[1] - 1) > 0.05]
    print(f"\n== {label}: {len(wrong)} of {len(rows)} wrong (median speed not within 5 %) ==")
    rel_wrong = sum(1 for r in wrong if r[3])
    print(f"wrong and reliable: {rel_wrong}")
    if wrong:
        rat = np.array([r[1] for r in wrong])
        vals, cnt = np.unique(np.round(rat, 1), return_counts=True)
        print("ratios read: " + ", ".join(f"{v:.1f}x ({c})" for v, c in zip(vals, cnt)))
    for key in ("cylinders", "fs", "band_Hz", "rpm"):
        by = {}
        for kw, ratio, conf, rel in rows:
            by.setdefault(str(kw[key] if key != "cylinders" else f"{kw['cylinders']}c/{kw['strokes']}s"),
                          []).append(abs(ratio - 1) > 0.05)
        print(f"wrong by {key}: " + ", ".join(f"{k} {sum(v)}/{len(v)}" for k, v in by.items()))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--incoherent", action="store_true", help="also run the fresh-noise bursts (control)")
    ap.add_argument("-v", "--verbose", action="store_true")
    args = ap.parse_args(argv)
    t0 = time.time()
    rows = run(args.seeds, args.quick, verbose=args.verbose)
    report(rows, "coherent combustion comb")
    if args.incoherent:
        report(run(args.seeds, args.quick, coherent=False, verbose=args.verbose), "fresh noise per firing (control)")
    print(f"\n{time.time() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
