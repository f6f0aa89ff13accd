"""Benchmark: engine torque of 10,000 random cycles (scatter) at 1 deg resolution.

Vectorised path: rattlediag.engine.random_cycles_torque (numpy, one core).
Baseline measured in the same run: a naive loop over cycles and cylinders that
evaluates the indicator diagram of each cylinder's own cycle with
``indicator_pressure`` (numpy per cycle), on fewer cycles and scaled linearly.
Both paths are checked to give the same torque on the common cycles.

Run:  .venv/bin/python benchmarks/bench_engine.py [--cycles 10000] [--baseline-cycles 200]
"""

from __future__ import annotations

import os

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import math  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from rattlediag import config  # noqa: E402
from rattlediag.engine import (  # noqa: E402
    CycleParams,
    Geometry,
    cylinder_inertia_torque,
    draw_cycle_params,
    firing_angles_rad,
    indicator_pressure,
    random_cycles_torque,
)


def scattered_engine(cycles: int):
    e = config.default().engine
    v = dataclasses.replace(e.variation, seed=7, cycles=cycles, n_compression_sd=0.01, n_expansion_sd=0.02,
                            pressure_rise_ratio_sd=0.1)
    return dataclasses.replace(e, variation=v, resolution_deg=1.0)


def naive(e, d, n_cycles: int):
    """Loop over cycles and cylinders; each cylinder's own cycle evaluated from the diagram."""
    g = Geometry.from_config(e)
    phis = firing_angles_rad(e)
    n = 720
    th_cycle = np.arange(n) * (4 * math.pi / n)
    om = e.speed_rpm * 2 * math.pi / 60
    out = np.zeros(n_cycles * n)
    for j in range(n_cycles):
        th = th_cycle + j * 4 * math.pi
        for c in range(e.cylinders):
            psi = th - phis[c]
            k = np.mod(np.floor(psi / (4 * math.pi)).astype(int), d.n_compression.shape[0])
            for kk in np.unique(k):
                sel = k == kk
                p = CycleParams(e.intake_pressure_bar * 1e5, e.exhaust_pressure_bar * 1e5,
                                d.pressure_rise_ratio[kk, c], e.pre_expansion_ratio, d.n_compression[kk, c],
                                d.n_expansion[kk, c])
                out[j * n + np.flatnonzero(sel)] += (
                    (indicator_pressure(psi[sel], g, p) - e.crankcase_pressure_bar * 1e5) * g.volume_d1(psi[sel])
                )
            out[j * n : (j + 1) * n] += cylinder_inertia_torque(psi, g, e.reciprocating_mass_kg, om)
    return out


def best_of(fn, repeat: int) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=10_000)
    ap.add_argument("--baseline-cycles", type=int, default=200)
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()

    e = scattered_engine(a.cycles)
    random_cycles_torque(scattered_engine(10))  # warm-up (imports, scipy.special)
    t_draw = best_of(lambda: draw_cycle_params(e), a.repeat)
    t_vec = best_of(lambda: random_cycles_torque(e), a.repeat)

    # baseline on fewer cycles, with the same draws for its first cycles (periodic wrap aside)
    eb = scattered_engine(a.baseline_cycles)
    db = draw_cycle_params(eb)
    t0 = time.perf_counter()
    ref = naive(eb, db, a.baseline_cycles)
    t_naive = time.perf_counter() - t0
    vec_b = random_cycles_torque(eb, draws=db)[1]
    err = float(np.max(np.abs(ref - vec_b)))
    t_naive_scaled = t_naive * a.cycles / a.baseline_cycles

    n_samples = a.cycles * 720
    print(f"engine torque, {a.cycles} random cycles x 720 points (1 deg), 4 cylinders, scatter on n1, n2, lambda_p")
    print(f"  vectorised random_cycles_torque : {t_vec:8.3f} s  (best of {a.repeat}; draws alone {t_draw:.3f} s;"
          f" {n_samples / t_vec / 1e6:.1f} M samples/s)")
    print(f"  naive per-cycle loop (baseline) : {t_naive:8.3f} s for {a.baseline_cycles} cycles"
          f" -> {t_naive_scaled:8.2f} s scaled to {a.cycles}")
    print(f"  speed-up                         : {t_naive_scaled / t_vec:8.1f} x")
    print(f"  max |vectorised - naive|         : {err:.2e} N m over {a.baseline_cycles} cycles")
    print(f"  target < 2 s                     : {'met' if t_vec < 2.0 else 'NOT met'}")


if __name__ == "__main__":
    main()
