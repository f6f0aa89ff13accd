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
