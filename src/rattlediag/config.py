"""Configuration: frozen dataclasses with SI units, loaded from TOML.

The embedded default configuration *is* the set of dataclass defaults below: a
four-cylinder passenger-car diesel at idle with the gearbox in neutral.  A user
TOML file is merged over it: keys it leaves out keep the default, keys the
default does not know are an error (:class:`~rattlediag.errors.ConfigError`
naming the key path and the valid keys).  Every field carries its range in its
metadata and is checked when the dataclass is built, so an invalid value can
never reach the numerics.

Keys that are not in SI base units carry the unit as a suffix
(``speed_rpm``, ``p_max_bar``, ``angle_deg``).

Functions
---------
load(path=None)      -> Config   (None: the embedded default)
loads(text, base_dir=None) -> Config
dumps(cfg)           -> str (TOML with a comment per key)
to_dict(cfg), from_dict(data)
replace(cfg, "engine.speed_rpm", 900.0) -> Config (dotted-path replace, validated)
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ._files import read_text_file
from .errors import ConfigError

__all__ = [
    "Config",
    "EngineConfig",
    "VariationConfig",
    "DrivelineConfig",
    "ClutchConfig",
    "LooseGearConfig",
    "ImpactConfig",
    "ScatterConfig",
    "ModeConfig",
    "TransferPathConfig",
    "RenderConfig",
    "PredictConfig",
    "CalibrationConfig",
    "AnalysisConfig",
    "load",
    "loads",
    "dumps",
    "to_dict",
    "from_dict",
    "replace",
    "override",
    "as_config",
    "default",
]


# --------------------------------------------------------------------------- #
# field helper
# --------------------------------------------------------------------------- #
def param(
    default: Any = dataclasses.MISSING,
    *,
    doc: str,
    gt: float | None = None,
    ge: float | None = None,
    lt: float | None = None,
    le: float | None = None,
    choices: tuple | None = None,
    path: bool = False,
    default_factory: Any = dataclasses.MISSING,
):
    """A dataclass field with a docstring, a range and optional choices.

    ``gt``/``ge``/``lt``/``le`` bound the value (for tuples: every element).
    ``path=True`` marks a file path that is resolved relative to the config file.
    """
    meta = dict(doc=doc, gt=gt, ge=ge, lt=lt, le=le, choices=choices, path=path)
    if default_factory is not dataclasses.MISSING:
        return field(default_factory=default_factory, metadata=meta)
    return field(default=default, metadata=meta)


def _range_text(meta: dict) -> str:
    parts = []
    if meta.get("gt") is not None:
        parts.append(f"> {meta['gt']:g}")
    if meta.get("ge") is not None:
        parts.append(f">= {meta['ge']:g}")
    if meta.get("lt") is not None:
        parts.append(f"< {meta['lt']:g}")
    if meta.get("le") is not None:
        parts.append(f"<= {meta['le']:g}")
    if meta.get("choices"):
        parts.append("one of " + ", ".join(repr(c) for c in meta["choices"]))
    return " and ".join(parts)


def _check_number(keypath: str, value: float, meta: dict) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{keypath}={value} must be finite")
    bad = (
        (meta.get("gt") is not None and not value > meta["gt"])
        or (meta.get("ge") is not None and not value >= meta["ge"])
        or (meta.get("lt") is not None and not value < meta["lt"])
        or (meta.get("le") is not None and not value <= meta["le"])
    )
    if bad:
        raise ConfigError(f"{keypath}={value!r} is out of range: must be {_range_text(meta)}")


def _validate_fields(obj: Any, prefix: str) -> None:
    """Check every field of a config dataclass against its metadata."""
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        keypath = f"{prefix}.{f.name}" if prefix else f.name
        value = getattr(obj, f.name)
        _check_type(keypath, value, hints[f.name])
        meta = f.metadata
        if meta.get("choices") and value not in meta["choices"]:
            raise ConfigError(
                f"{keypath}={value!r} is not allowed: must be {_range_text({'choices': meta['choices']})}"
            )
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            _check_number(keypath, value, meta)
        elif isinstance(value, tuple):
            for i, v in enumerate(value):
                if isinstance(v, (int, float)) and not isinstance(v, bool):
                    _check_number(f"{keypath}[{i}]", v, meta)


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    if origin is tuple:
        (inner, *_rest) = typing.get_args(tp)
        return f"list of {_type_name(inner)}"
    if dataclasses.is_dataclass(tp):
        return "table"
    return {float: "number", int: "integer", bool: "boolean", str: "string"}.get(tp, str(tp))


def _check_type(keypath: str, value: Any, tp: Any) -> None:
    origin = typing.get_origin(tp)
    if origin is tuple:
        if not isinstance(value, tuple):
            raise ConfigError(f"{keypath} must be a {_type_name(tp)}, got {value!r}")
        inner = typing.get_args(tp)[0]
        for i, v in enumerate(value):
            _check_type(f"{keypath}[{i}]", v, inner)
        return
    if dataclasses.is_dataclass(tp):
        if not isinstance(value, tp):
            raise ConfigError(f"{keypath} must be a table")
        return
    ok = {
        float: lambda v: isinstance(v, (int, float)) and not isinstance(v, bool),
        int: lambda v: isinstance(v, int) and not isinstance(v, bool),
        bool: lambda v: isinstance(v, bool),
        str: lambda v: isinstance(v, str),
    }[tp](value)
    if not ok:
        raise ConfigError(f"{keypath} must be a {_type_name(tp)}, got {value!r}")


class _Section:
    """Mixin: validate every field on construction."""

    _prefix: typing.ClassVar[str] = ""

    def __post_init__(self) -> None:
        # numbers given as int where float is expected are stored as float
        hints = typing.get_type_hints(type(self))
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if hints[f.name] is float and isinstance(v, int) and not isinstance(v, bool):
                object.__setattr__(self, f.name, float(v))
            if typing.get_origin(hints[f.name]) is tuple and isinstance(v, list):
                v = tuple(v)
                object.__setattr__(self, f.name, v)
            if typing.get_args(hints[f.name])[:1] == (float,) and isinstance(v, tuple):
                object.__setattr__(
                    self,
                    f.name,
                    tuple(float(x) if isinstance(x, int) and not isinstance(x, bool) else x for x in v),
                )
        _validate_fields(self, self._prefix)
        self._check()

    def _check(self) -> None:
        """Cross-field checks; overridden by sections that need them."""


_dc = dataclass(frozen=True, kw_only=True)


# --------------------------------------------------------------------------- #
# sections
# --------------------------------------------------------------------------- #
@_dc
class VariationConfig(_Section):
    """Cycle-to-cycle and cylinder-to-cylinder scatter (absolute standard deviations)."""

    _prefix: typing.ClassVar[str] = "engine.variation"
    seed: int = param(0, doc="seed of the random generator (identical seeds give identical results)", ge=0)
    cycles: int = param(20, doc="engine cycles generated", ge=1, le=1_000_000)
    n_compression_sd: float = param(0.0, doc="standard deviation of the compression exponent n1", ge=0, le=0.2)
    n_expansion_sd: float = param(0.0, doc="standard deviation of the expansion exponent n2", ge=0, le=0.2)
    pressure_rise_ratio_sd: float = param(
        0.0, doc="standard deviation of the pressure-rise ratio lambda_p", ge=0, le=1.0
    )
    exponent_min: float = param(
        1.05, doc="lower truncation limit of the random exponents n1, n2 (truncated normal)", gt=1.0, le=1.67
    )
    exponent_max: float = param(
        1.67, doc="upper truncation limit of the random exponents n1, n2", gt=1.0, le=2.0
    )
    pressure_rise_ratio_max: float = param(
        5.0, doc="upper truncation limit of the random lambda_p (lower limit 1)", ge=1.0, le=10.0
    )

    def _check(self) -> None:
        if self.exponent_max <= self.exponent_min:
            raise ConfigError(
                f"engine.variation.exponent_max={self.exponent_max} must exceed "
                f"engine.variation.exponent_min={self.exponent_min}"
            )


@_dc
class EngineConfig(_Section):
    """Diesel engine: geometry, elementary cycle (docs/physics.md#engine), speed."""

    _prefix: typing.ClassVar[str] = "engine"
    cylinders: int = param(4, doc="number of cylinders", ge=1, le=8)
    strokes: int = param(4, doc="4-stroke or 2-stroke", choices=(4, 2))
    firing_order: tuple[int, ...] = param((1, 3, 4, 2), doc="firing order: cylinder index of each firing, a permutation of 1..cylinders")
    bore_m: float = param(0.092, doc="cylinder bore [m]", gt=0.01, le=1.0)
    stroke_m: float = param(0.094, doc="piston stroke [m]", gt=0.01, le=2.0)
    rod_ratio: float = param(0.3, doc="crank radius / connecting-rod length lambda", gt=0, lt=1)
    compression_ratio: float = param(17.0, doc="compression ratio epsilon_c", gt=1, le=40)
    speed_rpm: float = param(800.0, doc="engine speed [rpm]", gt=0, le=10000)
    intake_pressure_bar: float = param(0.98, doc="intake pressure p_a [bar]", gt=0, le=10)
    exhaust_pressure_bar: float = param(1.05, doc="exhaust pressure p_r [bar]", gt=0, le=10)
    # idle in neutral: lambda_p small, rho solved so that the indicated work balances the
    # Chen-Flynn friction + accessories at 800 rpm (rattlediag.engine.friction.idle_operating_point:
    # 22.35 N m mean indicated torque, IMEP 1.12 bar, p_max 48.5 bar)
    pressure_rise_ratio: float = param(
        1.05, doc="lambda_p = p4/p3, constant-volume part of combustion", ge=1, le=5
    )
    pre_expansion_ratio: float = param(1.0218, doc="rho, constant-pressure part of combustion", ge=1, le=5)
    n_compression: float = param(1.36, doc="polytropic exponent of compression n1", gt=1, le=1.67)
    n_expansion: float = param(1.25, doc="polytropic exponent of expansion n2", gt=1, le=1.67)
    crankcase_pressure_bar: float = param(1.0, doc="crankcase pressure p_cc [bar]", ge=0, le=10)
    reciprocating_mass_kg: float = param(1.2, doc="reciprocating mass per cylinder [kg]", ge=0, le=100)
    include_inertia: bool = param(True, doc="add the reciprocating-inertia torque")
    fourier_terms: int = param(16, doc="terms of the Fourier series of the total torque", ge=1, le=200)
    pressure_trace_csv: str = param(
        "",
        doc="measured cylinder pressure (crank_angle_deg,pressure_bar over 0..720) replacing the model; '' = none",
        path=True,
    )
    firing_intervals_deg: tuple[float, ...] = param(
        (),
        doc="crank angle from each firing to the next, in firing order [deg]; one per cylinder, "
        "summing to 720 (4-stroke) or 360 (2-stroke); [] = even firing",
        gt=0,
    )
    resolution_deg: float = param(
        0.25, doc="crank-angle step of the torque grid [deg]; must divide the cycle", gt=0, le=5
    )
    harmonics_max_order: float = param(
        64.0, doc="highest engine order listed in the harmonics [order] (at least the last Fourier term)", gt=0, le=1000
    )
    variation: VariationConfig = param(default_factory=VariationConfig, doc="scatter")

    def _check(self) -> None:
        if sorted(self.firing_order) != list(range(1, self.cylinders + 1)):
            raise ConfigError(
                f"engine.firing_order={list(self.firing_order)} must be a permutation of 1..{self.cylinders}"
            )
        cycle_deg = 360.0 * self.strokes / 2.0
        if self.firing_intervals_deg:
            if len(self.firing_intervals_deg) != self.cylinders:
                raise ConfigError(
                    f"engine.firing_intervals_deg has {len(self.firing_intervals_deg)} values, "
                    f"expected one per cylinder ({self.cylinders}) or none"
                )
            total = sum(self.firing_intervals_deg)
            if abs(total - cycle_deg) > 1e-6:
                raise ConfigError(
                    f"engine.firing_intervals_deg sum to {total:g} deg, must sum to {cycle_deg:g} "
                    f"(one {self.strokes}-stroke cycle)"
                )
        steps = cycle_deg / self.resolution_deg
        if abs(steps - round(steps)) > 1e-6 or round(steps) < 72:
            raise ConfigError(
                f"engine.resolution_deg={self.resolution_deg:g} must divide the {cycle_deg:g} deg cycle "
                "into a whole number (>= 72) of steps"
            )
        if self.pre_expansion_ratio >= self.compression_ratio:
            raise ConfigError(
                f"engine.pre_expansion_ratio={self.pre_expansion_ratio:g} must be less than "
                f"engine.compression_ratio={self.compression_ratio:g}"
            )


@_dc
class ClutchConfig(_Section):
    """Dual-stage dry clutch damper (docs/physics.md#clutch)."""

    _prefix: typing.ClassVar[str] = "clutch"
    stage1_stiffness_Nm_per_rad: float = param(10.0, doc="pre-damper stiffness k_c1 [N m/rad]", gt=0)
    stage2_stiffness_Nm_per_rad: float = param(1000.0, doc="main-stage stiffness k_c2 [N m/rad]", gt=0)
    transition_angle_deg: float = param(5.0, doc="stage-1 (pre-damper) travel phi_1 [deg]", gt=0, le=45)
    stage1_hysteresis_Nm: float = param(0.3, doc="stage-1 dry-friction hysteresis H_c1 [N m]", ge=0)
    stage2_hysteresis_Nm: float = param(8.0, doc="stage-2 dry-friction hysteresis H_c2 [N m]", ge=0)
    stage1_damping_Nm_s_per_rad: float = param(0.02, doc="stage-1 viscous damping c_c1 [N m s/rad]", ge=0)
    stage2_damping_Nm_s_per_rad: float = param(0.5, doc="stage-2 viscous damping c_c2 [N m s/rad]", ge=0)
    second_stage_hysteresis: bool = param(True, doc="apply H_c2 in stage 2 (else H_c1 throughout)")
    smoothing_velocity_rad_per_s: float = param(
        0.01, doc="v0 of the friction regularisation tanh(v/v0) [rad/s]", gt=0
    )


@_dc
class LooseGearConfig(_Section):
    """One loose gear pair on the input shaft: driver gear (lumped in I3) and loose gear."""

    _prefix: typing.ClassVar[str] = "loose_gears[]"
    name: str = param("gear", doc="label")
    module_mm: float = param(2.0, doc="normal module [mm]", gt=0, le=50)
    teeth_driver: int = param(20, doc="teeth of the gear on the input shaft", ge=6, le=400)
    teeth_loose: int = param(40, doc="teeth of the loose gear", ge=6, le=400)
    pressure_angle_deg: float = param(20.0, doc="pressure angle [deg]", gt=5, lt=45)
    addendum_coefficient: float = param(1.0, doc="addendum / module", gt=0, le=2)
    face_width_m: float = param(0.015, doc="face width [m]", gt=0, le=1)
    inertia_kg_m2: float = param(1.0e-3, doc="loose-gear inertia I4 [kg m^2]", gt=0)
    backlash_m: float = param(1.0e-4, doc="circumferential backlash on the line of action [m]", gt=0, le=0.01)
    drag_torque_Nm: float = param(0.02, doc="constant drag torque T_d0 on the loose gear [N m]", ge=0)
    drag_coefficient_Nm_s_per_rad: float = param(
        1.0e-5, doc="speed-proportional drag c_h (on the vibration velocity) [N m s/rad]", ge=0
    )
    drag_quadratic_Nm_s2_per_rad2: float = param(
        0.0, doc="quadratic drag c_h2 (oil churning), T_d = T_d0 + c_h w + c_h2 w^2 [N m s^2/rad^2]", ge=0
    )
    restitution: float = param(0.5, doc="coefficient of restitution of the tooth impacts", ge=0, le=1)
    mesh_stiffness_N_per_m: float = param(3.0e8, doc="mean mesh stiffness k_g [N/m]", gt=0)
    mesh_stiffness_ratio: float = param(
        1.5, doc="mesh stiffness with n+1 tooth pairs over that with n pairs (1 = constant mesh)", ge=1, le=4
    )
    pitch_deviation_m: tuple[float, ...] = param(
        (), doc="single-pitch deviation per loose-gear tooth [m], repeating each revolution; [] = none"
    )

    def _check(self) -> None:
        if self.pitch_deviation_m and len(self.pitch_deviation_m) != self.teeth_loose:
            raise ConfigError(
                f"loose_gears[].pitch_deviation_m has {len(self.pitch_deviation_m)} values, "
                f"expected one per tooth ({self.teeth_loose}) or none"
            )


@_dc
class DrivelineConfig(_Section):
    """4-DOF driveline: flywheel, clutch hub, input shaft, input gear (docs/physics.md#driveline)."""

    _prefix: typing.ClassVar[str] = "driveline"
    flywheel_inertia_kg_m2: float = param(0.25, doc="flywheel + engine inertia I1 [kg m^2]", gt=0)
    hub_inertia_kg_m2: float = param(0.004, doc="clutch hub / input shaft inertia I2 [kg m^2]", gt=0)
    shaft_stiffness_Nm_per_rad: float = param(5000.0, doc="input shaft stiffness k_s [N m/rad]", gt=0)
    shaft_damping_Nm_s_per_rad: float = param(0.2, doc="input shaft damping c_s [N m s/rad]", ge=0)
    input_gear_inertia_kg_m2: float = param(
        0.004, doc="input gear I3, equivalent of all gears behind it [kg m^2]", gt=0
    )
    input_drag_torque_Nm: float = param(0.2, doc="constant drag torque on the input gear T_d3 [N m]", ge=0)
    input_drag_coefficient_Nm_s_per_rad: float = param(
        1.0e-4, doc="speed-proportional drag on the input gear [N m s/rad]", ge=0
    )
    excitation: str = param(
        "direct", doc="engine torque used: the model's direct torque, its Fourier form, or random cycles",
        choices=("direct", "fourier", "random"),
    )
    duration_s: float = param(2.0, doc="simulated time after the transient [s]", gt=0, le=3600)
    transient_s: float = param(1.0, doc="simulated and discarded before results [s]", ge=0, le=3600)
    sample_rate_Hz: float = param(20000.0, doc="rate of the returned histories [Hz]", gt=0, le=1e6)
    rtol: float = param(1e-7, doc="relative tolerance of the integrator", gt=0, lt=1)
    governor_bandwidth_Hz: float = param(
        1.0, doc="bandwidth of the idle-speed governor holding the mean engine speed (0 = off) [Hz]", ge=0, le=5
    )
    impact_speed_min_m_s: float = param(
        1.0e-4, doc="contacts entered slower than this are not counted as impacts [m/s]", ge=0
    )


@_dc
class ScatterConfig(_Section):
    """Per-firing-period scatter of the impact model's driver (docs/physics.md#driver-scatter).

    In firing period ``k`` the driver acceleration is ``g_k s''(tau - d_k)`` with
    ``g_k = 1 + a_k + c_(k mod cylinders)``.  It applies where the impact model makes sound
    (``render``, ``render --onto`` and the training cases made with them), drawn from the
    render's seed; ``simulate --model impact`` and ``predict`` keep the periodic steady state on
    which the regime labels, ``period_cycles`` and C_M/C_s are defined.  All three at 0: no scatter
    (the periodic driver, identical results).

    Defaults [estimate]: a diesel's cycle-to-cycle scatter of peak pressure / IMEP at idle is a
    few per cent and its combustion timing scatters with a standard deviation of the order of
    0.5-1 deg crank angle; cylinder-to-cylinder imbalance of injected quantity is a few per cent
    (idle balance control reduces it).  The driver is the chain's mass-controlled response
    (firing frequency far above the clutch pre-damper mode), so its acceleration follows the
    torque within the period.  The amplitude sd 0.02 is applied to the whole driver, of which
    the compression part does not scatter, and the timing shift moves the whole driver, though
    only the combustion part moves: both are upper-end readings of the combustion scatter, so the
    lower ends of the ranges were taken (0.02, 0.5 deg).  Not fitted to any measurement nor to
    any classifier score.
    """

    _prefix: typing.ClassVar[str] = "impact.scatter"
    amplitude_sd: float = param(
        0.02, doc="cycle-to-cycle standard deviation of the driver amplitude factor g_k (dimensionless) [estimate]",
        ge=0, le=0.1,
    )
    cylinder_sd: float = param(
        0.02, doc="standard deviation of the fixed per-cylinder amplitude pattern, repeating every `cylinders` "
        "firing periods, zero mean (dimensionless) [estimate]", ge=0, le=0.1,
    )
    timing_sd_deg: float = param(
        0.5, doc="standard deviation of the combustion timing shift d_k of each firing period [deg crank angle] "
        "[estimate]", ge=0, le=5,
    )


@_dc
class ImpactConfig(_Section):
    """Impact model (free gear in its backlash) driven from the configuration."""

    _prefix: typing.ClassVar[str] = "impact"
    gear: int = param(0, doc="index into loose_gears of the gear modelled", ge=0)
    driver: str = param(
        "engine",
        doc="driver motion: 'engine' (equivalent system driven by the engine torque) or 'harmonic'",
        choices=("engine", "harmonic"),
    )
    amplitude_m: float = param(4.0e-5, doc="harmonic driver amplitude X1 on the line of action [m]", gt=0)
    frequency_Hz: float = param(26.6667, doc="harmonic driver frequency [Hz]", gt=0)
    cycles: int = param(400, doc="forcing cycles simulated", ge=1)
    transient_cycles: int = param(100, doc="forcing cycles discarded before events are reported", ge=0)
    equivalent_system: str = param(
        "driveline",
        doc="engine driver: 'driveline' (linearised flywheel-clutch stage 1-hub-shaft-input gear chain) "
        "or 'given' (m x'' + c x' + k x = T_e/r_b1 with the equivalent_* keys)",
        choices=("driveline", "given"),
    )
    equivalent_mass_kg: float = param(
        600.0, doc="equivalent mass m_eq on the input gear's line of action (equivalent_system='given') [kg]", gt=0
    )
    equivalent_damping_N_s_per_m: float = param(
        0.0, doc="equivalent damping c_eq (equivalent_system='given') [N s/m]", ge=0
    )
    equivalent_stiffness_N_per_m: float = param(
        0.0, doc="equivalent stiffness k_eq (equivalent_system='given') [N/m]", ge=0
    )
    chatter_speed_tol: float = param(
        1.0e-7, doc="chatter cut-off: post-impact relative speed [X1 omega] below which the gear sticks",
        gt=0, le=1e-4,
    )
    scatter: ScatterConfig = param(
        default_factory=ScatterConfig, doc="per-firing-period scatter of the driver (render and render --onto)"
    )

    def _check(self) -> None:
        if self.transient_cycles >= self.cycles:
            raise ConfigError(
                f"impact.transient_cycles={self.transient_cycles} must be less than impact.cycles={self.cycles}"
            )


@_dc
class ModeConfig(_Section):
    """One housing mode of the transfer path, as seen from the bearing where the force enters."""

    _prefix: typing.ClassVar[str] = "transfer_path.modes[]"
    _removed_keys: typing.ClassVar[dict] = {
        "participation": "a mode's relative participation weight no longer exists: give its modal_mass_kg "
                         "(modal mass seen from the bearing [kg]; a larger modal mass means a weaker mode)",
    }
    frequency_Hz: float = param(1000.0, doc="natural frequency [Hz]", gt=0, le=40000)
    damping_ratio: float = param(0.02, doc="modal damping ratio", gt=0, lt=1)
    modal_mass_kg: float = param(
        3.0, doc="modal mass seen from the bearing (mode shape 1 there) [kg]", gt=0, le=1e4
    )


# Estimates for a die-cast aluminium passenger-car gearbox housing (docs/physics.md#housing,
# #transmission-stage): modes between 1 and 6 kHz, damping ratios 1.2-3 % (bolted cast aluminium) [estimate].
# Modal masses are the apparent masses at the bearing boss where the force enters (mode shape 1 there),
# derived from the boss's point mobility by the mean-value argument (the frequency average of a finite
# structure's Re Y is the mobility of the corresponding infinite structure; Skudrzyk 1980, Cremer & Heckl
# [literature]): the boss, 17.5 mm of die-cast aluminium (15-20 mm [estimate]), has the infinite-plate
# mobility Y_b = 1/(8 sqrt(B m'')) = sqrt(3)/(4 rho c_L h^2) = 1.0e-4 m/(s N) (rho 2700 kg/m^3, c_L 5200
# m/s, the wall's material below), and a mode standing for the band Delta f_k between the geometric means
# of its neighbours (outer bands mirrored) has M_k = 1/(4 Y_b Delta f_k), so that the modes' integral
# of Re Y, sum pi/(2 M_k), equals Y_b times the band 946-6179 Hz. Peak point mobility 1/(2 zeta omega M)
# 4-5e-4 m/(s N). Not taken from a measured housing.
_DEFAULT_MODES = (
    ModeConfig(frequency_Hz=1150.0, damping_ratio=0.03, modal_mass_kg=5.5),
    ModeConfig(frequency_Hz=1700.0, damping_ratio=0.025, modal_mass_kg=4.3),
    ModeConfig(frequency_Hz=2300.0, damping_ratio=0.02, modal_mass_kg=4.1),
    ModeConfig(frequency_Hz=2900.0, damping_ratio=0.02, modal_mass_kg=3.6),
    ModeConfig(frequency_Hz=3700.0, damping_ratio=0.018, modal_mass_kg=2.9),
    ModeConfig(frequency_Hz=4600.0, damping_ratio=0.015, modal_mass_kg=2.6),
    ModeConfig(frequency_Hz=5600.0, damping_ratio=0.012, modal_mass_kg=2.25),
)


@_dc
class TransferPathConfig(_Section):
    """From impact forces at the bearing to sound pressure at the listener (docs/physics.md#sound)."""

    _prefix: typing.ClassVar[str] = "transfer_path"
    distance_m: float = param(
        1.0, doc="listener distance from the housing's acoustic centre, far field over a reflecting floor [m]",
        gt=0, le=100,
    )
    radiating_area_m2: float = param(0.4, doc="radiating housing wall area S [m^2] (estimate for a car gearbox)",
                                     gt=0, le=100)
    wall_thickness_m: float = param(0.0055, doc="housing wall thickness h [m] (estimate: die-cast aluminium)",
                                    gt=0, le=0.1)
    wall_density_kg_m3: float = param(2700.0, doc="housing wall density [kg/m^3] (aluminium)", gt=0, le=20000)
    wall_longitudinal_speed_m_s: float = param(
        5200.0, doc="quasi-longitudinal wave speed c_L of the wall material [m/s] (aluminium, steel: 5100-5400)",
        gt=0, le=20000,
    )
    panel_edge_m: float = param(
        0.2, doc="edge length of the wall panels between ribs, for the radiation efficiency below f_c [m] (estimate)",
        gt=0, le=10,
    )
    radiation_efficiency: float = param(
        0.0, doc="constant radiation efficiency sigma = W / (rho c S <v^2>) replacing the panel formula; "
        "0 = panel formula (1 above f_c = c^2/(1.8 c_L h), Maidanik/Leppington below)", ge=0, le=1,
    )
    modes: tuple[ModeConfig, ...] = param(_DEFAULT_MODES, doc="housing modes")
    bearing_frequency_Hz: float = param(
        450.0, doc="resonance f_b of the gear-shaft-bearing stage carrying the contact force to the housing "
        "[Hz]; bearing force = T(f) x contact force, T = 1/(1 - (f/f_b)^2 + 2i zeta_b f/f_b), falling as "
        "(f_b/f)^2 above f_b; 0 = no stage (the impulse acts directly at the bearing). Default [estimate] "
        "(docs/physics.md#transmission-stage): a 28 mm steel shaft on a 250 mm span, its bending compliance "
        "averaged over the gear's position (k = 90 EI/L^3 = 3.6e7 N/m), in series with two ball bearings "
        "(2e8 N/m each) and the housing's own static compliance at the boss (1.15e8 N/m), k_b = 2.7e7 N/m, "
        "carrying ~3.5 kg (gear 1.1, half the shaft 0.6, neighbouring gears and synchroniser ~1.8): 445 Hz; "
        "the estimates span ~310-580 Hz, a gear next to a bearing ~730 Hz", ge=0, le=40000,
    )
    bearing_damping_ratio: float = param(
        0.1, doc="damping ratio zeta_b of the gear-shaft-bearing stage [-] (default [estimate]: oil-film "
        "and joint damping of shaft and bearings)", gt=0, lt=1,
    )
    bearing_transmission_floor: float = param(
        0.0, doc="high-frequency floor T_inf of the stage's transmissibility [-]: T = -T_inf + (1 + T_inf)/(1 - "
        "(f/f_b)^2 + 2i zeta_b f/f_b), |T| -> T_inf above f_b; 0 = the plain single-DOF stage (docs/physics.md#stage-floor-and-rolloff)", ge=0, le=1,
    )
    modal_radiation_rolloff: bool = param(
        False, doc="radiate each mode's off-resonant response with the mode's own low-frequency efficiency: "
        "pressure x R_k = sqrt(2) s/(s + omega_k), |R_k|^2 = 2 (f/f_k)^2 well below f_k (a volume-displacing "
        "mode shape, Wallace 1972), 1 at f_k; false = sigma(f_k) at every frequency of mode k (docs/physics.md#stage-floor-and-rolloff)",
    )
    impulse_response_wav: str = param("", doc="measured impulse response [Pa/N/s] replacing the modes; ''", path=True)
    frf_csv: str = param("", doc="measured FRF (f_Hz,re,im) [Pa/N] replacing the modes; ''", path=True)


@_dc
class RenderConfig(_Section):
    """Audio rendering."""

    _prefix: typing.ClassVar[str] = "render"
    sample_rate_Hz: float = param(48000.0, doc="audio sample rate [Hz]", ge=16000, le=384000)
    duration_s: float = param(5.0, doc="rendered duration [s]", gt=0, le=3600)
    model: str = param("impact", doc="model that drives the rendering", choices=("impact", "driveline"))
    engine_noise: bool = param(True, doc="mix in engine noise (combustion and mechanical noise of the engine model)")
    engine_noise_level_dBA: float = param(
        0.0, doc="engine noise at the listener [dB(A)]: 0 = the engine-noise model at the operating point "
        "(combustion + mechanical, rattlediag.synthesis.engine_noise); > 0 scales the model's spectrum to it",
        ge=0, le=140,
    )
    seed: int = param(0, doc="seed for the engine-noise generator", ge=0)
    engine_amplitude_sd: float = param(
        0.03, doc="cycle-to-cycle standard deviation of each firing's engine-noise amplitude, relative [-] "
        "[estimate: idle IMEP scatter of a few %] (docs/physics.md#engine-noise-scatter)", ge=0, le=0.5,
    )
    engine_imbalance_sd: float = param(
        0.05, doc="standard deviation of the fixed cylinder-to-cylinder amplitude difference of the engine "
        "noise, relative [-] [estimate]; puts lines at order 1 and the half orders", ge=0, le=0.5,
    )
    engine_timing_sd_deg: float = param(
        0.7, doc="cycle-to-cycle standard deviation of each firing's combustion timing [deg CA] [estimate: "
        "0.5-1 at idle]", ge=0, le=10,
    )
    speed_wander_sd: float = param(
        1.0e-3, doc="standard deviation of the idle governor's relative speed wander [-] (measured on real "
        "idle recordings: 8e-4..1.1e-3); the engine noise and the rattle's impacts follow the same crank", ge=0,
        le=0.05,
    )
    speed_wander_band_Hz: tuple[float, ...] = param(
        (0.1, 1.0), doc="band of the speed wander [Hz]: low, high [estimate]", gt=0, le=50,
    )
    wav_format: str = param(
        "float", doc="WAV samples: 'float' (32-bit, 1.0 = 1 Pa) or 'pcm24' (24-bit, pa_per_unit in the sidecar)",
        choices=("float", "pcm24"),
    )
    shared_combustion: bool = param(
        True, doc="one combustion per firing drives both the impact model's driver scatter ([impact.scatter]) and "
        "the engine noise's per-firing scatter: the same timing draw shifts the torque pulse and the noise burst, "
        "the strength draws are correlated (combustion_strength_correlation); false: independent draws "
        "(docs/physics.md#shared-combustion)",
    )
    combustion_strength_correlation: float = param(
        0.7, doc="correlation, firing by firing and cylinder by cylinder, of the combustion's strength in the "
        "driver torque (IMEP) and in the engine noise (pressure-rise rate) when shared_combustion is on [-] "
        "[estimate]", ge=-1, le=1,
    )

    def _check(self) -> None:
        if abs(self.sample_rate_Hz - round(self.sample_rate_Hz)) > 1e-9:
            raise ConfigError(f"render.sample_rate_Hz={self.sample_rate_Hz:g} must be a whole number of Hz for WAV")
        b = self.speed_wander_band_Hz
        if len(b) != 2 or not b[0] < b[1]:
            raise ConfigError(f"render.speed_wander_band_Hz={list(b)} must be two frequencies, low < high [Hz]")


@_dc
class PredictConfig(_Section):
    """Operating points of `rattlediag predict`."""

    _prefix: typing.ClassVar[str] = "predict"
    speeds_rpm: tuple[float, ...] = param(
        (700.0, 750.0, 800.0, 850.0, 900.0), doc="engine speeds of the operating points [rpm]", gt=0, le=10000
    )
    model: str = param("impact", doc="model used", choices=("impact", "driveline", "both"))
    audible_threshold_dBA: float = param(
        30.0,
        doc="impacts whose predicted level stays below this [dB(A)] are reported but not called rattle",
        ge=-50, le=140,
    )


@_dc
class CalibrationConfig(_Section):
    """Noise-level mapping L = k log10(P_R/P0) + K (docs/physics.md#calibration)."""

    _prefix: typing.ClassVar[str] = "calibration"
    slope_dB_per_decade: float = param(10.0, doc="k", gt=0, le=100)
    offset_dB: float = param(0.0, doc="K [dB]; with source='physical' it is computed", ge=-200, le=300)
    reference_power_W: float = param(1.0e-12, doc="P0 [W]", gt=0)
    source: str = param(
        "physical", doc="'physical' (radiation model) or 'fitted' (from rattlediag calibrate)",
        choices=("physical", "fitted"),
    )
    fitted_from: str = param("", doc="stand data the fitted constants came from (information only)")
    fit_points: int = param(0, doc="operating points used by the fit (information only)", ge=0)
    fit_rms_residual_dB: float = param(0.0, doc="RMS residual of the fit [dB] (information only)", ge=0)


@_dc
class AnalysisConfig(_Section):
    """Diagnostics of recorded and synthesised signals."""

    _prefix: typing.ClassVar[str] = "analysis"
    n_fft: int = param(8192, doc="FFT length of spectrograms", ge=64, le=1 << 20)
    hop: int = param(2048, doc="hop between frames [samples]", ge=1)
    band_low_Hz: float = param(1000.0, doc="lower edge of the impact (housing-resonance) band [Hz]", gt=0)
    band_high_Hz: float = param(8000.0, doc="upper edge of the impact band [Hz]", gt=0)
    min_rpm: float = param(400.0, doc="lowest engine speed searched by the rpm estimator [rpm]", gt=0)
    max_rpm: float = param(6000.0, doc="highest engine speed searched [rpm]", gt=0)
    prewhiten_ms: float = param(
        4.0, doc="length of the linear-prediction filter that whitens the signal before the impact-band envelope "
        "(the impact detector's input) [ms]; 0: none", ge=0, le=20
    )
    vk_bandwidth_orders: float = param(
        0.25, doc="Vold-Kalman bandwidth of the order-level tracks [orders]", gt=0, le=10
    )
    loudness_span_s: float = param(
        10.0, doc="seconds from the start used for the ISO 532-1 loudness (analyze --loudness) [s]", gt=0, le=600
    )

    def _check(self) -> None:
        if self.band_high_Hz <= self.band_low_Hz:
            raise ConfigError(
                f"analysis.band_high_Hz={self.band_high_Hz} must exceed analysis.band_low_Hz={self.band_low_Hz}"
            )
        if self.max_rpm <= self.min_rpm:
            raise ConfigError(f"analysis.max_rpm={self.max_rpm} must exceed analysis.min_rpm={self.min_rpm}")


@_dc
class Config(_Section):
    """The whole configuration."""

    engine: EngineConfig = param(default_factory=EngineConfig, doc="engine")
    driveline: DrivelineConfig = param(default_factory=DrivelineConfig, doc="driveline")
    clutch: ClutchConfig = param(default_factory=ClutchConfig, doc="clutch")
    loose_gears: tuple[LooseGearConfig, ...] = param(
        (LooseGearConfig(name="3rd"),), doc="loose gear pairs on the driven shaft"
    )
    impact: ImpactConfig = param(default_factory=ImpactConfig, doc="impact model")
    transfer_path: TransferPathConfig = param(default_factory=TransferPathConfig, doc="transfer path")
    render: RenderConfig = param(default_factory=RenderConfig, doc="rendering")
    predict: PredictConfig = param(default_factory=PredictConfig, doc="prediction")
    calibration: CalibrationConfig = param(default_factory=CalibrationConfig, doc="calibration")
    analysis: AnalysisConfig = param(default_factory=AnalysisConfig, doc="analysis")

    def _check(self) -> None:
        if not self.loose_gears:
            raise ConfigError("loose_gears must list at least one gear pair")
        if self.impact.gear >= len(self.loose_gears):
            raise ConfigError(
                f"impact.gear={self.impact.gear} is out of range: there are {len(self.loose_gears)} loose gears"
            )

    @property
    def gear(self) -> LooseGearConfig:
        """The loose gear selected by ``impact.gear``."""
        return self.loose_gears[self.impact.gear]


# --------------------------------------------------------------------------- #
# building from dicts (merge over defaults)
# --------------------------------------------------------------------------- #
def _section_type(tp: Any) -> Any | None:
    """The dataclass type of a table or array-of-tables field, else None."""
    if dataclasses.is_dataclass(tp):
        return tp
    if typing.get_origin(tp) is tuple:
        inner = typing.get_args(tp)[0]
        if dataclasses.is_dataclass(inner):
            return inner
    return None


def _build(cls: type, data: dict, base: Any, keypath: str, base_dir: Path | None) -> Any:
    """Build ``cls`` from ``data`` merged over the instance ``base``."""
    if not isinstance(data, dict):
        raise ConfigError(f"[{keypath or 'top level'}] must be a table, got {data!r}")
    hints = typing.get_type_hints(cls)
    names = {f.name: f for f in dataclasses.fields(cls)}
    unknown = [k for k in data if k not in names]
    removed = getattr(cls, "_removed_keys", {})
    for k in unknown:
        if k in removed:
            raise ConfigError(f"'{_join(keypath, k)}' was removed: {removed[k]}")
    if unknown:
        where = f"[{keypath}]" if keypath else "the top level"
        raise ConfigError(
            f"unknown key '{_join(keypath, unknown[0])}'; valid keys in {where}: {', '.join(names)}"
        )
    kwargs = {}
    for name, f in names.items():
        kp = _join(keypath, name)
        tp = hints[name]
        current = getattr(base, name)
        if name not in data:
            kwargs[name] = current
            continue
        value = data[name]
        sub = _section_type(tp)
        if sub is not None and dataclasses.is_dataclass(tp):
            kwargs[name] = _build(sub, value, current, kp, base_dir)
        elif sub is not None:  # array of tables: replaces the default list; items from item defaults
            if not isinstance(value, list):
                raise ConfigError(f"{kp} must be an array of tables ([[{kp}]])")
            kwargs[name] = tuple(
                _build(sub, item, sub(), f"{kp}[{i}]", base_dir) for i, item in enumerate(value)
            )
        else:
            if isinstance(value, list):
                value = tuple(value)
            if f.metadata.get("path") and isinstance(value, str) and value and base_dir is not None:
                p = Path(value)
                if not p.is_absolute():
                    value = str((base_dir / p).resolve())
            kwargs[name] = value
    try:
        return _with_prefix(cls, keypath, kwargs)
    except ConfigError:
        raise
    except TypeError as exc:  # pragma: no cover - defensive
        raise ConfigError(f"[{keypath}]: {exc}") from None


def _with_prefix(cls: type, keypath: str, kwargs: dict) -> Any:
    """Construct while error messages carry the actual key path (e.g. loose_gears[1])."""
    try:
        return cls(**kwargs)
    except ConfigError as exc:
        msg = str(exc)
        generic = getattr(cls, "_prefix", "")
        if generic and keypath and generic != keypath:
            msg = msg.replace(generic + ".", keypath + ".")
        raise ConfigError(msg) from None


def _join(prefix: str, name: str) -> str:
    return f"{prefix}.{name}" if prefix else name


def default() -> Config:
    """The embedded default configuration."""
    return Config()


def from_dict(data: dict, *, base: Config | None = None, base_dir: Path | None = None) -> Config:
    """Build a :class:`Config` from a nested dict merged over ``base`` (default: the embedded one).

    Parameters
    ----------
    data : dict
        Nested tables and keys as in the TOML file (e.g. :func:`to_dict` output).
    base : Config, optional
        Configuration the keys of ``data`` are merged over; default the embedded one.
    base_dir : Path, optional
        Folder that relative file paths in ``data`` are resolved against.

    Returns
    -------
    Config
    """
    return _build(Config, data, base if base is not None else Config(), "", base_dir)


def loads(text: str, *, base_dir: Path | None = None, source: str = "<string>") -> Config:
    """Parse TOML text merged over the embedded default.

    Parameters
    ----------
    text : str
        TOML document.
    base_dir : Path, optional
        Folder that relative file paths in ``text`` are resolved against.
    source : str
        Name of the text in error messages (e.g. the file path).

    Returns
    -------
    Config
    """
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: invalid TOML: {exc}") from None
    return from_dict(data, base_dir=base_dir)


def load(path: str | Path | None = None) -> Config:
    """Load a TOML config file merged over the embedded default; ``None`` gives the default.

    Parameters
    ----------
    path : str or Path, optional
        TOML file; relative file paths inside it (pressure trace, impulse response, FRF)
        are resolved against its folder.  None: the embedded default configuration.

    Returns
    -------
    Config

    Raises
    ------
    ConfigError
        Invalid TOML, an unknown key (named with its table and the valid keys) or a value
        out of its range.
    """
    if path is None:
        return Config()
    p = Path(path)
    text = read_text_file(p, "config file")
    return loads(text, base_dir=p.resolve().parent, source=str(p))


def to_dict(cfg: Any) -> dict:
    """Nested dict of plain TOML/JSON types (tuples become lists).

    Parameters
    ----------
    cfg : Config or any configuration dataclass
        Configuration (or one of its tables).

    Returns
    -------
    dict
    """
    out = {}
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if dataclasses.is_dataclass(v):
            out[f.name] = to_dict(v)
        elif isinstance(v, tuple):
            out[f.name] = [to_dict(x) if dataclasses.is_dataclass(x) else x for x in v]
        else:
            out[f.name] = v
    return out


def replace(cfg: Config, keypath: str, value: Any) -> Config:
    """Return a copy of ``cfg`` with the dotted ``keypath`` set to ``value`` (validated).

    ``replace(cfg, "engine.speed_rpm", 900.0)``; array items as ``"loose_gears.0.backlash_m"``.

    Parameters
    ----------
    cfg : Config
        Configuration to copy.
    keypath : str
        Dotted key path (table names, array indices, key), e.g. ``"engine.speed_rpm"``.
    value : any
        New value, in the unit the key's suffix names (checked against the key's range).

    Returns
    -------
    Config
    """
    parts = keypath.split(".")

    def rec(obj: Any, parts: list[str]) -> Any:
        head, rest = parts[0], parts[1:]
        if isinstance(obj, tuple):
            idx = int(head)
            items = list(obj)
            items[idx] = rec(items[idx], rest) if rest else value
            return tuple(items)
        if not hasattr(obj, head):
            raise ConfigError(f"unknown key '{keypath}'")
        new = rec(getattr(obj, head), rest) if rest else value
        return _with_prefix(type(obj), "", {**{f.name: getattr(obj, f.name) for f in dataclasses.fields(obj)}, head: new})

    return rec(cfg, parts)


def as_config(cfg: Config | str | Path | None = None) -> Config:
    """The configuration a job was given: a :class:`Config`, a TOML file, or None for the default.

    Parameters
    ----------
    cfg : Config, str, Path or None
        A configuration, the path of a TOML file merged over the default (:func:`load`), or None
        for the embedded default.

    Returns
    -------
    Config
    """
    if cfg is None:
        return default()
    if isinstance(cfg, Config):
        return cfg
    if isinstance(cfg, str | Path):
        return load(cfg)
    raise ConfigError(f"cfg={cfg!r} must be a Config, the path of a TOML file or None", param="cfg")


def override(cfg: Config, keypath: str, value: Any, *, param: str) -> Config:
    """:func:`replace` for a value given as a function parameter: errors name the parameter.

    Jobs take options that override configuration keys (``speed_rpm`` -> ``engine.speed_rpm``);
    the key's range and type checks are the only validation, and a violation reads
    ``speed_rpm=-5 is out of range: must be > 0 (engine.speed_rpm)`` with
    ``ConfigError.param = "speed_rpm"`` (the CLI prints its flag instead, see
    :mod:`rattlediag.errors`).

    Parameters
    ----------
    cfg : Config
        Configuration.
    keypath : str
        Dotted key (as :func:`replace`).
    value : object
        New value (None: ``cfg`` unchanged).
    param : str
        Name of the parameter the value was passed as.

    Returns
    -------
    Config
    """
    if value is None:
        return cfg
    try:
        return replace(cfg, keypath, value)
    except ConfigError as exc:
        msg = str(exc)
        if msg.startswith(keypath):
            msg = param + msg[len(keypath):] + f" ({keypath})"
        else:
            msg = f"{param}={value!r}: {msg}"
        raise ConfigError(msg, param=param) from None


# --------------------------------------------------------------------------- #
# TOML output (small writer for this schema: scalars, lists, tables, arrays of tables)
# --------------------------------------------------------------------------- #
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        r = repr(v)
        return r if ("." in r or "e" in r or "inf" in r or "nan" in r) else r + ".0"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, tuple | list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def _dump_table(obj: Any, name: str, lines: list[str], comments: bool, array: bool = False) -> None:
    scalars, tables, arrays = [], [], []
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            tables.append((f.name, v))
        elif isinstance(v, tuple) and v and dataclasses.is_dataclass(v[0]):
            arrays.append((f.name, v))
        else:
            scalars.append((f, v))
    if name:
        lines.append("")
        if comments and obj.__doc__:
            lines.append(f"# {obj.__doc__.strip().splitlines()[0]}")
        lines.append(f"[[{name}]]" if array else f"[{name}]")
    for f, v in scalars:
        line = f"{f.name} = {_toml_value(v)}"
        if comments:
            rng = _range_text(f.metadata)
            line += f"  # {f.metadata['doc']}" + (f" ({rng})" if rng else "")
        lines.append(line)
    for tname, t in tables:
        _dump_table(t, _join(name, tname), lines, comments)
    for aname, items in arrays:
        for item in items:
            _dump_table(item, _join(name, aname), lines, comments, array=True)


def dumps(cfg: Config, *, comments: bool = True) -> str:
    """The configuration as TOML, with a comment (meaning and range) per key.

    Parameters
    ----------
    cfg : Config
        Configuration to write.
    comments : bool
        Write the header and a comment per key and table (``config show``); False gives
        bare TOML.

    Returns
    -------
    str
        TOML text; :func:`loads` of it gives ``cfg`` back.
    """
    lines: list[str] = []
    if comments:
        lines += [
            "# rattlediag configuration (the embedded default: a four-cylinder passenger-car",
            "# diesel at idle, gearbox in neutral). SI units unless the key carries a unit suffix.",
            "# A user file is merged over this default: leave out what you do not change.",
        ]
    _dump_table(cfg, "", lines, comments)
    return "\n".join(lines).lstrip("\n") + "\n"

