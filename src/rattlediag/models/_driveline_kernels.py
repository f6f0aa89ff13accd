"""numba kernels of the driveline model: right-hand side, event functions and an
event-locating Dormand-Prince 5(4) integrator with dense output.

Private module, imported lazily by :mod:`rattlediag.models.driveline`.  Everything
here works on plain float64/int64 arrays; the layout of the parameter arrays is
defined by the ``P_*`` and ``G_*`` index constants below and filled in by
``driveline._pack``.

State vector ``y`` (``G`` loose gears, ``nq = 3 + G``)::

    y[0:nq]          vibratory angles phi_i = theta_i - Omega_i t [rad]
                     (flywheel, clutch hub, input gear, loose gears)
    y[nq:2nq]        vibratory speeds [rad/s]
    y[2nq]           governor filter state (low-passed flywheel speed) [rad/s]
    y[2nq+1]         governor integral torque [N m]
    y[2nq+2]         work done on the flywheel by the net engine torque and the governor [J]
    y[2nq+3]         energy dissipated (clutch, shaft, drags, mesh damping) [J]
    y[2nq+4+2g]      integral of the mesh force of gear g [N s]
    y[2nq+5+2g]      energy dissipated in the mesh damper of gear g [J]

Only ``y[0:2nq+2]`` enter the error norm; the accumulators are integrated along.

Discrete modes ``modes`` (int64): ``modes[0]`` clutch stage (-1, 0, +1), then per
gear ``modes[1+g]`` contact (+1 drive flank, 0 separated, -1 back flank) and
``modes[1+G+g]`` mesh stiffness level (1: n+1 tooth pairs, 0: n pairs).  Within a
step the modes are frozen, so every force law is smooth (its continuation beyond a
boundary is used by the stages); every mode change is an event located by root
finding on the dense output.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

# --------------------------------------------------------------------------- #
# parameter layout
# --------------------------------------------------------------------------- #
P_OMEGA = 0  # nominal crank speed [rad/s]
P_I1 = 1
P_I2 = 2
P_I3 = 3
P_KC1 = 4
P_KC2 = 5
P_PHI1 = 6  # transition angle [rad]
P_HC1 = 7
P_HC2 = 8
P_CC1 = 9
P_CC2 = 10
P_V0 = 11  # friction regularisation velocity [rad/s]
P_KS = 12
P_CS = 13
P_TD3 = 14
P_CH3 = 15
P_TLOAD = 16  # mean load torque on the flywheel [N m]
P_TMEAN = 17  # mean of the engine torque table [N m] (subtracted)
P_GKI = 18  # governor integral gain [N m/rad]
P_GKP = 19  # governor proportional gain [N m s/rad]
P_GTAU = 20  # governor filter time constant [s]
P_TPER = 21  # period of the torque table [rad]
P_TSCALE = 22  # multiplier of the fluctuating engine torque
P_PRESC = 23  # 1: prescribed harmonic input-gear motion
P_PAMP = 24  # prescribed amplitude of phi3 [rad]
P_POMG = 25  # prescribed angular frequency [rad/s]
P_HMAX = 26  # largest step [s]
P_STALL = 27  # abort when |phi1'| exceeds this [rad/s]
P_THETA0 = 28  # crank angle at t = 0 [rad]
P_VDRAG = 29  # regularisation speed of the constant drag sign [rad/s]
P_PPHASE = 30  # phase of the prescribed motion at t = 0 [rad]
N_P = 31

G_R3 = 0  # base radius of the driver gear [m]
G_R4 = 1  # base radius of the loose gear [m]
G_I4 = 2
G_B = 3  # backlash on the line of action [m]; 0 = no dead zone
G_KLO = 4  # mesh stiffness with n tooth pairs [N/m]
G_KHI = 5  # mesh stiffness with n + 1 tooth pairs [N/m]
G_CG = 6  # mesh damping in contact [N s/m]
G_TD = 7  # constant drag [N m]
G_CH = 8  # speed-proportional drag [N m s/rad]
G_Z3 = 9  # teeth of the driver gear
G_FHI = 10  # fraction of the mesh cycle with n + 1 pairs
G_OMEGA4 = 11  # nominal loose-gear speed [rad/s]
G_Z4 = 12  # teeth of the loose gear
G_NPITCH = 13  # 0 (no pitch deviations) or z4
G_VARY = 14  # 1: time-varying mesh stiffness (mesh-switch events)
G_HC = 15  # first step after entering contact [s] (a fraction of the contact period)
G_CH2 = 16  # quadratic drag [N m s^2/rad^2]
N_G = 17

# event kinds recorded
EV_DRIVE_IN = 1
EV_DRIVE_OUT = 2
EV_BACK_IN = 3
EV_BACK_OUT = 4

# status codes
ST_DONE = 0
ST_EVENTS_FULL = 1
ST_NONFINITE = 3
ST_UNDERFLOW = 4
ST_STALL = 5
ST_MAXSTEPS = 6

# Dormand-Prince 5(4) tableau and Hairer's dense output (as scipy's RK45)
_C = np.array([0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0])
_A = np.array(
    [
        [0.0, 0.0, 0.0, 0.0, 0.0],
        [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0],
        [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0],
        [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0],
        [19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0, 0.0],
        [9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0],
    ]
)
_B = np.array([35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0])
_E = np.array(
    [-71.0 / 57600.0, 0.0, 71.0 / 16695.0, -71.0 / 1920.0, 17253.0 / 339200.0, -22.0 / 525.0, 1.0 / 40.0]
)
_P = np.array(
    [
        [1.0, -8048581381.0 / 2820520608.0, 8663915743.0 / 2820520608.0, -12715105075.0 / 11282082432.0],
        [0.0, 0.0, 0.0, 0.0],
        [0.0, 131558114200.0 / 32700410799.0, -68118460800.0 / 10900136933.0, 87487479700.0 / 32700410799.0],
        [0.0, -1754552775.0 / 470086768.0, 14199869525.0 / 1410260304.0, -10690763975.0 / 1880347072.0],
        [0.0, 127303824393.0 / 49829197408.0, -318862633887.0 / 49829197408.0, 701980252875.0 / 199316789632.0],
        [0.0, -282668133.0 / 205662961.0, 2019193451.0 / 616988883.0, -1453857185.0 / 822651844.0],
        [0.0, 40617522.0 / 29380423.0, -110615467.0 / 29380423.0, 69997945.0 / 29380423.0],
    ]
)


# --------------------------------------------------------------------------- #
# force laws (small pure kernels, tested one by one)
# --------------------------------------------------------------------------- #
@njit(cache=True)
def clutch_spring(phi, stage, k1, k2, phi1):
    """Elastic clutch torque K(phi) [N m] continued smoothly within ``stage``."""
    if stage == 0:
        return k1 * phi
    if stage > 0:
        return k1 * phi1 + k2 * (phi - phi1)
    return -k1 * phi1 + k2 * (phi + phi1)


@njit(cache=True)
def clutch_stage_of(phi, phi1):
    """Stage of a clutch twist ``phi`` [rad]: 0 inside +-phi1, else its sign."""
    if phi > phi1:
        return 1
    if phi < -phi1:
        return -1
    return 0


@njit(cache=True)
def table_value(table, period, theta):
    """Periodic linear interpolation of a uniform table over one ``period`` [rad]."""
    n = table.size
    u = theta / period
    u = (u - math.floor(u)) * n
    i = int(u)
    f = u - i
    if i >= n:
        i -= n
    j = i + 1
    if j >= n:
        j = 0
    return table[i] + f * (table[j] - table[i])


@njit(cache=True)
def pitch_error(pit, g, npitch, z4, theta4):
    """Transmission error of loose gear ``g``'s teeth at its angle ``theta4`` [rad].

    Linear interpolation between the per-tooth flank positions ``pit[g, k]`` [m]
    (tooth k at 2 pi k / z4).  Returns (x_er [m], d x_er / d theta4 [m/rad]).
    """
    if npitch == 0:
        return 0.0, 0.0
    u = theta4 * z4 / (2.0 * math.pi)
    i0 = math.floor(u)
    f = u - i0
    i = int(i0) % npitch
    j = i + 1
    if j == npitch:
        j = 0
    d = pit[g, j] - pit[g, i]
    return pit[g, i] + f * d, d * z4 / (2.0 * math.pi)


@njit(cache=True)
def smooth_sign(v, v0):
    """tanh(v / v0), exactly +-1 beyond |v| = 20 v0 (where tanh rounds to +-1)."""
    u = v / v0
    if u > 20.0:
        return 1.0
    if u < -20.0:
        return -1.0
    return math.tanh(u)


@njit(cache=True)
def dead_zone(x, mode, b):
    """Deflection F(x) of the dead-zone law within a contact ``mode`` [m]."""
    if mode == 1:
        return x
    if mode == -1:
        return x + b
    return 0.0


# --------------------------------------------------------------------------- #
# right-hand side
# --------------------------------------------------------------------------- #
@njit(cache=True)
def _presc(t, p):
    a = p[P_PAMP]
    w = p[P_POMG]
    s = math.sin(w * t + p[P_PPHASE])
    c = math.cos(w * t + p[P_PPHASE])
    return a * s, a * w * c, -a * w * w * s


@njit(cache=True)
def rhs(t, y, modes, p, gp, table, pit, dy, aux):
    """Time derivative ``dy`` of the state ``y`` with the discrete ``modes`` frozen.

    ``aux`` receives, per gear g: ``aux[3g]`` the mesh displacement x [m],
    ``aux[3g+1]`` the mesh force W [N], ``aux[3g+2]`` the relative velocity x' [m/s].
    """
    G = gp.shape[0]
    nq = 3 + G
    om = p[P_OMEGA]
    presc = p[P_PRESC] > 0.5
    ph1 = y[0]
    ph2 = y[1]
    ph3 = y[2]
    w1 = y[nq]
    w2 = y[nq + 1]
    w3 = y[nq + 2]
    a3_presc = 0.0
    if presc:
        ph3, w3, a3_presc = _presc(t, p)
    # clutch
    st = modes[0]
    phc = ph1 - ph2
    vc = w1 - w2
    kc = clutch_spring(phc, st, p[P_KC1], p[P_KC2], p[P_PHI1])
    if st == 0:
        hc = p[P_HC1]
        cc = p[P_CC1]
    else:
        hc = p[P_HC2]
        cc = p[P_CC2]
    fr = hc * smooth_sign(vc, p[P_V0])
    tc = kc + fr + cc * vc
    # shaft
    ts = p[P_KS] * (ph2 - ph3) + p[P_CS] * (w2 - w3)
    # input-gear drag on the absolute speed
    w3abs = om + w3
    td3 = p[P_TD3] * smooth_sign(w3abs, p[P_VDRAG]) + p[P_CH3] * w3abs
    diss = fr * vc + cc * vc * vc + p[P_CS] * (w2 - w3) * (w2 - w3) + td3 * w3abs
    mesh_t3 = 0.0
    for g in range(G):
        r3 = gp[g, G_R3]
        r4 = gp[g, G_R4]
        om4 = gp[g, G_OMEGA4]
        ph4 = y[3 + g]
        w4 = y[nq + 3 + g]
        w4abs = om4 + w4
        xer, dxer = pitch_error(pit, g, int(gp[g, G_NPITCH]), gp[g, G_Z4], om4 * t + ph4)
        x = r3 * ph3 - r4 * ph4 - xer
        xd = r3 * w3 - r4 * w4 - dxer * w4abs
        m = modes[1 + g]
        if m != 0:
            k = gp[g, G_KHI] if modes[1 + G + g] == 1 else gp[g, G_KLO]
            cg = gp[g, G_CG]
            wf = k * dead_zone(x, m, gp[g, G_B]) + cg * xd
            dmesh = cg * xd * xd
        else:
            wf = 0.0
            dmesh = 0.0
        td4 = gp[g, G_TD] * smooth_sign(w4abs, p[P_VDRAG]) + (gp[g, G_CH] + gp[g, G_CH2] * abs(w4abs)) * w4abs
        dy[3 + g] = w4
        dy[nq + 3 + g] = ((r4 + dxer) * wf - td4) / gp[g, G_I4]
        mesh_t3 += r3 * wf
        diss += td4 * w4abs + dmesh
        dy[2 * nq + 4 + 2 * g] = wf
        dy[2 * nq + 5 + 2 * g] = dmesh
        aux[3 * g] = x
        aux[3 * g + 1] = wf
        aux[3 * g + 2] = xd
    if presc:
        dy[0] = 0.0
        dy[1] = 0.0
        dy[2] = 0.0
        dy[nq] = 0.0
        dy[nq + 1] = 0.0
        dy[nq + 2] = 0.0
        dy[2 * nq] = 0.0
        dy[2 * nq + 1] = 0.0
        dy[2 * nq + 2] = 0.0
        dy[2 * nq + 3] = diss
        return
    # net engine torque (mean replaced by the load) and governor
    te = table_value(table, p[P_TPER], p[P_THETA0] + om * t + ph1)
    tin = p[P_TLOAD] + p[P_TSCALE] * (te - p[P_TMEAN]) + y[2 * nq + 1] - p[P_GKP] * y[2 * nq]
    dy[0] = w1
    dy[1] = w2
    dy[2] = w3
    dy[nq] = (tin - tc) / p[P_I1]
    dy[nq + 1] = (tc - ts) / p[P_I2]
    dy[nq + 2] = (ts - td3 - mesh_t3) / p[P_I3]
    dy[2 * nq] = (w1 - y[2 * nq]) / p[P_GTAU]
    dy[2 * nq + 1] = -p[P_GKI] * w1
    dy[2 * nq + 2] = tin * (om + w1)
    dy[2 * nq + 3] = diss


# --------------------------------------------------------------------------- #
# event functions (negative inside the current mode, zero at a mode change)
# --------------------------------------------------------------------------- #
@njit(cache=True)
def event_values(t, q, modes, bnext, p, gp, pit, gv):
    """Event functions from the angles ``q`` (vibratory, [rad]); an event is a rise through 0.

    ``gv[0:2]`` clutch stage boundaries; per gear ``gv[2+3g]`` drive flank,
    ``gv[3+3g]`` back flank, ``gv[4+3g]`` next mesh-stiffness switch.
    Inactive functions are -1.
    """
    G = gp.shape[0]
    om = p[P_OMEGA]
    phi1 = p[P_PHI1]
    ph3 = q[2]
    if p[P_PRESC] > 0.5:
        ph3, _w, _a = _presc(t, p)
        gv[0] = -1.0
        gv[1] = -1.0
    else:
        phc = q[0] - q[1]
        st = modes[0]
        if st == 0:
            gv[0] = (phc - phi1) / phi1
            gv[1] = (-phc - phi1) / phi1
        elif st > 0:
            gv[0] = (phi1 - phc) / phi1
            gv[1] = -1.0
        else:
            gv[0] = -1.0
            gv[1] = (phc + phi1) / phi1
    for g in range(G):
        r3 = gp[g, G_R3]
        r4 = gp[g, G_R4]
        b = gp[g, G_B]
        om4 = gp[g, G_OMEGA4]
        ph4 = q[3 + g]
        xer, _d = pitch_error(pit, g, int(gp[g, G_NPITCH]), gp[g, G_Z4], om4 * t + ph4)
        x = r3 * ph3 - r4 * ph4 - xer
        m = modes[1 + g]
        if b <= 0.0:  # no dead zone: the flank changes at x = 0 without free flight
            gv[2 + 3 * g] = -1.0
            gv[3 + 3 * g] = -1.0
        elif m == 0:
            gv[2 + 3 * g] = x / b
            gv[3 + 3 * g] = -(x + b) / b
        elif m == 1:
            gv[2 + 3 * g] = -x / b
            gv[3 + 3 * g] = -1.0
        else:
            gv[2 + 3 * g] = -1.0
            gv[3 + 3 * g] = (x + b) / b
        if gp[g, G_VARY] > 0.5:
            gv[4 + 3 * g] = gp[g, G_Z3] * (om * t + ph3) / (2.0 * math.pi) - bnext[g]
        else:
            gv[4 + 3 * g] = -1.0


@njit(cache=True)
def _dense_w(theta, w):
    """Weights of the stages in the dense output at the step fraction ``theta``."""
    t1 = theta
    t2 = t1 * theta
    t3 = t2 * theta
    t4 = t3 * theta
    for j in range(7):
        w[j] = _P[j, 0] * t1 + _P[j, 1] * t2 + _P[j, 2] * t3 + _P[j, 3] * t4


@njit(cache=True)
def _dense_q(y0, K, h, theta, nq, q, w):
    """Angles (the first ``nq`` components) at the step fraction ``theta``."""
    _dense_w(theta, w)
    for i in range(nq):
        s = 0.0
        for j in range(7):
            s += K[j, i] * w[j]
        q[i] = y0[i] + h * s


@njit(cache=True)
def _dense_all(y0, K, h, theta, out, w):
    """The whole state at the step fraction ``theta``."""
    _dense_w(theta, w)
    for i in range(y0.size):
        s = 0.0
        for j in range(7):
            s += K[j, i] * w[j]
        out[i] = y0[i] + h * s


@njit(cache=True)
def _apply_event(i, t, y, modes, bnext, p, gp, pit, aux, acc, E_t, E_kind, E_gear, E_v, E_crank, E_imp, E_dis, ne):
    """Change the mode for event function ``i`` at the state ``y``; record contact events.

    Returns the new number of recorded events.
    """
    G = gp.shape[0]
    nq = 3 + G
    if i < 2:
        st = modes[0]
        if st == 0:
            modes[0] = 1 if i == 0 else -1
        else:
            modes[0] = 0
        acc[1] += 1.0
        return ne
    g = (i - 2) // 3
    kind = (i - 2) % 3
    om4 = gp[g, G_OMEGA4]
    r3 = gp[g, G_R3]
    r4 = gp[g, G_R4]
    ph3 = y[2]
    w3 = y[nq + 2]
    if p[P_PRESC] > 0.5:
        ph3, w3, _a = _presc(t, p)
    ph4 = y[3 + g]
    w4 = y[nq + 3 + g]
    xer, dxer = pitch_error(pit, g, int(gp[g, G_NPITCH]), gp[g, G_Z4], om4 * t + ph4)
    x = r3 * ph3 - r4 * ph4 - xer
    xd = r3 * w3 - r4 * w4 - dxer * (om4 + w4)
    if kind == 2:  # mesh stiffness switch: record the work of the stiffness change
        m = modes[1 + g]
        f = dead_zone(x, m, gp[g, G_B])
        lvl = modes[1 + G + g]
        if lvl == 1:
            acc[0] += 0.5 * (gp[g, G_KLO] - gp[g, G_KHI]) * f * f
            modes[1 + G + g] = 0
            bnext[g] = math.floor(bnext[g]) + 1.0
        else:
            acc[0] += 0.5 * (gp[g, G_KHI] - gp[g, G_KLO]) * f * f
            modes[1 + G + g] = 1
            bnext[g] = bnext[g] + gp[g, G_FHI]
        acc[2] += 1.0
        return ne
    m = modes[1 + g]
    code = 0
    v = 0.0
    if kind == 0:
        if m == 0:
            modes[1 + g] = 1
            code = EV_DRIVE_IN
            v = xd
        else:
            modes[1 + g] = 0
            code = EV_DRIVE_OUT
            v = -xd
    else:
        if m == 0:
            modes[1 + g] = -1
            code = EV_BACK_IN
            v = -xd
        else:
            modes[1 + g] = 0
            code = EV_BACK_OUT
            v = xd
    if ne < E_t.size:
        E_t[ne] = t
        E_kind[ne] = code
        E_gear[ne] = g
        E_v[ne] = v
        E_crank[ne] = p[P_THETA0] + p[P_OMEGA] * t + y[0]
        E_imp[ne] = y[2 * nq + 4 + 2 * g]
        E_dis[ne] = y[2 * nq + 5 + 2 * g]
    return ne + 1


# --------------------------------------------------------------------------- #
# the integrator
# --------------------------------------------------------------------------- #
@njit(cache=True)
def integrate(
    t, t_end, y, modes, bnext, h, p, gp, table, pit, atol, rtol,
    fs, t_rec0, k_next, n_samples, H_q, H_v, H_a, H_x, H_xv, H_w, H_c,
    E_t, E_kind, E_gear, E_v, E_crank, E_imp, E_dis, acc, max_steps,
):
    """Integrate from ``t`` to ``t_end`` in place (``y``, ``modes``, ``bnext``, ``acc``).

    Events are located by Illinois root finding on the 4th-order dense output to
    1e-9 of the step.  Samples at ``t_rec0 + k / fs`` (k = k_next .. n_samples-1)
    are written to the history arrays.  Returns (status, t, h, k_next, n_events,
    n_steps, n_rejected).

    ``acc``: [0] work of the mesh-stiffness switches [J], [1] clutch stage changes,
    [2] mesh switches.
    """
    n = y.size
    G = gp.shape[0]
    nq = 3 + G
    ndyn = 2 * nq + 2
    nev = 2 + 3 * G
    K = np.empty((7, n))
    ytmp = np.empty(n)
    ynew = np.empty(n)
    ys = np.empty(n)
    dys = np.empty(n)
    aux = np.empty(3 * G)
    q = np.empty(nq)
    wd = np.empty(7)
    g0 = np.empty(nev)
    g1 = np.empty(nev)
    gs = np.empty(nev)
    hmax = p[P_HMAX]
    ne = 0
    nsteps = 0
    nrej = 0
    fsal = False
    status = ST_DONE
    thetas = np.array([0.25, 0.5, 0.75, 1.0])
    g0_valid = False
    err_old = 1e-4
    while t < t_end:
        if nsteps >= max_steps:
            status = ST_MAXSTEPS
            break
        if ne >= E_t.size - 4:
            status = ST_EVENTS_FULL
            break
        if t_end - t <= 1e-13 * max(1.0, abs(t)):
            t = t_end  # within rounding of the end (e.g. an event just before it)
            break
        if h > hmax:
            h = hmax
        last = False
        if t + h >= t_end:
            h = t_end - t
            last = True
        if h < 1e-14 * max(1.0, abs(t)):
            status = ST_UNDERFLOW
            break
        if not fsal:
            rhs(t, y, modes, p, gp, table, pit, K[0], aux)
        # stages
        for s in range(1, 6):
            for i in range(n):
                acc_i = 0.0
                for j in range(s):
                    acc_i += _A[s, j] * K[j, i]
                ytmp[i] = y[i] + h * acc_i
            rhs(t + _C[s] * h, ytmp, modes, p, gp, table, pit, K[s], aux)
        for i in range(n):
            acc_i = 0.0
            for j in range(6):
                acc_i += _B[j] * K[j, i]
            ynew[i] = y[i] + h * acc_i
        rhs(t + h, ynew, modes, p, gp, table, pit, K[6], aux)
        err = 0.0
        for i in range(ndyn):
            e = 0.0
            for j in range(7):
                e += _E[j] * K[j, i]
            sc = atol[i] + rtol * max(abs(y[i]), abs(ynew[i]))
            r = h * e / sc
            err += r * r
        err = math.sqrt(err / ndyn)
        nsteps += 1
        if not (err <= 1.0):
            nrej += 1
            if err != err:  # NaN: non-finite stage
                fac = 0.1
            else:
                fac = max(0.2, 0.9 * err ** -0.2)
            h = h * fac
            fsal = True  # K[0] is still valid at (t, y)
            continue
        # PI step-size control (Hairer's DOPRI5: beta = 0.04)
        err_c = max(err, 1e-10)
        fac = min(5.0, max(0.2, 0.9 * err_c ** -0.17 * err_old ** 0.04))
        err_old = max(err_c, 1e-4)
        # ---- event detection on the dense output
        if not g0_valid:
            event_values(t, y[:nq], modes, bnext, p, gp, pit, g0)
            g0_valid = True
        th_a = 0.0
        found = -1
        th_hit = 1.0
        for k in range(thetas.size):
            th = thetas[k]
            if th == 1.0:
                for i in range(nq):
                    q[i] = ynew[i]
            else:
                _dense_q(y, K, h, th, nq, q, wd)
            event_values(t + th * h, q, modes, bnext, p, gp, pit, g1)
            for i in range(nev):
                if g1[i] > 0.0:
                    # root of event i in [th_a, th] (Illinois)
                    if th_a == 0.0:
                        ga = g0[i]
                    else:
                        _dense_q(y, K, h, th_a, nq, q, wd)
                        event_values(t + th_a * h, q, modes, bnext, p, gp, pit, gs)
                        ga = gs[i]
                    if ga > 0.0:
                        ga = -1e-300  # started on the boundary: the event is at th_a
                    a = th_a
                    b = th
                    gb = g1[i]
                    side = 0
                    for _it in range(200):
                        if b - a <= 1e-9:
                            break
                        c = (a * gb - b * ga) / (gb - ga)
                        if not (c > a and c < b):
                            c = 0.5 * (a + b)
                        _dense_q(y, K, h, c, nq, q, wd)
                        event_values(t + c * h, q, modes, bnext, p, gp, pit, gs)
                        gc = gs[i]
                        if gc > 0.0:
                            b = c
                            gb = gc
                            if side == 1:
                                ga *= 0.5
                            side = 1
                        else:
                            a = c
                            ga = gc
                            if side == -1:
                                gb *= 0.5
                            side = -1
                    if b < th_hit or found < 0:
                        th_hit = b
                        found = i
            if found >= 0:
                break
            th_a = th
        # ---- accept (up to the event)
        if found >= 0:
            t_new = t + th_hit * h
            _dense_all(y, K, h, th_hit, ys, wd)
        else:
            t_new = t + h
            if last:
                t_new = t_end
            for i in range(n):
                ys[i] = ynew[i]
        # samples in (t, t_new]
        while k_next < n_samples:
            ts = t_rec0 + k_next / fs
            if ts > t_new:
                break
            if ts >= t:
                th = (ts - t) / h
                if th > 1.0:
                    th = 1.0
                _dense_all(y, K, h, th, ytmp, wd)
                rhs(ts, ytmp, modes, p, gp, table, pit, dys, aux)
                if p[P_PRESC] > 0.5:
                    a_, b_, c_ = _presc(ts, p)
                    ytmp[2] = a_
                    ytmp[nq + 2] = b_
                    dys[nq + 2] = c_
                for i in range(nq):
                    H_q[i, k_next] = ytmp[i]
                    H_v[i, k_next] = ytmp[nq + i]
                    H_a[i, k_next] = dys[nq + i]
                for g in range(G):
                    H_x[g, k_next] = aux[3 * g]
                    H_xv[g, k_next] = aux[3 * g + 2]
                    H_w[g, k_next] = aux[3 * g + 1]
                    H_c[g, k_next] = modes[1 + g]
            k_next += 1
        t = t_new
        for i in range(n):
            y[i] = ys[i]
        # divergence checks
        bad = False
        for i in range(n):
            if not math.isfinite(y[i]):
                bad = True
        if bad:
            status = ST_NONFINITE
            break
        if abs(y[nq]) > p[P_STALL]:
            status = ST_STALL
            break
        if found >= 0:
            ne = _apply_event(found, t, y, modes, bnext, p, gp, pit, aux, acc,
                              E_t, E_kind, E_gear, E_v, E_crank, E_imp, E_dis, ne)
            # simultaneous events: settle every function that is not negative now
            for _k in range(8):
                event_values(t, y[:nq], modes, bnext, p, gp, pit, gs)
                j = -1
                for i in range(nev):
                    if gs[i] >= 0.0:
                        j = i
                        break
                if j < 0:
                    break
                ne = _apply_event(j, t, y, modes, bnext, p, gp, pit, aux, acc,
                                  E_t, E_kind, E_gear, E_v, E_crank, E_imp, E_dis, ne)
            fsal = False
            g0_valid = False
            # entering a contact: start with a step resolving the contact oscillation
            if found >= 2 and (found - 2) % 3 != 2:
                g = (found - 2) // 3
                if modes[1 + g] != 0:
                    h = min(h, gp[g, G_HC])
        else:
            for i in range(n):
                K[0, i] = K[6, i]
            for i in range(nev):
                g0[i] = g1[i]  # the event functions at the end of this step start the next
            fsal = True
            h = h * fac
    return status, t, h, k_next, ne, nsteps, nrej
