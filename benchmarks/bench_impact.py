"""Benchmark of the exact impact solver against scipy.integrate.solve_ivp with terminal events.

Run:  .venv/bin/python benchmarks/bench_impact.py [--ivp-cycles 40] [--cycles 10000]

Cases with closed-form impact times (REFERENCE §1.5-c and §2.1), both started on the orbit:

- period-1 bouncing orbit, Gamma = 1.3, e = 0.5, no back flank: impacts at phi + 2 pi n,
  cos(phi) = (1 - e) pi / ((1 + e) Gamma);
- Masri container, eta = 4, e = 0.5, no drag: impacts at phi + pi n, alternately on both flanks.

The baseline integrates zeta'' = sin(tau) - 1/Gamma with DOP853 (rtol 1e-10, atol 1e-12) and
terminal events on zeta = 0 and zeta = eta, restarting after each impact with the restitution
law.  Both are timed per forcing cycle in this run; accuracy is the largest error of the impact
phase (tau mod 2 pi, i.e. the impact time within its cycle) against the closed form.  Finally 10,000 cycles of the paper's example (Gamma = 2, eta = 0.5,
e = 0, from rest) are timed after the JIT warm-up.

``--scatter``: the per-firing-period driver scatter (docs/physics.md#driver-scatter) against the
periodic driver in the same run: the event solver on the default engine driver (700/800/900 rpm,
2000 cycles, ``[impact.scatter]`` defaults) and the model run a 5 s render makes (``models.run.run``,
which with scatter also runs the periodic steady state for the regime label).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy.integrate import solve_ivp

from rattlediag.models.impact import simulate_dimless


def period1_case(gamma=1.3, e=0.5):
    phi = math.acos((1 - e) * math.pi / ((1 + e) * gamma))
    v = 2 * math.pi / ((1 + e) * gamma)
    init = (phi, 0.0, e * v)  # just after a drive-flank impact
    oracle = lambda n: np.full(n, phi)  # noqa: E731  (phase of every impact)
    return dict(name="period-1 G=1.3 e=0.5", gamma=gamma, eta=math.inf, e=e, init=init, oracle=oracle, per_cycle=1)


def masri_case(eta=4.0, e=0.5):
    r = (1 - e) / (1 + e)
    R = math.sqrt(4 * r * r + math.pi**2)
    phi = math.pi + math.asin(r * eta / R) - math.atan2(math.pi, 2 * r)
    V = (2 * math.sin(phi) + eta) / math.pi
    init = (phi, eta, -V - math.cos(phi))  # just after a back-flank impact
    # alternately drive (phi + pi) and back (phi); no large sums, so the oracle keeps full precision
    oracle = lambda n: np.where(np.arange(1, n + 1) % 2 == 1, (phi + math.pi) % (2 * math.pi), phi)  # noqa: E731
    return dict(name="Masri eta=4 e=0.5", gamma=math.inf, eta=eta, e=e, init=init, oracle=oracle, per_cycle=2)


def ivp_run(case, cycles):
    """solve_ivp with terminal events, restarted at each impact. Returns impact times."""
    invg = 0.0 if math.isinf(case["gamma"]) else 1.0 / case["gamma"]
    eta, e = case["eta"], case["e"]
    tau, z, u = case["init"]
    end = tau + 2 * math.pi * cycles

    def rhs(t, y):
        return (y[1], math.sin(t) - invg)

    def hit_drive(t, y):
        return y[0]

    hit_drive.terminal, hit_drive.direction = True, -1

    def hit_back(t, y):
        return y[0] - eta

    hit_back.terminal, hit_back.direction = True, 1
    events = [hit_drive] + ([hit_back] if math.isfinite(eta) else [])
    times = []
    while tau < end:
        # the event at the start (gap 0, opening) has the wrong direction and is not found again
        sol = solve_ivp(rhs, (tau, end), (z, u), method="DOP853", rtol=1e-10, atol=1e-12, events=events)
        if sol.status != 1:
            break
        hit = [i for i, te in enumerate(sol.t_events) if te.size][0]
        tau = float(sol.t_events[hit][0])
        y = sol.y_events[hit][0]
        times.append(tau)  # tau < 2 pi (cycles + 1): rounding ~ 1e-13 at most
        z = 0.0 if hit == 0 else eta
        u = -e * y[1]
    return np.mod(np.array(times), 2 * math.pi)


def exact_run(case, cycles):
    tau0 = case["init"][0]
    c0 = int(tau0 // (2 * math.pi))
    r = simulate_dimless(case["gamma"], case["eta"], case["e"], cycles=c0 + cycles + 1, transient_cycles=0,
                         initial=case["init"])
    keep = r.impact_tau <= tau0 + 2 * math.pi * cycles
    return r.impact_phase_rad[keep]  # kept exact as (cycle, phase) inside the solver


def best_of(fn, repeat):
    best = math.inf
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ivp-cycles", type=int, default=40, help="forcing cycles for solve_ivp")
    ap.add_argument("--cycles", type=int, default=10000, help="forcing cycles for the exact solver")
    ap.add_argument("--scatter", action="store_true", help="only: per-firing driver scatter vs periodic driver")
    args = ap.parse_args()
    if args.scatter:
        scatter_bench()
        return

    t0 = time.perf_counter()
    simulate_dimless(2.0, 0.5, 0.0, cycles=3, transient_cycles=1)  # JIT warm-up (or cache load)
    print(f"JIT warm-up / cache load: {time.perf_counter() - t0:.3f} s")
    print()
    hdr = f"{'case':24s} {'solver':10s} {'cycles':>7s} {'s/cycle':>11s} {'max phase err [rad]':>20s}"
    print(hdr)
    print("-" * len(hdr))
    for case in (period1_case(), masri_case()):
        t_ivp, ti = best_of(lambda: ivp_run(case, args.ivp_cycles), 2)
        t_ex, te = best_of(lambda: exact_run(case, args.cycles), 3)
        ni, ne = ti.size, te.size
        err_i = np.max(np.abs(ti - case["oracle"](ni)))
        err_e = np.max(np.abs(te - case["oracle"](ne)))
        floor = 4.4e-16  # one ulp of a phase in [2, 4) rad: an error of 0 is reported as this
        pc_i, pc_e = t_ivp / args.ivp_cycles, t_ex / args.cycles
        print(f"{case['name']:24s} {'solve_ivp':10s} {args.ivp_cycles:7d} {pc_i:11.3e} {err_i:20.3e}")
        print(f"{case['name']:24s} {'exact':10s} {args.cycles:7d} {pc_e:11.3e} {err_e:20.3e}")
        print(f"  -> speed-up per cycle: {pc_i / pc_e:,.0f} x; accuracy ratio (ivp error / exact error): "
              f"{err_i / max(err_e, floor):.3g}")
    t_p, r = best_of(lambda: simulate_dimless(2.0, 0.5, 0.0, cycles=10000, transient_cycles=100), 5)
    print()
    print(f"paper example (Gamma=2, eta=0.5, e=0), 10,000 cycles: {t_p * 1e3:.1f} ms "
          f"({r.n_events} events, regime {r.regime}, period {r.period_cycles}); goal < 50 ms")
    t_c, r = best_of(lambda: simulate_dimless(2.0, 0.5, 0.5, cycles=10000, transient_cycles=100), 3)
    print(f"chatter case (Gamma=2, eta=0.5, e=0.5), 10,000 cycles: {t_c * 1e3:.1f} ms ({r.n_events} events)")


def scatter_bench() -> None:
    """Ratio of the scattered to the periodic driver, measured in this run."""
    from rattlediag import config
    from rattlediag.models import impact
    from rattlediag.models.run import run

    cfg = config.default()
    n = 2000
    print(f"{'rpm':>5s} {'periodic [ms]':>14s} {'scattered [ms]':>15s} {'ratio':>6s}   event solver, {n} cycles")
    for rpm in (700.0, 800.0, 900.0):
        prm = impact.physical_params(cfg, speed_rpm=rpm)
        sc = impact.scatter_from_config(cfg, n, seed=0)
        kw = dict(cycles=n, transient_cycles=100, driver=prm.driver)
        impact.simulate_dimless(prm.gamma, prm.eta, prm.restitution, scatter=sc, **kw)  # JIT / cache
        t_p, _ = best_of(lambda: impact.simulate_dimless(prm.gamma, prm.eta, prm.restitution, **kw), 3)
        t_s, _ = best_of(lambda: impact.simulate_dimless(prm.gamma, prm.eta, prm.restitution, scatter=sc, **kw), 3)
        print(f"{rpm:5.0f} {t_p * 1e3:14.1f} {t_s * 1e3:15.1f} {t_s / t_p:6.2f}")
    print(f"{'rpm':>5s} {'periodic [ms]':>14s} {'scattered [ms]':>15s} {'ratio':>6s}   models.run.run, 5 s")
    for rpm in (700.0, 800.0, 900.0):
        t_p, _ = best_of(lambda: run(cfg, "impact", speed_rpm=rpm, duration_s=5.0), 3)
        t_s, _ = best_of(lambda: run(cfg, "impact", speed_rpm=rpm, duration_s=5.0, scatter_seed=0), 3)
        print(f"{rpm:5.0f} {t_p * 1e3:14.1f} {t_s * 1e3:15.1f} {t_s / t_p:6.2f}")


if __name__ == "__main__":
    main()
