"""Per-firing-period scatter of the impact model's driver (docs/physics.md#driver-scatter).

In forcing cycle k the driver acceleration is ``g_k s''(tau - d_k)``; the gap obeys
``zeta'' = -g_k s''(tau - d_k) - 1/Gamma`` and stays continuous with its rate across the cycle
boundaries.  The checks, each against an independent truth:

- no scatter (all sds 0) is the periodic solution, bit for bit; a unit scatter (g = 1, d = 0) run
  through the restarting solver is the periodic solution to rounding;
- a constant gain g is the unscattered run at ``Gamma g``, ``eta / g`` with ``zeta = g zeta~``
  (``zeta~ = zeta / g`` obeys ``zeta~'' = -s'' - 1/(g Gamma)`` in ``[0, eta / g]``; the chatter
  cut-off becomes ``v_tol / g``): same impact times, speeds times g;
- a constant shift d is the unscattered run shifted in time by d (started from the shifted state);
- a scattered run matches an independent integration (scipy DOP853 with terminal events,
  restarted at every impact and cycle boundary);
- gap and rate are continuous at the boundaries and the gap stays in [0, eta] (no impact missed);
- the gear's energy balance over a window closes with the continuous driver motion;
- draws are reproducible by seed and have the configured standard deviations.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rattlediag import config
from rattlediag.models import impact
from rattlediag.models.run import run as run_model

TWO_PI = 2.0 * math.pi


def _unit(n):
    return impact.DriverScatter(np.ones(n), np.zeros(n))


def _no_scatter_cfg(cfg=None):
    cfg = cfg or config.default()
    for k in ("amplitude_sd", "cylinder_sd", "timing_sd_deg"):
        cfg = config.replace(cfg, f"impact.scatter.{k}", 0.0)
    return cfg


# --------------------------------------------------------------------------- #
# limits: no scatter, unit scatter, constant gain, constant shift
# --------------------------------------------------------------------------- #
def test_zero_sds_give_the_periodic_run_bit_for_bit():
    cfg = _no_scatter_cfg()
    a = impact.simulate(cfg, speed_rpm=800.0, cycles=160, transient_cycles=100)
    b = impact.simulate(cfg, speed_rpm=800.0, cycles=160, transient_cycles=100, scatter_seed=7)
    assert b.scatter is None
    for name in ("impact_tau", "impact_speed", "impact_flank", "impact_sticks", "release_tau"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    ra = run_model(cfg, "impact", speed_rpm=800.0, duration_s=1.0)
    rb = run_model(cfg, "impact", speed_rpm=800.0, duration_s=1.0, scatter_seed=7)
    assert rb.details["scatter"] is None
    assert np.array_equal(ra.events[0].t_s, rb.events[0].t_s) and ra.regime == rb.regime


@pytest.mark.parametrize("gamma,eta,e", [(2.0, 0.5, 0.0), (1.3, math.inf, 0.5), (3.0, 0.8, 0.5)])
def test_unit_scatter_through_the_restarting_solver_is_the_periodic_solution(gamma, eta, e):
    n = 300
    a = impact.simulate_dimless(gamma, eta, e, cycles=n, transient_cycles=100)
    b = impact.simulate_dimless(gamma, eta, e, cycles=n, transient_cycles=100, scatter=_unit(n))
    assert a.period_cycles is not None and b.regime == a.regime and b.period_cycles == a.period_cycles
    assert a.impact_tau.size == b.impact_tau.size > 0
    assert np.max(np.abs(a.impact_tau - b.impact_tau)) < 1e-9
    assert np.max(np.abs(a.impact_speed - b.impact_speed)) < 1e-9
    assert np.array_equal(a.impact_sticks, b.impact_sticks)
    assert np.max(np.abs(a.release_tau - b.release_tau), initial=0.0) < 1e-9


@pytest.mark.parametrize("intervals,period,rpm_unit,rpm_gain", [((), 1, 850.0, 650.0),
                                                                  ((170.0, 190.0, 175.0, 185.0), 4, 800.0, 800.0)])
def test_unit_scatter_of_the_engine_driver_is_the_periodic_solution(intervals, period, rpm_unit, rpm_gain):
    """Also for a driver whose period spans several forcing cycles (uneven firing: L = 4), where each
    cycle's driver is the period's piece (k mod L).  At operating points whose orbits are periodic
    (checked): a chaotic orbit amplifies rounding tenfold per cycle (the default at 800 rpm)."""
    cfg = config.replace(config.default(), "engine.firing_intervals_deg", intervals)
    prm = impact.physical_params(cfg, speed_rpm=rpm_unit)
    assert prm.driver.period_cycles == period
    kw = dict(cycles=200, transient_cycles=100, driver=prm.driver)
    a = impact.simulate_dimless(prm.gamma, prm.eta, prm.restitution, **kw)
    assert a.period_cycles is not None
    b = impact.simulate_dimless(prm.gamma, prm.eta, prm.restitution, scatter=_unit(200), **kw)
    assert a.impact_tau.size == b.impact_tau.size > 0 and b.regime == a.regime
    assert np.max(np.abs(a.impact_tau - b.impact_tau)) < 1e-8
    # and a constant gain is the rescaled run (v_tol scales with it)
    g = 1.1
    prm = impact.physical_params(cfg, speed_rpm=rpm_gain)
    kw = dict(cycles=200, transient_cycles=100, driver=prm.driver)
    c = impact.simulate_dimless(prm.gamma, prm.eta, prm.restitution, scatter=impact.DriverScatter(
        np.full(200, g), np.zeros(200)), **kw)
    d = impact.simulate_dimless(prm.gamma * g, prm.eta / g, prm.restitution, v_tol=impact.DEFAULT_V_TOL / g, **kw)
    assert d.period_cycles is not None
    assert c.impact_tau.size == d.impact_tau.size > 0
    assert np.max(np.abs(c.impact_tau - d.impact_tau)) < 1e-8


@pytest.mark.parametrize("g", [0.9, 1.15])
@pytest.mark.parametrize("gamma,eta,e,initial", [(2.0, 0.5, 0.0, None), (1.3, math.inf, 0.5, None),
                                                  (3.0, 0.8, 0.5, (1.0, 0.3, 0.2))])
def test_a_constant_gain_is_the_rescaled_unscattered_run(g, gamma, eta, e, initial):
    n = 200
    sc = impact.DriverScatter(np.full(n, g), np.zeros(n))
    init_s = None if initial is None else (initial[0], g * initial[1], g * initial[2])
    a = impact.simulate_dimless(gamma, eta, e, cycles=n, transient_cycles=20, scatter=sc, initial=init_s,
                                trajectory=True, trajectory_cycles=5)
    # the chatter cut-off is a speed in X1 omega: v_tol / g on the rescaled gap
    b = impact.simulate_dimless(gamma * g, eta / g, e, cycles=n, transient_cycles=20, initial=initial,
                                v_tol=impact.DEFAULT_V_TOL / g, trajectory=True, trajectory_cycles=5)
    assert a.impact_tau.size == b.impact_tau.size > 0
    assert np.max(np.abs(a.impact_tau - b.impact_tau)) < 1e-9
    np.testing.assert_allclose(a.impact_speed, g * b.impact_speed, rtol=1e-9, atol=1e-12)
    assert np.array_equal(a.impact_flank, b.impact_flank)
    np.testing.assert_allclose(a.trajectory["zeta"], g * b.trajectory["zeta"], atol=1e-9)
    np.testing.assert_allclose(a.trajectory["zeta_dot"], g * b.trajectory["zeta_dot"], atol=1e-9)


@pytest.mark.parametrize("d", [0.07, -0.2, 1.3])
def test_a_constant_shift_is_the_time_shifted_run(d):
    gamma, eta, e = 3.0, 0.8, 0.5
    n = 120
    tau0, z0, u0 = 2.0, 0.3, 0.2
    sc = impact.DriverScatter(np.ones(n), np.full(n, d))
    a = impact.simulate_dimless(gamma, eta, e, cycles=n, transient_cycles=0, scatter=sc, initial=(tau0 + d, z0, u0))
    b = impact.simulate_dimless(gamma, eta, e, cycles=n, transient_cycles=0, initial=(tau0, z0, u0))
    m = min(a.impact_tau.size, b.impact_tau.size) - 3
    assert m > 100
    assert np.max(np.abs(a.impact_tau[:m] - (b.impact_tau[:m] + d))) < 1e-9
    np.testing.assert_allclose(a.impact_speed[:m], b.impact_speed[:m], rtol=1e-9, atol=1e-12)


def test_sticking_ends_at_a_boundary_where_the_contact_force_changes_sign():
    """Harmonic driver, Gamma = 2, e = 0, no back flank: the gear sticks on the drive flank while
    f = g sin(tau - d) - 1/2 <= 0 and releases where f turns positive: at phase pi/6 (sin = 1/2) in an
    unshifted cycle.  Cycle 5 shifted by d = -pi/2 has f = cos(tau) - 1/2 > 0 at its start: the gear,
    sticking since cycle 4, is released AT the boundary (an event, not an impact); it lands within the
    cycle, sticks, and is released again where cos(tau) = 1/2 rises through it, at phase 5 pi / 3."""
    n = 12
    d = np.zeros(n)
    d[5] = -math.pi / 2
    r = impact.simulate_dimless(2.0, math.inf, 0.0, cycles=n, transient_cycles=0,
                                scatter=impact.DriverScatter(np.ones(n), d))
    assert np.all(r.impact_sticks)
    rel_cycle = np.floor(r.release_tau / TWO_PI + 1e-12).astype(int)
    rel_phase = r.release_tau - TWO_PI * rel_cycle
    in5 = rel_cycle == 5
    assert in5.sum() == 2
    assert rel_phase[in5][0] == pytest.approx(0.0, abs=1e-12)  # at the boundary itself
    assert rel_phase[in5][1] == pytest.approx(5 * math.pi / 3, abs=1e-9)
    assert np.allclose(rel_phase[~in5 & (rel_cycle != 6)], math.pi / 6, atol=1e-9)
    # cycle 6: the gear is in flight since 5 pi / 3 of cycle 5 (no release in 6 before its landing)
    assert not np.any(rel_cycle == 6)


# --------------------------------------------------------------------------- #
# an independent integration of the scattered equation
# --------------------------------------------------------------------------- #
def _ivp_impacts(gamma, eta, e, scatter, tau0, z0, u0, tau_end):
    """Impact times and speeds of zeta'' = g_k sin(tau - d_k) - 1/Gamma by DOP853, restarted at every
    impact and every cycle boundary (the harmonic driver s = sin, s'' = -sin)."""
    from scipy.integrate import solve_ivp

    invg = 0.0 if math.isinf(gamma) else 1.0 / gamma
    out_t, out_v = [], []
    tau, z, u = tau0, z0, u0
    while tau < tau_end - 1e-12:
        k = int(math.floor(tau / TWO_PI + 1e-13))
        g, dk = scatter.gain[k], scatter.shift[k]
        t_b = min(TWO_PI * (k + 1), tau_end)

        def rhs(t, y):
            return (y[1], g * math.sin(t - dk) - invg)

        def hit_drive(t, y):
            return y[0]

        def hit_back(t, y):
            return y[0] - eta

        hit_drive.terminal, hit_drive.direction = True, -1
        hit_back.terminal, hit_back.direction = True, 1
        sol = solve_ivp(rhs, (tau, t_b), (z, u), method="DOP853", rtol=1e-12, atol=1e-13, events=[hit_drive, hit_back])
        if sol.status == 1:
            hit = [i for i, te in enumerate(sol.t_events) if te.size][0]
            tau = float(sol.t_events[hit][0])
            v = float(sol.y_events[hit][0][1])
            out_t.append(tau)
            out_v.append(abs(v))
            z, u = (0.0 if hit == 0 else eta), -e * v
        else:
            tau, z, u = t_b, float(sol.y[0, -1]), float(sol.y[1, -1])
    return np.array(out_t), np.array(out_v)


def test_a_scattered_run_matches_an_independent_integration():
    gamma, eta, e = 3.0, 2.0, 0.7
    n = 12
    sc = impact.driver_scatter(n, amplitude_sd=0.08, cylinder_sd=0.05, timing_sd_deg=4.0, seed=3)
    assert np.ptp(sc.gain) > 0.1 and np.ptp(sc.shift) > 0.05
    init = (0.5, 1.0, 0.3)
    r = impact.simulate_dimless(gamma, eta, e, cycles=n, transient_cycles=0, scatter=sc, initial=init)
    assert not np.any(r.impact_sticks) and r.release_tau.size == 0  # the ivp reference knows no sticking
    t_ref, v_ref = _ivp_impacts(gamma, eta, e, sc, *init, TWO_PI * n)
    assert r.impact_tau.size == t_ref.size >= 15
    assert np.max(np.abs(r.impact_tau - t_ref)) < 1e-7
    assert np.max(np.abs(r.impact_speed - v_ref)) < 1e-7
    # and the unscattered run is somewhere else: the check can tell the scatter
    u = impact.simulate_dimless(gamma, eta, e, cycles=n, transient_cycles=0, initial=init)
    m = min(u.impact_tau.size, t_ref.size)
    assert np.max(np.abs(u.impact_tau[:m] - t_ref[:m])) > 1e-3


# --------------------------------------------------------------------------- #
# continuity, no missed impact, energy balance
# --------------------------------------------------------------------------- #
@pytest.fixture(scope="module")
def scattered_engine_run():
    cfg = config.default()
    prm = impact.physical_params(cfg, speed_rpm=850.0)
    n = 140
    sc = impact.driver_scatter(n, amplitude_sd=0.05, cylinder_sd=0.05, timing_sd_deg=2.0, seed=11)
    r = impact.simulate_dimless(prm.gamma, prm.eta, prm.restitution, cycles=n, transient_cycles=100,
                                driver=prm.driver, scatter=sc, trajectory=True, samples_per_cycle=4096,
                                trajectory_cycles=40)
    return r, sc


def test_gap_and_rate_are_continuous_across_cycle_boundaries(scattered_engine_run):
    r, sc = scattered_engine_run
    tr = r.trajectory
    spc = 4096
    h = TWO_PI / spc
    zeta, zdot, x1, v1 = tr["zeta"], tr["zeta_dot"], tr["x1"], tr["v1"]
    drv = r.driver
    amax = float(np.sum(np.abs(drv.amplitudes) * drv.multiples**2)) * float(sc.gain.max()) + 1.0 / r.gamma
    vmax = float(np.max(np.abs(zdot)))
    checked = 0
    for i in range(spc, zeta.size - 1, spc):  # sample i sits on a cycle boundary
        lo, hi = tr["tau"][i - 1], tr["tau"][i]
        if np.any((r.impact_tau > lo - 1e-12) & (r.impact_tau <= hi + 1e-12)):
            continue  # an impact in between: the rate jumps there, by the restitution law
        checked += 1
        # one step of a Taylor expansion from the left: a jump would stand out by orders of magnitude
        assert abs(zeta[i] - zeta[i - 1] - zdot[i - 1] * h) <= 0.5 * amax * h * h + 1e-12
        assert abs(zdot[i] - zdot[i - 1]) <= amax * h + 1e-12
        assert abs(x1[i] - x1[i - 1] - v1[i - 1] * h) <= 0.5 * amax * h * h + 1e-12
        assert abs(v1[i] - v1[i - 1]) <= amax * h + 1e-12
    assert checked >= 30
    assert vmax > 10 * amax * h  # the bound is far below the rate's own scale


def test_the_gap_stays_in_the_backlash(scattered_engine_run):
    r, _ = scattered_engine_run
    z = r.trajectory["zeta"]
    assert r.impact_tau.size > 100
    assert z.min() >= -1e-12 and z.max() <= r.eta + 1e-12
    # both flanks are reached (the check is not vacuous)
    assert np.any(r.impact_flank == -1) and np.any(r.impact_flank == 1)


def test_energy_balance_of_the_gear_with_the_scattered_driver(scattered_engine_run):
    """E2 = v2^2/2 + x2/Gamma (m2 = 1) changes by the impacts' v2+^2/2 - v2-^2/2 and, while sticking,
    by the contact force's work, whose primitive is v1^2/2 + x1/Gamma (the gear moves with the driver)."""
    r, sc = scattered_engine_run
    tr = r.trajectory
    taus = tr["tau"]
    inside = (tr["zeta"] > 1e-6) & (tr["zeta"] < r.eta - 1e-6)
    i0 = int(np.flatnonzero(inside)[0])
    i1 = int(np.flatnonzero(inside)[-1])
    t0, t1 = taus[i0], taus[i1]
    assert t1 - t0 > TWO_PI * 30

    def e2(i):
        return 0.5 * tr["v2"][i] ** 2 + tr["x2"][i] / r.gamma

    def drv_motion(t):
        x, v, _ = sc.motion(r.driver, np.array([t]))
        return float(x[0]), float(v[0])

    sel = (r.impact_tau > t0) & (r.impact_tau < t1)
    tau_i = r.impact_tau[sel]
    u_minus = np.where(r.impact_flank[sel] == 1, -1.0, 1.0) * r.impact_speed[sel]
    u_plus = np.where(r.impact_sticks[sel], 0.0, -r.restitution * u_minus)
    v1_i = sc.motion(r.driver, tau_i)[1]
    impacts = float(np.sum(0.5 * ((v1_i + u_plus) ** 2 - (v1_i + u_minus) ** 2)))
    sticking = 0.0
    for t in tau_i[r.impact_sticks[sel]]:
        t_rel = float(r.release_tau[r.release_tau > t][0])
        assert t_rel < t1
        (xa, va), (xb, vb) = drv_motion(t), drv_motion(t_rel)
        sticking += (0.5 * vb * vb + xb / r.gamma) - (0.5 * va * va + xa / r.gamma)
    lhs = e2(i1) - e2(i0)
    scale = float(np.sum(0.5 * (1 - r.restitution**2) * r.impact_speed[sel] ** 2))
    assert scale > 0
    assert lhs == pytest.approx(impacts + sticking, abs=1e-8 * max(scale, abs(lhs)))


# --------------------------------------------------------------------------- #
# draws
# --------------------------------------------------------------------------- #
def test_draws_are_reproducible_and_have_the_configured_spread():
    kw = dict(amplitude_sd=0.03, cylinder_sd=0.04, timing_sd_deg=0.8, cylinders=6, strokes=4)
    a = impact.driver_scatter(30000, seed=5, **kw)
    b = impact.driver_scatter(30000, seed=5, **kw)
    c = impact.driver_scatter(30000, seed=6, **kw)
    assert np.array_equal(a.gain, b.gain) and np.array_equal(a.shift, b.shift)
    assert not np.array_equal(a.gain, c.gain)
    pat = np.array(a.info["cylinder_pattern"])
    assert pat.size == 6 and abs(pat.sum()) < 1e-15 and np.ptp(pat) > 0
    cyc = a.gain - 1.0 - pat[np.arange(a.gain.size) % 6]
    assert np.std(cyc) == pytest.approx(0.03, rel=0.03) and abs(np.mean(cyc)) < 0.001
    # the timing in deg crank angle: a 6-cylinder four-stroke fires every 120 deg = 2 pi of tau
    assert np.std(a.shift * 120.0 / TWO_PI) == pytest.approx(0.8, rel=0.03)
    assert np.max(np.abs(cyc)) <= 3 * 0.03 + 1e-12  # clipped at 3 sd
    # one component off leaves the others' draws unchanged (independent streams)
    d = impact.driver_scatter(30000, seed=5, **{**kw, "timing_sd_deg": 0.0})
    assert np.array_equal(d.gain, a.gain) and not np.any(d.shift)
    # a second segment of the same engine: same cylinder pattern, new cycle draws
    s1 = impact.driver_scatter(100, seed=5, stream=1, **kw)
    assert s1.info["cylinder_pattern"] == a.info["cylinder_pattern"] and not np.array_equal(s1.gain, a.gain[:100])


def test_scattered_runs_are_reproducible_by_seed():
    cfg = config.default()
    a = impact.simulate(cfg, speed_rpm=800.0, cycles=200, transient_cycles=100, scatter_seed=4)
    b = impact.simulate(cfg, speed_rpm=800.0, cycles=200, transient_cycles=100, scatter_seed=4)
    c = impact.simulate(cfg, speed_rpm=800.0, cycles=200, transient_cycles=100, scatter_seed=5)
    assert a.scatter["seed"] == 4 and a.scatter["amplitude_sd"] == cfg.impact.scatter.amplitude_sd
    assert np.array_equal(a.impact_tau, b.impact_tau)
    assert a.impact_tau.size != c.impact_tau.size or not np.array_equal(a.impact_tau, c.impact_tau)


@pytest.mark.parametrize("kw", [dict(amplitude_sd=-0.01), dict(cylinder_sd=0.2), dict(timing_sd_deg=float("nan"))])
def test_bad_draw_parameters_are_refused(kw):
    from rattlediag.errors import ParameterError

    with pytest.raises(ParameterError):
        impact.driver_scatter(10, **kw)


def test_a_scatter_shorter_than_the_run_is_refused():
    from rattlediag.errors import ParameterError

    with pytest.raises(ParameterError):
        impact.simulate_dimless(2.0, 0.5, 0.0, cycles=20, transient_cycles=10, scatter=_unit(10))


# --------------------------------------------------------------------------- #
# config and CLI
# --------------------------------------------------------------------------- #
@pytest.mark.parametrize("key,value", [("amplitude_sd", 0.5), ("cylinder_sd", -0.1), ("timing_sd_deg", 9.0)])
def test_bad_scatter_config_exits_2(cli, tmp_path, key, value):
    p = tmp_path / "c.toml"
    p.write_text(f"[impact.scatter]\n{key} = {value}\n", encoding="utf-8")
    r = cli("render", str(p), "-o", str(tmp_path / "x.wav"), "--duration", "0.2", "--no-engine-noise")
    assert r.exit_code == 2
    assert r.stderr.strip().startswith("error:") and f"impact.scatter.{key}" in r.stderr
    assert not (tmp_path / "x.wav").exists()


def test_render_records_the_driver_scatter_it_assumed(cli, tmp_path):
    out = tmp_path / "r.wav"
    r = cli("render", "-o", str(out), "--duration", "0.5", "--sample-rate", "16000", "--no-engine-noise",
            "--seed", "3", "--speed-rpm", "800")
    assert r.exit_code == 0, r.stderr
    side = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
    ds = side["driver_scatter"]
    sc = config.default().impact.scatter
    assert ds["seed"] == 3
    assert (ds["amplitude_sd"], ds["cylinder_sd"], ds["timing_sd_deg"]) == (sc.amplitude_sd, sc.cylinder_sd,
                                                                          sc.timing_sd_deg)
    assert ds["firing_period_deg"] == 180.0 and len(ds["cylinder_pattern"]) == 4
    # the regime is the periodic steady state's over the same cycles (the labels are defined there)
    periodic = run_model(_no_scatter_cfg(), "impact", speed_rpm=800.0, duration_s=0.5)
    assert side["regime"] == periodic.regime
    # with the sds at 0 the sidecar says no scatter and the impacts are the periodic run's
    p = tmp_path / "c.toml"
    p.write_text("[impact.scatter]\namplitude_sd = 0.0\ncylinder_sd = 0.0\ntiming_sd_deg = 0.0\n", encoding="utf-8")
    out0 = tmp_path / "r0.wav"
    r = cli("render", str(p), "-o", str(out0), "--duration", "0.5", "--sample-rate", "16000", "--no-engine-noise",
            "--seed", "3", "--speed-rpm", "800")
    assert r.exit_code == 0, r.stderr
    side0 = json.loads(out0.with_suffix(".json").read_text(encoding="utf-8"))
    assert side0["driver_scatter"] is None
    run0 = run_model(_no_scatter_cfg(), "impact", speed_rpm=800.0, duration_s=0.5)
    assert side0["impacts"] == int(np.sum(run0.events[0].t_s < run0.t0_s + 0.5))


def test_rattle_along_scatters_by_seed():
    from rattlediag.jobs.onto import rattle_along

    cfg = config.default()
    fs, n = 16000.0, 16000
    t, rpm = np.array([0.0, 1.0]), np.array([800.0, 800.0])
    a, ia = rattle_along(t, rpm, n, fs, cfg, seed=1)
    b, ib = rattle_along(t, rpm, n, fs, cfg, seed=1)
    c, _ = rattle_along(t, rpm, n, fs, cfg, seed=2)
    assert ia["driver_scatter"]["seed"] == 1 and np.array_equal(a, b) and not np.array_equal(a, c)
    z1, iz = rattle_along(t, rpm, n, fs, _no_scatter_cfg(), seed=1)
    z2, _ = rattle_along(t, rpm, n, fs, _no_scatter_cfg(), seed=2)
    assert iz["driver_scatter"] is None and np.array_equal(z1, z2)
