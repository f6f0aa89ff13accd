"""The impact model: a free gear rattling in its backlash, solved exactly event by event.

Model (docs/physics.md#impact-model, the paper's equations 4 to 10).  The driver (element 1, the
input gear reduced to the line of action) moves as ``x1(t)``; the free (loose)
gear of mass ``m2`` flies under the constant drag force ``R2`` (the drag at the gear's mean speed) inside the backlash
``x_eta`` and hits the drive flank (``x2 = x1``) or the back flank
(``x2 = x1 + x_eta``) with Newton's restitution law ``zeta'+ = -e zeta'-``.

Dimensionless form, ``tau = omega t``, ``zeta = (x2 - x1)/X1``::

    zeta'' = -s''(tau) - 1/Gamma,     x1 = X1 s(tau)
    Gamma = m2 X1 omega^2 / R2,       eta = x_eta / X1

with ``s = sin`` for the harmonic driver.  Between events the motion is a
parabola plus the driver's sines; impacts are the roots of that closed form,
bracketed with the convexity of the gap between the (precomputed) sign changes of
``f = zeta''`` so that no grazing contact can be stepped over, and refined to
machine precision (:mod:`rattlediag.models._impact_kernels`).  Sticking on either
flank lasts while the contact force presses the teeth together (docs/physics.md#sticking-chatter:
drive ``f <= 0``, back ``f >= 0``) and ends when it changes sign.  Chatter, the
Zeno sequence of ever smaller impacts, is resolved into sticking when an impact
leaves less than ``v_tol`` (default 1e-7 X1 omega) of relative speed on a flank the
contact force presses on.

C_M / C_s convention "B-i" (docs/physics.md#cm-cs): ``C_M = R2/(m2 omega^2 x_eta)``,
``C_s = x_eta/X1``, so ``Gamma = 1/(C_M C_s)`` and ``eta = C_s``.

Drivers from a configuration (:func:`physical_params`):

``harmonic``
    ``x1 = X1 sin(omega t)`` with ``X1 = impact.amplitude_m`` and
    ``omega = 2 pi impact.frequency_Hz`` (or the firing frequency when a speed is given).
``engine``
    The engine torque ``T_e(t) = T0 + sum_k A_k sin(o_k Omega t + phi_k)`` of
    :func:`rattlediag.engine.engine_torque` drives an *equivalent system* whose
    periodic steady state gives the driver motion.  ``impact.equivalent_system``:

    - ``"driveline"`` (default): the driveline up to the input gear, flywheel ``I1``
      -- clutch stage 1 (``k_c1``, ``c_c1``, hysteresis ``H_c1``) -- hub ``I2`` --
      input shaft (``k_s``, ``c_s``) -- input gear ``I3`` (with its viscous drag), the
      torque acting on ``I1``; ``x1 = r_b1 theta_3``.  As in the driveline model
      (:mod:`rattlediag.models.driveline`), the loose gears ride on the input gear
      while they are on the drive flank (the state separation starts from), so their
      inertias and speed drags are reflected through the ratio onto ``I3``, and the
      idle governor acts on the flywheel.  The periodic steady state is solved by
      harmonic balance (:func:`rattlediag.models.equivalent.driveline_response`): the engine torque acts at the
      actual crank angle ``Omega t + phi_1``, and the clutch dry friction is its
      describing function ``c_eq = 4 H/(pi omega A)`` (:func:`~rattlediag.models.equivalent.clutch_equivalent_damping`;
      for the multi-harmonic twist its power-equivalent form
      :func:`~rattlediag.models.equivalent.energy_equivalent_damping`) iterated on the relative clutch motion, plus
      the harmonics of the rest of the friction law evaluated in time.  The
      ``details`` report the clutch's equivalent damping and twist range and whether
      it stays in stage 1 (outside it the equivalent does not hold), and
      ``gamma_eff_unfiltered``, the peak of the whole response before the band filter.
    - ``"given"``: equation (10) with constant ``impact.equivalent_mass_kg``,
      ``impact.equivalent_damping_N_s_per_m`` and ``impact.equivalent_stiffness_N_per_m``.

    The mean torque (order 0) only sets the mean rotation and is left out.  The
    driver carries every harmonic ``k/L`` of the firing frequency the response has up
    to the highest engine order (the clutch friction also answers at harmonics the
    engine does not excite), seen through the Gamma_eff band filter of both models
    (below a quarter of the contact frequency, :func:`rattlediag.models.equivalent.gamma_eff_gain`;
    for the engine orders its gain is 0.98..1).  The
    dimensionless groups are taken from the dominant (firing) harmonic:
    ``omega`` is the firing angular frequency and ``X1 = max(-x1'')/omega^2``, so
    that ``Gamma = Gamma_eff = m2 max(-x1'')/R2`` (docs/physics.md#gamma-eff) and ``Gamma > 1`` is
    the rattle criterion for any driver.  ``x1/X1 = s(tau)`` then carries every
    engine order as ``n = order / firing order`` harmonics of ``tau``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..errors import ParameterError, SolverError
from .equivalent import (
    chain_from_config,
    driveline_response,
    engine_harmonics,
    gamma_eff_cutoff_Hz,
    gamma_eff_gain,
    loose_gear_drag_torque_Nm,
    max_trig,
    period_cycles,
)
from .regime import classify_regime, detect_period
from .results import FLANK_BACK, FLANK_DRIVE, ImpactEvents, flank_name

__all__ = [
    "Driver",
    "DriverScatter",
    "driver_scatter",
    "scatter_normals",
    "scatter_from_config",
    "ImpactParams",
    "ImpactResult",
    "harmonic_driver",
    "simulate_dimless",
    "physical_params",
    "simulate",
    "cm_cs_from",
    "gamma_eta_from",
    "DEFAULT_V_TOL",
]

DEFAULT_V_TOL = 1e-7
"""Chatter cut-off [X1 omega]: smaller post-impact speeds on a pressed flank stick."""

_CONVENTIONS = ("B-i",)


# --------------------------------------------------------------------------- #
# C_M / C_s
# --------------------------------------------------------------------------- #
def cm_cs_from(gamma: float, eta: float, convention: str = "B-i") -> tuple[float, float]:
    """Paper parameters (C_M, C_s) from (Gamma, eta).

    Convention "B-i" (docs/physics.md#cm-cs): ``C_M = R2/(m2 omega^2 x_eta) = 1/(Gamma eta)``,
    ``C_s = x_eta/X1 = eta``.

    Parameters
    ----------
    gamma : float
        ``Gamma = m2 X1 omega^2 / R2``, dimensionless, > 0.
    eta : float
        ``eta = x_eta / X1``, dimensionless, > 0.
    convention : {'B-i'}
        The C_M / C_s convention (the only one implemented).

    Returns
    -------
    C_M, C_s : float
        Dimensionless paper parameters.
    """
    _check_convention(convention)
    return 1.0 / (gamma * eta), float(eta)


def gamma_eta_from(cm: float, cs: float, convention: str = "B-i") -> tuple[float, float]:
    """(Gamma, eta) from the paper parameters (C_M, C_s): ``Gamma = 1/(C_M C_s)``, ``eta = C_s``.

    Parameters
    ----------
    cm, cs : float
        C_M and C_s, dimensionless, > 0 (convention B-i, docs/physics.md#cm-cs).
    convention : {'B-i'}
        The C_M / C_s convention (the only one implemented).

    Returns
    -------
    gamma, eta : float
        Dimensionless groups.
    """
    _check_convention(convention)
    return 1.0 / (cm * cs), float(cs)


def _check_convention(convention: str) -> None:
    if convention not in _CONVENTIONS:
        raise ParameterError(f"convention={convention!r} is not known: use one of {', '.join(_CONVENTIONS)}")


# --------------------------------------------------------------------------- #
# driver
# --------------------------------------------------------------------------- #
@dataclass(frozen=True, eq=False)
class Driver:
    """Dimensionless driver motion ``x1/X1 = s(tau) = sum_k a_k sin(n_k tau + p_k)``.

    Attributes
    ----------
    amplitudes : ndarray, shape (K,)
        ``a_k`` [X1].
    multiples : ndarray, shape (K,)
        ``n_k``, harmonic numbers of the forcing frequency (engine order / firing order),
        dimensionless.
    phases : ndarray, shape (K,)
        ``p_k`` [rad].
    period_cycles : int
        Period of ``s`` in forcing cycles (``2 pi period_cycles`` in tau).
    description : str
        Where the driver comes from.
    """

    amplitudes: np.ndarray
    multiples: np.ndarray
    phases: np.ndarray
    period_cycles: int = 1
    description: str = "harmonic"

    def s(self, tau):
        """Driver displacement ``x1/X1`` at ``tau``."""
        tau = np.asarray(tau, dtype=float)[..., None]
        return np.sum(self.amplitudes * np.sin(self.multiples * tau + self.phases), axis=-1)

    def ds(self, tau):
        """Driver velocity ``x1'/(X1 omega)``."""
        tau = np.asarray(tau, dtype=float)[..., None]
        return np.sum(self.amplitudes * self.multiples * np.cos(self.multiples * tau + self.phases), axis=-1)

    def dds(self, tau):
        """Driver acceleration ``x1''/(X1 omega^2)``."""
        tau = np.asarray(tau, dtype=float)[..., None]
        return -np.sum(
            self.amplitudes * self.multiples**2 * np.sin(self.multiples * tau + self.phases), axis=-1
        )

    def to_dict(self) -> dict:
        return {
            "description": self.description,
            "period_cycles": int(self.period_cycles),
            "harmonics": [
                {"multiple": float(n), "amplitude": float(a), "phase_rad": float(p)}
                for a, n, p in zip(self.amplitudes, self.multiples, self.phases)
            ],
        }


def harmonic_driver() -> Driver:
    """The harmonic driver ``x1 = X1 sin(tau)``."""
    return Driver(np.array([1.0]), np.array([1.0]), np.array([0.0]), 1, "harmonic")


# --------------------------------------------------------------------------- #
# per-firing-period scatter of the driver (docs/physics.md#driver-scatter)
# --------------------------------------------------------------------------- #
_SCATTER_TAG = 0x5CA77E12
"""Mixed into the scatter's seeds so that its draws are independent of other streams of the same seed."""

_SCATTER_CLIP = 3.0
"""Normal draws of the scatter are clipped at this many standard deviations."""


@dataclass(frozen=True, eq=False)
class DriverScatter:
    """Per-forcing-cycle scatter of the driver acceleration (docs/physics.md#driver-scatter).

    In forcing cycle ``k`` (``tau`` in ``[2 pi k, 2 pi (k + 1))``) the driver's acceleration is
    ``g_k s''(tau - d_k)``; the driver's displacement and velocity are its integrals, continuous at
    the cycle boundaries (so is the gap ``zeta`` and its rate: only the acceleration jumps).

    Attributes
    ----------
    gain : ndarray, shape (cycles,)
        Amplitude factors ``g_k`` (dimensionless, > 0).
    shift : ndarray, shape (cycles,)
        Timing shifts ``d_k`` [rad of tau].
    info : dict
        What was assumed (JSON-ready: the standard deviations, seed, model).
    """

    gain: np.ndarray
    shift: np.ndarray
    info: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        g = np.asarray(self.gain, dtype=float)
        d = np.asarray(self.shift, dtype=float)
        if g.ndim != 1 or d.shape != g.shape or g.size == 0:
            raise ParameterError("scatter: gain and shift must be 1-d arrays of one value per forcing cycle")
        if not (np.all(np.isfinite(g)) and np.all(g > 0) and np.all(np.isfinite(d))):
            raise ParameterError("scatter: gains must be finite and > 0, shifts finite")
        object.__setattr__(self, "gain", g)
        object.__setattr__(self, "shift", d)

    def _check_cycles(self, cycles: int) -> None:
        if self.gain.size < cycles:
            raise ParameterError(f"scatter holds {self.gain.size} forcing cycles, the run needs {cycles}")

    def motion(self, drv: Driver, taus, first_cycle: int = 0):
        """The scattered driver's displacement, velocity and acceleration [X1, X1 omega, X1 omega^2] at ``taus``.

        Displacement and velocity are continuous: in cycle ``k`` they are ``g_k s(tau - d_k)`` plus
        the linear function that joins them to the previous cycle's end (zero in ``first_cycle``).
        ``taus`` must lie in the cycles the scatter covers.

        Parameters
        ----------
        drv : Driver
            The unscattered driver ``s``.
        taus : array_like
            Times [rad of tau].
        first_cycle : int
            Cycle the run starts in (where the offsets are zero).

        Returns
        -------
        x1, v1, a1 : ndarray
            Displacement [X1], velocity [X1 omega], acceleration [X1 omega^2].
        """
        two_pi = 2.0 * math.pi
        taus = np.asarray(taus, dtype=float)
        g, d = self.gain, self.shift
        nc = g.size
        k = np.clip(np.floor(taus / two_pi).astype(np.int64), first_cycle, nc - 1)
        # continuity offsets alpha_k + beta_k (tau - 2 pi k), accumulated from first_cycle
        kk = np.arange(first_cycle, nc)
        tb = two_pi * kk[1:]  # boundaries between cycle kk[:-1] and kk[1:]
        jump_x = g[kk[:-1]] * drv.s(tb - d[kk[:-1]]) - g[kk[1:]] * drv.s(tb - d[kk[1:]])
        jump_v = g[kk[:-1]] * drv.ds(tb - d[kk[:-1]]) - g[kk[1:]] * drv.ds(tb - d[kk[1:]])
        beta = np.concatenate([[0.0], np.cumsum(jump_v)])
        # alpha_{k+1} = alpha_k + beta_k 2 pi + jump_x  (offset at the start of each cycle)
        alpha = np.concatenate([[0.0], np.cumsum(jump_x + beta[:-1] * two_pi)])
        i = k - first_cycle
        dt = taus - two_pi * k
        gk, dk = g[k], d[k]
        x = gk * drv.s(taus - dk) + alpha[i] + beta[i] * dt
        v = gk * drv.ds(taus - dk) + beta[i]
        acc = gk * drv.dds(taus - dk)
        return x, v, acc


def driver_scatter(cycles: int, *, amplitude_sd: float = 0.0, cylinder_sd: float = 0.0,
                   timing_sd_deg: float = 0.0, cylinders: int = 4, strokes: int = 4,
                   seed: int | tuple = 0, stream: int = 0) -> DriverScatter:
    """Draw the per-firing-period scatter of the driver (docs/physics.md#driver-scatter).

    ``g_k = 1 + a_k + c_(k mod cylinders)``: ``a_k`` cycle-to-cycle, normal with sd ``amplitude_sd``;
    ``c_j`` a fixed zero-mean pattern over the firing slots (one per cylinder), normal with sd
    ``cylinder_sd`` before its mean is removed.  ``d_k`` normal with sd ``timing_sd_deg`` [deg crank
    angle], converted to tau with the firing period ``360 strokes / (2 cylinders)`` deg = ``2 pi``.
    Normal draws are clipped at 3 sd.  Draws come from ``numpy.random.default_rng`` seeded with
    ``seed`` (the pattern: ``seed`` only; the cycles: ``seed`` and ``stream``, so that consecutive
    segments of one engine share its cylinder pattern).

    Parameters
    ----------
    cycles : int
        Forcing (firing) cycles to draw.
    amplitude_sd, cylinder_sd : float
        Standard deviations of the amplitude factor (dimensionless, in [0, 0.1]).
    timing_sd_deg : float
        Standard deviation of the timing [deg crank angle], in [0, 5].
    cylinders, strokes : int
        Engine layout (firing period and pattern length).
    seed : int or tuple of int
        Seed (>= 0).
    stream : int
        Index of the cycle draws for this seed (>= 0).

    Returns
    -------
    DriverScatter
    """
    for name, v, hi in (("amplitude_sd", amplitude_sd, 0.1), ("cylinder_sd", cylinder_sd, 0.1),
                        ("timing_sd_deg", timing_sd_deg, 5.0)):
        if not (isinstance(v, (int, float, np.floating)) and math.isfinite(v) and 0.0 <= v <= hi):
            raise ParameterError(f"{name}={v!r} must be in [0, {hi:g}]", param=name)
    if not (isinstance(cycles, (int, np.integer)) and cycles >= 1):
        raise ParameterError(f"cycles={cycles!r} must be an integer >= 1", param="cycles")
    if not (isinstance(cylinders, (int, np.integer)) and cylinders >= 1) or strokes not in (2, 4):
        raise ParameterError(f"cylinders={cylinders!r}, strokes={strokes!r}: need cylinders >= 1, strokes 2 or 4")
    seeds = _scatter_seeds(seed, stream)
    z = scatter_normals(cycles, cylinders=cylinders, seed=seed, stream=stream)
    pattern = z["pattern"] * float(cylinder_sd)
    if cylinders > 1:
        pattern = pattern - pattern.mean()
    else:
        pattern = np.zeros(1)
    a = z["amplitude"] * float(amplitude_sd)
    firing_deg = 360.0 * (strokes / 2.0) / cylinders
    d_deg = z["timing"] * float(timing_sd_deg)
    gain = 1.0 + a + pattern[np.arange(cycles) % cylinders]
    shift = d_deg * (2.0 * math.pi / firing_deg)
    info = {
        "model": "per firing period k: driver acceleration g_k s''(tau - d_k), g_k = 1 + a_k + c_(k mod cylinders)",
        "amplitude_sd": float(amplitude_sd),
        "cylinder_sd": float(cylinder_sd),
        "timing_sd_deg": float(timing_sd_deg),
        "firing_period_deg": firing_deg,
        "clip_sd": _SCATTER_CLIP,
        "seed": list(seeds) if len(seeds) > 1 else seeds[0],
        "stream": int(stream),
        "cylinder_pattern": [float(x) for x in pattern],
    }
    return DriverScatter(gain, shift, info)


def _scatter_seeds(seed, stream) -> tuple:
    seeds = tuple(int(x) for x in (seed if isinstance(seed, tuple) else (seed,)))
    if any(x < 0 for x in seeds) or stream < 0:
        raise ParameterError(f"seed={seed!r}, stream={stream!r} must be >= 0", param="seed")
    return seeds


def scatter_normals(cycles: int, *, cylinders: int, seed: int | tuple = 0, stream: int = 0) -> dict:
    """The standard normal draws behind :func:`driver_scatter` (clipped at 3 sd), before their scaling.

    ``pattern`` (one per firing slot, before its mean is removed), and per forcing cycle ``k`` from 0:
    ``amplitude`` (``a_k / amplitude_sd``) and ``timing`` (``d_k / timing_sd_deg``).  Each comes from its own
    ``numpy.random.default_rng`` stream, drawn in order, so the first ``n`` draws do not depend on ``cycles``: a
    caller may ask for more cycles than a run simulated and gets the run's draws followed by the next ones (the
    render's engine noise takes the combustions it shares with the driver from here,
    docs/physics.md#shared-combustion).

    Parameters
    ----------
    cycles : int
        Forcing cycles (>= 0).
    cylinders : int
        Firing slots of the pattern (>= 1).
    seed : int or tuple of int
        Seed (>= 0).
    stream : int
        Index of the cycle draws for this seed (>= 0).

    Returns
    -------
    dict
        ``pattern`` (cylinders,), ``amplitude`` (cycles,), ``timing`` (cycles,) [standard deviations].
    """
    seeds = _scatter_seeds(seed, stream)

    def normal(key, size):
        z = np.random.default_rng([_SCATTER_TAG, *seeds, *key]).standard_normal(size)
        return np.clip(z, -_SCATTER_CLIP, _SCATTER_CLIP)

    return {"pattern": normal((0,), int(cylinders)), "amplitude": normal((1, int(stream)), int(cycles)),
            "timing": normal((2, int(stream)), int(cycles))}


def scatter_from_config(cfg, cycles: int, *, seed: int | tuple, stream: int = 0) -> DriverScatter | None:
    """The driver scatter of ``cfg.impact.scatter`` for ``cycles`` forcing cycles (None when all its sds are 0).

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration (``[impact.scatter]`` and the engine layout).
    cycles : int
        Forcing cycles to draw.
    seed : int or tuple of int
        Seed of the draws (the render's ``render.seed``).
    stream : int
        Index of the cycle draws (one per simulated segment).
    """
    sc = cfg.impact.scatter
    if sc.amplitude_sd == 0 and sc.cylinder_sd == 0 and sc.timing_sd_deg == 0:
        return None
    return driver_scatter(cycles, amplitude_sd=sc.amplitude_sd, cylinder_sd=sc.cylinder_sd,
                          timing_sd_deg=sc.timing_sd_deg, cylinders=cfg.engine.cylinders,
                          strokes=cfg.engine.strokes, seed=seed, stream=stream)


# --------------------------------------------------------------------------- #
# results
# --------------------------------------------------------------------------- #
@dataclass(frozen=True, eq=False)
class ImpactParams:
    """Physical parameters of the impact model and their dimensionless groups (SI).

    Attributes
    ----------
    m2_kg : float
        Loose-gear mass on the line of action ``I2 / r_b2^2`` [kg].
    R2_N : float
        Drag force on the line of action ``T_d / r_b2`` [N].
    X1_m : float
        Driver amplitude [m] (engine driver: ``max(-x1'')/omega^2``).
    omega_rad_s : float
        Forcing angular frequency [rad/s] (engine driver: firing frequency).
    x_eta_m : float
        Backlash on the line of action [m].
    restitution : float
        Coefficient of restitution.
    gamma, eta, C_M, C_s : float
        Dimensionless groups (convention B-i, docs/physics.md#cm-cs).
    driver : Driver
        Dimensionless driver motion.
    driver_kind : str
        'harmonic' or 'engine'.
    speed_rpm : float or None
        Engine speed [rpm] the driver belongs to.
    base_radius_driver_m, base_radius_loose_m : float
        Base radii r_b1, r_b2 [m].
    mesh_stiffness_N_per_m : float
        Mean mesh stiffness [N/m] (for the sound chain's contact pulses).
    details : dict
        Driver description (harmonics of x1 in m, equivalent system).
    """

    m2_kg: float
    R2_N: float
    X1_m: float
    omega_rad_s: float
    x_eta_m: float
    restitution: float
    gamma: float
    eta: float
    C_M: float
    C_s: float
    driver: Driver
    driver_kind: str
    speed_rpm: float | None
    base_radius_driver_m: float
    base_radius_loose_m: float
    mesh_stiffness_N_per_m: float
    details: dict = field(default_factory=dict)

    @property
    def power_scale_W(self) -> float:
        """``m2 X1^2 omega^3`` [W]: P_R = p_R * power_scale_W."""
        return self.m2_kg * self.X1_m**2 * self.omega_rad_s**3

    def to_dict(self) -> dict:
        return {
            "m2_kg": self.m2_kg,
            "R2_N": self.R2_N,
            "X1_m": self.X1_m,
            "omega_rad_s": self.omega_rad_s,
            "frequency_Hz": self.omega_rad_s / (2.0 * math.pi),
            "x_eta_m": self.x_eta_m,
            "restitution": self.restitution,
            "gamma": self.gamma,
            "eta": self.eta,
            "C_M": self.C_M,
            "C_s": self.C_s,
            "driver": self.driver_kind,
            "speed_rpm": self.speed_rpm,
            "base_radius_driver_m": self.base_radius_driver_m,
            "base_radius_loose_m": self.base_radius_loose_m,
            "driver_motion": self.driver.to_dict(),
            **self.details,
        }


@dataclass(frozen=True, eq=False)
class ImpactResult:
    """Result of an impact-model run.

    All ``impact_*`` arrays hold the impacts after the transient, in time order;
    times and speeds are dimensionless (tau, X1 omega) unless the name says otherwise.

    Attributes
    ----------
    gamma, eta, restitution : float
        Dimensionless groups.
    cycles, transient_cycles : int
        Forcing cycles simulated / discarded.
    impact_tau : ndarray
        Impact times [rad of tau].
    impact_cycle : ndarray of int
        ``floor(tau / 2 pi)``.
    impact_phase_rad : ndarray
        ``tau mod 2 pi`` [rad].
    impact_flank : ndarray of int8
        +1 drive, -1 back.
    impact_speed : ndarray
        Relative speed just before impact [X1 omega], positive.
    impact_sticks : ndarray of bool
        The gear stays in contact after the impact.
    release_tau, release_flank : ndarray
        Releases (end of sticking) after the transient: time [rad of tau] and flank code
        (+1 drive, -1 back, dimensionless).
    regime : str
        no_impact | single_sided | double_sided | irregular.
    period_cycles : int or None
        Detected period [forcing cycles].
    impacts_per_cycle : float
        Number of impacts per forcing cycle after the transient (chatter impacts included).
    rattle_power_dimless : float
        ``p_R = (1/(2 pi N)) sum 1/2 (1 - e^2) v_i^2``, dimensionless
        (docs/physics.md#rattle-indices).
    rattle_power_W : float or None
        ``P_R = p_R m2 X1^2 omega^3`` [W]; None for a dimensionless run.
    events : ImpactEvents
        Dimensional events (seconds, m/s, N s, J); a dimensionless run uses
        ``m2 = X1 = omega = 1``.
    params : ImpactParams or None
        Physical parameters (None for a dimensionless run).
    v_tol : float
        Chatter cut-off used [X1 omega].
    driver : Driver
        The dimensionless driver.
    trajectory : dict or None
        Sampled histories on request: ``tau``, ``t_s``, ``x1``, ``x2``, ``zeta``,
        ``zeta_dot``, ``v1``, ``v2`` (dimensionless X1 / X1 omega; ``x2 = x1 + zeta``).
    final_state : dict
        Mode, tau, zeta, zeta' at the end (for continuation).
    n_events : int
        Events (impacts and releases, transient included) computed.
    v_tol : float
        Chatter cut-off used [X1 omega].
    scatter : dict or None
        The driver scatter assumed (:class:`DriverScatter` ``info``; docs/physics.md#driver-scatter),
        None for the periodic driver.  With scatter the impacts have no period, so ``regime`` is
        ``irregular`` whenever there are impacts: the regime labels belong to the periodic run.
    """

    gamma: float
    eta: float
    restitution: float
    cycles: int
    transient_cycles: int
    impact_tau: np.ndarray
    impact_cycle: np.ndarray
    impact_phase_rad: np.ndarray
    impact_flank: np.ndarray
    impact_speed: np.ndarray
    impact_sticks: np.ndarray
    release_tau: np.ndarray
    release_flank: np.ndarray
    regime: str
    period_cycles: int | None
    impacts_per_cycle: float
    rattle_power_dimless: float
    rattle_power_W: float | None
    events: ImpactEvents
    params: ImpactParams | None
    driver: Driver
    trajectory: dict | None
    final_state: dict
    n_events: int
    v_tol: float = DEFAULT_V_TOL
    scatter: dict | None = None

    @property
    def observed_cycles(self) -> int:
        """Forcing cycles after the transient."""
        return self.cycles - self.transient_cycles

    @property
    def time_scale_s(self) -> float:
        """Seconds per unit of tau (1/omega; 1 for a dimensionless run)."""
        return 1.0 / self.params.omega_rad_s if self.params is not None else 1.0

    def impacts_list(self, limit: int | None = None) -> list[dict]:
        """The ``impacts`` list of ``simulate --model impact --json`` (t_s, tau, cycle, phase_deg, flank, speed_rel, sticks).

        ``tau`` is the dimensionless time (units of 1/omega); ``t_s`` the time in seconds, None for
        a dimensionless run (which has no seconds). A physical run adds ``speed_m_s``,
        ``impulse_N_s`` and ``energy_J``.

        Parameters
        ----------
        limit : int, optional
            Most impacts listed (the first ones); default all.
        """
        n = self.impact_tau.size if limit is None else min(limit, self.impact_tau.size)
        ts = self.time_scale_s
        physical = self.params is not None
        out = [
            {
                "t_s": float(self.impact_tau[i] * ts) if physical else None,
                "tau": float(self.impact_tau[i]),
                "cycle": int(self.impact_cycle[i]),
                "phase_deg": float(math.degrees(self.impact_phase_rad[i])),
                "flank": flank_name(int(self.impact_flank[i])),
                "speed_rel": float(self.impact_speed[i]),
                "sticks": bool(self.impact_sticks[i]),
            }
            for i in range(n)
        ]
        if self.params is not None:  # physical run: the SI values as well
            ev = self.events
            for i, d in enumerate(out):
                d["speed_m_s"] = float(ev.speed_m_s[i])
                d["impulse_N_s"] = float(ev.impulse_N_s[i])
                d["energy_J"] = float(ev.energy_J[i])
        return out

    def to_dict(self, *, max_impacts: int | None = None) -> dict:
        """The JSON document of ``simulate --model impact --json``."""
        n = self.impact_tau.size
        d: dict[str, Any] = {
            "model": "impact",
            "gamma": _finite_or_none(self.gamma),
            "eta": _finite_or_none(self.eta),
            "restitution": self.restitution,
            "C_M": _finite_or_none(cm_cs_from(self.gamma, self.eta)[0]),
            "C_s": _finite_or_none(self.eta),
            "cycles": self.cycles,
            "transient_cycles": self.transient_cycles,
            "regime": self.regime,
            "period_cycles": self.period_cycles,
            "impacts_per_cycle": self.impacts_per_cycle,
            "rattle_power_dimless": self.rattle_power_dimless,
            "rattle_power_W": self.rattle_power_W,
            "n_impacts": int(n),
            "impacts_per_cycle_drive": float(np.sum(self.impact_flank == FLANK_DRIVE)) / self.observed_cycles,
            "impacts_per_cycle_back": float(np.sum(self.impact_flank == FLANK_BACK)) / self.observed_cycles,
            "chatter_speed_tol": self.v_tol,
            "time_unit": "s",
            "tau_unit": "1/omega",
        }
        if self.params is not None:
            d["impacts_per_s"] = self.events.impacts_per_s
            d["speed_rpm"] = self.params.speed_rpm
            d["parameters"] = self.params.to_dict()
        else:
            d["driver_motion"] = self.driver.to_dict()
        lim = max_impacts if max_impacts is not None else None
        d["impacts"] = self.impacts_list(lim)
        d["impacts_truncated"] = bool(lim is not None and n > lim)
        if self.scatter is not None:
            d["scatter"] = dict(self.scatter)
        return d


def _finite_or_none(x: float) -> float | None:
    return float(x) if math.isfinite(x) else None


# --------------------------------------------------------------------------- #
# dimensionless solver
# --------------------------------------------------------------------------- #
def _check_groups(gamma: float, eta: float, restitution: float) -> None:
    for name, v in (("gamma", gamma), ("eta", eta), ("restitution", restitution)):
        if not isinstance(v, (int, float, np.floating, np.integer)) or isinstance(v, bool) or math.isnan(v):
            raise ParameterError(f"{name}={v!r} must be a number", param=name)
    if not gamma > 0:
        raise ParameterError(f"gamma={gamma} must be > 0", param="gamma")
    if not eta > 0:
        raise ParameterError(f"eta={eta} must be > 0", param="eta")
    if not (0.0 <= restitution <= 1.0):
        raise ParameterError(f"restitution={restitution} must be in [0, 1]", param="restitution")


def simulate_dimless(
    gamma: float,
    eta: float,
    restitution: float,
    *,
    cycles: int = 200,
    transient_cycles: int = 100,
    driver: Driver | None = None,
    v_tol: float = DEFAULT_V_TOL,
    initial: tuple[float, float, float] | None = None,
    trajectory: bool = False,
    samples_per_cycle: int = 256,
    trajectory_cycles: int | None = None,
    max_events: int = 50_000_000,
    scatter: DriverScatter | None = None,
    _params: ImpactParams | None = None,
) -> ImpactResult:
    """Exact event-driven solution of the dimensionless impact model.

    Parameters
    ----------
    gamma : float
        ``Gamma = m2 X1 omega^2 / R2``, dimensionless (> 0; ``inf`` means no drag).
    eta : float
        Backlash ``x_eta / X1``, dimensionless (> 0; ``inf`` means no back flank).
    restitution : float
        Coefficient of restitution ``e`` in [0, 1].
    cycles : int
        Forcing cycles simulated (tau from 0 to ``2 pi cycles``).
    transient_cycles : int
        Cycles discarded before impacts are reported (< ``cycles``).
    driver : Driver, optional
        Driver motion ``x1/X1``; default ``sin(tau)``.
    v_tol : float
        Chatter cut-off [X1 omega] (docs/physics.md#sticking-chatter).
    initial : (tau0, zeta0, zeta_dot0), optional
        Start in flight from this state instead of resting on the drive flank at
        ``tau = 0`` (``0 < zeta0 < eta``, or on a flank with a velocity away from it).
    trajectory : bool
        Also return sampled histories.
    samples_per_cycle : int
        Trajectory samples per forcing cycle.
    trajectory_cycles : int, optional
        Sample only the last this many cycles (default: all after the transient).
    max_events : int
        Upper bound on computed events (impacts and releases).
    scatter : DriverScatter, optional
        Per-forcing-cycle scatter of the driver (docs/physics.md#driver-scatter): in cycle ``k``
        the driver acceleration is ``gain[k] s''(tau - shift[k])``.  The solution stays exact: each
        cycle boundary restarts the closed-form flight from the continuous state (a boundary is
        an event, not an impact; sticking ends there when the contact force changes sign).
        None (default): the periodic driver, exactly as without this option.

    Returns
    -------
    ImpactResult

    Raises
    ------
    ParameterError
        Invalid groups or cycle counts.
    SolverError
        More than ``max_events`` events.

    Examples
    --------
    >>> r = simulate_dimless(2.0, 0.5, 0.0, cycles=20, transient_cycles=10)
    >>> r.regime, r.period_cycles
    ('double_sided', 1)
    """
    _check_groups(gamma, eta, restitution)
    if not (isinstance(cycles, (int, np.integer)) and cycles >= 1):
        raise ParameterError(f"cycles={cycles!r} must be an integer >= 1", param="cycles")
    if not (isinstance(transient_cycles, (int, np.integer)) and transient_cycles >= 0):
        raise ParameterError(f"transient_cycles={transient_cycles!r} must be an integer >= 0", param="transient_cycles")
    if transient_cycles >= cycles:
        raise ParameterError(f"cycles={cycles} must exceed transient_cycles={transient_cycles}",
                             param=("cycles", "transient_cycles"))
    if not (v_tol > 0 and math.isfinite(v_tol)):
        raise ParameterError(f"v_tol={v_tol} must be > 0")
    from . import _impact_kernels as K

    drv = driver if driver is not None else harmonic_driver()
    a = np.ascontiguousarray(drv.amplitudes, dtype=float)
    n = np.ascontiguousarray(drv.multiples, dtype=float)
    p = np.ascontiguousarray(drv.phases, dtype=float)
    L = int(drv.period_cycles)
    period = 2.0 * math.pi * L
    invg = 0.0 if math.isinf(gamma) else 1.0 / float(gamma)
    eta_f = float(eta)
    tau_end = 2.0 * math.pi * cycles
    if scatter is not None:
        scatter._check_cycles(int(cycles))
        if initial is not None:
            tau0, z0, u0 = (float(x) for x in initial)
            _check_initial(initial, tau0, z0, u0, eta_f, tau_end)
        kind, cyc, phase, tau, um, up, st, fin, bnd = _events_scattered(
            a, n, p, invg, eta_f, float(restitution), float(v_tol), L, int(cycles), scatter, initial, max_events,
        )
        return _result(drv, gamma, eta_f, restitution, cycles, transient_cycles, kind, cyc, phase, tau, um, up, st,
                       fin, v_tol, trajectory, samples_per_cycle, trajectory_cycles, initial, _params,
                       scatter=scatter, boundaries=bnd)
    nsamp = max(64, int(32 * float(np.max(n)) * L))
    splits, signs = K.find_splits(a, n, p, invg, period, nsamp)
    kend = int(tau_end // period)
    tend = tau_end - kend * period
    if initial is None:
        mode, kper, t0, z0, u0 = K.MODE_STICK_DRIVE, 0, 0.0, 0.0, 0.0
    else:
        tau0, z0, u0 = (float(x) for x in initial)
        _check_initial(initial, tau0, z0, u0, eta_f, tau_end)
        kper = int(tau0 // period)
        t0 = tau0 - kper * period
        mode = K.MODE_FLIGHT

    chunks = []
    count_total = 0
    cap = int(min(max_events, max(1024, 8 * cycles + 64)))
    while True:
        kind = np.empty(cap, dtype=np.int8)
        kk = np.empty(cap, dtype=np.int64)
        tt = np.empty(cap)
        um = np.empty(cap)
        up = np.empty(cap)
        st = np.empty(cap, dtype=np.bool_)
        status, cnt, mode, kper, t0, z0, u0 = K.run_events(
            a, n, p, invg, eta_f, float(restitution), float(v_tol), splits, signs, period,
            mode, kper, t0, z0, u0, kend, tend, kind, kk, tt, um, up, st, 0,
        )
        chunks.append((kind[:cnt], kk[:cnt], tt[:cnt], um[:cnt], up[:cnt], st[:cnt]))
        count_total += cnt
        if status == K.STATUS_DONE:
            break
        if count_total >= max_events:
            raise SolverError(
                f"more than max_events={max_events} events in {cycles} cycles "
                f"(gamma={gamma}, eta={eta}, restitution={restitution}); raise max_events or v_tol"
            )
        cap = int(min(max_events - count_total, cap * 2))

    kind = np.concatenate([c[0] for c in chunks])
    kk = np.concatenate([c[1] for c in chunks])
    tt = np.concatenate([c[2] for c in chunks])
    um = np.concatenate([c[3] for c in chunks])
    up = np.concatenate([c[4] for c in chunks])
    st = np.concatenate([c[5] for c in chunks])

    # cycle and phase from (period count, local time) without loss of precision
    two_pi = 2.0 * math.pi
    sub = np.floor(tt / two_pi).astype(np.int64)
    phase = tt - sub * two_pi
    fix = phase >= two_pi
    sub[fix] += 1
    phase[fix] -= two_pi
    cyc = kk * L + sub
    tau = kk * period + tt
    fin = {"mode": int(mode), "tau": float(kper * period + t0), "zeta": float(z0), "zeta_dot": float(u0)}
    return _result(drv, gamma, eta_f, restitution, cycles, transient_cycles, kind, cyc, phase, tau, um, up, st,
                   fin, v_tol, trajectory, samples_per_cycle, trajectory_cycles, initial, _params)


def _check_initial(initial, tau0, z0, u0, eta_f, tau_end) -> None:
    if not (0.0 <= z0 <= eta_f) or not (0.0 <= tau0 < tau_end):
        raise ParameterError(f"initial={initial} must have 0 <= zeta0 <= eta and 0 <= tau0 < 2 pi cycles")
    if (z0 == 0.0 and u0 < 0.0) or (z0 == eta_f and u0 > 0.0):
        raise ParameterError(f"initial={initial}: on a flank the relative velocity must point into the gap")


def _result(drv, gamma, eta_f, restitution, cycles, transient_cycles, kind, cyc, phase, tau, um, up, st, fin,
            v_tol, trajectory, samples_per_cycle, trajectory_cycles, initial, _params, *, scatter=None,
            boundaries=None) -> ImpactResult:
    """The :class:`ImpactResult` of an event list (cycle, phase and tau of every event given)."""
    from . import _impact_kernels as K

    two_pi = 2.0 * math.pi
    invg = 0.0 if math.isinf(gamma) else 1.0 / float(gamma)
    is_imp = (kind == K.KIND_IMPACT_DRIVE) | (kind == K.KIND_IMPACT_BACK)
    rep = cyc >= transient_cycles
    sel = is_imp & rep
    flank = np.where(kind[sel] == K.KIND_IMPACT_DRIVE, FLANK_DRIVE, FLANK_BACK).astype(np.int8)
    speed = np.abs(um[sel])
    rsel = (~is_imp) & rep
    n_obs = cycles - transient_cycles
    e = float(restitution)
    p_r = float(np.sum(0.5 * (1.0 - e * e) * speed**2)) / (two_pi * n_obs)
    period_c = detect_period(cyc[sel], phase[sel], flank, speed, n_obs, first_cycle=transient_cycles)
    regime = classify_regime(flank, period_c)

    # dimensional events
    if _params is not None:
        m2, X1, om = _params.m2_kg, _params.X1_m, _params.omega_rad_s
        kstiff = _params.mesh_stiffness_N_per_m
    else:
        m2, X1, om, kstiff = 1.0, 1.0, 1.0, 3.0e8
    v = speed * X1 * om
    events = ImpactEvents(
        t_s=tau[sel] / om,
        flank=flank,
        speed_m_s=v,
        impulse_N_s=m2 * (1.0 + e) * v,
        energy_J=0.5 * m2 * (1.0 - e * e) * v**2,
        sticks=st[sel].copy(),
        t_start_s=two_pi * transient_cycles / om,
        duration_s=two_pi * n_obs / om,
        effective_mass_kg=m2,
        contact_stiffness_N_per_m=kstiff,
        extra={"phase_rad": phase[sel].copy(), "cycle": cyc[sel].copy()},
    )
    traj = None
    if trajectory:
        c0 = transient_cycles if trajectory_cycles is None else max(transient_cycles, cycles - int(trajectory_cycles))
        ns = int(samples_per_cycle) * (cycles - c0)
        taus = two_pi * c0 + np.arange(ns + 1) * (two_pi / samples_per_cycle)
        if scatter is None:
            traj = _sample(drv, invg, eta_f, taus, kind, tau, up, st, initial)
        else:
            traj = _sample_scattered(drv, scatter, invg, eta_f, taus, kind, tau, up, st, initial, boundaries)
    return ImpactResult(
        gamma=float(gamma), eta=eta_f, restitution=e, cycles=int(cycles), transient_cycles=int(transient_cycles),
        impact_tau=tau[sel], impact_cycle=cyc[sel], impact_phase_rad=phase[sel], impact_flank=flank,
        impact_speed=speed, impact_sticks=st[sel].copy(),
        release_tau=tau[rsel],
        release_flank=np.where(kind[rsel] == K.KIND_RELEASE_DRIVE, FLANK_DRIVE, FLANK_BACK).astype(np.int8),
        regime=regime, period_cycles=period_c, impacts_per_cycle=float(sel.sum()) / n_obs,
        rattle_power_dimless=p_r,
        rattle_power_W=p_r * _params.power_scale_W if _params is not None else None,
        events=events, params=_params, driver=drv, trajectory=traj,
        final_state=fin, n_events=int(kind.size), v_tol=float(v_tol),
        scatter=None if scatter is None else dict(scatter.info),
    )


def _events_scattered(a, n, p, invg, eta, e, vtol, L, cycles, scatter, initial, max_events):
    """Event list of the scattered driver: the exact kernel restarted at every forcing-cycle boundary.

    Cycle ``k`` runs the kernel on local time ``t`` in ``[0, 2 pi)`` with the driver
    ``gain[k] s(2 pi k + t - shift[k])`` (amplitudes ``gain[k] a``, phases ``p + n (2 pi (k mod L) -
    shift[k])``; ``n 2 pi L`` is a whole number of turns) and its own sign changes of the relative
    acceleration; the state at the boundary (mode, gap, relative velocity) carries over unchanged.
    Returns ``(kind, cycle, phase, tau, u-, u+, sticks, final_state, boundaries)``, the boundaries
    as arrays ``(tau, mode, zeta, zeta')`` of the state at each cycle start after the first.
    """
    from . import _impact_kernels as K

    two_pi = 2.0 * math.pi
    nsamp = 64  # any count is exact (root-free certificates, else subdivision); few is fastest here
    if initial is None:
        mode, k0, t0, z0, u0 = K.MODE_STICK_DRIVE, 0, 0.0, 0.0, 0.0
    else:
        tau0, z0, u0 = (float(x) for x in initial)
        k0 = int(tau0 // two_pi)
        t0 = tau0 - k0 * two_pi
        mode = K.MODE_FLIGHT
    cap = int(min(max_events, max(1024, 8 * cycles + 64)))
    kind = np.empty(cap, dtype=np.int8)
    kk = np.empty(cap, dtype=np.int64)
    tt = np.empty(cap)
    um = np.empty(cap)
    up = np.empty(cap)
    st = np.empty(cap, dtype=np.bool_)
    kc = np.empty(cap, dtype=np.int64)
    nb = cycles - k0
    b_mode = np.empty(nb, dtype=np.int64)
    b_z = np.empty(nb)
    b_u = np.empty(nb)
    count = 0
    for k in range(k0, cycles):
        j = k % L
        ak = a * scatter.gain[k]
        pk = np.mod(p + n * (two_pi * j - scatter.shift[k]), two_pi)
        splits, signs = K.find_splits(ak, n, pk, invg, two_pi, nsamp, True)
        kper = 0
        while True:
            c_in = count
            status, count, mode, kper, t0, z0, u0 = K.run_events(
                ak, n, pk, invg, eta, e, vtol, splits, signs, two_pi,
                mode, kper, t0, z0, u0, 1, 0.0, kind, kk, tt, um, up, st, count,
            )
            kc[c_in:count] = k
            if status == K.STATUS_DONE:
                break
            if count >= max_events:
                raise SolverError(
                    f"more than max_events={max_events} events in {cycles} cycles "
                    f"(1/gamma={invg}, eta={eta}, restitution={e}); raise max_events or v_tol"
                )
            new = int(min(max_events, 2 * kind.size))
            kind, kk, tt, um, up, st, kc = (np.concatenate([x, np.empty(new - x.size, dtype=x.dtype)])
                                             for x in (kind, kk, tt, um, up, st, kc))
        b_mode[k - k0], b_z[k - k0], b_u[k - k0] = mode, z0, u0
        t0 = 0.0
    kind, kk, tt, um, up, st, kc = (x[:count] for x in (kind, kk, tt, um, up, st, kc))
    cyc = kc + kk  # an event exactly at a cycle's end is the next cycle's, at phase 0
    phase = tt.copy()
    tau = two_pi * cyc + phase
    fin = {"mode": int(mode), "tau": two_pi * cycles, "zeta": float(z0), "zeta_dot": float(u0)}
    # state at the start of cycles k0+1 .. cycles-1 (the end of the previous one)
    bt = two_pi * np.arange(k0 + 1, cycles)
    bnd = (bt, b_mode[:-1], b_z[:-1], b_u[:-1])
    return kind, cyc, phase, tau, um, up, st, fin, bnd


def _start_anchor(initial):
    """The state a run starts from, as an anchor ``(tau, zeta, zeta', contact)``: resting on the drive flank at 0
    (contact 1), or in flight from ``initial`` (contact 0)."""
    if initial is None:
        return [0.0], [0.0], [0.0], [1]
    return [float(initial[0])], [float(initial[1])], [float(initial[2])], [0]


def _event_anchors(kind, up, st, eta: float):
    """The state just after each event: ``(zeta, zeta', contact)``, contact 1 sticking on the drive flank, 2 on
    the back flank, 0 in flight."""
    from . import _impact_kernels as K

    is_drive = kind == K.KIND_IMPACT_DRIVE
    is_back = kind == K.KIND_IMPACT_BACK
    zpos = np.where(is_drive | (kind == K.KIND_RELEASE_DRIVE), 0.0, eta)
    mode = np.zeros(kind.size, dtype=np.int64)
    mode[is_drive & st] = 1
    mode[is_back & st] = 2
    u = np.where(st | ~(is_drive | is_back), 0.0, up)
    return zpos, u, mode


def _flight(s, ds, invg: float, eta: float, taus, t0, z0, u0, contact):
    """Gap and gap rate at ``taus`` in the closed-form flight from the anchors ``(t0, z0, u0)`` (``s``, ``ds``: the
    driver's displacement and velocity); held on the flank where the anchor's ``contact`` is 1 or 2."""
    dt = taus - t0
    zeta = z0 + u0 * dt - (s(taus) - s(t0) - ds(t0) * dt) - 0.5 * invg * dt**2
    zdot = u0 - (ds(taus) - ds(t0)) - invg * dt
    zeta = np.where(contact == 1, 0.0, np.where(contact == 2, eta, zeta))
    zdot = np.where(contact > 0, 0.0, zdot)
    return zeta, zdot


def _sample_scattered(drv: Driver, scatter: DriverScatter, invg: float, eta: float, taus, kind, tau_ev, up, st,
                      initial, boundaries) -> dict:
    """Histories at ``taus`` of a scattered run: closed-form flight from the last event or cycle boundary."""
    from . import _impact_kernels as K

    two_pi = 2.0 * math.pi
    a_tau, a_z, a_u, a_m = _start_anchor(initial)
    k0 = int(a_tau[0] // two_pi)
    zpos, u, mode = _event_anchors(kind, up, st, eta)
    bt, bm, bz, bu = boundaries
    # anchors in time order; a boundary sorts before an event at the same tau (the event follows it)
    A_tau = np.concatenate([a_tau, bt, tau_ev])
    A_z = np.concatenate([a_z, bz, zpos])
    A_u = np.concatenate([a_u, bu, u])
    A_m = np.concatenate([a_m, np.where(bm == K.MODE_STICK_DRIVE, 1, np.where(bm == K.MODE_STICK_BACK, 2, 0)), mode])
    pri = np.concatenate([[0], np.zeros(bt.size, dtype=np.int64), np.ones(tau_ev.size, dtype=np.int64)])
    order = np.lexsort((pri, A_tau))
    A_tau, A_z, A_u, A_m = A_tau[order], A_z[order], A_u[order], A_m[order]
    idx = np.clip(np.searchsorted(A_tau, taus, side="right") - 1, 0, A_tau.size - 1)
    # the anchor lies in the sample's cycle (every cycle start is an anchor): that cycle's driver
    kc = np.clip(np.floor(taus / two_pi).astype(np.int64), k0, scatter.gain.size - 1)
    g, d = scatter.gain[kc], scatter.shift[kc]

    def sk(t):
        return g * drv.s(t - d)

    def dsk(t):
        return g * drv.ds(t - d)

    zeta, zdot = _flight(sk, dsk, invg, eta, taus, A_tau[idx], A_z[idx], A_u[idx], A_m[idx])
    x1, v1, _ = scatter.motion(drv, taus, first_cycle=k0)
    return {
        "tau": taus, "x1": x1, "x2": x1 + zeta, "zeta": zeta, "zeta_dot": zdot, "v1": v1, "v2": v1 + zdot,
    }


def _sample(drv: Driver, invg: float, eta: float, taus, kind, tau_ev, up, st, initial) -> dict:
    """Histories at ``taus`` from the event list (closed-form flight between events)."""
    a_tau, a_z, a_u, a_stick = _start_anchor(initial)  # anchors: state just after each event
    zpos, u, mode = _event_anchors(kind, up, st, eta)
    A_tau = np.concatenate([a_tau, tau_ev])
    A_z = np.concatenate([a_z, zpos])
    A_u = np.concatenate([a_u, u])
    A_m = np.concatenate([a_stick, mode])
    idx = np.clip(np.searchsorted(A_tau, taus, side="right") - 1, 0, A_tau.size - 1)
    zeta, zdot = _flight(drv.s, drv.ds, invg, eta, taus, A_tau[idx], A_z[idx], A_u[idx], A_m[idx])
    x1 = drv.s(taus)
    v1 = drv.ds(taus)
    return {
        "tau": taus, "x1": x1, "x2": x1 + zeta, "zeta": zeta, "zeta_dot": zdot, "v1": v1, "v2": v1 + zdot,
    }


def physical_params(cfg, *, speed_rpm: float | None = None) -> ImpactParams:
    """Physical impact-model parameters and dimensionless groups from a configuration.

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration; the gear is ``cfg.loose_gears[cfg.impact.gear]``.
    speed_rpm : float, optional
        Engine speed [rpm] (default ``cfg.engine.speed_rpm``).  With the harmonic
        driver a given speed sets ``omega`` to the firing frequency (amplitude kept).

    Returns
    -------
    ImpactParams

    Notes
    -----
    ``m2 = I_loose / r_b2^2``, ``R2 = T_d(w) / r_b2`` with the drag at the gear's mean speed
    (:func:`rattlediag.models.equivalent.loose_gear_drag_torque_Nm`, the driveline model's
    drag), ``x_eta = backlash_m``; the driver as described in the module docstring (engine
    driver: the chain's response in the Gamma_eff band, ``Gamma = Gamma_eff``).
    """
    from ..units import firing_frequency_Hz
    from .gears import from_config

    icfg = cfg.impact
    gear = cfg.gear
    geo = from_config(gear)
    rb1, rb2 = geo.base_radius_driver_m, geo.base_radius_loose_m
    if speed_rpm is not None and not (math.isfinite(speed_rpm) and speed_rpm > 0):
        raise ParameterError(f"speed_rpm={speed_rpm} must be > 0", param="speed_rpm")
    ecfg = cfg.engine if speed_rpm is None else replace(cfg.engine, speed_rpm=float(speed_rpm))
    m2 = gear.inertia_kg_m2 / rb2**2
    # the driveline model's drag at the operating speed: T_d0 + c_h w + c_h2 w^2 (models.equivalent)
    R2 = loose_gear_drag_torque_Nm(gear, ecfg.speed_rpm * 2.0 * math.pi / 60.0) / rb2
    x_eta = gear.backlash_m
    e = gear.restitution
    n_f = ecfg.cylinders * 2.0 / ecfg.strokes  # firing order (engine orders per firing)
    details: dict[str, Any] = {}
    if icfg.driver == "harmonic":
        X1 = icfg.amplitude_m
        f = icfg.frequency_Hz if speed_rpm is None else firing_frequency_Hz(speed_rpm, ecfg.cylinders, ecfg.strokes)
        omega = 2.0 * math.pi * f
        drv = harmonic_driver()
        rpm_out = None if speed_rpm is None else float(speed_rpm)
    else:
        orders, A, ph, src = engine_harmonics(ecfg)
        Omega = ecfg.speed_rpm * 2.0 * math.pi / 60.0
        omega = n_f * Omega
        mult = orders / n_f
        L = period_cycles(mult)
        clutch_info: dict[str, Any] = {}
        if icfg.equivalent_system == "driveline":
            # every harmonic k/L of the firing frequency up to the highest engine order: the
            # clutch friction also responds at harmonics the engine torque does not excite
            cl = chain_from_config(cfg, Omega)
            resp = driveline_response(cl, Omega, n_f, L, orders, A, ph, rb1)
            xg, Tg, mult_g = resp["x1"], resp["torque"], resp["mult"]
            keep = np.abs(xg) > 1e-9 * np.max(np.abs(xg))
            mult, Tk, xk = mult_g[keep], Tg[keep], xg[keep]
            orders = mult * n_f
            Xk, psi = np.abs(xk), np.angle(xk)
            with np.errstate(divide="ignore", invalid="ignore"):
                D = np.where(np.abs(Tk) > 1e-9 * np.max(np.abs(Tk)), Tk / (rb1 * xk), np.nan)
            tw = resp["twist"]
            tw0 = resp["mean_twist"]
            tw_peak = max_trig(np.abs(tw), mult_g, np.angle(tw), L) if np.any(tw != 0) else 0.0
            tw_min = -max_trig(np.abs(tw), mult_g, np.angle(tw) + math.pi, L) if np.any(tw != 0) else 0.0
            clutch_info = {
                "clutch_hysteresis_Nm": cl["hysteresis_Nm"],
                "clutch_equivalent_damping_Nm_s_per_rad": resp["c_eq"],
                "harmonic_balance_iterations": resp["iterations"],
                "harmonic_balance_converged": resp["converged"],
                "clutch_mean_twist_rad": tw0,
                "clutch_twist_range_rad": [tw0 + tw_min, tw0 + tw_peak],
                "clutch_stays_in_stage1": bool(max(abs(tw0 + tw_min), abs(tw0 + tw_peak)) <= cl["transition_rad"]),
            }
        else:
            m_eq, c_eq, k_eq = (
                icfg.equivalent_mass_kg, icfg.equivalent_damping_N_s_per_m, icfg.equivalent_stiffness_N_per_m,
            )
            w = orders * Omega
            H = (1.0 / rb1) / (k_eq - m_eq * w**2 + 1j * c_eq * w)
            Xk = np.abs(H) * A  # x1 harmonic amplitudes [m]
            psi = ph + np.angle(H)
            D = 1.0 / (rb1 * H)  # dynamic stiffness on the line of action [N/m]
        w = orders * Omega
        # the driver the loose gear follows: the chain's response in the Gamma_eff band (below a quarter
        # of the contact frequency, the zero-phase filter both models use; models.equivalent)
        f_cut = gamma_eff_cutoff_Hz(cfg)
        X_all = Xk
        Xk = X_all * gamma_eff_gain(w / (2.0 * math.pi), f_cut)
        # X1 from the peak deceleration: -x1'' = sum Xk w^2 sin(...)
        amax = max_trig(Xk * w**2, mult, psi, L)
        if not amax > 0:
            raise ParameterError("engine driver: the equivalent system gives no driver motion")
        amax_all = max_trig(X_all * w**2, mult, psi, L)
        X1 = amax / omega**2
        drv = Driver(Xk / X1, mult, psi, L, f"engine ({src}, equivalent system '{icfg.equivalent_system}')")
        rpm_out = float(ecfg.speed_rpm)
        details = {
            "equivalent_system": icfg.equivalent_system,
            "max_decel_m_s2": float(amax),
            "gamma_eff": float(m2 * amax / R2) if R2 > 0 else None,
            "gamma_eff_cutoff_Hz": float(f_cut),
            "max_decel_unfiltered_m_s2": float(amax_all),
            "gamma_eff_unfiltered": float(m2 * amax_all / R2) if R2 > 0 else None,
            **clutch_info,
            "x1_harmonics": [
                {"order": float(o), "amplitude_m": float(x), "unfiltered_amplitude_m": float(xa),
                 "phase_rad": float(q),
                 "dynamic_stiffness_N_per_m": ([float(dd.real), float(dd.imag)] if np.isfinite(dd) else None)}
                for o, x, xa, q, dd in zip(orders, Xk, X_all, psi, D)
            ],
        }
    gamma = m2 * X1 * omega**2 / R2 if R2 > 0 else math.inf
    eta = x_eta / X1
    C_M = R2 / (m2 * omega**2 * x_eta)
    return ImpactParams(
        m2_kg=m2, R2_N=R2, X1_m=X1, omega_rad_s=omega, x_eta_m=x_eta, restitution=e, gamma=gamma, eta=eta,
        C_M=C_M, C_s=eta, driver=drv, driver_kind=icfg.driver, speed_rpm=rpm_out,
        base_radius_driver_m=rb1, base_radius_loose_m=rb2, mesh_stiffness_N_per_m=gear.mesh_stiffness_N_per_m,
        details=details,
    )


def simulate(
    cfg,
    *,
    speed_rpm: float | None = None,
    cycles: int | None = None,
    transient_cycles: int | None = None,
    restitution: float | None = None,
    trajectory: bool = False,
    samples_per_cycle: int = 256,
    trajectory_cycles: int | None = None,
    scatter_seed: int | tuple | None = None,
    scatter_stream: int = 0,
) -> ImpactResult:
    """Impact model in physical form from a configuration.

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration (gear, drag, backlash, driver; ``[impact]`` cycle counts).
    speed_rpm : float, optional
        Engine speed [rpm], overriding ``cfg.engine.speed_rpm``.
    cycles, transient_cycles : int, optional
        Override ``impact.cycles`` / ``impact.transient_cycles``.
    restitution : float, optional
        Override the gear's coefficient of restitution (dimensionless, in [0, 1]).
    trajectory : bool
        Also return sampled histories.
    samples_per_cycle : int
        Trajectory samples per forcing cycle.
    trajectory_cycles : int, optional
        Sample only the last this many cycles (default: all after the transient).
    scatter_seed : int or tuple of int, optional
        Apply the per-firing-period scatter of ``[impact.scatter]`` (docs/physics.md#driver-scatter)
        drawn with this seed; None (default): the periodic steady state, on which the regime
        labels, ``period_cycles`` and C_M / C_s are defined.
    scatter_stream : int
        Index of the cycle draws for the seed (one per simulated segment of one engine).

    Returns
    -------
    ImpactResult
        ``events`` in SI units (s, m/s, N s, J), ``rattle_power_W`` [W].
    """
    prm = physical_params(cfg, speed_rpm=speed_rpm)
    if restitution is not None:
        _check_groups(1.0, 1.0, restitution)
        prm = replace(prm, restitution=float(restitution))
    icfg = cfg.impact
    cyc = icfg.cycles if cycles is None else cycles
    tr = icfg.transient_cycles if transient_cycles is None else transient_cycles
    sc = None
    if scatter_seed is not None and isinstance(cyc, (int, np.integer)) and cyc >= 1:
        sc = scatter_from_config(cfg, int(cyc), seed=scatter_seed, stream=scatter_stream)
    return simulate_dimless(
        prm.gamma, prm.eta, prm.restitution, cycles=cyc, transient_cycles=tr, driver=prm.driver,
        v_tol=icfg.chatter_speed_tol, trajectory=trajectory, samples_per_cycle=samples_per_cycle,
        trajectory_cycles=trajectory_cycles, scatter=sc, _params=prm,
    )
