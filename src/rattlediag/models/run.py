"""One model run at one operating point, in the form the sound chain needs (:class:`ModelRun`, :func:`run`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from ..errors import ParameterError

__all__ = ["MODELS", "ModelRun", "run", "finite_or_none"]

MODELS = ("impact", "driveline")
"""The two rattle models."""


@dataclass(frozen=True, eq=False)
class ModelRun:
    """One operating point simulated by one model, in the form the sound chain needs.

    Attributes
    ----------
    model : str
        'impact' or 'driveline'.
    speed_rpm : float
        Engine speed [rpm].
    events : tuple of ImpactEvents
        Impacts (one object per loose gear).
    regime : str
        Regime label of the (selected) gear.
    gamma, eta, C_M, C_s : float or None
        Dimensionless groups (convention B-i, docs/physics.md#cm-cs).
    restitution : float
        Coefficient of restitution of the selected gear.
    impacts_per_s : float
        Impact rate [1/s].
    rattle_power_W : float
        ``P_R`` [W] (all gears).
    rattle_power_dimless : float or None
        ``p_R = P_R / (m2 X1^2 omega^3)``, dimensionless (impact model;
        docs/physics.md#rattle-indices).
    power_scale_W : float or None
        ``m2 X1^2 omega^3`` [W].
    t0_s, duration_s : float
        Observation window [s].
    details : dict
        Model parameters (JSON-ready).
    """

    model: str
    speed_rpm: float
    events: tuple
    regime: str
    gamma: float | None
    eta: float | None
    C_M: float | None
    C_s: float | None
    restitution: float
    impacts_per_s: float
    rattle_power_W: float
    rattle_power_dimless: float | None
    power_scale_W: float | None
    t0_s: float
    duration_s: float
    details: dict = field(default_factory=dict)


def finite_or_none(x) -> float | None:
    """``float(x)`` when finite, else None (JSON-ready optional numbers).

    Parameters
    ----------
    x : float or None
        A number [any unit].
    """
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def run(cfg, model: str, *, speed_rpm: float | None = None, duration_s: float | None = None,
        scatter_seed: int | tuple | None = None, scatter_stream: int = 0) -> ModelRun:
    """Simulate one operating point with the impact or the driveline model.

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration.
    model : {'impact', 'driveline'}
        Model.
    speed_rpm : float, optional
        Engine speed [rpm] (default ``cfg.engine.speed_rpm``).
    duration_s : float, optional
        Observed time after the transient [s] (impact model: enough forcing cycles to cover
        it; default ``impact.cycles - impact.transient_cycles``; driveline: its own default).
    scatter_seed : int or tuple of int, optional
        Impact model: drive it with the per-firing-period scatter of ``[impact.scatter]`` drawn
        with this seed (docs/physics.md#driver-scatter); the events are the scattered run's, while
        ``regime`` and ``details['period_cycles']`` stay those of the periodic steady state (a
        second, periodic run) and ``details['scatter']`` says what was assumed.  None (default),
        all its sds 0, or the driveline model: no scatter (``details['scatter']`` None).
    scatter_stream : int
        Index of the cycle draws for the seed (one per simulated segment of one engine).

    Returns
    -------
    ModelRun

    Raises
    ------
    ParameterError
        ``model`` is not one of :data:`MODELS`, ``speed_rpm`` or ``duration_s`` not > 0
        (``param`` names it).
    """
    _finite = finite_or_none
    if speed_rpm is not None and not (math.isfinite(speed_rpm) and speed_rpm > 0):
        raise ParameterError(f"speed_rpm={speed_rpm:g} must be > 0", param="speed_rpm")
    if duration_s is not None and not (math.isfinite(duration_s) and duration_s > 0):
        raise ParameterError(f"duration_s={duration_s:g} must be > 0", param="duration_s")
    speed = float(cfg.engine.speed_rpm if speed_rpm is None else speed_rpm)
    if model == "impact":
        from . import impact

        kw: dict[str, Any] = {}
        if duration_s is not None:
            prm = impact.physical_params(cfg, speed_rpm=speed)
            f = prm.omega_rad_s / (2.0 * math.pi)
            kw["cycles"] = cfg.impact.transient_cycles + max(1, int(math.ceil(duration_s * f - 1e-9)))
        r = impact.simulate(cfg, speed_rpm=speed, scatter_seed=scatter_seed, scatter_stream=scatter_stream, **kw)
        regime, period = r.regime, r.period_cycles
        scat = None
        if r.scatter is not None:  # the labels belong to the periodic steady state
            r0 = impact.simulate_dimless(  # the same parameters, periodic driver
                r.gamma, r.eta, r.restitution, cycles=r.cycles, transient_cycles=r.transient_cycles, driver=r.driver,
                v_tol=r.v_tol, _params=r.params)
            regime, period = r0.regime, r0.period_cycles
            scat = {**r.scatter, "impacts_per_cycle": r.impacts_per_cycle,
                    "impacts_per_cycle_periodic": r0.impacts_per_cycle,
                    "rattle_power_W_periodic": float(r0.rattle_power_W or 0.0)}
        p = r.params
        return ModelRun(
            model="impact", speed_rpm=speed, events=(r.events,), regime=regime,
            gamma=_finite(r.gamma), eta=_finite(r.eta), C_M=_finite(p.C_M), C_s=_finite(p.C_s),
            restitution=float(r.restitution), impacts_per_s=float(r.events.impacts_per_s),
            rattle_power_W=float(r.rattle_power_W or 0.0), rattle_power_dimless=float(r.rattle_power_dimless),
            power_scale_W=float(p.power_scale_W), t0_s=float(r.events.t_start_s),
            duration_s=float(r.events.duration_s),
            details={"period_cycles": period, "impacts_per_cycle": r.impacts_per_cycle,
                     "firing_frequency_Hz": p.omega_rad_s / (2 * math.pi), "scatter": scat},
        )
    if model == "driveline":
        from . import driveline as dl

        kw = {} if duration_s is None else {"duration_s": float(duration_s)}
        r = dl.simulate(cfg, speed_rpm=speed, **kw)
        events = tuple(r.events) if isinstance(r.events, list | tuple) else (r.events,)
        g = dict(getattr(r, "groups", {}) or {})
        ev0 = events[0] if events else None
        return ModelRun(
            model="driveline", speed_rpm=speed, events=events, regime=str(r.regime),
            gamma=_finite(g.get("gamma")), eta=_finite(g.get("eta")), C_M=_finite(g.get("C_M")),
            C_s=_finite(g.get("C_s")), restitution=float(cfg.gear.restitution),
            impacts_per_s=float(r.impacts_per_s), rattle_power_W=float(r.rattle_power_W),
            rattle_power_dimless=None, power_scale_W=None,
            t0_s=float(ev0.t_start_s) if ev0 is not None else 0.0,
            duration_s=float(ev0.duration_s) if ev0 is not None else float(duration_s or 0.0),
            details={"contact_fraction": dict(getattr(r, "contact_fraction", {}) or {})},
        )
    raise ParameterError(f"model={model!r} is not known: use 'impact' or 'driveline'", param="model")
