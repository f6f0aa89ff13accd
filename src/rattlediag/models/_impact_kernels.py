"""numba kernels of the exact event-driven impact solver (imported lazily).

Dimensionless model (docs/physics.md#impact-equations): the driver moves as ``x1/X1 = s(tau)``,
``s(tau) = sum_k a_k sin(n_k tau + p_k)`` (``a = [1], n = [1], p = [0]`` for the
harmonic driver), the relative gap ``zeta = (x2 - x1)/X1`` obeys in flight

    zeta'' = f(tau) = -s''(tau) - 1/Gamma = sum_k a_k n_k^2 sin(n_k tau + p_k) - 1/Gamma,

so between events ``zeta`` is known in closed form (a parabola plus the driver's
sines).  ``f`` depends on ``tau`` only, so its sign changes over one driver period
``P`` are found once (:func:`find_splits`); between two of them ``zeta`` is convex
(``f > 0``) or concave (``f <= 0``), which decides exactly whether a flank can be
reached inside the piece and brackets the first crossing without ever stepping
over a grazing contact.  Crossings are refined by safeguarded Newton iteration to
machine precision.

Time is kept as (period count ``k``, local time ``t`` in ``[0, P)``) so that phases
stay exact over long runs.

Event kinds: 1 impact on the drive flank (zeta = 0), 2 impact on the back flank
(zeta = eta), 3 release from the drive flank, 4 release from the back flank.
Modes: 0 flight, 1 sticking on the drive flank, 2 sticking on the back flank.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

KIND_IMPACT_DRIVE = 1
KIND_IMPACT_BACK = 2
KIND_RELEASE_DRIVE = 3
KIND_RELEASE_BACK = 4

MODE_FLIGHT = 0
MODE_STICK_DRIVE = 1
MODE_STICK_BACK = 2

STATUS_DONE = 0
STATUS_FULL = 1

_EPS = 2.220446049250313e-16


# --------------------------------------------------------------------------- #
# small pieces
# --------------------------------------------------------------------------- #
@njit(cache=True)
def sin_minus_x(x):
    """``sin(x) - x`` without cancellation for small ``|x|``."""
    if abs(x) < 0.1:
        x2 = x * x
        return -x * x2 * (1.0 / 6.0 - x2 * (1.0 / 120.0 - x2 * (1.0 / 5040.0 - x2 / 362880.0)))
    return math.sin(x) - x


@njit(cache=True)
def cos_minus_1(x):
    """``cos(x) - 1`` without cancellation."""
    s = math.sin(0.5 * x)
    return -2.0 * s * s


@njit(cache=True)
def rel_accel(t, a, n, p, invg):
    """Relative acceleration in flight ``f(t) = -s''(t) - 1/Gamma`` [X1 omega^2]."""
    acc = 0.0
    for k in range(a.size):
        acc += a[k] * n[k] * n[k] * math.sin(n[k] * t + p[k])
    return acc - invg


@njit(cache=True)
def set_anchor(t0, n, p, s0, c0):
    """Cache ``sin``/``cos`` of every driver harmonic at the anchor time ``t0``."""
    for k in range(n.size):
        th = n[k] * t0 + p[k]
        s0[k] = math.sin(th)
        c0[k] = math.cos(th)


@njit(cache=True)
def flight(dt, z0, u0, a, n, s0, c0, invg):
    """Closed-form flight: gap and relative velocity ``dt`` after the anchor.

    ``zeta = z0 + u0 dt - [s(t0+dt) - s(t0) - s'(t0) dt] - dt^2/(2 Gamma)``, with the
    bracket evaluated term by term in a cancellation-free form.
    """
    z = z0 + u0 * dt - 0.5 * invg * dt * dt
    u = u0 - invg * dt
    for k in range(a.size):
        x = n[k] * dt
        sx = math.sin(x)
        if abs(x) < 0.5:
            cm = cos_minus_1(x)
            sm = sin_minus_x(x) if abs(x) < 0.1 else sx - x
        else:
            cm = math.cos(x) - 1.0
            sm = sx - x
        z -= a[k] * (s0[k] * cm + c0[k] * sm)
        u -= a[k] * n[k] * (c0[k] * cm - s0[k] * sx)
    return z, u


@njit(cache=True)
def flight_accel(dt, a, n, s0, c0, invg):
    """Relative acceleration ``f`` at ``dt`` after the anchor."""
    acc = 0.0
    for k in range(a.size):
        x = n[k] * dt
        # sin(th0 + x) = s0 cos x + c0 sin x
        acc += a[k] * n[k] * n[k] * (s0[k] * math.cos(x) + c0[k] * math.sin(x))
    return acc - invg


@njit(cache=True)
def _quad_step(h, d, f):
    """Smallest positive root of ``h + d x + f x^2 / 2`` (-1 if none)."""
    if f == 0.0:
        if d != 0.0 and -h / d > 0.0:
            return -h / d
        return -1.0
    disc = d * d - 2.0 * f * h
    if disc < 0.0:
        return -1.0
    q = -0.5 * (d + math.copysign(math.sqrt(disc), d))
    if q == 0.0:
        return -1.0
    r1 = q / (0.5 * f)
    r2 = h / q
    best = -1.0
    if r1 > 0.0:
        best = r1
    if r2 > 0.0 and (best < 0.0 or r2 < best):
        best = r2
    return best


@njit(cache=True)
def refine_crossing(lo, hi, zh, uh, target, sgn, z0, u0, a, n, s0, c0, invg, t0):
    """First crossing of ``zeta = target`` in ``(lo, hi]`` (times after the anchor).

    ``h(dt) = sgn (zeta(dt) - target)`` has ``h(lo) >= 0`` and ``h(hi) < 0`` and a
    (``zh``, ``uh``: gap and relative velocity at ``hi``, already known to the caller)
    single crossing in between.  Safeguarded Newton from a quadratic Taylor guess,
    bisection when Newton leaves the bracket.  Returns ``dt``.
    """
    # quadratic Taylor guess: from the anchor for a flight that has just begun (chatter:
    # the root is ~2 u/|f| away and nearly exact), else from the far end of the bracket
    x = -1.0
    if lo == 0.0:
        zl, ul = flight(lo, z0, u0, a, n, s0, c0, invg)
        d = _quad_step(sgn * (zl - target), sgn * ul, sgn * flight_accel(lo, a, n, s0, c0, invg))
        if d > 0.0 and lo + d < hi:
            x = lo + d
    if x < 0.0:
        d = _quad_step(sgn * (zh - target), -sgn * uh, sgn * flight_accel(hi, a, n, s0, c0, invg))
        if d > 0.0 and hi - d > lo:
            x = hi - d
        else:
            x = 0.5 * (lo + hi)
    for _ in range(200):
        zx, ux = flight(x, z0, u0, a, n, s0, c0, invg)
        hx = sgn * (zx - target)
        if hx == 0.0:
            return x
        if hx > 0.0:
            lo = x
        else:
            hi = x
        tol = 2.0 * _EPS * (abs(t0) + abs(x)) + 1e-300
        if hi - lo <= tol:
            return hi
        dh = sgn * ux
        if dh != 0.0:
            step = hx / dh
            if abs(step) <= tol:  # Newton has converged (to within an ulp of tau)
                return hi if hx > 0.0 and x - step >= hi else x
            xn = x - step
        else:
            xn = 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        x = xn
    return hi


@njit(cache=True)
def refine_turning(lo, hi, u0, a, n, s0, c0, invg, t0):
    """Root of the relative velocity in ``[lo, hi]`` where it changes sign monotonically."""
    _, ul = flight(lo, 0.0, u0, a, n, s0, c0, invg)
    sl = ul > 0.0
    x = 0.5 * (lo + hi)
    for _ in range(200):
        _, ux = flight(x, 0.0, u0, a, n, s0, c0, invg)
        if ux == 0.0:
            return x
        if (ux > 0.0) == sl:
            lo = x
        else:
            hi = x
        tol = 2.0 * _EPS * (abs(t0) + abs(x)) + 1e-300
        if hi - lo <= tol:
            return 0.5 * (lo + hi)
        fx = flight_accel(x, a, n, s0, c0, invg)
        if fx != 0.0:
            step = ux / fx
            if abs(step) <= tol:
                return x
            xn = x - step
        else:
            xn = 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        x = xn
    return 0.5 * (lo + hi)


@njit(cache=True)
def _tangent_meet(da, za, ua, db, zb, ub):
    """Value where the tangents of the gap at both ends of a piece intersect.

    A convex gap is never below it, a concave one never above it: a cheap
    certificate that the extremum inside the piece cannot reach a flank.
    """
    den = ua - ub
    if den == 0.0:
        return za
    t = (zb - ub * db - za + ua * da) / den
    return za + ua * (t - da)


# --------------------------------------------------------------------------- #
# sign changes of the relative acceleration over one driver period
# --------------------------------------------------------------------------- #
@njit(cache=True)
def _bisect_sign(x0, x1, pos0, a, n, p, invg):
    """Transition point of ``f > 0`` between ``x0`` (state ``pos0``) and ``x1``."""
    for _ in range(200):
        m = 0.5 * (x0 + x1)
        if m <= x0 or m >= x1:
            break
        if (rel_accel(m, a, n, p, invg) > 0.0) == pos0:
            x0 = m
        else:
            x1 = m
    return x1


@njit(cache=True)
def _newton_sign(x0, x1, pos0, a, n, p, invg):
    """:func:`_bisect_sign` by safeguarded Newton steps (``f' = sum a n^3 cos(n t + p)``), then bisection.

    Same result contract (the first float of the other sign, to within the bisection's last
    step); a few evaluations instead of ~50.  Used where the splits are recomputed often
    (the scattered driver, one set per forcing cycle).
    """
    x = 0.5 * (x0 + x1)
    for _ in range(60):
        if not (x0 < x < x1):
            break
        fx = rel_accel(x, a, n, p, invg)
        if (fx > 0.0) == pos0:
            x0 = x
        else:
            x1 = x
        if x1 - x0 <= 8.0 * _EPS * (abs(x0) + abs(x1)):
            break
        d = 0.0
        for k in range(a.size):
            d += a[k] * n[k] ** 3 * math.cos(n[k] * x + p[k])
        xn = x - fx / d if d != 0.0 else 0.5 * (x0 + x1)
        if not (x0 < xn < x1):
            xn = 0.5 * (x0 + x1)
        elif abs(xn - x) < 1e-9 * (abs(x0) + abs(x1) + 1.0):
            # converging from one side: overshoot by one more step to collapse the far end of the bracket
            q = xn + (xn - x)
            if x0 < q < x1:
                if (rel_accel(q, a, n, p, invg) > 0.0) == pos0:
                    x0 = q
                else:
                    x1 = q
            if not (x0 < xn < x1):
                xn = 0.5 * (x0 + x1)
        x = xn
    return _bisect_sign(x0, x1, pos0, a, n, p, invg)


@njit(cache=True)
def find_splits(a, n, p, invg, period, nsamp, fast_roots=False):
    """Sign changes of ``f(t)`` on ``[0, period]`` and the sign on each piece.

    The interval is sampled on ``nsamp`` points; a sub-interval whose end values
    have the same sign is certified root-free with the bounds ``|f'| <= M3 =
    sum |a_k| n_k^3`` (``|f| >= (|f0| + |f1| - M3 h)/2``) or ``|f''| <= M4 = sum
    |a_k| n_k^4`` (``|f| >= min(|f0|, |f1|) - M4 h^2/8``), else bisected, down to a
    depth limit where an unresolved tangency only adds a harmless split point.

    ``fast_roots`` refines the sign changes with :func:`_newton_sign` instead of bisection.

    Returns
    -------
    splits : ndarray, shape (m + 1,)
        ``0 = splits[0] < ... < splits[m] = period``.
    signs : ndarray of int8, shape (m,)
        +1 where ``f > 0`` (the gap is convex), -1 where ``f <= 0``.
    """
    m3 = 0.0
    m4 = 0.0
    for k in range(a.size):
        m3 += abs(a[k]) * n[k] ** 3
        m4 += abs(a[k]) * n[k] ** 4
    cap = 4 * nsamp + 64
    roots = np.empty(cap)
    nr = 0
    st_x0 = np.empty(256)
    st_x1 = np.empty(256)
    st_f0 = np.empty(256)
    st_f1 = np.empty(256)
    st_d = np.empty(256, dtype=np.int64)
    h0 = period / nsamp
    xa = 0.0
    fa = rel_accel(xa, a, n, p, invg)
    for i in range(nsamp):
        xb = period if i == nsamp - 1 else (i + 1) * h0
        fb = rel_accel(xb, a, n, p, invg)
        sp = 0
        st_x0[0] = xa
        st_x1[0] = xb
        st_f0[0] = fa
        st_f1[0] = fb
        st_d[0] = 0
        sp = 1
        while sp > 0:
            sp -= 1
            x0 = st_x0[sp]
            x1 = st_x1[sp]
            f0 = st_f0[sp]
            f1 = st_f1[sp]
            d = st_d[sp]
            p0 = f0 > 0.0
            p1 = f1 > 0.0
            if p0 != p1:
                if nr < cap:
                    if fast_roots:
                        roots[nr] = _newton_sign(x0, x1, p0, a, n, p, invg)
                    else:
                        roots[nr] = _bisect_sign(x0, x1, p0, a, n, p, invg)
                    nr += 1
                continue
            w = x1 - x0
            if f0 == 0.0 and f1 == 0.0:
                # numerically flat at zero (a tangency, e.g. Gamma = 1 at pi/2): no sign
                # change can be resolved below rounding, and none is counted
                continue
            if f0 != 0.0 and f1 != 0.0:
                if abs(f0) + abs(f1) - m3 * w > 0.0:
                    continue
                # |f''| <= M4: f stays within M4 w^2/8 of its chord, so near a tangency
                # only the intervals next to it need subdividing
                if min(abs(f0), abs(f1)) > 0.125 * m4 * w * w:
                    continue
            if d >= 60 or w <= 4.0 * _EPS * period:
                if nr < cap:
                    roots[nr] = 0.5 * (x0 + x1)
                    nr += 1
                continue
            xm = 0.5 * (x0 + x1)
            fm = rel_accel(xm, a, n, p, invg)
            if sp + 2 <= 256:
                st_x0[sp] = xm
                st_x1[sp] = x1
                st_f0[sp] = fm
                st_f1[sp] = f1
                st_d[sp] = d + 1
                sp += 1
                st_x0[sp] = x0
                st_x1[sp] = xm
                st_f0[sp] = f0
                st_f1[sp] = fm
                st_d[sp] = d + 1
                sp += 1
        xa = xb
        fa = fb
    r = np.sort(roots[:nr])
    # pieces: [0, r0], [r0, r1], ..., [r_last, period]; drop degenerate ones
    pts = np.empty(nr + 2)
    pts[0] = 0.0
    npts = 1
    for i in range(nr):
        if r[i] > pts[npts - 1] and r[i] < period:
            pts[npts] = r[i]
            npts += 1
    pts[npts] = period
    npts += 1
    sg = np.empty(npts - 1, dtype=np.int8)
    for i in range(npts - 1):
        mid = 0.5 * (pts[i] + pts[i + 1])
        sg[i] = 1 if rel_accel(mid, a, n, p, invg) > 0.0 else -1
    # merge neighbours of equal sign
    out_p = np.empty(npts)
    out_s = np.empty(npts - 1, dtype=np.int8)
    out_p[0] = pts[0]
    out_s[0] = sg[0]
    m = 1
    for i in range(1, npts - 1):
        if sg[i] == out_s[m - 1]:
            continue
        out_p[m] = pts[i]
        out_s[m] = sg[i]
        m += 1
    out_p[m] = period
    return out_p[: m + 1].copy(), out_s[:m].copy()


@njit(cache=True)
def piece_index(splits, t):
    """Index of the piece ``[splits[i], splits[i+1])`` that holds ``t``."""
    m = splits.size - 1
    i = np.searchsorted(splits, t, side="right") - 1
    if i < 0:
        i = 0
    if i > m - 1:
        i = m - 1
    return i


# --------------------------------------------------------------------------- #
# the event loop
# --------------------------------------------------------------------------- #
@njit(cache=True)
def run_events(
    a, n, p, invg, eta, e, vtol, splits, signs, period,
    mode, kper, t0, z0, u0, kend, tend,
    out_kind, out_k, out_t, out_um, out_up, out_st, count,
):
    """Advance the exact solution from an anchor state to ``kend * period + tend``.

    Parameters
    ----------
    a, n, p : ndarray
        Driver harmonics: ``s = sum a sin(n tau + p)``.
    invg : float
        ``1/Gamma`` (0 for no drag).
    eta : float
        Backlash [X1]; ``inf`` for no back flank.
    e : float
        Restitution.
    vtol : float
        Chatter cut-off [X1 omega]: an impact leaving ``|zeta'| < vtol`` on a flank that
        the contact force presses on ends in sticking (docs/physics.md#sticking-chatter).
    splits, signs : ndarray
        From :func:`find_splits`.
    period : float
        Driver period ``P`` [rad of tau].
    mode, kper, t0, z0, u0 : state
        Mode, period count, local time, gap and relative velocity at the anchor.
    kend, tend : end time as period count and local time.
    out_* : preallocated event arrays; filled from index ``count``.

    Returns
    -------
    (status, count, mode, kper, t0, z0, u0)
        ``status`` 0 when the end was reached, 1 when the event arrays are full
        (the state is the last event; call again with new arrays).
    """
    cap = out_kind.size
    m = splits.size - 1
    K = a.size
    s0 = np.empty(K)
    c0 = np.empty(K)
    has_pos = False
    has_neg = False
    for i in range(m):
        if signs[i] > 0:
            has_pos = True
        else:
            has_neg = True
    while True:
        if count >= cap:
            return STATUS_FULL, count, mode, kper, t0, z0, u0
        if mode != MODE_FLIGHT:
            want = 1 if mode == MODE_STICK_DRIVE else -1
            if (want > 0 and not has_pos) or (want < 0 and not has_neg):
                return STATUS_DONE, count, mode, kend, tend, z0, 0.0
            i = piece_index(splits, t0)
            kk = kper
            if signs[i] == want:
                tr = t0  # contact force already pulls away: release now
            else:
                while True:
                    i += 1
                    if i == m:
                        i = 0
                        kk += 1
                    if signs[i] == want:
                        break
                tr = splits[i]
            if kk > kend or (kk == kend and tr >= tend):
                return STATUS_DONE, count, mode, kend, tend, z0, 0.0
            out_kind[count] = KIND_RELEASE_DRIVE if mode == MODE_STICK_DRIVE else KIND_RELEASE_BACK
            out_k[count] = kk
            out_t[count] = tr
            out_um[count] = 0.0
            out_up[count] = 0.0
            out_st[count] = False
            count += 1
            mode = MODE_FLIGHT
            kper = kk
            t0 = tr
            u0 = 0.0
            continue
        # ---- flight from the anchor (kper, t0, z0, u0)
        set_anchor(t0, n, p, s0, c0)
        i = piece_index(splits, t0)
        koff = 0
        da = 0.0
        za = z0
        ua = u0
        dend = (kend - kper) * period + tend - t0
        while True:
            db = splits[i + 1] + koff * period - t0
            last = False
            if db >= dend:
                db = dend
                last = True
            zb, ub = flight(db, z0, u0, a, n, s0, c0, invg)
            kind = 0
            lo = 0.0
            hi = db
            zh = zb
            uh = ub
            if signs[i] > 0:  # convex: drive flank first, back flank only at the end point
                if ua < 0.0:
                    if ub <= 0.0:
                        if zb < 0.0:
                            kind = KIND_IMPACT_DRIVE
                            lo = da
                            hi = db
                    elif _tangent_meet(da, za, ua, db, zb, ub) <= 0.0:
                        # the convex gap lies above both end tangents; only if they meet
                        # below the flank can the minimum reach it: locate the minimum
                        dm = refine_turning(da, db, u0, a, n, s0, c0, invg, t0)
                        zm, _ = flight(dm, z0, u0, a, n, s0, c0, invg)
                        if zm < 0.0:
                            kind = KIND_IMPACT_DRIVE
                            lo = da
                            hi = dm
                            zh = zm
                            uh = 0.0
                if kind == 0 and zb > eta:
                    kind = KIND_IMPACT_BACK
                    lo = da
                    hi = db
            else:  # concave: back flank first, drive flank only at the end point
                if ua > 0.0:
                    if ub >= 0.0:
                        if zb > eta:
                            kind = KIND_IMPACT_BACK
                            lo = da
                            hi = db
                    elif _tangent_meet(da, za, ua, db, zb, ub) >= eta:
                        # the concave gap lies below both end tangents
                        dm = refine_turning(da, db, u0, a, n, s0, c0, invg, t0)
                        zm, _ = flight(dm, z0, u0, a, n, s0, c0, invg)
                        if zm > eta:
                            kind = KIND_IMPACT_BACK
                            lo = da
                            hi = dm
                            zh = zm
                            uh = 0.0
                if kind == 0 and zb < 0.0:
                    kind = KIND_IMPACT_DRIVE
                    lo = da
                    hi = db
            if kind != 0:
                if kind == KIND_IMPACT_DRIVE:
                    ds = refine_crossing(lo, hi, zh, uh, 0.0, 1.0, z0, u0, a, n, s0, c0, invg, t0)
                else:
                    ds = refine_crossing(lo, hi, zh, uh, eta, -1.0, z0, u0, a, n, s0, c0, invg, t0)
                _, um = flight(ds, z0, u0, a, n, s0, c0, invg)
                up = -e * um
                tn = t0 + ds
                kn = kper
                while tn >= period:
                    tn -= period
                    kn += 1
                # sign of the contact force from the piece that holds the impact
                sgn_here = signs[piece_index(splits, tn)]
                if kind == KIND_IMPACT_DRIVE:
                    stick = abs(up) < vtol and sgn_here < 0
                    newmode = MODE_STICK_DRIVE
                    zn = 0.0
                else:
                    stick = abs(up) < vtol and sgn_here > 0
                    newmode = MODE_STICK_BACK
                    zn = eta
                out_kind[count] = kind
                out_k[count] = kn
                out_t[count] = tn
                out_um[count] = um
                out_up[count] = up
                out_st[count] = stick
                count += 1
                kper = kn
                t0 = tn
                z0 = zn
                if stick:
                    mode = newmode
                    u0 = 0.0
                else:
                    u0 = up
                break
            if last:
                return STATUS_DONE, count, MODE_FLIGHT, kend, tend, zb, ub
            da = db
            za = zb
            ua = ub
            i += 1
            if i == m:
                i = 0
                koff += 1


# --------------------------------------------------------------------------- #
# smooth two-mass variant (models/twomass.py): RK4 with flank crossings cut out
# --------------------------------------------------------------------------- #
@njit(cache=True)
def _tm_region(z, eta):
    """+1 in drive-flank contact (zeta < 0), -1 in back-flank contact (zeta > eta), 0 free."""
    if z < 0.0:
        return 1
    if z > eta:
        return -1
    return 0


@njit(cache=True)
def _tm_acc(t, z, u, a, n, p, invg, eta, wc, zc, region):
    acc = rel_accel(t, a, n, p, invg)
    if region == 1:
        acc += -wc * wc * z - 2.0 * zc * wc * u
    elif region == -1:
        acc += -wc * wc * (z - eta) - 2.0 * zc * wc * u
    return acc


@njit(cache=True)
def _tm_rk4(t, z, u, h, a, n, p, invg, eta, wc, zc, region):
    k1z = u
    k1u = _tm_acc(t, z, u, a, n, p, invg, eta, wc, zc, region)
    k2z = u + 0.5 * h * k1u
    k2u = _tm_acc(t + 0.5 * h, z + 0.5 * h * k1z, k2z, a, n, p, invg, eta, wc, zc, region)
    k3z = u + 0.5 * h * k2u
    k3u = _tm_acc(t + 0.5 * h, z + 0.5 * h * k2z, k3z, a, n, p, invg, eta, wc, zc, region)
    k4z = u + h * k3u
    k4u = _tm_acc(t + h, z + h * k3z, k4z, a, n, p, invg, eta, wc, zc, region)
    zn = z + h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z)
    un = u + h / 6.0 * (k1u + 2.0 * k2u + 2.0 * k3u + k4u)
    return zn, un


@njit(cache=True)
def integrate(a, n, p, invg, eta, wc, zc, t0, z0, u0, h, nsteps, t_report, cap, sample_every):
    """Integrate the two-mass relative equation; record contact onsets and exits.

    Returns ``(ev_t, ev_flank, ev_speed_in, ev_speed_out, n_ev, s_t, s_z, s_u, n_s)``.
    """
    t_end = t0 + nsteps * h
    ev_t = np.empty(cap)
    ev_f = np.empty(cap, dtype=np.int64)
    ev_v = np.empty(cap)
    ev_x = np.empty(cap)
    n_ev = 0
    ns_cap = nsteps // sample_every + 2 if sample_every > 0 else 1
    s_t = np.empty(ns_cap)
    s_z = np.empty(ns_cap)
    s_u = np.empty(ns_cap)
    n_s = 0
    t = t0
    z = z0
    u = u0
    region = _tm_region(z, eta)
    open_ev = -1
    step = 0
    while t < t_end:
        hs = min(h, t_end - t)
        zn, un = _tm_rk4(t, z, u, hs, a, n, p, invg, eta, wc, zc, region)
        rn = _tm_region(zn, eta)
        if rn != region:
            lo = 0.0
            hi = hs
            for _ in range(80):
                mid = 0.5 * (lo + hi)
                if mid <= lo or mid >= hi:
                    break
                zm, _um = _tm_rk4(t, z, u, mid, a, n, p, invg, eta, wc, zc, region)
                if _tm_region(zm, eta) == region:
                    lo = mid
                else:
                    hi = mid
            zn, un = _tm_rk4(t, z, u, hi, a, n, p, invg, eta, wc, zc, region)
            hs = hi
            rn = _tm_region(zn, eta)
        t += hs
        if rn != region:
            if region == 0:  # contact onset
                if t >= t_report and n_ev < cap:
                    ev_t[n_ev] = t
                    ev_f[n_ev] = rn
                    ev_v[n_ev] = abs(un)
                    ev_x[n_ev] = np.nan
                    open_ev = n_ev
                    n_ev += 1
                else:
                    open_ev = -1
            else:  # contact ends (normally into free flight)
                if open_ev >= 0 and rn == 0:
                    ev_x[open_ev] = abs(un)
                open_ev = -1
        z = zn
        u = un
        region = rn
        step += 1
        if sample_every > 0 and step % sample_every == 0 and t >= t_report and n_s < ns_cap:
            s_t[n_s] = t
            s_z[n_s] = z
            s_u[n_s] = u
            n_s += 1
    return ev_t, ev_f, ev_v, ev_x, n_ev, s_t, s_z, s_u, n_s
