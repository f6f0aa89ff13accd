"""Property tests (hypothesis): the gap stays in the backlash; impacts reverse the relative speed times e.

The checks rebuild every flight from the REFERENCE §1.1 closed form (numpy, independent of the
numba kernels): between an impact and the next event the gap must stay in [0, eta], reach the
flank of the next event exactly there, and leave each impact with e times the incoming speed.
"""

from __future__ import annotations

import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rattlediag.models.impact import simulate_dimless

groups = st.tuples(
    st.floats(0.6, 25.0),  # Gamma
    st.floats(0.05, 8.0),  # eta
    st.floats(0.0, 1.0),  # restitution
)


def zeta_flight(tau, tau0, z0, u0, gamma):
    """REFERENCE §1.1: zeta(tau) = z0 + u0 dt - (sin tau - sin tau0) + cos tau0 dt - dt^2/(2 Gamma)."""
    dt = tau - tau0
    return z0 + u0 * dt - (np.sin(tau) - math.sin(tau0)) + math.cos(tau0) * dt - dt**2 / (2 * gamma)


def zeta_dot_flight(tau, tau0, u0, gamma):
    dt = tau - tau0
    return u0 - (np.cos(tau) - math.cos(tau0)) - dt / gamma


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(groups)
def test_gap_never_leaves_the_backlash(g):
    gamma, eta, e = g
    r = simulate_dimless(gamma, eta, e, cycles=6, transient_cycles=0, trajectory=True, samples_per_cycle=2000)
    z = r.trajectory["zeta"]
    # tolerance: 1e-9 X1 on gaps of O(1..10) X1 (closed-form rounding only)
    assert z.min() >= -1e-9
    assert z.max() <= eta + 1e-9


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(groups)
def test_each_flight_leaves_with_e_times_the_speed_and_lands_on_the_next_flank(g):
    gamma, eta, e = g
    r = simulate_dimless(gamma, eta, e, cycles=5, transient_cycles=0)
    # all events in time order: impacts (flank, speed, sticks) and releases
    ev = [(t, "imp", int(f), s, bool(k)) for t, f, s, k in zip(r.impact_tau, r.impact_flank, r.impact_speed,
                                                              r.impact_sticks)]
    ev += [(t, "rel", int(f), 0.0, False) for t, f in zip(r.release_tau, r.release_flank)]
    ev.sort(key=lambda x: x[0])
    checked = 0
    for (t0, kind0, f0, s0, k0), (t1, kind1, f1, s1, _k1) in zip(ev[:-1], ev[1:]):
        if kind0 == "imp" and k0:
            continue  # sticking follows: the next event is a release
        if kind1 != "imp":
            continue
        z0 = 0.0 if f0 == 1 else eta
        # post-impact relative velocity: -e times the pre-impact one (drive: pre < 0; back: pre > 0)
        u0 = (e * s0 if f0 == 1 else -e * s0) if kind0 == "imp" else 0.0
        z1 = 0.0 if f1 == 1 else eta
        scale = max(1.0, eta)
        # lands on the next flank at the reported time (1e-9 X1: root refined to machine precision)
        assert abs(zeta_flight(t1, t0, z0, u0, gamma) - z1) <= 1e-9 * scale * max(1.0, t1 - t0)
        # arrives with the reported speed (sign: towards the flank), 1e-8 X1 omega
        v1 = zeta_dot_flight(t1, t0, u0, gamma)
        assert abs(abs(v1) - s1) <= 1e-8 * max(1.0, t1 - t0)
        assert (v1 <= 0) if f1 == 1 else (v1 >= 0)
        # stays inside the backlash in between
        tt = np.linspace(t0, t1, 400)[1:-1]
        zz = zeta_flight(tt, t0, z0, u0, gamma)
        assert np.all(zz >= -1e-9 * scale) and np.all(zz <= eta + 1e-9 * scale)
        checked += 1
    if r.impact_tau.size:
        assert checked >= 1 or np.all(r.impact_sticks)


# --------------------------------------------------------------------------- #
# multi-harmonic drivers (engine forcing): the same invariants
# --------------------------------------------------------------------------- #
multi = st.tuples(
    st.floats(0.8, 12.0),  # Gamma
    st.floats(0.2, 6.0),  # eta
    st.floats(0.0, 1.0),  # restitution
    st.lists(st.tuples(st.sampled_from([0.5, 1.0, 1.5, 2.0, 3.0]), st.floats(0.05, 1.0), st.floats(0.0, 6.283)),
             min_size=1, max_size=4),
)


def make_driver(terms):
    from rattlediag.models.impact import Driver

    n = np.array([t[0] for t in terms])
    a = np.array([t[1] for t in terms]) / n**2
    p = np.array([t[2] for t in terms])
    L = 2 if np.any(n % 1 != 0) else 1
    tau = np.linspace(0, 2 * math.pi * L, 20001)
    peak = np.max((a * n**2 * np.sin(np.outer(tau, n) + p)).sum(axis=1))  # max(-s'') on a grid
    return Driver(a / peak, n, p, L, "random")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(multi)
def test_multi_harmonic_flights_are_consistent_and_stay_in_the_backlash(g):
    gamma, eta, e, terms = g
    drv = make_driver(terms)
    r = simulate_dimless(gamma, eta, e, cycles=6, transient_cycles=0, driver=drv, trajectory=True,
                         samples_per_cycle=1000)
    z = r.trajectory["zeta"]
    assert z.min() >= -1e-9 and z.max() <= eta + 1e-9  # [X1]
    ev = [(t, "imp", int(f), s, bool(k)) for t, f, s, k in zip(r.impact_tau, r.impact_flank, r.impact_speed,
                                                              r.impact_sticks)]
    ev += [(t, "rel", int(f), 0.0, False) for t, f in zip(r.release_tau, r.release_flank)]
    ev.sort(key=lambda x: x[0])
    invg = 1.0 / gamma
    for (t0, kind0, f0, s0, k0), (t1, kind1, f1, s1, _k1) in zip(ev[:-1], ev[1:]):
        if (kind0 == "imp" and k0) or kind1 != "imp":
            continue
        z0 = 0.0 if f0 == 1 else eta
        u0 = (e * s0 if f0 == 1 else -e * s0) if kind0 == "imp" else 0.0
        tt = np.linspace(t0, t1, 300)
        dt = tt - t0
        # closed form with the driver's own s, s' (numpy): zeta = z0 + u0 dt - [s - s0 - s0' dt] - dt^2/(2 Gamma)
        zz = z0 + u0 * dt - (drv.s(tt) - drv.s(t0) - drv.ds(t0) * dt) - 0.5 * invg * dt**2
        scale = max(1.0, eta) * max(1.0, t1 - t0)
        assert abs(zz[-1] - (0.0 if f1 == 1 else eta)) <= 1e-9 * scale
        assert np.all(zz[1:-1] >= -1e-9 * scale) and np.all(zz[1:-1] <= eta + 1e-9 * scale)


def test_relabelled_harmonic_driver_gives_the_same_events():
    """sin(tau) written as two half-amplitude terms over a declared 2-cycle period: identical impacts."""
    from rattlediag.models.impact import Driver

    ref = simulate_dimless(3.0, 2.0, 0.6, cycles=20, transient_cycles=0)
    drv = Driver(np.array([0.5, 0.5]), np.array([1.0, 1.0]), np.array([0.0, 0.0]), 2, "split")
    r = simulate_dimless(3.0, 2.0, 0.6, cycles=20, transient_cycles=0, driver=drv)
    assert np.array_equal(r.impact_flank, ref.impact_flank)
    assert np.allclose(r.impact_tau, ref.impact_tau, atol=1e-11)  # [rad], rounding of the split sum only
    assert np.allclose(r.impact_speed, ref.impact_speed, atol=1e-11)
