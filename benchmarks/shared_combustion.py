"""Rattle against its own combustion: the rattle-minus-burst timing scatter with and without shared combustions.

Run:  nice -n 5 .venv/bin/python benchmarks/shared_combustion.py [--seeds 2] [--duration 6] [--cost 3]

For each speed, drag torque and seed, the render's own sources (``rattlediag.jobs.render._sources``: the impact
model with its per-firing driver scatter, the engine noise with its per-firing scatter and governor wander, the
impacts on the engine's crank) are built with ``render.shared_combustion`` on and off, everything else at the
defaults (docs/physics.md#shared-combustion).  For the first impact of every forcing cycle the crank angle from the
combustion (burst: pressure maximum plus its timing draw) of the firing just before it is taken on the engine's
own crank; its standard deviation over the cycles [deg CA] is what a listener's "is the rattle locked to the
firing" hears, since a real rattle is driven by the actual combustion, not by the mean crank.  The rattle's own
timing (against the mean crank) is printed too: it is the same either way (the driver is never redrawn).

``--analyze``: each case is also rendered (rattle alone, then with its engine noise ``--engine-dB`` (default -12) re
the rattle's rendered A-weighted level, shared and independent; at 0 dB re the rattle the detector finds no impacts
in these renders, the lead's issue 12) and analysed as the classifier's training does (``analyze_array``,
speed-free); the detections and the rattle features' ``timing_scatter`` [firing periods] are compared.

``--cost N``: N interleaved pairs of whole renders (4 s, 16 kHz, rattle + engine noise, 800 rpm) with sharing on
and off; the ratio of the median wall times is printed (measured in the same run).

Measured (main 2523f6f, ``--seeds 2 --cost 5 --analyze``, 650-950 rpm x drag 0.01-0.06 N m x 2 seeds, nice 5, 84 s):
rattle-minus-burst sd over 32 cases, median [p25, p75]: shared 8.80 [2.74, 24.4] deg CA, independent 8.90 [3.12, 24.5]
(ratio 0.999 [0.974, 1.002]): the rattle's own dynamics (flights over several firings, chaos) scatter it by 1-60 deg,
far more than the 0.5-0.7 deg of the combustion.  Where the rattle is locked to its firing the sharing shows:
850 rpm / 0.04 N m 0.91 and 1.32 deg (independent 1.25, 1.63), 950 / 0.04 1.99 and 2.75 (2.48, 3.22); the sticking
rattle (800 rpm, 0.06 N m) 1.04 against 1.32, and with timing scatter only 0.199 against 0.860 deg (the driver moves
by 0.5 z, the burst by 0.7 z: 0.2 z; independent sqrt(0.5^2 + 0.7^2) = 0.86).  The rattle against the mean crank is
the same either way.  analyze (engine -12 dB re rattle): detected 11/32 shared, 12/32 independent, timing_scatter
median 0.0055 / 0.0042 (16 cases, median |difference| 0.0009), confidence median 0.839 both.  Render cost ratio
shared / independent 0.987 (4 s, 16 kHz, 5 interleaved pairs).
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np


def rattle_minus_burst(cfg):
    """(sd of the first impact's crank angle after its firing's burst, sd of its crank angle against the mean
    crank's firing TDC, cycles) [deg CA], from the render's sources."""
    from rattlediag.jobs.render import _sources

    run, eng, events, _ = _sources(cfg, None)
    ev = events[0]
    if len(ev) < 10:
        return float("nan"), float("nan"), 0
    nf = cfg.engine.cylinders
    deg = eng.spectrum_cycle_deg()
    u = eng.crank_cycles(ev.t_s)
    k = np.floor(run.events[0].t_s * eng.f_cyc * nf).astype(int)  # forcing cycle (nominal crank)
    _, first = np.unique(k, return_index=True)
    u = u[first]
    cs = np.arange(int(np.floor(u.min())) - 1, int(np.ceil(u.max())) + 2)
    actual, _ = eng.firing_crank_cycles(cs)
    nominal = (cs[:, None] + eng.firing_phases[None, :]).ravel()
    o = np.argsort(nominal)
    nominal, actual = nominal[o], actual.ravel()[o]
    j = np.searchsorted(nominal, u) - 1
    after_burst = (u - actual[j]) * deg
    after_mean = (u - nominal[j]) * deg
    return float(np.std(after_burst)), float(np.std(after_mean)), int(u.size)


def analysed(cfg, shared: bool, engine_dB: float):
    """(detected, timing_scatter, confidence) of the render with engine noise ``engine_dB`` re the rattle [dB(A)]."""
    from rattlediag import config
    from rattlediag.analysis.io import read_signal
    from rattlediag.analysis.pipeline import analyze_array
    from rattlediag.jobs.render import write_render

    with tempfile.TemporaryDirectory() as d:
        side = write_render(Path(d) / "r.wav", cfg, engine_noise=False)
        lvl = side["rendered_rattle_level_dBA"]
        if lvl is None or not np.isfinite(lvl):
            return False, float("nan"), float("nan")
        c = config.replace(cfg, "render.shared_combustion", shared)
        write_render(Path(d) / "m.wav", c, engine_noise=True, engine_noise_level_dBA=max(10.0, lvl + engine_dB))
        p, fs = read_signal(Path(d) / "m.wav")
    res = analyze_array(p, fs, with_orders=False, pa_per_unit=1.0, speed_free=True)
    f = res.features
    ok = f is not None and f.timing_triples > 0
    return bool(res.verdict.detected), float(f.timing_scatter) if ok else float("nan"), float(res.verdict.confidence)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--duration", type=float, default=6.0)
    ap.add_argument("--cost", type=int, default=3)
    ap.add_argument("--analyze", action="store_true")
    ap.add_argument("--engine-dB", type=float, default=-12.0)
    args = ap.parse_args()
    from rattlediag import config

    base = config.replace(config.default(), "render.duration_s", float(args.duration))
    base = config.replace(base, "render.sample_rate_Hz", 16000.0)
    print(f"{'rpm':>4s} {'drag':>5s} {'seed':>4s} {'cycles':>6s} | {'rattle-burst sd shared':>22s} "
          f"{'independent':>11s} | {'rattle-mean crank sd':>20s}")
    rows, ana = [], []
    for rpm in (650.0, 750.0, 850.0, 950.0):
        for drag in (0.01, 0.02, 0.04, 0.06):
            for seed in range(args.seeds):
                c = config.replace(base, "engine.speed_rpm", rpm)
                c = config.replace(c, "loose_gears.0.drag_torque_Nm", drag)
                c = config.replace(c, "render.seed", seed)
                on = rattle_minus_burst(c)
                off = rattle_minus_burst(config.replace(c, "render.shared_combustion", False))
                if on[2] < 20:
                    continue
                rows.append((on[0], off[0]))
                extra = ""
                if args.analyze:
                    a_on, a_off = analysed(c, True, args.engine_dB), analysed(c, False, args.engine_dB)
                    ana.append((a_on, a_off))
                    extra = (f" | detected {a_on[0]:d}/{a_off[0]:d} timing_scatter {a_on[1]:.4f}/{a_off[1]:.4f} "
                             f"confidence {a_on[2]:.3f}/{a_off[2]:.3f}")
                print(f"{rpm:4.0f} {drag:5.2f} {seed:4d} {on[2]:6d} | {on[0]:22.3f} {off[0]:11.3f} | "
                      f"{on[1]:9.3f} / {off[1]:.3f}{extra}", flush=True)
    if rows:
        a = np.array(rows)
        q = lambda x: f"{np.median(x):.3f} [{np.percentile(x, 25):.3f}, {np.percentile(x, 75):.3f}]"  # noqa: E731
        print(f"rattle-minus-burst sd [deg CA], median [p25, p75] over {len(rows)} cases: shared {q(a[:, 0])}, "
              f"independent {q(a[:, 1])}; ratio shared/independent {q(a[:, 0] / a[:, 1])}")
    # the rattle that sticks before every impact (its impacts move by the driver's shift exactly)
    c = config.replace(config.replace(base, "engine.speed_rpm", 800.0), "loose_gears.0.drag_torque_Nm", 0.06)
    on, off = rattle_minus_burst(c), rattle_minus_burst(config.replace(c, "render.shared_combustion", False))
    print(f"sticking rattle, 800 rpm, 0.06 N m ({on[2]} cycles): rattle-minus-burst sd shared {on[0]:.3f}, "
          f"independent {off[0]:.3f} deg CA; rattle against the mean crank {on[1]:.3f}")
    if ana:
        b = np.array([(x[0], y[0], x[1], y[1], x[2], y[2]) for x, y in ana], dtype=float)
        ok = np.isfinite(b[:, 2]) & np.isfinite(b[:, 3])
        print(f"analyze (engine {args.engine_dB:+.0f} dB re rattle): detected shared {int(b[:, 0].sum())}/{len(b)}, "
              f"independent {int(b[:, 1].sum())}/{len(b)}; timing_scatter median shared {np.median(b[ok, 2]):.4f}, "
              f"independent {np.median(b[ok, 3]):.4f}, median |difference| {np.median(np.abs(b[ok, 2] - b[ok, 3])):.4f} "
              f"({int(ok.sum())} cases); confidence median shared {np.median(b[:, 4]):.3f}, independent "
              f"{np.median(b[:, 5]):.3f}, median |difference| {np.median(np.abs(b[:, 4] - b[:, 5])):.3f}")
    if args.cost > 0:
        from rattlediag.jobs.render import write_render

        c = config.replace(config.default(), "engine.speed_rpm", 800.0)
        times = {True: [], False: []}
        with tempfile.TemporaryDirectory() as d:
            for sh in (True, False):  # warm-up (JIT, caches)
                write_render(Path(d) / "w.wav", config.replace(c, "render.shared_combustion", sh), duration_s=0.3,
                             fs=16000.0, force=True)
            for i in range(args.cost):
                for sh in (True, False) if i % 2 == 0 else (False, True):
                    t = time.perf_counter()
                    write_render(Path(d) / "w.wav", config.replace(c, "render.shared_combustion", sh),
                                 duration_s=4.0, fs=16000.0, force=True)
                    times[sh].append(time.perf_counter() - t)
        on_t, off_t = np.median(times[True]), np.median(times[False])
        print(f"render 4 s at 16 kHz with engine noise: shared {on_t:.3f} s, independent {off_t:.3f} s, "
              f"ratio {on_t / off_t:.3f} (median of {args.cost})")


if __name__ == "__main__":
    main()
