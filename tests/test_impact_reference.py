"""The numba kernels against a readable pure-Python reference, and the kernels' small pieces.

The reference is the method REFERENCE §6 describes for its own oracle computation: exact
flight solutions, a fixed detection step, brentq refinement; releases at the closed-form
phases arcsin(1/Gamma) and pi - arcsin(1/Gamma).  It is written for clarity, not speed,
for the harmonic driver only.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from rattlediag.models import _impact_kernels as K
from rattlediag.models.impact import simulate_dimless

TWO_PI = 2 * math.pi


def reference_events(gamma, eta, e, cycles, *, step=1e-3, v_tol=1e-7):
    """List of (kind, tau, speed_before) with kind in impact_drive/impact_back/release_drive/release_back."""
    ts = math.asin(1.0 / gamma)
    end = TWO_PI * cycles
    out = []
    tau, z, u, mode = 0.0, 0.0, 0.0, "stick_drive"
    while tau < end:
        if mode.startswith("stick"):
            drive = mode == "stick_drive"
            base = ts if drive else math.pi - ts
            pressed_away = math.sin(tau) > 1 / gamma if drive else math.sin(tau) < 1 / gamma
            if pressed_away:
                t_rel = tau
            else:
                k = math.ceil((tau - base) / TWO_PI)
                t_rel = base + TWO_PI * k
                if t_rel < tau:
                    t_rel += TWO_PI
            if t_rel >= end:
                break
            out.append(("release_drive" if drive else "release_back", t_rel, 0.0))
            tau, z, u, mode = t_rel, (0.0 if drive else eta), 0.0, "flight"
            continue

        def gap(t, tau0=tau, z0=z, u0=u):
            dt = t - tau0
            return z0 + u0 * dt - (math.sin(t) - math.sin(tau0)) + math.cos(tau0) * dt - dt * dt / (2 * gamma)

        # leaving a flank with speed |u|: since |zeta''| <= M = 1 + 1/Gamma the gap stays open for
        # dt < 2|u|/M, so the scan starts at |u|/M with steps no longer than that (chatter scale)
        m_bound = 1.0 + 1.0 / gamma
        h = min(step, abs(u) / m_bound) if u != 0.0 else step
        t = tau + (h if u != 0.0 else 0.0)
        hit = None
        while t < end:
            t1 = min(t + h, end)
            g1 = gap(t1)
            if g1 < 0.0:
                hit = ("impact_drive", brentq(gap, t, t1, xtol=1e-15, rtol=8.9e-16))
                break
            if g1 > eta:
                hit = ("impact_back", brentq(lambda x: gap(x) - eta, t, t1, xtol=1e-15, rtol=8.9e-16))
                break
            t = t1
        if hit is None:
            break
        kind, ti = hit
        dt = ti - tau
        u_before = u - (math.cos(ti) - math.cos(tau)) - dt / gamma
        out.append((kind, ti, abs(u_before)))
        u_after = -e * u_before
        drive = kind == "impact_drive"
        pressed = (math.sin(ti) <= 1 / gamma) if drive else (math.sin(ti) >= 1 / gamma)
        tau, z = ti, (0.0 if drive else eta)
        if abs(u_after) < v_tol and pressed:
            mode, u = ("stick_drive" if drive else "stick_back"), 0.0
        else:
            mode, u = "flight", u_after
    return out


def kernel_events(gamma, eta, e, cycles):
    r = simulate_dimless(gamma, eta, e, cycles=cycles, transient_cycles=0)
    ev = [("impact_drive" if f == 1 else "impact_back", t, s) for t, f, s in
          zip(r.impact_tau, r.impact_flank, r.impact_speed)]
    ev += [("release_drive" if f == 1 else "release_back", t, 0.0) for t, f in zip(r.release_tau, r.release_flank)]
    return sorted(ev, key=lambda x: x[1])


@pytest.mark.parametrize(
    "case", [(3.0, 2.0, 0.6), (2.0, 0.5, 0.0), (2.0, 1e9, 0.0), (1.7, 3.0, 0.3)],
    ids=["two-sided", "paper", "one-sided", "mixed"],
)
def test_kernel_matches_pure_python_reference(case):
    ref = reference_events(*case, cycles=6)
    ker = kernel_events(*case, cycles=6)
    assert len(ref) == len(ker) > 5
    for (k1, t1, s1), (k2, t2, s2) in zip(ref, ker):
        assert k1 == k2
        # event times [rad] and speeds [X1 omega]: the reference's direct formula loses digits to
        # cancellation (absolute gap error ~1e-15), so a root with approach speed s is only good to
        # ~1e-15/s; the kernel's form is cancellation-free
        tol_t = 1e-10 + 1e-14 / max(s1, 1e-300) if k1.startswith("impact") else 1e-12
        assert t2 == pytest.approx(t1, abs=tol_t)
        assert s2 == pytest.approx(s1, abs=1e-9)


def test_flight_kernel_against_direct_formula():
    a, n, p = np.array([1.0]), np.array([1.0]), np.array([0.0])
    s0, c0 = np.empty(1), np.empty(1)
    t0, z0, u0, invg = 0.7, 0.3, -0.4, 1 / 1.8
    K.set_anchor(t0, n, p, s0, c0)
    for dt in (1e-9, 1e-4, 0.05, 0.5, 3.0, 40.0):
        z, u = K.flight(dt, z0, u0, a, n, s0, c0, invg)
        t = t0 + dt
        zd = z0 + u0 * dt - (math.sin(t) - math.sin(t0)) + math.cos(t0) * dt - dt * dt * invg / 2
        ud = u0 - (math.cos(t) - math.cos(t0)) - dt * invg
        assert z == pytest.approx(zd, abs=1e-13 * max(1.0, dt * dt))
        assert u == pytest.approx(ud, abs=1e-13 * max(1.0, dt))


def test_small_argument_helpers():
    for x in (1e-8, 1e-3, 0.05, 0.0999, 0.1, 0.5, -0.03):
        # series against long-double-free exact identities: sin x - x = -x^3/6 + ..., relative 1e-14
        ref = float(sum((-1) ** k * x ** (2 * k + 1) / math.factorial(2 * k + 1) for k in range(1, 12)))
        assert K.sin_minus_x(x) == pytest.approx(ref, rel=1e-13)
        assert K.cos_minus_1(x) == pytest.approx(-2 * math.sin(x / 2) ** 2, rel=1e-15)


@pytest.mark.parametrize("gamma", [1.01, 1.5, 4.0])
def test_find_splits_harmonic_driver(gamma):
    a, n, p = np.array([1.0]), np.array([1.0]), np.array([0.0])
    sp, sg = K.find_splits(a, n, p, 1 / gamma, TWO_PI, 64)
    ts = math.asin(1 / gamma)
    assert sp == pytest.approx([0.0, ts, math.pi - ts, TWO_PI], abs=1e-15)
    assert list(sg) == [-1, 1, -1]


def test_find_splits_tangency_gamma_one_has_no_positive_piece():
    a, n, p = np.array([1.0]), np.array([1.0]), np.array([0.0])
    sp, sg = K.find_splits(a, n, p, 1.0, TWO_PI, 64)
    assert np.all(sg < 0)


def test_find_splits_multi_harmonic_against_dense_sampling():
    rng = np.random.default_rng(3)
    a = rng.uniform(0.1, 1.0, 6) / np.arange(1, 7) ** 2
    n = np.arange(1, 7) / 2.0
    p = rng.uniform(0, TWO_PI, 6)
    invg = 0.2
    sp, sg = K.find_splits(a, n, p, invg, 2 * TWO_PI, 256)
    t = np.linspace(0, 2 * TWO_PI, 2_000_001)
    f = (a * n**2 * np.sin(np.outer(t, n) + p)).sum(axis=1) - invg
    change = np.nonzero(np.diff(f > 0))[0]
    roots = t[change]
    assert sp[1:-1] == pytest.approx(roots, abs=2 * 2 * TWO_PI / 2_000_000)  # within the sampling step
    mid = 0.5 * (sp[1:] + sp[:-1])
    fm = (a * n**2 * np.sin(np.outer(mid, n) + p)).sum(axis=1) - invg
    assert np.array_equal(np.where(fm > 0, 1, -1), sg)
