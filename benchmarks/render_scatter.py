"""Impact-timing scatter of rendered rattle with and without the driver's per-firing scatter.

Run:  .venv/bin/python benchmarks/render_scatter.py [--seeds 2] [--duration 4]

For each speed, drag torque and seed, the rattle alone is rendered (``write_render``, impact
model, 16 kHz, no engine noise) twice: with ``[impact.scatter]`` at its defaults
(docs/physics.md#driver-scatter) and with all its sds at 0 (the periodic driver).  Each render is
analysed as the classifier's training does (``analyze_array``, speed-free on, pa_per_unit 1) and
the rattle features' ``timing_scatter`` (the impacts' cycle-to-cycle timing scatter [firing
periods]) and ``timing_triples`` are printed with the rendered A-weighted rattle level, the
impact rate, the verdict's reason and the wall time of the render, so that the change the
scatter makes is read in one run.  The model's own impact times give the scatter without the
detector: the sd over impacts of the phase change from one firing to the next, of the first impact
of each firing [firing periods].

Measured (main 0dad9f7, ``--seeds 3``, 4 speeds x 3 drags x 3 seeds, 77 s, nice 5, load ~2):
timing_scatter over renders with >= 20 triples, median [p25, p75]: scatter on 0.0291 [0.0229, 0.0366]
(36 renders), off 0.0493 [0.0015, 0.0510] (27; the three seeds are identical without scatter).
The periodic renders that read tick-like (off < 0.01: 650 rpm / 0.04 N m, 850 / 0.02, 850 / 0.04)
read 0.0008 without and 0.019-0.035 with scatter; the chaotic ones (750 rpm, 0.01-0.02 N m) stay
at 0.047-0.074; one low-drag case (650 / 0.01) reads 0.007-0.008 with scatter (its periodic render
had too few triples).  Rattle level on - off: median -0.08 dB, -0.75 .. +3.30 dB (the +3.3 dB:
850 rpm / 0.02 N m, where the scatter moves the gear off a fragile 650 impacts/s chatter orbit).
Render time on / off 1.13 (the model run, the synthesis unchanged).
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

import numpy as np


def model_phase_jitter(cfg, rpm, duration_s, scatter_seed):
    """sd of the first impact's phase change between consecutive firing periods [periods], from the model."""
    from rattlediag.models.run import run

    r = run(cfg, "impact", speed_rpm=rpm, duration_s=duration_s, scatter_seed=scatter_seed)
    ev = r.events[0]
    if len(ev) < 4:
        return float("nan")
    cyc = np.asarray(ev.extra["cycle"])
    ph = np.asarray(ev.extra["phase_rad"]) / (2 * math.pi)
    first = np.unique(cyc, return_index=True)[1]
    c, p = cyc[first], ph[first]
    ok = np.diff(c) == 1
    d = np.diff(p)[ok]
    d = (d + 0.5) % 1.0 - 0.5
    return float(np.std(d)) if d.size > 3 else float("nan")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--duration", type=float, default=4.0)
    args = ap.parse_args()
    from rattlediag import config
    from rattlediag.analysis.pipeline import analyze_array
    from rattlediag.analysis.io import read_signal
    from rattlediag.jobs.render import write_render

    base = config.default()
    off = base
    for k in ("amplitude_sd", "cylinder_sd", "timing_sd_deg"):
        off = config.replace(off, f"impact.scatter.{k}", 0.0)
    from rattlediag.analysis.rattle import TICK_MIN_TRIPLES

    with tempfile.TemporaryDirectory() as d:  # JIT / cache load of both paths before any timing
        for i, c in enumerate((base, off)):
            write_render(Path(d) / f"w{i}.wav", c, model="impact", duration_s=0.2, fs=16000.0, engine_noise=False)
    print(f"{'rpm':>4s} {'drag':>6s} {'seed':>4s} | {'scat':>4s} {'timing_scatter':>14s} {'triples':>7s} "
          f"{'model jitter':>12s} {'L_A dB':>7s} {'imp/s':>6s} {'reason':>12s} {'t_render s':>10s}")
    rows = []
    for rpm in (650.0, 750.0, 850.0, 950.0):
        for drag in (0.01, 0.02, 0.04):
            for seed in range(args.seeds):
                for tag, cfg0 in (("on", base), ("off", off)):
                    cfg = config.replace(cfg0, "loose_gears.0.drag_torque_Nm", drag)
                    with tempfile.TemporaryDirectory() as d:
                        w = Path(d) / "r.wav"
                        t0 = time.perf_counter()
                        side = write_render(w, cfg, model="impact", speed_rpm=rpm, duration_s=args.duration,
                                            fs=16000.0, engine_noise=False, seed=seed)
                        t_r = time.perf_counter() - t0
                        p, fs = read_signal(w)
                    res = analyze_array(p, fs, with_orders=False, pa_per_unit=1.0, speed_free=True)
                    f = res.features
                    v = res.verdict
                    jit = model_phase_jitter(cfg, rpm, args.duration, seed)
                    lvl = side["rendered_rattle_level_dBA"]
                    row = dict(rpm=rpm, drag=drag, seed=seed, tag=tag, ts=f.timing_scatter if f else float("nan"),
                               n=f.timing_triples if f else 0, jit=jit, lvl=lvl, ips=side["impacts_per_s"],
                               reason=getattr(v, "reason", "-"), t=t_r)
                    rows.append(row)
                    print(f"{rpm:4.0f} {drag:6.3f} {seed:4d} | {tag:>4s} {row['ts']:14.4f} {row['n']:7d} {jit:12.4f} "
                          f"{lvl if lvl is not None else float('nan'):7.1f} {row['ips']:6.1f} {row['reason']:>12s} "
                          f"{t_r:10.2f}", flush=True)
    print()
    print(f"summaries over renders whose timing_scatter rests on >= {TICK_MIN_TRIPLES} triples:")
    for tag in ("on", "off"):
        sel = [r for r in rows if r["tag"] == tag]
        ts = np.array([r["ts"] for r in sel if r["n"] >= TICK_MIN_TRIPLES])
        jit = np.array([r["jit"] for r in sel if np.isfinite(r["jit"])])
        print(f"scatter {tag:>3s}: timing_scatter median {np.median(ts):.4f} [p25 {np.percentile(ts, 25):.4f}, "
              f"p75 {np.percentile(ts, 75):.4f}] of {ts.size}; model jitter median {np.median(jit):.4f}; "
              f"reasons {sorted({r['reason'] for r in sel})}; render time {sum(r['t'] for r in sel):.1f} s")
    on = {(r["rpm"], r["drag"], r["seed"]): r for r in rows if r["tag"] == "on"}
    p1 = [(r, on[(r["rpm"], r["drag"], r["seed"])]) for r in rows if r["tag"] == "off"
          and r["n"] >= TICK_MIN_TRIPLES and r["ts"] < 0.01]
    if p1:
        print(f"tick-like periodic renders (off: timing_scatter < 0.01): {len(p1)}; off median "
              f"{np.median([a['ts'] for a, _ in p1]):.4f} -> on median {np.median([b['ts'] for _, b in p1]):.4f} "
              f"(on range {min(b['ts'] for _, b in p1):.4f} .. {max(b['ts'] for _, b in p1):.4f})")
    dl = [on[k]["lvl"] - r["lvl"] for r in rows if r["tag"] == "off" for k in [(r["rpm"], r["drag"], r["seed"])]
          if r["lvl"] is not None and on[k]["lvl"] is not None and np.isfinite(r["lvl"]) and np.isfinite(on[k]["lvl"])]
    if dl:
        print(f"rattle level on - off: median {np.median(dl):+.2f} dB, range {min(dl):+.2f} .. {max(dl):+.2f} dB "
              f"({len(dl)} pairs)")
    tn = sum(r["t"] for r in rows if r["tag"] == "on") / max(1e-9, sum(r["t"] for r in rows if r["tag"] == "off"))
    print(f"render time ratio on / off: {tn:.2f}")


if __name__ == "__main__":
    main()
