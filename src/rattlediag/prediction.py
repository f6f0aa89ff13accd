"""Noise-level prediction: rattle power index, the p_R map, level mapping, calibration, predict.

The procedure (REFERENCE §1.4):

1. the rattle power index ``P_R = (1/T) sum_i 1/2 m2 (1 - e^2) v_i^2`` [W] from the impacts of a
   model run (:func:`rattle_power_W`), or from the dimensionless map
   ``P_R = p_R(Gamma, eta, e) m2 X1^2 omega^3`` (:class:`PRMap`, computed once with the impact
   model and shipped as ``rattlediag/data/pr_map.npz``);
2. the level ``L = k log10(P_R / P0) + K`` [dB(A) re 20 µPa at the listener] with ``k`` and ``K``
   from a :class:`Calibration`: either *physical* (the default: radiated sound power =
   radiation efficiency x P_R, spread over a hemisphere at the listener distance, plus the
   A-weighting of the pulse spectrum; :func:`physical_calibration`) or *fitted* to stand
   measurements (:func:`fit_calibration`, ``rattlediag calibrate``).

:func:`predict` runs the operating points (engine speeds x models) in parallel
(:mod:`rattlediag.sweep`).
"""

from __future__ import annotations

import csv
import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError, DataFileError, ParameterError
from .units import P_REF

__all__ = [
    "is_rattle",
    "MODELS",
    "ModelRun",
    "run_model",
    "rattle_power_W",
    "Calibration",
    "physical_calibration",
    "calibration_from_config",
    "load_calibration",
    "FitResult",
    "fit_calibration",
    "read_stand_csv",
    "background_correction",
    "PRMap",
    "REGIMES",
    "load_pr_map",
    "compute_pr_map",
    "save_pr_map",
    "OperatingPoint",
    "PredictResult",
    "predict_point",
    "predict",
]

MODELS = ("impact", "driveline")


# --------------------------------------------------------------------------- P_R
def rattle_power_W(events) -> float:
    """Rattle power index [W] from impact events, independent of their ``energy_J`` field.

    Each impact on a gear of effective mass ``m`` with relative speed ``v`` and impulse
    ``J = m (1 + e) v`` loses ``1/2 m (1 - e^2) v^2 = J v - J^2 / (2 m)`` of kinetic energy
    (REFERENCE §1.1); ``P_R`` is the sum over the observation window divided by its duration.

    Parameters
    ----------
    events : ImpactEvents or sequence of ImpactEvents
        One object per loose gear, each with its window ``duration_s``.

    Returns
    -------
    float
        ``P_R`` [W].
    """
    from .models.results import ImpactEvents

    if isinstance(events, ImpactEvents):
        events = (events,)
    total = 0.0
    for ev in events:
        if len(ev) == 0 or ev.duration_s <= 0:
            continue
        j = np.asarray(ev.impulse_N_s, dtype=float)
        v = np.asarray(ev.speed_m_s, dtype=float)
        total += float(np.sum(j * v - j * j / (2.0 * ev.effective_mass_kg))) / ev.duration_s
    return total


# --------------------------------------------------------------------------- model runs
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
        Dimensionless groups (convention B-i).
    restitution : float
        Restitution of the selected gear.
    impacts_per_s : float
        Impact rate [1/s].
    rattle_power_W : float
        ``P_R`` [W] (all gears).
    rattle_power_dimless : float or None
        ``p_R`` (impact model).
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


def _finite(x) -> float | None:
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _driveline_module():
    try:
        from .models import driveline
    except ImportError as exc:
        raise ParameterError(
            f"--model driveline is not available in this build (rattlediag.models.driveline: {exc}); "
            "use --model impact"
        ) from None
    if not hasattr(driveline, "simulate"):
        raise ParameterError("--model driveline is not available in this build; use --model impact")
    return driveline


def run_model(cfg, model: str, *, speed_rpm: float | None = None, duration_s: float | None = None) -> ModelRun:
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

    Returns
    -------
    ModelRun
    """
    speed = float(cfg.engine.speed_rpm if speed_rpm is None else speed_rpm)
    if model == "impact":
        from .models import impact

        kw: dict[str, Any] = {}
        if duration_s is not None:
            prm = impact.physical_params(cfg, speed_rpm=speed)
            f = prm.omega_rad_s / (2.0 * math.pi)
            kw["cycles"] = cfg.impact.transient_cycles + max(1, int(math.ceil(duration_s * f - 1e-9)))
        r = impact.simulate(cfg, speed_rpm=speed, **kw)
        p = r.params
        return ModelRun(
            model="impact", speed_rpm=speed, events=(r.events,), regime=r.regime,
            gamma=_finite(r.gamma), eta=_finite(r.eta), C_M=_finite(p.C_M), C_s=_finite(p.C_s),
            restitution=float(r.restitution), impacts_per_s=float(r.events.impacts_per_s),
            rattle_power_W=float(r.rattle_power_W or 0.0), rattle_power_dimless=float(r.rattle_power_dimless),
            power_scale_W=float(p.power_scale_W), t0_s=float(r.events.t_start_s),
            duration_s=float(r.events.duration_s),
            details={"period_cycles": r.period_cycles, "impacts_per_cycle": r.impacts_per_cycle,
                     "firing_frequency_Hz": p.omega_rad_s / (2 * math.pi)},
        )
    if model == "driveline":
        dl = _driveline_module()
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
    raise ParameterError(f"--model {model!r} is not known: use impact, driveline or both")


# --------------------------------------------------------------------------- calibration
@dataclass(frozen=True, eq=False)
class Calibration:
    """Level mapping ``L = k log10(P_R / P0) + K`` [dB(A)].

    Attributes
    ----------
    slope_dB_per_decade : float
        ``k`` [dB per decade of P_R].
    offset_dB : float
        ``K`` [dB].
    reference_power_W : float
        ``P0`` [W].
    source : str
        'physical' or 'fitted'.
    details : dict
        Where the constants come from (JSON-ready).
    """

    slope_dB_per_decade: float
    offset_dB: float
    reference_power_W: float
    source: str
    details: dict = field(default_factory=dict)

    def level_dBA(self, p_r_W: float) -> float | None:
        """Predicted level [dB(A)] for ``P_R`` [W]; None without rattle power."""
        if not (p_r_W is not None and p_r_W > 0 and math.isfinite(p_r_W)):
            return None
        return self.slope_dB_per_decade * math.log10(p_r_W / self.reference_power_W) + self.offset_dB

    def to_dict(self) -> dict:
        """The SPEC ``calibration`` object."""
        return {
            "source": self.source,
            "formula": "level_dBA = slope_dB_per_decade * log10(rattle_power_W / reference_power_W) + offset_dB",
            "slope_dB_per_decade": self.slope_dB_per_decade,
            "offset_dB": self.offset_dB,
            "reference_power_W": self.reference_power_W,
            **self.details,
        }


def _gear_pulse(cfg) -> tuple[float, float, float]:
    """(m2 [kg], contact duration [s], restitution) of the selected loose gear."""
    from .models.gears import from_config
    from .synthesis.transfer import contact_duration_s

    gear = cfg.gear
    rb2 = from_config(gear).base_radius_loose_m
    m2 = gear.inertia_kg_m2 / rb2**2
    return m2, contact_duration_s(m2, gear.mesh_stiffness_N_per_m, gear.restitution), gear.restitution


def physical_calibration(cfg) -> Calibration:
    """The default, physical calibration of the level mapping.

    Radiated sound power ``W = sigma P_R`` (radiation efficiency times the impact energy-loss
    rate), spread over a hemisphere of radius ``R = r + sqrt(S / (2 pi))`` (listener distance
    ``r`` from a hemispherical housing of radiating area ``S``): ``p_rms^2 = rho c W / (2 pi R^2)``.
    The A-weighting correction ``Delta_A`` is that of one impact's pressure pulse (housing modes x
    half-sine contact pulse of the selected gear). Hence ``k = 10`` and
    ``K = 10 log10(sigma rho c P0 / (2 pi R^2 p0^2)) + Delta_A``.

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration: ``[transfer_path]`` (modes, radiation efficiency, distance, area), the
        selected gear (pulse) and ``calibration.reference_power_W``.

    Returns
    -------
    Calibration
    """
    from .synthesis.transfer import ModalPath, hemisphere_radius_m

    tp = cfg.transfer_path
    if not tp.modes:
        raise ConfigError("transfer_path.modes is empty: the physical calibration needs the housing modes")
    path = ModalPath(
        freqs_hz=np.array([m.frequency_Hz for m in tp.modes]), damping=np.array([m.damping_ratio for m in tp.modes]),
        participation=np.array([m.participation for m in tp.modes]),
        radiation_efficiency=tp.radiation_efficiency, distance_m=tp.distance_m, radiating_area_m2=tp.radiating_area_m2,
    )
    m2, tc, e = _gear_pulse(cfg)
    p0w = cfg.calibration.reference_power_W
    da = path.a_weighting_correction_db(tc)
    K = 10.0 * math.log10(path.energy_to_pressure2 * p0w / P_REF**2) + da
    R = hemisphere_radius_m(tp.distance_m, tp.radiating_area_m2)
    return Calibration(
        slope_dB_per_decade=10.0, offset_dB=K, reference_power_W=p0w, source="physical",
        details={
            "description": (
                "physical default: radiated sound power = radiation_efficiency x rattle power index "
                "(impact energy-loss rate), spread over a hemisphere of radius distance_m + "
                "sqrt(radiating_area_m2 / 2 pi) around the housing; p^2 = rho c W / (2 pi R^2); "
                "A-weighting of the housing-mode x contact-pulse spectrum added"
            ),
            "radiation_efficiency": tp.radiation_efficiency,
            "distance_m": tp.distance_m,
            "radiating_area_m2": tp.radiating_area_m2,
            "hemisphere_radius_m": R,
            "rho_c_Pa_s_per_m": path.rho_c,
            "a_weighting_correction_dB": da,
            "contact_duration_s": tc,
            "gear_mass_kg": m2,
            "restitution": e,
            "reference": "REFERENCE §1.4 (noise-level mapping, project convention)",
            **({"note": "a measured transfer function is configured; render uses it, this calibration "
                        "uses the radiation model and the housing modes"}
               if (tp.impulse_response_wav or tp.frf_csv) else {}),
        },
    )


def calibration_from_config(cfg, *, source_file: str | None = None) -> Calibration:
    """The calibration a configuration asks for: physical, or the fitted constants it holds.

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration (``[calibration]`` table).
    source_file : str, optional
        File the fitted constants were read from (reported in the details).

    Returns
    -------
    Calibration
    """
    c = cfg.calibration
    if c.source == "physical":
        return physical_calibration(cfg)
    details: dict[str, Any] = {"description": "fitted to stand measurements (rattlediag calibrate)"}
    for name in ("fitted_from", "fit_points", "fit_rms_residual_dB"):
        if hasattr(c, name):
            details[name] = getattr(c, name)
    if source_file:
        details["file"] = source_file
    return Calibration(
        slope_dB_per_decade=c.slope_dB_per_decade, offset_dB=c.offset_dB, reference_power_W=c.reference_power_W,
        source="fitted", details=details,
    )


def load_calibration(path: str | Path, cfg) -> Calibration:
    """Read a calibration file (``rattlediag calibrate`` output: a TOML with a ``[calibration]`` table).

    The table is validated like the configuration's; other tables are refused.

    Parameters
    ----------
    path : str or Path
        The calibration file.
    cfg : rattlediag.config.Config
        Configuration it applies to (for the physical fall-back and the defaults).

    Returns
    -------
    Calibration
    """
    import tomllib

    from . import config
    from ._files import read_text_file

    p = Path(path)
    text = read_text_file(p, "--calibration")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: invalid TOML: {exc}") from None
    other = [k for k in data if k != "calibration"]
    if "calibration" not in data:
        raise ConfigError(f"{p}: no [calibration] table")
    if other:
        raise ConfigError(f"{p}: unexpected key '{other[0]}'; a calibration file holds only [calibration]")
    try:
        c = config.from_dict({"calibration": data["calibration"]}, base=cfg).calibration
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None
    import dataclasses

    return calibration_from_config(dataclasses.replace(cfg, calibration=c), source_file=str(p))


@dataclass(frozen=True, eq=False)
class FitResult:
    """Least-squares fit of ``L = k log10(P_R/P0) + K`` to stand data.

    Attributes
    ----------
    slope_dB_per_decade, offset_dB : float
        ``k``, ``K``.
    reference_power_W : float
        ``P0`` [W].
    fit_slope : bool
        ``k`` fitted (else fixed at 10).
    residuals_dB : ndarray
        Measured minus fitted level per point used [dB].
    rms_residual_dB, max_abs_residual_dB : float
        Residual statistics [dB].
    slope_stderr, offset_stderr : float or None
        Standard errors of ``k`` and ``K`` (None when not defined).
    n_points, n_skipped : int
        Points used, and points without rattle power (no rattle) left out.
    """

    slope_dB_per_decade: float
    offset_dB: float
    reference_power_W: float
    fit_slope: bool
    residuals_dB: np.ndarray
    rms_residual_dB: float
    max_abs_residual_dB: float
    slope_stderr: float | None
    offset_stderr: float | None
    n_points: int
    n_skipped: int

    def to_dict(self) -> dict:
        """JSON-ready fit report (constants, standard errors, residuals)."""
        return {
            "slope_dB_per_decade": self.slope_dB_per_decade,
            "offset_dB": self.offset_dB,
            "reference_power_W": self.reference_power_W,
            "fit_slope": self.fit_slope,
            "slope_stderr": self.slope_stderr,
            "offset_stderr": self.offset_stderr,
            "n_points": self.n_points,
            "n_skipped": self.n_skipped,
            "rms_residual_dB": self.rms_residual_dB,
            "max_abs_residual_dB": self.max_abs_residual_dB,
            "residuals_dB": [float(r) for r in self.residuals_dB],
        }


def fit_calibration(p_r_W, level_dBA, *, fit_slope: bool = True, reference_power_W: float = 1e-12,
                    fixed_slope: float = 10.0) -> FitResult:
    """Fit ``k`` and ``K`` of ``L = k log10(P_R/P0) + K`` to measured levels.

    Parameters
    ----------
    p_r_W : array_like, shape (n,)
        Rattle power index of each stand operating point [W]; points with ``P_R <= 0`` (no
        rattle) are left out.
    level_dBA : array_like, shape (n,)
        Measured levels [dB(A)].
    fit_slope : bool
        Fit ``k`` too (needs 3 points and a spread of P_R); else ``k = fixed_slope``.
    reference_power_W : float
        ``P0`` [W].
    fixed_slope : float
        ``k`` when not fitted [dB/decade].

    Returns
    -------
    FitResult
    """
    p = np.asarray(p_r_W, dtype=float)
    lv = np.asarray(level_dBA, dtype=float)
    if p.shape != lv.shape or p.ndim != 1:
        raise ParameterError(f"rattle power ({p.shape}) and levels ({lv.shape}) must be 1-D of equal length")
    use = (p > 0) & np.isfinite(p) & np.isfinite(lv)
    x = np.log10(p[use] / reference_power_W)
    y = lv[use]
    n = int(x.size)
    skipped = int(p.size - n)
    if fit_slope:
        if n < 3:
            raise ParameterError(f"fitting k and K needs at least 3 rattling points, got {n}; use --fixed-slope")
        if np.ptp(x) < 0.05:
            raise ParameterError("the rattle power of the stand points spans less than 0.05 decades: k cannot be fitted")
        A = np.column_stack([x, np.ones(n)])
        coef, *_ = np.linalg.lstsq(A, y, rcond=None)
        k, K = float(coef[0]), float(coef[1])
        res = y - (k * x + K)
        dof = n - 2
        if dof > 0:
            s2 = float(np.sum(res**2)) / dof
            cov = s2 * np.linalg.inv(A.T @ A)
            sk, sK = math.sqrt(cov[0, 0]), math.sqrt(cov[1, 1])
        else:  # pragma: no cover - n >= 3
            sk = sK = None
    else:
        if n < 1:
            raise ParameterError("fitting K needs at least one rattling point")
        k = float(fixed_slope)
        K = float(np.mean(y - k * x))
        res = y - (k * x + K)
        sk = None
        sK = float(np.std(res, ddof=1) / math.sqrt(n)) if n > 1 else None
    return FitResult(
        slope_dB_per_decade=k, offset_dB=K, reference_power_W=reference_power_W, fit_slope=fit_slope,
        residuals_dB=res, rms_residual_dB=float(np.sqrt(np.mean(res**2))),
        max_abs_residual_dB=float(np.max(np.abs(res))), slope_stderr=sk, offset_stderr=sK,
        n_points=n, n_skipped=skipped,
    )


_STAND_GROUP_COLS = ("C_M", "C_s", "restitution", "mass_kg", "amplitude_m", "frequency_Hz")


def read_stand_csv(path: str | Path, *, pr_map: "PRMap | None" = None) -> dict:
    """Read stand measurements: one operating point per row.

    Required columns: ``level_dBA`` (measured) and either ``rattle_power_W`` (from a model of the
    stand gearbox) or the groups ``C_M, C_s, restitution, mass_kg, amplitude_m, frequency_Hz``
    (gear mass on the line of action, driver amplitude and frequency), from which
    ``P_R = p_R(Gamma, eta, e) m2 X1^2 omega^3`` is looked up in the p_R map. Other columns
    (e.g. ``speed_rpm``) are kept as labels. An optional ``background_dBA`` column (the level
    at the point with the rattle absent) is subtracted energetically
    (:func:`background_correction`); points less than 3 dB above it are left out of fits.

    Parameters
    ----------
    path : str or Path
        The CSV file.
    pr_map : PRMap, optional
        Map for the group columns (default: the shipped one).

    Returns
    -------
    dict
        ``rattle_power_W`` and ``level_dBA`` (background-corrected when given; NaN where the
        background limits) arrays, ``source`` ('column' or 'map'), ``rows``,
        ``background_corrected``, ``background_limited_rows`` (1-based data rows).

    Raises
    ------
    DataFileError
        Missing file, missing columns (named), a malformed line (named by number), no rows.
    """
    from ._files import read_text_file

    p = Path(path)
    text = read_text_file(p, "stand data")
    rows = [r for r in csv.reader(text.splitlines())]
    if not rows:
        raise DataFileError(f"{p}: empty file; needs a header line")
    header = [c.strip() for c in rows[0]]
    need_groups = [c for c in _STAND_GROUP_COLS if c not in header]
    missing = []
    if "level_dBA" not in header:
        missing.append("level_dBA")
    if "rattle_power_W" not in header and need_groups:
        missing.append("rattle_power_W (or " + ",".join(need_groups) + ")")
    if missing:
        raise DataFileError(
            f"{p}: missing column(s) {', '.join(missing)}; a stand CSV needs level_dBA and either "
            f"rattle_power_W or {','.join(_STAND_GROUP_COLS)}"
        )
    use_col = "rattle_power_W" in header
    cols = ["level_dBA"] + (["rattle_power_W"] if use_col else list(_STAND_GROUP_COLS))
    if "background_dBA" in header:
        cols.append("background_dBA")
    idx = {c: header.index(c) for c in cols}
    data: dict[str, list] = {c: [] for c in cols}
    labels = []
    for i, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise DataFileError(f"{p}: line {i} has {len(row)} fields, the header has {len(header)}")
        for c in cols:
            try:
                v = float(row[idx[c]])
            except ValueError:
                raise DataFileError(f"{p}: line {i}: {c}={row[idx[c]]!r} is not a number") from None
            if not math.isfinite(v):
                raise DataFileError(f"{p}: line {i}: {c}={row[idx[c]]!r} must be finite")
            data[c].append(v)
        labels.append(dict(zip(header, (x.strip() for x in row))))
    if not labels:
        raise DataFileError(f"{p}: no data rows")
    lv = np.array(data["level_dBA"])
    if use_col:
        pr = np.array(data["rattle_power_W"])
        if np.any(pr < 0):
            raise DataFileError(f"{p}: rattle_power_W must be >= 0")
        src = "column"
    else:
        m = pr_map if pr_map is not None else load_pr_map()
        pr = np.empty(lv.size)
        for j in range(lv.size):
            cm, cs, e, m2, x1, f = (data[c][j] for c in _STAND_GROUP_COLS)
            if not (cm > 0 and cs > 0 and m2 > 0 and x1 > 0 and f > 0 and 0 <= e <= 1):
                raise DataFileError(f"{p}: data row {j + 1}: C_M, C_s, mass_kg, amplitude_m, frequency_Hz must be > 0 "
                                    "and restitution in [0, 1]")
            gamma, eta = 1.0 / (cm * cs), cs
            val = m.lookup(gamma, eta, e)
            if not math.isfinite(val):
                raise DataFileError(
                    f"{p}: data row {j + 1}: (Gamma={gamma:.4g}, eta={eta:.4g}, e={e:.3g}) is outside the p_R map "
                    f"({m.domain_text()}); give rattle_power_W instead"
                )
            w = 2 * math.pi * f
            pr[j] = val * m2 * x1**2 * w**3
        src = "map"
    out = {"rattle_power_W": pr, "level_dBA": lv, "source": src, "rows": labels,
           "background_corrected": False, "background_limited_rows": []}
    if "background_dBA" in data:
        corr, limited = background_correction(lv, np.array(data["background_dBA"]))
        out.update(level_dBA=corr, level_measured_dBA=lv, background_corrected=True,
                   background_limited_rows=[int(i) + 1 for i in np.flatnonzero(limited)])
    return out


def background_correction(level_dBA, background_dBA, *, min_excess_dB: float = 3.0):
    """Remove background noise from measured levels (energetic subtraction, ISO 3744 K1).

    ``L_corr = L + 10 log10(1 - 10^(-Delta L / 10))`` with ``Delta L = L - L_background``. Points
    whose level exceeds the background by less than ``min_excess_dB`` cannot be corrected
    reliably (ISO 3744: at least 3 dB, better 6 dB) and come back as NaN.

    Parameters
    ----------
    level_dBA : array_like
        Measured levels [dB].
    background_dBA : array_like
        Background levels at the same points, rattle absent [dB].
    min_excess_dB : float
        Smallest usable excess of the level over the background [dB].

    Returns
    -------
    corrected : ndarray
        Background-corrected levels [dB]; NaN where the excess is too small.
    limited : ndarray of bool
        Points left uncorrected (NaN) because of the background.
    """
    lv = np.asarray(level_dBA, dtype=float)
    bg = np.asarray(background_dBA, dtype=float)
    d = lv - bg
    limited = d < min_excess_dB
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = lv + 10.0 * np.log10(1.0 - 10.0 ** (-d / 10.0))
    corr[limited] = np.nan
    return corr, limited


# --------------------------------------------------------------------------- p_R map
_REGIME_CODES = ("no_impact", "single_sided", "double_sided", "irregular")
REGIMES = _REGIME_CODES


@dataclass(frozen=True, eq=False)
class PRMap:
    """Dimensionless rattle power ``p_R(Gamma, eta, e)`` of the harmonic impact model on a grid.

    Attributes
    ----------
    gamma, eta, restitution : ndarray
        Grid axes (increasing).
    p_r : ndarray, shape (n_gamma, n_eta, n_e)
        ``p_R = P_R / (m2 X1^2 omega^3)``.
    impacts_per_cycle : ndarray, same shape
        Impacts per forcing cycle.
    regime : ndarray of int8, same shape
        Index into ``('no_impact', 'single_sided', 'double_sided', 'irregular')``.
    meta : dict
        How the map was computed.
    """

    gamma: np.ndarray
    eta: np.ndarray
    restitution: np.ndarray
    p_r: np.ndarray
    impacts_per_cycle: np.ndarray
    regime: np.ndarray
    meta: dict

    def domain_text(self) -> str:
        """The grid's extent, for messages."""
        return (f"Gamma {self.gamma[0]:g}..{self.gamma[-1]:g}, eta {self.eta[0]:g}..{self.eta[-1]:g}, "
                f"e {self.restitution[0]:g}..{self.restitution[-1]:g}")

    def _interp(self, values, gamma, eta, e, method="linear") -> float:
        from scipy.interpolate import RegularGridInterpolator

        pts = (np.log(self.gamma), np.log(self.eta), self.restitution)
        f = RegularGridInterpolator(pts, values, method=method, bounds_error=False, fill_value=np.nan)
        return float(f([[math.log(gamma), math.log(eta), e]])[0])

    def lookup(self, gamma: float, eta: float, restitution: float) -> float:
        """``p_R`` interpolated (linear in log Gamma, log eta, e); 0 for Gamma <= 1, NaN outside the grid."""
        if gamma <= 1.0:
            return 0.0
        if not (math.isfinite(gamma) and math.isfinite(eta) and eta > 0):
            return math.nan
        return self._interp(self.p_r, gamma, eta, restitution)

    def regime_at(self, gamma: float, eta: float, restitution: float) -> str | None:
        """Regime of the nearest grid point (None outside)."""
        if gamma <= 1.0:
            return "no_impact"
        v = self._interp(self.regime.astype(float), gamma, eta, restitution, method="nearest")
        return None if not math.isfinite(v) else _REGIME_CODES[int(v)]

    def regime_array(self, gamma, eta, restitution: float) -> np.ndarray:
        """Regime codes (index into :data:`REGIMES`) at arrays of (Gamma, eta); -1 outside the grid."""
        from scipy.interpolate import RegularGridInterpolator

        g = np.asarray(gamma, dtype=float)
        h = np.asarray(eta, dtype=float)
        pts = (np.log(self.gamma), np.log(self.eta), self.restitution)
        f = RegularGridInterpolator(pts, self.regime.astype(float), method="nearest", bounds_error=False,
                                    fill_value=-1.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            q = np.stack([np.log(np.maximum(g, 1e-300)), np.log(np.maximum(h, 1e-300)),
                          np.full(g.shape, float(restitution))], axis=-1)
        out = f(q).astype(int)
        out[g <= 1.0] = 0
        return out

    def impacts_per_cycle_at(self, gamma: float, eta: float, restitution: float) -> float:
        """Impacts per forcing cycle, interpolated like :meth:`lookup` (0 for Gamma <= 1)."""
        if gamma <= 1.0:
            return 0.0
        return self._interp(self.impacts_per_cycle, gamma, eta, restitution)


def _map_point(gamma: float, eta: float, e: float, cycles: int, transient: int) -> tuple[float, float, int]:
    from .models.impact import simulate_dimless

    if gamma <= 1.0:  # REFERENCE §1.2: the gear never leaves the drive flank (no run needed)
        return 0.0, 0.0, 0
    r = simulate_dimless(float(gamma), float(eta), float(e), cycles=cycles, transient_cycles=transient)
    return r.rattle_power_dimless, r.impacts_per_cycle, _REGIME_CODES.index(r.regime)


def compute_pr_map(gammas, etas, restitutions, *, cycles: int = 300, transient_cycles: int = 100,
                   n_jobs: int | None = None, scheduler: str | None = None, progress=None) -> PRMap:
    """Compute the p_R map with the exact impact model (harmonic driver, start on the drive flank).

    ``p_R`` is averaged over the ``cycles - transient_cycles`` cycles after the transient, so in
    irregular regions it is a time average. Points run in parallel (:func:`rattlediag.sweep.run`),
    locally or on a Dask cluster (``scheduler`` address).

    Parameters
    ----------
    gammas, etas, restitutions : array_like
        Grid axes (increasing): Gamma, eta, e.
    cycles, transient_cycles : int
        Forcing cycles simulated / discarded per point.
    n_jobs : int, optional
        Local workers (see :func:`rattlediag.sweep.run`).
    scheduler : str, optional
        Dask scheduler address.
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    PRMap
    """
    from . import sweep
    from .models.impact import __name__ as _impact_name  # noqa: F401  (fail early if absent)

    g = np.asarray(gammas, dtype=float)
    h = np.asarray(etas, dtype=float)
    r = np.asarray(restitutions, dtype=float)
    cases = [(gi, hi, ei, cycles, transient_cycles) for gi in g for hi in h for ei in r]
    out = sweep.run(_map_point, cases, n_jobs=n_jobs, scheduler=scheduler, progress=progress)
    shape = (g.size, h.size, r.size)
    pr = np.array([o[0] for o in out]).reshape(shape)
    ipc = np.array([o[1] for o in out]).reshape(shape)
    reg = np.array([o[2] for o in out], dtype=np.int8).reshape(shape)
    from . import __version__

    meta = {
        "description": "dimensionless rattle power p_R = P_R/(m2 X1^2 omega^3) of the exact impact model "
                       "(REFERENCE §1.4), harmonic driver x1 = X1 sin(tau), start resting on the drive flank",
        "cycles": cycles, "transient_cycles": transient_cycles, "rattlediag_version": __version__,
        "interpolation": "linear in (log Gamma, log eta, e)",
    }
    return PRMap(gamma=g, eta=h, restitution=r, p_r=pr, impacts_per_cycle=ipc, regime=reg, meta=meta)


def save_pr_map(m: PRMap, path: str | Path) -> Path:
    """Write a p_R map as a compressed ``.npz`` (atomically).

    Parameters
    ----------
    m : PRMap
        The map.
    path : str or Path
        Output file.

    Returns
    -------
    Path
    """
    import io

    from ._files import atomic_write_bytes

    buf = io.BytesIO()
    np.savez_compressed(buf, gamma=m.gamma, eta=m.eta, restitution=m.restitution, p_r=m.p_r,
                        impacts_per_cycle=m.impacts_per_cycle, regime=m.regime,
                        meta=np.array(json.dumps(m.meta)))
    return atomic_write_bytes(path, buf.getvalue())


def _default_map_path() -> Path:
    return Path(__file__).resolve().parent / "data" / "pr_map.npz"


@functools.lru_cache(maxsize=4)
def load_pr_map(path: str | None = None) -> PRMap:
    """Load the p_R map (default: the one shipped in ``rattlediag/data/pr_map.npz``)."""
    p = Path(path) if path is not None else _default_map_path()
    if not p.is_file():
        raise DataFileError(f"p_R map {str(p)!r} is missing; regenerate it with src/rattlediag/data/make_pr_map.py")
    try:
        with np.load(p, allow_pickle=False) as z:
            return PRMap(
                gamma=z["gamma"], eta=z["eta"], restitution=z["restitution"], p_r=z["p_r"],
                impacts_per_cycle=z["impacts_per_cycle"], regime=z["regime"], meta=json.loads(str(z["meta"])),
            )
    except (OSError, KeyError, ValueError) as exc:
        raise DataFileError(f"p_R map {str(p)!r} is unreadable: {exc}") from None


# --------------------------------------------------------------------------- predict
@dataclass(frozen=True)
class OperatingPoint:
    """One predicted operating point (SPEC ``operating_points`` entry, plus extras).

    Attributes
    ----------
    speed_rpm : float
        Engine speed [rpm].
    model : str
        'impact' or 'driveline'.
    rattle : bool
        The teeth separate and impact (regime other than ``no_impact``).
    regime : str
        Regime label.
    C_M, C_s, gamma, eta : float or None
        Dimensionless groups (convention B-i).
    restitution : float
        Restitution of the gear.
    impacts_per_s : float
        Impact rate [1/s].
    rattle_power_W : float
        ``P_R`` [W].
    level_dBA : float or None
        Predicted A-weighted sound pressure level at the listener [dB re 20 µPa]; None without rattle.
    rattle_power_map_W : float or None
        ``P_R`` from the p_R map at (Gamma, eta, e) (harmonic equivalent; None outside the map or
        without the dimensional scale).
    method : str
        'simulate' (model run) or 'map'.
    seed : int or None
        ``engine.variation.seed`` of a Monte Carlo run (None outside Monte Carlo).
    """

    speed_rpm: float
    model: str
    rattle: bool
    regime: str
    C_M: float | None
    C_s: float | None
    gamma: float | None
    eta: float | None
    restitution: float
    impacts_per_s: float
    rattle_power_W: float
    level_dBA: float | None
    rattle_power_map_W: float | None = None
    method: str = "simulate"
    seed: int | None = None

    def to_dict(self) -> dict:
        """The SPEC ``operating_points`` entry (JSON-ready)."""
        import dataclasses

        return dataclasses.asdict(self)


def _map_power(gamma, eta, e, scale) -> float | None:
    if gamma is None or eta is None or scale is None:
        return None
    try:
        m = load_pr_map()
    except DataFileError:
        return None
    v = m.lookup(gamma, eta, e)
    return float(v * scale) if math.isfinite(v) else None


def is_rattle(regime: str, impacts_per_s: float, level_dBA: float | None, threshold_dBA: float) -> bool:
    """Rattle verdict of an operating point.

    Rattle means the teeth separate and hit (regime not ``no_impact``, impacts counted) *and*
    the predicted level reaches ``threshold_dBA`` (``predict.audible_threshold_dBA``): a
    grazing orbit just above Gamma = 1 whose impacts carry next to no energy is reported
    with its regime and impact rate but is not called rattle.

    Parameters
    ----------
    regime : str
        Regime label of the run.
    impacts_per_s : float
        Impact rate [1/s].
    level_dBA : float or None
        Predicted A-weighted level [dB(A)]; None without rattle power.
    threshold_dBA : float
        Audibility threshold [dB(A)].
    """
    if regime == "no_impact" or not impacts_per_s > 0:
        return False
    return level_dBA is not None and math.isfinite(level_dBA) and level_dBA >= threshold_dBA


def predict_point(cfg, speed_rpm: float, model: str, calibration: Calibration, method: str = "simulate") -> OperatingPoint:
    """Predict one operating point (picklable, for parallel runs).

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration.
    speed_rpm : float
        Engine speed [rpm].
    model : {'impact', 'driveline'}
        Model.
    calibration : Calibration
        Level mapping.
    method : {'simulate', 'map'}
        'simulate' runs the model; 'map' (impact model only) looks P_R, the impact rate and the
        regime up in the p_R map at the operating point's (Gamma, eta, e).
    """
    if method == "map":
        if model != "impact":
            raise ParameterError("--method map works with --model impact only")
        from .models.impact import physical_params

        prm = physical_params(cfg, speed_rpm=speed_rpm)
        m = load_pr_map()
        e = prm.restitution
        pr = m.lookup(prm.gamma, prm.eta, e)
        if not math.isfinite(pr):
            raise ParameterError(
                f"speed {speed_rpm:g} rpm: (Gamma={prm.gamma:.4g}, eta={prm.eta:.4g}, e={e:g}) is outside the "
                f"p_R map ({m.domain_text()}); use --method simulate"
            )
        p_w = pr * prm.power_scale_W
        regime = m.regime_at(prm.gamma, prm.eta, e) or "irregular"
        ips = m.impacts_per_cycle_at(prm.gamma, prm.eta, e) * prm.omega_rad_s / (2 * math.pi)
        level = calibration.level_dBA(p_w)
        return OperatingPoint(
            speed_rpm=float(speed_rpm), model=model,
            rattle=is_rattle(regime, ips, level, cfg.predict.audible_threshold_dBA), regime=regime,
            C_M=_finite(prm.C_M), C_s=_finite(prm.C_s), gamma=_finite(prm.gamma), eta=_finite(prm.eta),
            restitution=e, impacts_per_s=float(ips), rattle_power_W=float(p_w),
            level_dBA=level, rattle_power_map_W=float(p_w), method="map",
        )
    if method != "simulate":
        raise ParameterError(f"--method {method!r} is not known: use simulate or map")
    run = run_model(cfg, model, speed_rpm=speed_rpm)
    mp = _map_power(run.gamma, run.eta, run.restitution, run.power_scale_W) if model == "impact" else None
    level = calibration.level_dBA(run.rattle_power_W)
    return OperatingPoint(
        speed_rpm=float(speed_rpm), model=model,
        rattle=is_rattle(run.regime, run.impacts_per_s, level, cfg.predict.audible_threshold_dBA),
        regime=run.regime, C_M=run.C_M, C_s=run.C_s, gamma=run.gamma, eta=run.eta, restitution=run.restitution,
        impacts_per_s=run.impacts_per_s, rattle_power_W=run.rattle_power_W,
        level_dBA=level, rattle_power_map_W=mp, method="simulate",
    )


@dataclass(frozen=True, eq=False)
class PredictResult:
    """Operating points and the calibration used."""

    points: tuple
    calibration: Calibration
    seeds: tuple = ()
    audible_threshold_dBA: float = 30.0

    def monte_carlo(self) -> list[dict]:
        """Statistics per (speed, model) over the seeds of a Monte Carlo run ([] otherwise).

        ``level_dBA_energy_mean`` is ``10 log10(mean 10^(L/10))`` over the rattling runs (the
        level of the averaged power), with min and max; ``rattle_fraction`` the share of runs
        that rattle.
        """
        if len(self.seeds) < 2:
            return []
        groups: dict[tuple, list] = {}
        for p in self.points:
            groups.setdefault((p.speed_rpm, p.model), []).append(p)
        out = []
        for (speed, model), pts in groups.items():
            lv = np.array([p.level_dBA for p in pts if p.level_dBA is not None], dtype=float)
            pr = np.array([p.rattle_power_W for p in pts], dtype=float)
            out.append({
                "speed_rpm": speed, "model": model, "runs": len(pts),
                "rattle_fraction": float(np.mean([p.rattle for p in pts])),
                "rattle_power_W_mean": float(np.mean(pr)),
                "rattle_power_W_std": float(np.std(pr, ddof=1)) if len(pts) > 1 else 0.0,
                "level_dBA_energy_mean": float(10 * np.log10(np.mean(10 ** (lv / 10)))) if lv.size else None,
                "level_dBA_min": float(lv.min()) if lv.size else None,
                "level_dBA_max": float(lv.max()) if lv.size else None,
            })
        return out

    def to_dict(self) -> dict:
        """SPEC JSON of ``rattlediag predict`` (plus ``monte_carlo`` statistics with several seeds)."""
        d = {
            "operating_points": [p.to_dict() for p in self.points],
            "calibration": self.calibration.to_dict(),
            "rattle_rule": (
                "rattle = teeth separate and hit (regime not no_impact) and the predicted level "
                f">= predict.audible_threshold_dBA = {self.audible_threshold_dBA:g} dB(A)"
            ),
        }
        if len(self.seeds) > 1:
            d["monte_carlo"] = {"seeds": list(self.seeds), "statistics": self.monte_carlo()}
        return d


def predict(cfg, *, speeds_rpm=None, model: str | None = None, calibration: Calibration | None = None,
            method: str = "simulate", n_jobs: int | None = None, scheduler: str | None = None,
            seeds: int | None = None, progress=None) -> PredictResult:
    """Noise-level estimates and rattle verdicts over operating points.

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration.
    speeds_rpm : sequence of float, optional
        Engine speeds [rpm] (default ``predict.speeds_rpm``).
    model : {'impact', 'driveline', 'both'}, optional
        Model (default ``predict.model``).
    calibration : Calibration, optional
        Level mapping (default :func:`calibration_from_config`).
    method : {'simulate', 'map'}
        See :func:`predict_point`.
    n_jobs : int, optional
        Local workers (default: the CPUs, at most one per point).
    scheduler : str, optional
        Dask scheduler address: run the points on that cluster (joblib's Dask backend).
    seeds : int, optional
        Monte Carlo over the combustion scatter: run every speed with this many seeds of
        ``engine.variation`` (``seed``, ``seed + 1``, ...). Needs the driveline model with
        ``driveline.excitation = 'random'`` and a non-zero scatter (the impact model's driver is
        the deterministic engine torque).
    progress : callable, optional
        ``progress(done, total)``.

    Returns
    -------
    PredictResult
    """
    from . import sweep

    speeds = list(cfg.predict.speeds_rpm if speeds_rpm is None else speeds_rpm)
    for s in speeds:
        if not (math.isfinite(s) and s > 0):
            raise ParameterError(f"speed {s!r} rpm must be > 0")
    model = cfg.predict.model if model is None else model
    if model not in ("impact", "driveline", "both"):
        raise ParameterError(f"--model {model!r} is not known: use impact, driveline or both")
    models = MODELS if model == "both" else (model,)
    if "driveline" in models:
        _driveline_module()
    cal = calibration if calibration is not None else calibration_from_config(cfg)
    if seeds is None or seeds == 1:
        cases = [(cfg, s, m, cal, method) for s in speeds for m in models]
        pts = sweep.run(predict_point, cases, n_jobs=n_jobs, scheduler=scheduler, progress=progress)
        return PredictResult(points=tuple(pts), calibration=cal, audible_threshold_dBA=cfg.predict.audible_threshold_dBA)
    seed_list = _check_monte_carlo(cfg, models, method, seeds)
    cases = [(cfg, s, m, cal, method, sd) for s in speeds for m in models for sd in seed_list]
    pts = sweep.run(_predict_seeded, cases, n_jobs=n_jobs, scheduler=scheduler, progress=progress)
    return PredictResult(
        points=tuple(pts), calibration=cal, seeds=tuple(seed_list),
        audible_threshold_dBA=cfg.predict.audible_threshold_dBA,
    )


def _check_monte_carlo(cfg, models, method, seeds) -> list[int]:
    if not (isinstance(seeds, int) and seeds >= 1):
        raise ParameterError(f"--seeds={seeds!r} must be an integer >= 1")
    if models != ("driveline",) or method != "simulate":
        raise ParameterError(
            f"--seeds={seeds} needs --model driveline: the impact model's driver is the deterministic engine torque"
        )
    if cfg.driveline.excitation != "random":
        raise ParameterError(
            f"--seeds={seeds} needs driveline.excitation = 'random' (it is {cfg.driveline.excitation!r})"
        )
    v = cfg.engine.variation
    if not (v.n_compression_sd > 0 or v.n_expansion_sd > 0 or v.pressure_rise_ratio_sd > 0):
        raise ParameterError(
            f"--seeds={seeds}: engine.variation has no scatter (n_compression_sd, n_expansion_sd, "
            "pressure_rise_ratio_sd all 0): every seed would give the same result"
        )
    return [v.seed + i for i in range(seeds)]


def _predict_seeded(cfg, speed_rpm, model, calibration, method, seed) -> OperatingPoint:
    """One Monte Carlo run: the operating point with ``engine.variation.seed = seed``."""
    import dataclasses

    from . import config

    p = predict_point(config.replace(cfg, "engine.variation.seed", int(seed)), speed_rpm, model, calibration, method)
    return dataclasses.replace(p, seed=int(seed))
