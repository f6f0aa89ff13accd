"""Engine noise at the listener, from the engine's operating point (the masker of the rattle).

Model (docs/physics.md#engine-noise):

* **Combustion noise** [literature for the method: Austen & Priede, *Origins of diesel
  engine noise*, SAE 590127 (1959), and Priede's later work; the basis of combustion-noise
  meters].  The cylinder-pressure spectrum of the engine model's own pressure trace
  (:func:`rattlediag.engine.indicator_pressure` with its instantaneous constant-volume rise spread
  over :data:`COMBUSTION_RISE_DEG` = 2 deg CA [estimate], or the measured trace of
  ``engine.pressure_trace_csv``), minus a structural attenuation curve of the engine block
  (:data:`STRUCTURAL_ATTENUATION_DB`), is the radiated combustion noise at 1 m.  The
  cylinders are summed coherently at their firing angles through the same attenuation, so
  the result is a line spectrum at the harmonics of the cycle frequency
  ``f_cyc = n / 60 / (strokes/2)`` whose band powers are ``N_cyl`` times those of one
  cylinder wherever a band holds many harmonics.  The attenuation values are
  **[estimate]**: a curve of the published shape (high at low frequencies, where the gas
  force is reacted inside the stiff block; a minimum of about 93 dB near 2 kHz; rising
  slowly above), whose absolute level was set so that the default car diesel at idle gives
  about 72 dB(A) of combustion noise at 1 m (with the 2 deg CA rise).  No published attenuation
  table was available to the project.
* **Mechanical noise** (piston slap, valve train, injection pump, gears): a broadband floor
  growing with speed and displacement as the total engine noise of Austen & Priede (1959,
  abstract: sound intensity ~ speed^3 and ~ swept volume, little load dependence):
  ``L_A = MECHANICAL_LEVEL_DBA_1M + 30 log10(n / 1000 rpm) + 10 log10(V_d / 2.5 L)``
  at 1 m [estimate for the 71 dB(A) constant], with the band shape of
  :func:`_mechanical_shape` [estimate].  It is a stationary random noise (the events scatter from
  cycle to cycle), so there is broadband sound between the lines, as on a real engine.
* **Firing-order lines** (gas exchange and the block rocking on its mounts, below 1 kHz, which the
  attenuation method does not cover): the firing frequency at ``FIRING_ORDER_LEVEL_DB_1M`` =
  75 dB (Z) at 1 m for 2.5 L, its k-th harmonic ``40 log10 k`` lower [estimate]; a few dB(A) only,
  but what a microphone shows as the firing orders.
* **Distance**: a compact source over a reflecting floor, ``L(r) = L(1 m) - 20 log10(r / 1 m)``
  (the engine taken at the rattle's listener distance: engine and gearbox sit together).

Plausibility [estimate]: a passenger-car diesel at idle, about 1 m from the engine, is
usually quoted at roughly 70-80 dB(A).  The default (2.5 L, 800 rpm, idle cycle with
lambda_p = 1.05) gives 71.8 dB(A) combustion + 68.1 dB(A) mechanical + the firing-order
lines = 73.3 dB(A) (42.1 dB(A) firing-order lines).

The same spectrum serves both ``predict`` (band levels and the A-weighted total,
:func:`engine_noise_for`) and the render (:class:`EngineNoise`: the lines exactly, one engine
cycle tabulated and read out periodically, and the mechanical noise as filtered random noise),
so a rendered file has the band levels ``predict`` reports (within the 0.1-0.3 dB scatter of
the random part over a few seconds).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..units import P_REF

__all__ = [
    "THIRD_OCTAVE_NOMINAL_HZ",
    "STRUCTURAL_ATTENUATION_DB",
    "MECHANICAL_LEVEL_DBA_1M",
    "FIRING_ORDER_LEVEL_DB_1M",
    "FIRING_ORDER_MAX_HZ",
    "COMBUSTION_RISE_DEG",
    "EngineNoiseSpectrum",
    "cylinder_pressure_harmonics",
    "engine_noise_spectrum",
    "engine_noise_for",
    "nominal_band_Hz",
    "EngineScatter",
    "SharedCombustion",
    "forcing_cycle_offsets",
    "SpeedHistory",
    "EngineNoise",
    "engine_noise",
]

THIRD_OCTAVE_NOMINAL_HZ = (
    20.0, 25.0, 31.5, 40.0, 50.0, 63.0, 80.0, 100.0, 125.0, 160.0, 200.0, 250.0, 315.0, 400.0, 500.0, 630.0,
    800.0, 1000.0, 1250.0, 1600.0, 2000.0, 2500.0, 3150.0, 4000.0, 5000.0, 6300.0, 8000.0, 10000.0, 12500.0,
    16000.0, 20000.0,
)
"""Nominal 1/3-octave mid-band frequencies 20 Hz .. 20 kHz (IEC 61260-1) [Hz]."""

STRUCTURAL_ATTENUATION_DB = (
    196.0, 191.0, 186.0, 181.0, 176.0, 171.0, 166.0, 161.0, 154.0, 148.0, 142.0, 136.0, 130.0, 124.0, 118.0, 112.0,
    106.0, 101.0, 97.0, 94.0, 93.0, 93.0, 94.0, 96.0, 98.0, 101.0, 104.0, 107.0, 110.0, 113.0, 116.0,
)
"""Structural attenuation of the block at :data:`THIRD_OCTAVE_NOMINAL_HZ` [dB]: cylinder-pressure
level (dB re 20 µPa) minus the radiated sound pressure level at 1 m.  [estimate], see the module
docstring; interpolated linearly in log frequency between the band centres."""

MECHANICAL_LEVEL_DBA_1M = 71.0
"""A-weighted mechanical noise at 1 m of a 2.5 L engine at 1000 rpm [dB(A)] [estimate]."""

FIRING_ORDER_LEVEL_DB_1M = 75.0
"""Z-weighted level at 1 m of the firing-frequency line of a 2.5 L engine [dB] [estimate]: the
low-frequency sound of gas exchange (intake and exhaust pulses) and of the block's rocking on
its mounts, which the structural-attenuation method does not cover.  Its k-th harmonic is
``40 log10 k`` lower, up to :data:`FIRING_ORDER_MAX_HZ`."""

FIRING_ORDER_MAX_HZ = 1000.0
"""Highest firing harmonic of the low-frequency part [Hz]."""

COMBUSTION_RISE_DEG = 2.0
"""Crank angle over which the noise model spreads the indicator diagram's instantaneous
constant-volume pressure rise (a Hann window of this total width) [deg] [estimate: the premixed
pressure rise of an idle diesel combustion takes a few crank degrees].  Without it the ideal step
would radiate as a hard click at every firing with a 1/f pressure spectrum to any frequency."""

_MECH_REF_RPM = 1000.0
_MECH_REF_DISPLACEMENT_M3 = 2.5e-3
_MECH_CORNERS_HZ = (500.0, 3000.0)  # band-level shape: rises below, falls above [estimate]
_GRID = 1 << 16  # pressure samples per engine cycle for the cylinder-pressure spectrum
_F_MAX_HZ = 20000.0


def nominal_band_Hz(exact_Hz):
    """Nominal 1/3-octave frequency of exact base-10 mid-band frequencies ``1000 * 10**(n/10)``.

    Parameters
    ----------
    exact_Hz : array_like
        Exact mid-band frequencies [Hz] between 20 Hz and 20 kHz.

    Returns
    -------
    ndarray
        The nominal frequencies [Hz] (e.g. 1995.26 -> 2000, 31.62 -> 31.5).
    """
    nom = np.asarray(THIRD_OCTAVE_NOMINAL_HZ)
    f = np.atleast_1d(np.asarray(exact_Hz, dtype=float))
    idx = np.argmin(np.abs(np.log10(f)[:, None] - np.log10(nom)[None, :]), axis=1)
    return nom[idx]


def _attenuation_db(f_Hz: np.ndarray) -> np.ndarray:
    lf = np.log10(np.maximum(np.asarray(f_Hz, dtype=float), 1e-3))
    return np.interp(lf, np.log10(THIRD_OCTAVE_NOMINAL_HZ), STRUCTURAL_ATTENUATION_DB)


def _mechanical_shape(f_Hz: np.ndarray) -> np.ndarray:
    """Relative mechanical power per 1/3-octave band at ``f`` [-] [estimate]: flat between the corners."""
    f = np.asarray(f_Hz, dtype=float)
    lo, hi = _MECH_CORNERS_HZ
    return 1.0 / ((1.0 + (lo / f) ** 2) * (1.0 + (f / hi) ** 2))


def _rise_window(cycle_rad: float) -> np.ndarray:
    """Spectrum of the zero-phase Hann window of width COMBUSTION_RISE_DEG on the pressure grid."""
    nk = max(1, int(round(math.radians(COMBUSTION_RISE_DEG) / cycle_rad * _GRID)))
    h = np.hanning(nk + 2)[1:-1]
    ker = np.zeros(_GRID)
    ker[:nk] = h / h.sum()
    ker = np.roll(ker, -(nk // 2))
    return np.fft.rfft(ker)


def cylinder_pressure_harmonics(ecfg, *, speed_rpm: float | None = None):
    """Harmonics of one cylinder's pressure over the engine cycle.

    Parameters
    ----------
    ecfg : rattlediag.config.EngineConfig
        Engine: the indicator-diagram cycle (its constant-volume rise spread over
        :data:`COMBUSTION_RISE_DEG`), or ``pressure_trace_csv`` (as measured).
    speed_rpm : float, optional
        Engine speed [rpm] (default ``ecfg.speed_rpm``).

    Returns
    -------
    f_Hz : ndarray, shape (K,)
        Harmonics ``k f_cyc`` (k = 1..K, up to 20 kHz or the trace's own resolution) [Hz].
    P : ndarray, complex, shape (K,)
        Complex amplitudes [Pa]: ``p(t) = p0 + Re sum_k P_k exp(i 2 pi k f_cyc t)``, t = 0 at
        the gas-exchange TDC of cylinder 1.
    """
    from ..engine import CycleParams, Geometry, cycle_length_rad, indicator_pressure

    n = float(ecfg.speed_rpm if speed_rpm is None else speed_rpm)
    if not (math.isfinite(n) and n > 0):
        raise ParameterError(f"speed_rpm={n!r} must be > 0")
    L = cycle_length_rad(ecfg.strokes)
    f_cyc = n / 60.0 / (ecfg.strokes / 2.0)
    if ecfg.pressure_trace_csv:
        from ..engine import read_pressure_trace

        tr = read_pressure_trace(ecfg.pressure_trace_csv)
        # the trace's own samples: harmonics below its Nyquist only (no interpolation artefacts)
        m = tr.pressure_Pa.size
        P = np.fft.rfft(tr.pressure_Pa) * (2.0 / m)
        P = P * np.exp(-1j * np.arange(P.size) * 2.0 * math.pi * float(tr.theta_rad[0]) / L)
        kmax = m // 2 - 1
    else:
        th = np.arange(_GRID) * (L / _GRID)
        p = indicator_pressure(th, Geometry.from_config(ecfg), CycleParams.from_config(ecfg), strokes=ecfg.strokes)
        P = np.fft.rfft(p) * (2.0 / _GRID) * _rise_window(L)
        kmax = _GRID // 2 - 1
    kmax = min(kmax, int(_F_MAX_HZ // f_cyc))
    k = np.arange(1, kmax + 1)
    return k * f_cyc, P[1: kmax + 1]


@dataclass(frozen=True, eq=False)
class EngineNoiseSpectrum:
    """Engine noise at the listener: a line spectrum at the cycle harmonics, and its band levels.

    Attributes
    ----------
    speed_rpm : float
        Engine speed [rpm].
    cycle_frequency_Hz : float
        Engine cycles per second [Hz] (the line spacing).
    firing_frequency_Hz : float
        Firings per second [Hz].
    distance_m : float
        Listener distance [m].
    frequencies_Hz : ndarray, shape (K,)
        Harmonics ``k f_cyc`` [Hz].
    combustion_Pa : ndarray, complex, shape (K,)
        Complex amplitudes of the combustion noise [Pa] (phases of the pressure trace).
    firing_Pa : ndarray, shape (K,)
        Amplitudes of the low-frequency firing-order lines [Pa] (phases drawn by :class:`EngineNoise`).
    mechanical_f_Hz, mechanical_psd_Pa2_per_Hz : ndarray
        One-sided power spectral density of the mechanical noise, a stationary random noise
        [Pa^2/Hz], on a 1 Hz grid up to 20 kHz.
    band_centres_Hz : ndarray
        Nominal 1/3-octave centres 20 Hz .. 20 kHz [Hz].
    band_levels_dB, combustion_band_dB, mechanical_band_dB : ndarray
        Z-weighted band levels of the total, the combustion and the mechanical + firing-order part
        [dB re 20 µPa].
    level_dBA, combustion_dBA, mechanical_dBA, firing_orders_dBA : float
        A-weighted totals [dB(A)].
    scaled_to_dBA : float or None
        Set when the spectrum was scaled to a given level (its shape kept).
    source : str
        What the pressure came from.
    firing_phases : tuple of float
        Crank positions of the firings' combustion events (one cylinder's pressure maximum at each
        cylinder's firing angle) as fractions of the engine cycle from the gas-exchange TDC of cylinder 1,
        increasing (empty: even firing assumed by :class:`EngineNoise`).
    """

    speed_rpm: float
    cycle_frequency_Hz: float
    firing_frequency_Hz: float
    distance_m: float
    frequencies_Hz: np.ndarray
    combustion_Pa: np.ndarray
    firing_Pa: np.ndarray
    mechanical_f_Hz: np.ndarray
    mechanical_psd_Pa2_per_Hz: np.ndarray
    band_centres_Hz: np.ndarray
    band_levels_dB: np.ndarray
    combustion_band_dB: np.ndarray
    mechanical_band_dB: np.ndarray
    level_dBA: float
    combustion_dBA: float
    mechanical_dBA: float
    firing_orders_dBA: float
    scaled_to_dBA: float | None
    source: str
    firing_phases: tuple = ()

    def band_levels(self, f_min_Hz: float = 20.0, f_max_Hz: float = 20000.0) -> tuple[np.ndarray, np.ndarray]:
        """Nominal centres [Hz] and Z-weighted total band levels [dB] within ``[f_min_Hz, f_max_Hz]``.

        Parameters
        ----------
        f_min_Hz, f_max_Hz : float
            Range of nominal centres [Hz].
        """
        sel = (self.band_centres_Hz >= f_min_Hz) & (self.band_centres_Hz <= f_max_Hz)
        return self.band_centres_Hz[sel], self.band_levels_dB[sel]

    def to_dict(self) -> dict:
        """JSON-ready summary (levels and bands; not the line amplitudes)."""
        def fin(x):
            return [float(v) if np.isfinite(v) else None for v in x]

        return {
            "model": "combustion (cylinder-pressure spectrum - structural attenuation) + mechanical floor",
            "source": self.source,
            "speed_rpm": float(self.speed_rpm),
            "firing_frequency_Hz": float(self.firing_frequency_Hz),
            "distance_m": float(self.distance_m),
            "level_dBA": float(self.level_dBA),
            "combustion_dBA": float(self.combustion_dBA),
            "mechanical_dBA": float(self.mechanical_dBA),
            "firing_orders_dBA": float(self.firing_orders_dBA),
            "scaled_to_dBA": self.scaled_to_dBA,
            "band_centres_Hz": [float(f) for f in self.band_centres_Hz],
            "band_levels_dB": fin(self.band_levels_dB),
        }


def _band_sum(f: np.ndarray, ms: np.ndarray, exact: np.ndarray) -> np.ndarray:
    edges = np.concatenate([exact * 10.0**-0.05, exact[-1:] * 10.0**0.05])
    idx = np.searchsorted(f, edges, side="left")
    c = np.concatenate([[0.0], np.cumsum(ms)])
    return c[idx[1:]] - c[idx[:-1]]


def _db(ms):
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(np.asarray(ms, dtype=float) / P_REF**2)


def engine_noise_spectrum(ecfg, *, speed_rpm: float | None = None, distance_m: float = 1.0,
                          level_dBA: float | None = None) -> EngineNoiseSpectrum:
    """The engine noise at the listener for an operating point (combustion + mechanical).

    Parameters
    ----------
    ecfg : rattlediag.config.EngineConfig
        Engine (cycle or pressure trace, geometry, cylinders, firing order).
    speed_rpm : float, optional
        Engine speed [rpm]; default ``ecfg.speed_rpm``.
    distance_m : float
        Listener distance [m] (> 0).
    level_dBA : float, optional
        Scale the whole spectrum (shape kept) to this A-weighted level [dB(A)]; None: the model.

    Returns
    -------
    EngineNoiseSpectrum
    """
    from ..engine import firing_angles_rad
    from ..engine.kinematics import Geometry
    from ..levels import a_weighting_db, third_octave_centres_hz

    if not (math.isfinite(distance_m) and distance_m > 0):
        raise ParameterError(f"distance_m={distance_m!r} must be > 0")
    n = float(ecfg.speed_rpm if speed_rpm is None else speed_rpm)
    f, P1 = cylinder_pressure_harmonics(ecfg, speed_rpm=n)
    f_cyc = n / 60.0 / (ecfg.strokes / 2.0)
    k = np.rint(f / f_cyc)
    # cylinders at their firing angles: harmonic k of the cycle turns by -k phi_c (2 pi / cycle)
    from ..engine import cycle_length_rad

    L = cycle_length_rad(ecfg.strokes)
    phis = firing_angles_rad(ecfg)
    coh = np.exp(-1j * np.outer(k, phis) * (2.0 * math.pi / L)).sum(axis=1)
    comb = P1 * coh * 10.0 ** (-_attenuation_db(f) / 20.0) / distance_m  # p ~ 1/r
    # mechanical floor: a stationary random noise, A-weighted level law, band shape per 1/3 octave
    vd = ecfg.cylinders * Geometry.from_config(ecfg).swept_volume_m3
    l_mech = (MECHANICAL_LEVEL_DBA_1M + 30.0 * math.log10(n / _MECH_REF_RPM)
              + 10.0 * math.log10(vd / _MECH_REF_DISPLACEMENT_M3) - 20.0 * math.log10(distance_m))
    fm_grid = np.arange(1.0, _F_MAX_HZ + 1.0)  # 1 Hz grid
    psd = _mechanical_shape(fm_grid) / (0.23156 * fm_grid)  # band shape / band width
    wa_grid = 10.0 ** (a_weighting_db(fm_grid) / 10.0)
    psd *= P_REF**2 * 10.0 ** (l_mech / 10.0) / float(np.sum(psd * wa_grid))  # 1 Hz bins
    # low-frequency firing-order lines (gas exchange, block rocking): L_k = L_1 - 40 log10 k [estimate]
    on = np.mod(k, ecfg.cylinders) == 0
    kf = k / ecfg.cylinders
    l_fire = (FIRING_ORDER_LEVEL_DB_1M + 10.0 * math.log10(vd / _MECH_REF_DISPLACEMENT_M3)
              - 20.0 * math.log10(distance_m))
    ms_fire = np.where(on & (f <= FIRING_ORDER_MAX_HZ),
                       P_REF**2 * 10.0 ** (l_fire / 10.0) / np.maximum(kf, 1.0) ** 4, 0.0)
    ms_comb = np.abs(comb) ** 2 / 2.0
    wa = 10.0 ** (a_weighting_db(f) / 10.0)
    if level_dBA is not None:
        if not math.isfinite(level_dBA):
            raise ParameterError(f"level_dBA={level_dBA!r} must be finite")
        tot = float(np.sum((ms_comb + ms_fire) * wa) + np.sum(psd * wa_grid))
        scale = P_REF**2 * 10.0 ** (level_dBA / 10.0) / tot
        ms_comb, ms_fire, psd, comb = ms_comb * scale, ms_fire * scale, psd * scale, comb * math.sqrt(scale)
    exact = third_octave_centres_hz(20.0, 20000.0)
    bc = _band_sum(f, ms_comb, exact)
    bm = _band_sum(f, ms_fire, exact) + _band_sum(fm_grid - 0.5, psd, exact)  # 1 Hz bins [f-1/2, f+1/2)
    # where each firing's combustion sits in the cycle: one cylinder's pressure maximum, at every firing angle
    mg = 4096
    zz = np.zeros(mg // 2 + 1, dtype=complex)
    kk = k[k < mg // 2].astype(int)
    zz[kk] = P1[: kk.size]
    theta_pk = float(np.argmax(np.fft.irfft(zz, n=mg))) / mg
    fphases = tuple(float(v) for v in np.sort(np.mod(phis / L + theta_pk, 1.0)))
    src = f"pressure trace {ecfg.pressure_trace_csv}" if ecfg.pressure_trace_csv else (
        f"indicator diagram (lambda_p {ecfg.pressure_rise_ratio:g}, rho {ecfg.pre_expansion_ratio:g})")
    return EngineNoiseSpectrum(
        speed_rpm=n, cycle_frequency_Hz=f_cyc, firing_frequency_Hz=f_cyc * ecfg.cylinders, distance_m=float(distance_m), frequencies_Hz=f,
        combustion_Pa=comb, firing_Pa=np.sqrt(2.0 * ms_fire), mechanical_f_Hz=fm_grid,
        mechanical_psd_Pa2_per_Hz=psd, band_centres_Hz=nominal_band_Hz(exact),
        band_levels_dB=_db(bc + bm), combustion_band_dB=_db(bc), mechanical_band_dB=_db(bm),
        level_dBA=float(_db(np.sum((ms_comb + ms_fire) * wa) + np.sum(psd * wa_grid))),
        combustion_dBA=float(_db(np.sum(ms_comb * wa))),
        mechanical_dBA=float(_db(np.sum(psd * wa_grid))), firing_orders_dBA=float(_db(np.sum(ms_fire * wa))),
        scaled_to_dBA=None if level_dBA is None else float(level_dBA), source=src, firing_phases=fphases,
    )


def engine_noise_for(cfg, *, speed_rpm: float | None = None) -> EngineNoiseSpectrum:
    """The engine noise of a configuration's operating point, as ``predict`` and ``render`` use it.

    Parameters
    ----------
    cfg : rattlediag.config.Config
        Configuration: ``engine`` (the cycle and geometry), ``transfer_path.distance_m`` (the
        listener, taken at the same distance as for the rattle) and
        ``render.engine_noise_level_dBA`` (0: the model's own level; > 0: the model's spectrum
        scaled to that A-weighted level).
    speed_rpm : float, optional
        Engine speed [rpm]; default ``cfg.engine.speed_rpm``.

    Returns
    -------
    EngineNoiseSpectrum
    """
    lvl = float(cfg.render.engine_noise_level_dBA)
    return engine_noise_spectrum(cfg.engine, speed_rpm=speed_rpm, distance_m=cfg.transfer_path.distance_m,
                                 level_dBA=lvl if lvl > 0 else None)


COMBUSTION_AMPLITUDE_SD = 0.03
"""Cycle-to-cycle standard deviation of each firing's combustion-noise amplitude, relative [-] [estimate: the
peak-pressure / IMEP coefficient of variation of a diesel at idle is a few per cent]."""

CYLINDER_IMBALANCE_SD = 0.05
"""Standard deviation of the fixed cylinder-to-cylinder amplitude difference, relative [-] [estimate: injector
delivery and compression differences of a few per cent at idle; it puts energy at order 1 and the half orders
(docs/physics.md#scatter), well below the firing order here: the strong half orders of real idle recordings
(docs/physics.md#real-recordings) come mostly from exhaust pulses and the valve train, which the model does not
have]."""

COMBUSTION_TIMING_SD_DEG = 0.7
"""Cycle-to-cycle standard deviation of the combustion timing [deg CA] [estimate: 0.5-1 deg CA at idle]."""

SPEED_WANDER_SD = 1.0e-3
"""Standard deviation of the idle governor's relative speed deviation [-], [measured: the coherent sub-second
wander of the order lines of real idle recordings, 8e-4..1.1e-3 (benchmarks/rig_cues.py, session 4); machine
rigs <= 2.6e-4]."""

SPEED_WANDER_BAND_HZ = (0.1, 1.0)
"""Band of the speed wander [Hz] [estimate: an idle governor's sub-second hunting; the measured wander above is
sub-second]."""

_WANDER_COMPONENTS = 64
_WANDER_GRID_S = 0.005  # the lag is computed on this absolute time grid and interpolated to the samples
_DRAW_CHUNK = 256  # engine cycles per chunk of per-firing draws (the draws do not depend on the block size)


@dataclass(frozen=True)
class EngineScatter:
    """Cycle-to-cycle and cylinder-to-cylinder scatter of the engine sound, and the governor's speed wander.

    Attributes
    ----------
    amplitude_sd : float
        Cycle-to-cycle standard deviation of each firing's amplitude, relative [-].
    imbalance_sd : float
        Standard deviation of the fixed per-cylinder amplitude difference, relative [-] (drawn once per
        cylinder from the seed, its mean over the cylinders removed).
    timing_sd_deg : float
        Cycle-to-cycle standard deviation of each firing's timing [deg CA] (a Gaussian, clipped at 4 sd).
    wander_sd : float
        Standard deviation of the relative speed deviation [-].
    wander_band_Hz : (float, float)
        Band of the speed deviation [Hz] (flat spectrum inside).
    """

    amplitude_sd: float = COMBUSTION_AMPLITUDE_SD
    imbalance_sd: float = CYLINDER_IMBALANCE_SD
    timing_sd_deg: float = COMBUSTION_TIMING_SD_DEG
    wander_sd: float = SPEED_WANDER_SD
    wander_band_Hz: tuple = SPEED_WANDER_BAND_HZ

    def __post_init__(self):
        for name in ("amplitude_sd", "imbalance_sd", "timing_sd_deg", "wander_sd"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ParameterError(f"{name}={v!r} must be >= 0", param=name)
        if self.amplitude_sd > 0.5 or self.imbalance_sd > 0.5 or self.timing_sd_deg > 10 or self.wander_sd > 0.05:
            raise ParameterError(f"engine scatter {self!r} out of range (amplitude, imbalance <= 0.5, timing <= "
                                 "10 deg CA, wander <= 0.05)")
        lo, hi = (float(v) for v in self.wander_band_Hz)
        if not (0 < lo < hi <= 50):
            raise ParameterError(f"wander_band_Hz={self.wander_band_Hz!r} must be 0 < low < high <= 50 Hz",
                                 param="wander_band_Hz")

    @classmethod
    def none(cls) -> "EngineScatter":
        """No scatter: a perfectly periodic engine at a steady speed (the noise of rattlediag <= session 6)."""
        return cls(amplitude_sd=0.0, imbalance_sd=0.0, timing_sd_deg=0.0, wander_sd=0.0)

    @classmethod
    def from_config(cls, rc) -> "EngineScatter":
        """The scatter of a ``[render]`` section (:class:`rattlediag.config.RenderConfig`)."""
        return cls(amplitude_sd=rc.engine_amplitude_sd, imbalance_sd=rc.engine_imbalance_sd,
                   timing_sd_deg=rc.engine_timing_sd_deg, wander_sd=rc.speed_wander_sd,
                   wander_band_Hz=tuple(rc.speed_wander_band_Hz))

    @property
    def per_firing(self) -> bool:
        """Whether any firing differs from the others (amplitude, imbalance or timing)."""
        return self.amplitude_sd > 0 or self.imbalance_sd > 0 or self.timing_sd_deg > 0

    def to_dict(self) -> dict:
        """JSON-ready (what the render assumed)."""
        return {"amplitude_sd": self.amplitude_sd, "cylinder_imbalance_sd": self.imbalance_sd,
                "timing_sd_deg": self.timing_sd_deg, "speed_wander_sd": self.wander_sd,
                "speed_wander_band_Hz": [float(v) for v in self.wander_band_Hz]}


COMBUSTION_STRENGTH_CORRELATION = 0.7
"""Correlation, firing by firing, of the combustion's strength in the driver's torque and in the engine noise [-]
[estimate, docs/physics.md#shared-combustion: the torque follows the cycle's indicated work (IMEP), the noise the
premixed pressure-rise rate; both rise with the fuel burnt, the rise rate also with the ignition delay]."""


def forcing_cycle_offsets(firing_phases, firings: int) -> np.ndarray | None:
    """Which forcing cycle of the impact model's driver each firing of the engine cycle belongs to.

    The driver's forcing cycle ``k`` spans the crank angles ``[k, k + 1)`` firing periods from the gas-exchange TDC
    of cylinder 1 (the driver's ``tau = 2 pi k`` are the firing TDCs of an evenly firing engine); a firing whose
    combustion (its pressure maximum, at ``firing_phases`` of the engine cycle) lies nearest to the start of cycle
    ``k`` is that cycle's combustion.

    Parameters
    ----------
    firing_phases : array_like
        Crank positions of the firings as fractions of the engine cycle, in [0, 1), increasing
        (:attr:`EngineNoiseSpectrum.firing_phases`).
    firings : int
        Firings (forcing cycles) per engine cycle.

    Returns
    -------
    ndarray of int or None
        ``o_j`` in ``0..firings``: firing ``j`` of engine cycle ``c`` is the driver's forcing cycle
        ``firings c + o_j``; None when the firings do not fall one to one on the forcing cycles (an uneven firing
        further than half a firing period from even).
    """
    ph = np.asarray(firing_phases, dtype=float)
    o = np.rint(ph * firings).astype(np.int64)
    if ph.size != firings or np.unique(np.mod(o, firings)).size != firings:
        return None
    return o


@dataclass(frozen=True, eq=False)
class SharedCombustion:
    """The combustions the engine noise shares with the impact model's driver (docs/physics.md#shared-combustion).

    Firing ``k`` (the driver's forcing cycle ``k``, counted from t = 0) is one combustion: its timing shifts the
    driver's torque pulse and the noise burst by the same standard normal draw ``z_t,k`` (each scaled by its own sd),
    and its strength raises both, through ``rho z_a,k + sqrt(1 - rho^2) z'_k`` in the noise (``z_a,k``: the
    driver's amplitude draw, ``z'_k`` the noise's own draw); the cylinder imbalance likewise from the driver's
    pattern draw of the same cylinder.  Firings before t = 0 keep the noise's own draws.

    Attributes
    ----------
    normals : callable
        ``normals(n)`` -> dict with ``timing`` and ``amplitude`` (n,) and ``pattern`` (firings,): the driver's standard
        normal draws of forcing cycles ``0..n-1`` (the first ``n`` must not depend on ``n``;
        :func:`rattlediag.models.impact.scatter_normals`).
    correlation : float
        ``rho``, correlation of the strength draws (amplitude and cylinder pattern), in [-1, 1].
    info : dict
        What was assumed (JSON-ready), recorded in :meth:`EngineNoise.describe`.
    """

    normals: object
    correlation: float = COMBUSTION_STRENGTH_CORRELATION
    info: dict = dataclasses.field(default_factory=dict)

    def __post_init__(self):
        if not callable(self.normals):
            raise ParameterError("SharedCombustion.normals must be callable: n -> standard normal draws")
        r = float(self.correlation)
        if not (math.isfinite(r) and -1.0 <= r <= 1.0):
            raise ParameterError(f"correlation={self.correlation!r} must be in [-1, 1]", param="correlation")


class SpeedHistory:
    """The idle governor's speed wander: a band-limited random relative speed deviation and its crank angle.

    ``eps(t) = sum_i A_i cos(2 pi f_i t + phi_i)``, ``K`` = 64 components with frequencies drawn uniformly in the
    band (a flat spectrum; the sum of many is close to Gaussian) and ``A_i = sd sqrt(2/K)``, so the long-time
    standard deviation is ``sd`` exactly.  The engine's crank angle is that of a steady engine at the
    "crank time" ``t + lag(t)``, ``lag(t) = int_0^t eps`` (closed form), so the wander is defined for any time and
    streams without a duration.

    Parameters
    ----------
    sd : float
        Standard deviation of the relative speed deviation [-].
    band_Hz : (float, float)
        Band [Hz].
    seed : int
        Seed of the frequencies and phases.
    """

    def __init__(self, sd: float, band_Hz=SPEED_WANDER_BAND_HZ, *, seed: int = 0):
        self.sd = float(sd)
        self.band_Hz = (float(band_Hz[0]), float(band_Hz[1]))
        rng = np.random.default_rng([int(seed), 0x5EED, 1])
        k = _WANDER_COMPONENTS
        self.f_Hz = rng.uniform(self.band_Hz[0], self.band_Hz[1], k)
        self.phase = rng.uniform(0.0, 2.0 * math.pi, k)
        self.amp = np.full(k, self.sd * math.sqrt(2.0 / k))

    def eps(self, t) -> np.ndarray:
        """Relative speed deviation at times ``t`` [s] [-]."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        return np.cos(2.0 * math.pi * t[:, None] * self.f_Hz + self.phase) @ self.amp

    def _lag_exact(self, t) -> np.ndarray:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        w = 2.0 * math.pi * self.f_Hz
        return (np.sin(w * t[:, None] + self.phase) - np.sin(self.phase)) @ (self.amp / w)

    def lag(self, t) -> np.ndarray:
        """``int_0^t eps`` [s] at times ``t`` (increasing; computed on an absolute 5 ms grid and
        interpolated linearly: error below 1e-7 s for a wander of 1e-3 up to 1 Hz)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.sd == 0 or t.size == 0:
            return np.zeros(t.size)
        g0 = math.floor(float(t[0]) / _WANDER_GRID_S)
        g1 = math.ceil(float(t[-1]) / _WANDER_GRID_S)
        tg = np.arange(g0, g1 + 1) * _WANDER_GRID_S
        return np.interp(t, tg, self._lag_exact(tg))

    def warp(self, t_nominal) -> np.ndarray:
        """Times [s] at which the wandering engine reaches the crank angle a steady engine has at ``t_nominal``
        (solves ``t + lag(t) = t_nominal``; fixed point, 6 steps, error below 1e-12 s for a wander of 1e-3)."""
        tn = np.asarray(t_nominal, dtype=float)
        if self.sd == 0 or tn.size == 0:
            return tn.copy()
        t = tn.copy()
        flat = t.reshape(-1)
        for _ in range(6):
            flat = tn.reshape(-1) - self._lag_exact(flat)
        return flat.reshape(tn.shape)

    def describe(self) -> dict:
        """JSON-ready."""
        return {"speed_wander_sd": self.sd, "speed_wander_band_Hz": list(self.band_Hz),
                "components": int(self.f_Hz.size)}


def _smooth_step(x: np.ndarray) -> np.ndarray:
    """0 below -1, 1 above 1, ``(1 + sin(pi x / 2)) / 2`` between (a raised-cosine crossfade)."""
    return 0.5 * (1.0 + np.sin(0.5 * math.pi * np.clip(x, -1.0, 1.0)))


class EngineNoise:
    """Generator of the engine noise of an :class:`EngineNoiseSpectrum`, in blocks.

    The mechanical noise is seeded Gaussian noise through a linear-phase FIR of its PSD (4097 taps,
    overlap-add across blocks); its band levels scatter by about 0.1-0.3 dB over a few seconds.
    The lines (combustion and firing orders): one engine cycle is tabulated (inverse FFT of the line spectrum;
    each mechanical line gets a seeded random sign of quadrature to the combustion line at its frequency, so
    their powers add exactly) on a grid at least 8 times finer than the lines need, and read with linear
    interpolation at the crank position of each sample (error below 0.01 dB up to 8 kHz).  Lines at or above
    0.45 ``fs`` are left out.

    Scatter (:class:`EngineScatter`, docs/physics.md#engine-noise): the crank follows a :class:`SpeedHistory`
    (governor wander).  With per-firing scatter the tabulated cycle is cut into one unit per firing (the cycle
    times a raised-cosine partition of unity whose crossfades sit half-way between firings, a quarter of the
    shortest firing interval wide; the units add up to the cycle exactly) and each firing's unit is
    overlap-added at its own crank angle (jitter ``timing_sd_deg``) with its own amplitude
    ``(1 + b_cyl + amplitude_sd z) / sqrt(1 + mean(b^2) + amplitude_sd^2)`` (clipped at 0), whose mean square is
    one: the expected band levels are those of the spectrum; the cylinder terms ``b_cyl`` put lines at
    order 1 and the half orders, proportional to the imbalance.  With no scatter the cycle is read out
    periodically, as before.

    Parameters
    ----------
    spectrum : EngineNoiseSpectrum, optional
        What to synthesise; None: built by :func:`engine_noise_spectrum` from ``engine`` (or
        the default engine with ``cylinders``/``strokes``), ``speed_rpm``, ``distance_m``
        and ``level_dBA``.
    fs : float
        Sample rate [Hz].
    seed : int
        Seed of the mechanical phases (and, separately, of the scatter and the wander).
    t0_s : float
        Time of the first sample [s] (t = 0: gas-exchange TDC of cylinder 1, as the models).
    speed_rpm : float, optional
        Engine speed [rpm] (with ``spectrum=None``).
    engine : rattlediag.config.EngineConfig, optional
        Engine (with ``spectrum=None``).
    cylinders, strokes : int, optional
        Layout of the default engine when no ``engine`` is given.
    level_dBA : float, optional
        Scale the model's spectrum to this A-weighted level [dB(A)]; None: the model.
    distance_m : float
        Listener distance [m] (with ``spectrum=None``).
    scatter : EngineScatter, optional
        Scatter and wander; default ``EngineScatter()`` (the physical defaults); ``EngineScatter.none()`` for a
        perfectly periodic engine.
    cylinder_factors : sequence of float, optional
        Fixed relative amplitude of each firing of the cycle (in firing sequence, starting at the first firing
        after the gas-exchange TDC of cylinder 1), replacing the drawn imbalance (then ``1 + b_cyl`` = these,
        not normalised).
    shared : SharedCombustion, optional
        Take each firing's timing, and the strength (with its correlation), from the combustions of the impact
        model's driver (docs/physics.md#shared-combustion); None (default): the noise's own draws.
    """

    def __init__(self, spectrum: EngineNoiseSpectrum | None = None, *, fs: float, seed: int = 0,
                 t0_s: float = 0.0, speed_rpm: float | None = None, engine=None, cylinders: int | None = None,
                 strokes: int | None = None, level_dBA: float | None = None, distance_m: float = 1.0,
                 scatter: EngineScatter | None = None, cylinder_factors=None,
                 shared: SharedCombustion | None = None):
        if not (math.isfinite(fs) and fs > 0):
            raise ParameterError(f"fs={fs!r} must be > 0")
        if spectrum is None:
            if speed_rpm is None:
                raise ParameterError("EngineNoise needs a spectrum or speed_rpm")
            spectrum = engine_noise_spectrum(_engine_for(engine, cylinders, strokes), speed_rpm=speed_rpm,
                                             distance_m=distance_m, level_dBA=level_dBA)
        self.spectrum = spectrum
        self.fs = float(fs)
        self.t0 = float(t0_s)
        self.seed = int(seed)
        self.scatter = EngineScatter() if scatter is None else scatter
        keep = spectrum.frequencies_Hz < 0.45 * fs
        f = spectrum.frequencies_Hz[keep]
        rng = np.random.default_rng(seed)
        # firing-order phases: random, but in quadrature with the combustion line at the same frequency
        # (a random sign), so the powers add exactly and the bands are those of the spectrum
        cb = spectrum.combustion_Pa[keep]
        ph = np.where(np.abs(cb) > 0, np.angle(cb) + np.where(rng.random(f.size) < 0.5, 0.5, -0.5) * math.pi,
                      rng.uniform(0.0, 2.0 * math.pi, f.size))
        c = cb + spectrum.firing_Pa[keep] * np.exp(1j * ph)
        # mechanical noise: seeded white noise through a linear-phase FIR of the PSD (overlap-add)
        self._rng = rng
        self._fir = _psd_fir(spectrum.mechanical_f_Hz, spectrum.mechanical_psd_Pa2_per_Hz, self.fs)
        self._tail = np.zeros(self._fir.size - 1)
        self._primed = False
        self.f_cyc = spectrum.cycle_frequency_Hz
        kmax = int(round(f[-1] / self.f_cyc)) if f.size else 1
        m = 1 << int(math.ceil(math.log2(max(1024, 16 * kmax))))
        z = np.zeros(m // 2 + 1, dtype=complex)
        z[np.rint(f / self.f_cyc).astype(int)] = c
        wave = np.fft.irfft(z, n=m) * (m / 2.0)  # Re sum_k c_k exp(i 2 pi k j / m)
        self._wave = np.concatenate([wave, wave[:1]])
        self._m = m
        self.n_done = 0
        sc = self.scatter
        self.speed_history = SpeedHistory(sc.wander_sd, sc.wander_band_Hz, seed=seed) if sc.wander_sd > 0 else None
        self._events = sc.per_firing or cylinder_factors is not None
        self.shared = shared
        self._setup_firings(cylinder_factors)

    def _setup_firings(self, cylinder_factors) -> None:
        """Per-firing units of the tabulated cycle, the cylinder factors and the amplitude normalisation."""
        sp = self.spectrum
        n_fire = max(1, int(round(sp.firing_frequency_Hz / sp.cycle_frequency_Hz)))
        ph = np.asarray(sp.firing_phases if sp.firing_phases else np.mod(np.arange(n_fire) / n_fire + 0.5, 1.0))
        ph = np.sort(np.mod(ph, 1.0))
        self.firing_phases = ph
        nf = ph.size
        self._offsets = None
        if self.shared is not None:
            self._offsets = forcing_cycle_offsets(ph, nf)
            if self._offsets is None:
                raise ParameterError(f"the firings at {[round(float(v), 4) for v in ph]} of the engine cycle do not "
                                     "fall one to one on the driver's forcing cycles: the combustions cannot be "
                                     "shared", param="shared")
        self._shared_z: dict[str, np.ndarray] = {}
        nxt = np.concatenate([ph[1:], ph[:1] + 1.0])
        hi_b = 0.5 * (ph + nxt)  # boundary after each firing
        lo_b = np.concatenate([hi_b[-1:] - 1.0, hi_b[:-1]])  # boundary before it
        w = 0.25 * float(np.min(nxt - ph))
        self._crossfade = w
        m = self._m
        base = self._wave[:-1]
        self._units = []
        for j in range(nf):
            s0 = int(math.floor((lo_b[j] - w) * m))
            s1 = int(math.ceil((hi_b[j] + w) * m))
            g = np.arange(s0, s1 + 1)
            u = g / m
            win = _smooth_step((u - lo_b[j]) / w) - _smooth_step((u - hi_b[j]) / w)
            self._units.append((s0, base[np.mod(g, m)] * win))
        sc = self.scatter
        if cylinder_factors is not None:
            fac = np.asarray(cylinder_factors, dtype=float)
            if fac.shape != (nf,) or not np.all(np.isfinite(fac)) or np.any(fac < 0):
                raise ParameterError(f"cylinder_factors={cylinder_factors!r} must be {nf} values >= 0",
                                     param="cylinder_factors")
            self.cylinder_factors = fac
            self._norm = 1.0
        else:
            if self.shared is None:
                b = np.random.default_rng([self.seed, 0x5EED, 2]).normal(0.0, sc.imbalance_sd, nf)
            else:  # the driver's pattern draw of the cylinder firing in slot j, correlated
                rho = float(self.shared.correlation)
                zc = np.asarray(self.shared.normals(0)["pattern"], dtype=float)[np.mod(self._offsets, nf)]
                own = np.random.default_rng([self.seed, 0x5EED, 2]).standard_normal(nf)
                b = sc.imbalance_sd * (rho * zc + math.sqrt(max(0.0, 1.0 - rho * rho)) * own)
            b = b - b.mean() if nf > 1 else np.zeros(1)
            self.cylinder_factors = 1.0 + b
            self._norm = math.sqrt(1.0 + float(np.mean(b * b)) + sc.amplitude_sd**2)
        self._tmax = 4.0 * sc.timing_sd_deg / self.spectrum_cycle_deg()  # largest timing offset [cycles]
        self._draws: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def spectrum_cycle_deg(self) -> float:
        """Crank angle of one engine cycle [deg] (720 four-stroke, 360 two-stroke)."""
        sp = self.spectrum
        return 360.0 * sp.speed_rpm / 60.0 / sp.cycle_frequency_Hz

    def firing_draws(self, cycle: int) -> tuple[np.ndarray, np.ndarray]:
        """Amplitude factors [-] and timing offsets [engine cycles] of the firings of engine cycle ``cycle``
        (cycle 0 starts at t = 0), in firing sequence; the same whatever the block size."""
        ch = cycle // _DRAW_CHUNK
        if ch not in self._draws:
            if len(self._draws) > 4:
                self._draws.clear()
            sc = self.scatter
            nf = self.firing_phases.size
            r = np.random.default_rng([self.seed, 0x5EED, 3, ch + (1 << 40)])
            za = r.standard_normal((_DRAW_CHUNK, nf))
            zt = np.clip(r.standard_normal((_DRAW_CHUNK, nf)), -4.0, 4.0)
            if self.shared is not None:
                za, zt = self._shared_draws(ch, za, zt)
            amp = np.maximum((self.cylinder_factors + sc.amplitude_sd * za) / self._norm, 0.0)
            dly = zt * (sc.timing_sd_deg / self.spectrum_cycle_deg())
            self._draws[ch] = (amp, dly)
        amp, dly = self._draws[ch]
        i = cycle - ch * _DRAW_CHUNK
        return amp[i], dly[i]

    def _shared_draws(self, ch: int, za: np.ndarray, zt: np.ndarray):
        """The chunk's standard normal strength and timing draws with the driver's combustions (firings k >= 0)."""
        nf = self.firing_phases.size
        k = (ch * _DRAW_CHUNK + np.arange(_DRAW_CHUNK))[:, None] * nf + self._offsets[None, :]
        on = k >= 0
        if not np.any(on):  # firings before t = 0: the noise's own draws
            return za, zt
        need = int(k.max()) + 1
        if self._shared_z.get("timing", np.empty(0)).size < need:  # the driver's draws are prefix-stable
            n = max(need, 2 * self._shared_z.get("timing", np.empty(0)).size)
            z = self.shared.normals(n)
            self._shared_z = {"timing": np.asarray(z["timing"], dtype=float)[:n],
                              "amplitude": np.asarray(z["amplitude"], dtype=float)[:n]}
        kk = np.where(on, k, 0)
        rho = float(self.shared.correlation)
        za_s = rho * self._shared_z["amplitude"][kk] + math.sqrt(max(0.0, 1.0 - rho * rho)) * za
        return np.where(on, za_s, za), np.where(on, self._shared_z["timing"][kk], zt)

    def firing_crank_cycles(self, cycles) -> tuple[np.ndarray, np.ndarray]:
        """Where each firing's combustion happens and how strong it is: crank position [engine cycles since t = 0]
        (nominal phase plus timing offset) and amplitude factor [-] of every firing of the engine cycles ``cycles``.

        Parameters
        ----------
        cycles : array_like of int
            Engine cycles.

        Returns
        -------
        crank, amplitude : ndarray, shape (len(cycles), firings)
        """
        cyc = np.atleast_1d(np.asarray(cycles, dtype=np.int64))
        d = [self.firing_draws(int(c)) for c in cyc]
        amp = np.array([a for a, _ in d]).reshape(cyc.size, -1)
        dly = np.array([t for _, t in d]).reshape(cyc.size, -1)
        return cyc[:, None] + self.firing_phases[None, :] + dly, amp

    def crank_cycles(self, t) -> np.ndarray:
        """Crank position [engine cycles since t = 0] at times ``t`` [s], along the speed history."""
        t = np.asarray(t, dtype=float)
        if self.speed_history is None:
            return t * self.f_cyc
        return self.f_cyc * (t + self.speed_history.lag(t))

    def block(self, n: int) -> np.ndarray:
        """The next ``n`` samples [Pa].

        Parameters
        ----------
        n : int
            Number of samples.
        """
        t = self.t0 + (self.n_done + np.arange(n)) / self.fs
        self.n_done += n
        u = self.crank_cycles(t)
        if self._events:
            lines = self._overlap_add(u)
        else:
            x = np.mod(u, 1.0) * self._m
            i = np.minimum(x.astype(np.int64), self._m - 1)
            frac = x - i
            lines = self._wave[i] * (1.0 - frac) + self._wave[i + 1] * frac
        return lines + self._noise(n)

    def _overlap_add(self, u: np.ndarray) -> np.ndarray:
        out = np.zeros(u.size)
        if u.size == 0:
            return out
        m = self._m
        um = u * m
        for j, (s0, unit) in enumerate(self._units):
            ln = unit.size
            c_lo = int(math.floor((um[0] - s0 - ln) / m - self._tmax)) - 1
            c_hi = int(math.floor((um[-1] - s0) / m + self._tmax)) + 1
            for c in range(c_lo, c_hi + 1):
                amp, dly = self.firing_draws(c)
                a = amp[j]
                if a == 0.0:
                    continue
                start = (c + dly[j]) * m + s0
                i0 = int(np.searchsorted(um, start, side="left"))
                i1 = int(np.searchsorted(um, start + ln - 1, side="left"))
                if i1 <= i0:
                    continue
                x = um[i0:i1] - start
                ii = x.astype(np.int64)
                fr = x - ii
                out[i0:i1] += a * (unit[ii] * (1.0 - fr) + unit[ii + 1] * fr)
        return out

    def _noise(self, n: int) -> np.ndarray:
        if not self._primed:  # run the filter in, so that the first sample is already stationary
            self._filter(self._rng.standard_normal(self._fir.size))
            self._primed = True
        return self._filter(self._rng.standard_normal(n))

    def _filter(self, w: np.ndarray) -> np.ndarray:
        from scipy.signal import fftconvolve

        y = fftconvolve(w, self._fir)  # length w.size + taps - 1
        nt = self._tail.size
        y[:nt] += self._tail
        out = y[: w.size].copy()
        rest = y[w.size:]
        tail = np.zeros(nt)
        tail[: rest.size] = rest
        if w.size < nt:  # a block shorter than the filter: the old tail beyond it carries on
            tail[: nt - w.size] += 0.0
        self._tail = tail
        return out

    def blocks(self, n_total: int, block: int) -> Iterator[np.ndarray]:
        """Consecutive blocks adding up to ``n_total`` samples.

        Parameters
        ----------
        n_total : int
            Total samples.
        block : int
            Samples per block.
        """
        for b0 in range(0, n_total, block):
            yield self.block(min(block, n_total - b0))

    def describe(self) -> dict:
        """JSON-ready description (the spectrum's levels and bands, the seed, the scatter assumed)."""
        return {**self.spectrum.to_dict(), "seed": self.seed, "scatter": self.scatter.to_dict(),
                "cylinder_factors": [float(v) for v in self.cylinder_factors],
                "shares_driver_combustions": self.shared is not None}


def _psd_fir(f_Hz: np.ndarray, psd: np.ndarray, fs: float, n_taps: int = 4097) -> np.ndarray:
    """Linear-phase FIR whose output for unit-variance white noise has the one-sided PSD ``psd``."""
    nf = 1 << 14
    fg = np.fft.rfftfreq(nf, 1.0 / fs)
    s = np.interp(fg, f_Hz, psd, left=0.0, right=0.0)
    amp = np.sqrt(s * fs / 2.0)  # white noise of unit variance has the one-sided PSD 2/fs
    h = np.fft.irfft(amp, n=nf)
    return np.roll(h, n_taps // 2)[:n_taps] * np.hanning(n_taps)


def _engine_for(engine, cylinders: int | None, strokes: int | None):
    """``engine``, or the embedded default engine with another layout (even firing 1..N)."""
    if engine is not None:
        return engine
    from ..config import EngineConfig

    base = EngineConfig()
    c = base.cylinders if cylinders is None else int(cylinders)
    s = base.strokes if strokes is None else int(strokes)
    if (c, s) == (base.cylinders, base.strokes):
        return base
    return EngineConfig(cylinders=c, strokes=s, firing_order=tuple(range(1, c + 1)))


def engine_noise(*, speed_rpm: float, fs: float, duration_s: float, engine=None, cylinders: int | None = None,
                 strokes: int | None = None, level_dBA: float | None = None, distance_m: float = 1.0,
                 seed: int = 0, t0_s: float = 0.0, scatter: EngineScatter | None = None) -> np.ndarray:
    """Engine noise [Pa] of ``duration_s`` seconds.

    With ``engine`` given: the engine-noise model of this module (:func:`engine_noise_spectrum`,
    optionally scaled to ``level_dBA``), as the render mixes it.  Without ``engine`` (the call of
    the classifier's training cases, ``rattlediag.testing``): the earlier fixed-level masker
    (:class:`_LegacyMasker`: firing harmonics and cycle-modulated band noise at ``level_dBA``),
    kept so that the shipped classifier and its training cases stay as they were trained until
    they are regenerated on the model.

    Parameters
    ----------
    speed_rpm : float
        Engine speed [rpm].
    fs : float
        Sample rate [Hz].
    duration_s : float
        Duration [s].
    engine : rattlediag.config.EngineConfig, optional
        The engine (the model); None: the legacy masker.
    cylinders, strokes : int, optional
        Engine layout for the legacy masker (default 4, 4).
    level_dBA : float, optional
        A-weighted level [dB(A)]: the model scaled to it (its shape kept), or the legacy masker's
        level (then required).
    distance_m : float
        Listener distance [m] (model only).
    seed : int
        Seed of the phases and the noise.
    t0_s : float
        Time of the first sample [s].
    scatter : EngineScatter, optional
        Scatter and speed wander of the model (default: :class:`EngineScatter`'s physical defaults); not used by
        the legacy masker.

    Returns
    -------
    ndarray
        Sound pressure [Pa].
    """
    if not duration_s > 0:
        raise ParameterError(f"duration_s={duration_s!r} must be > 0")
    n = int(round(duration_s * fs))
    if engine is None:
        if level_dBA is None:
            raise ParameterError("engine_noise without engine (the legacy masker) needs level_dBA")
        return _LegacyMasker(speed_rpm=speed_rpm, cylinders=4 if cylinders is None else int(cylinders),
                             strokes=4 if strokes is None else int(strokes), fs=fs, level_dBA=level_dBA,
                             seed=seed, t0_s=t0_s).block(n)
    spec = engine_noise_spectrum(engine, speed_rpm=speed_rpm, distance_m=distance_m, level_dBA=level_dBA)
    return EngineNoise(spec, fs=fs, seed=seed, t0_s=t0_s, scatter=scatter).block(n)


class _LegacyMasker:
    """The earlier fixed-level masker (not the engine-noise model): firing harmonics ``1/k`` up to
    2 kHz with seeded phases plus Gaussian noise band-passed to 300 Hz - 4 kHz and modulated at every
    firing, each half of the A-weighted power, scaled analytically to ``level_dBA``.  Used only by
    :func:`engine_noise` without an engine (the classifier's training cases)."""

    _BAND_HZ = (300.0, 4000.0)
    _KAPPA = 12.0
    _FLOOR = 0.15

    def __init__(self, *, speed_rpm, cylinders, strokes, fs, level_dBA, seed=0, t0_s=0.0):
        from scipy import signal

        from ..levels import a_weighting_db
        from ..units import firing_frequency_Hz

        if not (speed_rpm > 0 and fs > 0):
            raise ParameterError(f"engine noise needs speed_rpm={speed_rpm!r} > 0 and fs={fs!r} > 0")
        self.fs, self.t0 = float(fs), float(t0_s)
        self.ff = firing_frequency_Hz(speed_rpm, cylinders, strokes)
        rng = np.random.default_rng(seed)
        kmax = max(1, int(min(2000.0, 0.45 * fs) // self.ff))
        self.fk = self.ff * np.arange(1, kmax + 1)
        self.ak = 1.0 / np.arange(1, kmax + 1)
        self.phk = rng.uniform(0.0, 2 * math.pi, kmax)
        self.rng = rng
        hi = min(self._BAND_HZ[1], 0.45 * fs)
        self.sos = signal.butter(2, [self._BAND_HZ[0], hi], btype="bandpass", fs=fs, output="sos")
        self.zi = np.zeros((self.sos.shape[0], 2))
        ms_harm = float(np.sum(self.ak**2 / 2.0 * 10.0 ** (a_weighting_db(self.fk) / 10.0)))
        f, h = signal.sosfreqz(self.sos, worN=16384, fs=fs)
        with np.errstate(divide="ignore"):
            wa = 10.0 ** (a_weighting_db(f) / 10.0)
        gain_a = float(2.0 / fs * np.trapezoid(np.abs(h) ** 2 * wa, f))
        ph = np.linspace(0, 2 * math.pi, 4096, endpoint=False)
        env_ms = float(np.mean((self._FLOOR + np.exp(self._KAPPA * (np.cos(ph) - 1.0))) ** 2))
        target = P_REF**2 * 10.0 ** (float(level_dBA) / 10.0)
        self.g_harm = math.sqrt(0.5 * target / ms_harm)
        self.g_noise = math.sqrt(0.5 * target / (gain_a * env_ms))
        self.n_done = 0

    def block(self, n: int) -> np.ndarray:
        from scipy import signal

        t = self.t0 + (self.n_done + np.arange(n)) / self.fs
        self.n_done += n
        z = np.exp(2j * math.pi * np.mod(self.ff * t, 1.0))
        c = self.ak * np.exp(1j * self.phk)
        acc = np.full(n, c[-1], dtype=complex)
        for ck in c[-2::-1]:
            acc *= z
            acc += ck
        harm = (acc * z).imag
        noise, self.zi = signal.sosfilt(self.sos, self.rng.standard_normal(n), zi=self.zi)
        env = self._FLOOR + np.exp(self._KAPPA * (np.cos(2 * math.pi * self.ff * t) - 1.0))
        return self.g_harm * harm + self.g_noise * noise * env
