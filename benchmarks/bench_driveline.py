"""Benchmark: the driveline kernel against scipy solve_ivp with events, same run.

Measures, after the JIT warm-up, on the default idle configuration (800 rpm):

1. real-time factor of ``driveline.simulate`` for 10 s simulated (1 s transient + 9 s
   recorded, histories at the default 20 kHz and at 1 kHz);
2. the same hybrid system integrated by ``scipy.integrate.solve_ivp`` (LSODA and
   Radau) with terminal events for every contact change, clutch stage change and
   mesh-stiffness switch (restart after each event with the new mode), over a short
   span, with the *same* compiled right-hand side (so the baseline is not slowed by
   Python arithmetic), and once with the plain Python source of that right-hand side;
3. accuracy of both against a reference run of the kernel at rtol = 1e-11: impact
   times and speeds over the span.  Tolerances of the baseline are chosen so its
   accuracy is at least that of the kernel (matched accuracy).

Run: ``.venv/bin/python benchmarks/bench_driveline.py [--span 0.15]``
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from rattlediag import config
from rattlediag.models import _driveline_kernels as K
from rattlediag.models import driveline as D


def kernel_run(sysm, t_end, fs=1000.0):
    return D.simulate_system(sysm, duration_s=t_end, transient_s=0.0, sample_rate_Hz=fs, impact_speed_min_m_s=0.0)


def impacts_of(res):
    ev = res.events[0]
    return ev.t_s, ev.speed_m_s


def scipy_run(sysm, t_end, method, rtol, atol_scale=1.0, python_rhs=False):
    """Hybrid integration with solve_ivp: terminal events, mode change, restart.

    ``python_rhs``: use the uncompiled Python source of the right-hand side and the
    event functions (what a plain solve_ivp model would run) instead of the numba ones.
    """
    from scipy.integrate import solve_ivp

    rhs = K.rhs.py_func if python_rhs else K.rhs
    event_values = K.event_values.py_func if python_rhs else K.event_values

    y, modes, bnext = D._initial_state(sysm)
    p, gp, table, pit = sysm.p, sysm.gp, sysm.table, sysm.pit
    G = sysm.n_gears
    nq = 3 + G
    nev = 2 + 3 * G
    n = y.size
    atol = np.full(n, 1e30)
    atol[: sysm.atol.size] = sysm.atol * atol_scale
    dy = np.empty(n)
    aux = np.empty(3 * G)
    gv = np.empty(nev)

    def f(t, yy):
        rhs(t, yy, modes, p, gp, table, pit, dy, aux)
        return dy.copy()

    def make(i):
        def ev(t, yy):
            event_values(t, yy[:nq], modes, bnext, p, gp, pit, gv)
            return gv[i]

        ev.terminal = True
        ev.direction = 1.0
        return ev

    events = [make(i) for i in range(nev)]
    cap = 16
    bufs = [np.zeros(cap), np.zeros(cap, np.int64), np.zeros(cap, np.int64), np.zeros(cap), np.zeros(cap),
            np.zeros(cap), np.zeros(cap)]
    acc = np.zeros(3)
    t = 0.0
    imp_t, imp_v = [], []
    nfev = 0
    restarts = 0
    while t < t_end:
        sol = solve_ivp(f, (t, t_end), y, method=method, rtol=rtol, atol=atol, events=events)
        nfev += sol.nfev
        if sol.status == -1:
            raise RuntimeError(sol.message)
        if sol.status == 1:
            hit = [(te[0], i) for i, te in enumerate(sol.t_events) if te.size]
            te, i = min(hit)
            y = sol.y_events[i][0].copy()
            t = float(te)
            ne = K._apply_event(i, t, y, modes, bnext, p, gp, pit, aux, acc, *bufs, 0)
            if ne and bufs[1][0] in (K.EV_DRIVE_IN, K.EV_BACK_IN) and bufs[2][0] == 0:
                imp_t.append(t)
                imp_v.append(bufs[3][0])
            restarts += 1
        else:
            t = t_end
            y = sol.y[:, -1].copy()
    return np.array(imp_t), np.array(imp_v), nfev, restarts


def errors(ref, got, t_span):
    """Impact time and speed errors against the reference, over the impacts faster than
    2 % of the fastest (the faint tail of a chatter sequence is left out)."""
    rt, rv = ref
    gt, gv = got
    floor = 0.02 * rv.max()
    keep = rv > floor
    rt, rv = rt[keep], rv[keep]
    keep = gv > floor
    gt, gv = gt[keep], gv[keep]
    if rt.size != gt.size:
        return f"impact count {gt.size} vs reference {rt.size}"
    dt = np.max(np.abs(gt - rt)) if rt.size else 0.0
    dv = np.abs(gv - rv) / rv
    return (f"{rt.size} impacts: max |dt| = {dt:.1e} s, speed error max {dv.max():.1e} / "
            f"median {np.median(dv):.1e} (relative)")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--span", type=float, default=0.15, help="span of the solve_ivp comparison [s]")
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    cfg = config.default()
    sysm = D.build_system(cfg)
    # warm-up (JIT compile or load from cache)
    kernel_run(sysm, 0.05)
    print(f"default idle configuration: {cfg.engine.speed_rpm:g} rpm, excitation {cfg.driveline.excitation!r}, "
          f"rtol {cfg.driveline.rtol:g}, one loose gear")

    # 1. real-time factor
    for fs in (cfg.driveline.sample_rate_Hz, 1000.0):
        best = best_cpu = math.inf
        for _ in range(args.repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            res = D.simulate(cfg, duration_s=9.0, transient_s=1.0, sample_rate_Hz=fs)
            best = min(best, time.perf_counter() - t0)
            best_cpu = min(best_cpu, time.process_time() - c0)
        print(f"kernel: 10 s simulated (histories at {fs:g} Hz) in {best:.3f} s wall, {best_cpu:.3f} s CPU -> "
              f"{10.0 / best:.1f} x real time ({10.0 / best_cpu:.1f} x on CPU time); "
              f"{res.stats['steps']} steps, {res.stats['contact_events']} contact events, regime {res.regime}")

    # 2./3. the short span, kernel vs solve_ivp, accuracy against a tight reference
    span = args.span
    # Both integrators start from the same initial state: the periodic steady state of the
    # equivalent chain (harmonic balance, see driveline._steady_start). That set-up does not
    # depend on the tolerances; it is computed once here and excluded from both timings, so
    # the ratios compare the integration alone.
    t0 = time.perf_counter()
    start = D._steady_start(sysm)
    t_setup = time.perf_counter() - t0
    steady_start = D._steady_start
    D._steady_start = lambda _sysm, _start=start: _start
    ref = impacts_of(kernel_run(dataclasses_replace_rtol(sysm, 1e-11), span))
    print(f"\nspan {span:g} s from the steady start (one-off harmonic-balance set-up {t_setup:.3f} s, "
          "excluded from both timings; reference: kernel at rtol 1e-11):")
    t_kernel = {}
    for rtol in (sysm.rtol, 1e-8):
        s2 = dataclasses_replace_rtol(sysm, rtol)
        best = math.inf
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            r = kernel_run(s2, span)
            best = min(best, time.perf_counter() - t0)
        t_kernel[rtol] = best / span
        print(f"kernel    DOPRI5 rtol {rtol:g}: {best:.4f} s ({best / span:.4f} s per simulated s); "
              f"{errors(ref, impacts_of(r), span)}")
    for method, rtol, py in (("LSODA", 1e-7, False), ("LSODA", 1e-8, False), ("Radau", 1e-7, False),
                             ("LSODA", 1e-7, True)):
        t0 = time.perf_counter()
        it, iv, nfev, restarts = scipy_run(sysm, span, method, rtol, python_rhs=py)
        el = time.perf_counter() - t0
        ratio = el / span / t_kernel[rtol]
        what = "Python rhs" if py else "numba rhs "
        print(f"solve_ivp {method:5s} rtol {rtol:g} ({what}): {el:.3f} s ({el / span:.3f} s per simulated s), "
              f"{nfev} f-evals, {restarts} event restarts; {errors(ref, (it, iv), span)}; "
              f"kernel at the same rtol is {ratio:.0f} x faster")
    D._steady_start = steady_start


def dataclasses_replace_rtol(sysm, rtol):
    import dataclasses

    return dataclasses.replace(sysm, rtol=rtol, atol=sysm.atol * (rtol / sysm.rtol))


if __name__ == "__main__":
    main()
