"""Transfer path: from tooth-impact force pulses to sound pressure at the listener.

Two kinds of path:

* :class:`ModalPath` (default): the housing responds as a sum of damped modes and radiates
  a fraction ``sigma`` (radiation efficiency) of the impact energy as sound, spread over a
  hemisphere around a hemispherical radiator of the configured area. Each impact of energy
  ``E`` gives a pressure pulse ``p(t) = a y(t)`` with ``y`` the modal response to a unit
  contact pulse and ``a`` chosen so that the acoustic energy through the hemisphere equals
  ``sigma E``::

      (2 pi R^2 / (rho c)) int p^2 dt = sigma E ,   R = r + sqrt(S / (2 pi))

  (``r`` listener distance from the housing surface, ``S`` radiating area).
* :class:`MeasuredPath`: a measured pressure-per-force transfer function, from an impulse
  response WAV [Pa/(N s) per sample value] or an FRF CSV ``f_Hz,re,im`` [Pa/N]. The pressure
  is the convolution of the actual contact forces with it.

The contact pulse of an impact is a half sine of duration ``t_c`` and area equal to the impact
impulse (REFERENCE §3.2): ``t_c = pi / (omega_c sqrt(1 - zeta_c^2))``, ``omega_c = sqrt(k/m)``,
``zeta_c = -ln e / sqrt(pi^2 + ln^2 e)``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataFileError, ParameterError

__all__ = [
    "RHO_C",
    "RESTITUTION_FLOOR",
    "contact_damping_ratio",
    "contact_duration_s",
    "pulse_spectrum",
    "pulse_integral",
    "ModalPath",
    "MeasuredPath",
    "build_path",
    "load_impulse_response_wav",
    "load_frf_csv",
    "hemisphere_radius_m",
]

RHO_C = 1.204 * 343.2
"""Characteristic impedance of air at 20 °C, 1013 hPa [Pa s/m] (rho = 1.204 kg/m^3, c = 343.2 m/s)."""

RESTITUTION_FLOOR = 0.05
"""Restitution below which the contact duration is evaluated at this value: a linear
spring-dashpot with ``e -> 0`` is critically damped and its contact time diverges."""


# --------------------------------------------------------------------------- contact pulse
def contact_damping_ratio(restitution: float) -> float:
    """Damping ratio of the linear spring-dashpot contact with restitution ``e`` (REFERENCE §3.2).

    ``zeta_c = -ln e / sqrt(pi^2 + ln^2 e)``; ``e`` is floored at :data:`RESTITUTION_FLOOR`.
    """
    e = min(max(float(restitution), RESTITUTION_FLOOR), 1.0)
    le = math.log(e)
    return -le / math.sqrt(math.pi**2 + le * le)


def contact_duration_s(mass_kg: float, stiffness_N_per_m: float, restitution: float) -> float:
    """Contact duration of a tooth impact [s] (REFERENCE §3.2).

    Parameters
    ----------
    mass_kg : float
        Effective mass on the line of action [kg].
    stiffness_N_per_m : float
        Mesh (contact) stiffness [N/m].
    restitution : float
        Coefficient of restitution (floored at :data:`RESTITUTION_FLOOR`).

    Returns
    -------
    float
        ``t_c = pi / (sqrt(k/m) sqrt(1 - zeta_c^2))`` [s]; 0.12 ms for k = 2e8 N/m, m = 0.3 kg, e = 1.
    """
    if not (mass_kg > 0 and stiffness_N_per_m > 0):
        raise ParameterError(
            f"contact needs mass_kg={mass_kg!r} > 0 and stiffness_N_per_m={stiffness_N_per_m!r} > 0"
        )
    wc = math.sqrt(stiffness_N_per_m / mass_kg)
    z = contact_damping_ratio(restitution)
    return math.pi / (wc * math.sqrt(1.0 - z * z))


def _phi(z: np.ndarray, tau: np.ndarray | float) -> np.ndarray:
    """(exp(z tau) - 1) / z, accurate for small |z tau|."""
    z = np.asarray(z, dtype=complex)
    zt = z * tau
    small = np.abs(zt) < 1e-6
    safe = np.where(small, 1.0, z)
    out = np.where(small, tau * (1.0 + 0.5 * zt + zt * zt / 6.0), (np.exp(zt) - 1.0) / safe)
    return out


def pulse_integral(tau, s, tc: float):
    """``I(tau; s) = int_0^tau f(u) exp(-s u) du`` of the unit-area half-sine contact pulse.

    ``f(u) = (pi / (2 t_c)) sin(pi u / t_c)`` on ``[0, t_c]``, zero outside; ``tau`` is clipped
    to ``[0, t_c]``. ``I(t_c; i omega)`` is the pulse spectrum, ``I(tau; s_k)`` gives the modal
    response during contact.

    Parameters
    ----------
    tau : float or ndarray
        Time since the start of the pulse [s].
    s : complex or ndarray
        Laplace variable [1/s] (broadcast against ``tau``).
    tc : float
        Pulse duration [s].
    """
    tau = np.clip(np.asarray(tau, dtype=float), 0.0, tc)
    s = np.asarray(s, dtype=complex)
    om = math.pi / tc
    a = 1j * om - s
    b = -(1j * om + s)
    return (math.pi / (2.0 * tc)) / 2j * (_phi(a, tau) - _phi(b, tau))


def pulse_spectrum(f_hz, tc: float) -> np.ndarray:
    """Fourier transform of the unit-area half-sine pulse of duration ``tc`` (1 at 0 Hz).

    Parameters
    ----------
    f_hz : float or ndarray
        Frequency [Hz].
    tc : float
        Pulse duration [s].
    """
    return pulse_integral(tc, 2j * math.pi * np.asarray(f_hz, dtype=float), tc)


def hemisphere_radius_m(distance_m: float, radiating_area_m2: float) -> float:
    """Radius of the hemisphere through the listener: ``r + sqrt(S / (2 pi))`` [m].

    Parameters
    ----------
    distance_m : float
        Listener distance ``r`` from the housing surface [m].
    radiating_area_m2 : float
        Radiating area ``S`` [m^2].

    Notes
    -----
    The housing is taken as a hemispherical radiator of area ``S``; the listener is at distance
    ``r`` from its surface, so the power spreads over a hemisphere of radius ``r + a``.
    """
    return float(distance_m) + math.sqrt(float(radiating_area_m2) / (2.0 * math.pi))


# --------------------------------------------------------------------------- modal path
@dataclass(frozen=True, eq=False)
class ModalPath:
    """Housing modes radiating a fraction of the impact energy.

    Parameters
    ----------
    freqs_hz, damping, participation : ndarray, shape (n_modes,)
        Natural frequencies [Hz], damping ratios and participations. The impulse response of
        mode k is ``w_k omega_k exp(-zeta_k omega_k t) sin(omega_dk t)``, so the peak of its
        FRF magnitude is about ``w_k / (2 zeta_k)``.
    radiation_efficiency : float
        Fraction sigma of the impact energy radiated as sound.
    distance_m, radiating_area_m2 : float
        Listener distance from the housing surface [m] and radiating area [m^2].
    rho_c : float
        Characteristic impedance of air [Pa s/m].
    """

    freqs_hz: np.ndarray
    damping: np.ndarray
    participation: np.ndarray
    radiation_efficiency: float
    distance_m: float
    radiating_area_m2: float
    rho_c: float = RHO_C

    kind = "modal"

    @property
    def poles(self) -> np.ndarray:
        """Complex poles ``s_k = -zeta omega + i omega sqrt(1 - zeta^2)`` [1/s]."""
        w = 2.0 * math.pi * self.freqs_hz
        return -self.damping * w + 1j * w * np.sqrt(1.0 - self.damping**2)

    @property
    def gains(self) -> np.ndarray:
        """``w_k omega_k`` [1/s]: scale of each mode's impulse response."""
        return self.participation * 2.0 * math.pi * self.freqs_hz

    @property
    def energy_to_pressure2(self) -> float:
        """``sigma rho c / (2 pi R^2)`` [Pa^2 s / J]: int p^2 dt per joule of impact energy."""
        r = hemisphere_radius_m(self.distance_m, self.radiating_area_m2)
        return self.radiation_efficiency * self.rho_c / (2.0 * math.pi * r * r)

    def shape_frf(self, f_hz) -> np.ndarray:
        """Transfer of the mode sum ``sum_k w_k omega_k omega_dk / ((i w + zeta_k w_k)^2 + w_dk^2)`` [1/s^0]."""
        s = 2j * math.pi * np.asarray(f_hz, dtype=float)[..., None]
        p = self.poles
        wd = p.imag
        return np.sum(self.gains * wd / ((s - p.real) ** 2 + wd**2), axis=-1)

    def _grid(self, tc: float) -> np.ndarray:
        """Frequency grid resolving every resonance and the pulse spectrum [Hz]."""
        fmax = min(max(4.0 * float(np.max(self.freqs_hz)), 10.0 / tc), 400e3)
        parts = [np.geomspace(0.5, fmax, 6000)]
        u = np.sinh(np.linspace(-6.0, 6.0, 1201))  # +-200 half-bandwidths, dense at the peak
        for f, z in zip(self.freqs_hz, self.damping):
            g = f * (1.0 + z * u)
            parts.append(g[(g > 0.5) & (g < fmax)])
        return np.unique(np.concatenate(parts))

    def shape_energy(self, tc: float, *, a_weighted: bool = False) -> float:
        """``int y^2 dt`` [1/s] of the response ``y`` to the unit-area pulse of duration ``tc``.

        ``2 int_0^inf |Y(f)|^2 df`` (Parseval) on a grid resolving every resonance; with
        ``a_weighted`` the integrand carries the A-weighting ``10^(A(f)/10)``.
        """
        from ..levels import a_weighting_db

        f = self._grid(tc)
        y2 = np.abs(self.shape_frf(f) * pulse_spectrum(f, tc)) ** 2
        if a_weighted:
            y2 = y2 * 10.0 ** (a_weighting_db(f) / 10.0)
        return float(2.0 * np.trapezoid(y2, f))

    def a_weighting_correction_db(self, tc: float) -> float:
        """A-weighted over unweighted energy of one impact's pressure pulse [dB]."""
        return 10.0 * math.log10(self.shape_energy(tc, a_weighted=True) / self.shape_energy(tc))

    def amplitudes(self, energy_J: np.ndarray, flank: np.ndarray, tc: float) -> np.ndarray:
        """Signed pulse amplitudes ``a_i`` so that ``int p_i^2 dt = sigma rho c E_i / (2 pi R^2)``.

        The sign is the flank (+1 drive, -1 back): the two flanks push the housing in
        opposite directions.
        """
        e = np.maximum(np.asarray(energy_J, dtype=float), 0.0)
        return np.sign(np.asarray(flank, dtype=float)) * np.sqrt(e * self.energy_to_pressure2 / self.shape_energy(tc))

    def describe(self) -> dict:
        """JSON-ready description."""
        return {
            "kind": "modal",
            "modes": [
                {"frequency_Hz": float(f), "damping_ratio": float(z), "participation": float(w)}
                for f, z, w in zip(self.freqs_hz, self.damping, self.participation)
            ],
            "radiation_efficiency": self.radiation_efficiency,
            "distance_m": self.distance_m,
            "radiating_area_m2": self.radiating_area_m2,
            "hemisphere_radius_m": hemisphere_radius_m(self.distance_m, self.radiating_area_m2),
            "rho_c_Pa_s_per_m": self.rho_c,
        }


# --------------------------------------------------------------------------- measured path
@dataclass(frozen=True, eq=False)
class MeasuredPath:
    """A measured pressure-per-force impulse response.

    Parameters
    ----------
    ir : ndarray, shape (n,)
        Impulse response samples [Pa/(N s)]: ``p(t) = int h(u) F(t - u) du``.
    fs : float
        Its sample rate [Hz].
    source : str
        File it came from.
    """

    ir: np.ndarray
    fs: float
    source: str

    kind = "measured"

    def resampled(self, fs: float) -> "MeasuredPath":
        """The same response at another sample rate (polyphase; values stay in Pa/(N s))."""
        if abs(fs - self.fs) < 1e-9:
            return self
        from fractions import Fraction

        from scipy import signal

        r = Fraction(fs).limit_denominator(1000) / Fraction(self.fs).limit_denominator(1000)
        h = signal.resample_poly(self.ir, r.numerator, r.denominator)
        return MeasuredPath(ir=h, fs=float(fs), source=self.source)

    def frf(self, f_hz) -> np.ndarray:
        """Transfer function [Pa/N] at ``f_hz`` (DFT of the response, ``H = (1/fs) sum h_n e^{-i w n/fs}``)."""
        n = 1 << int(math.ceil(math.log2(max(self.ir.size, 2) * 4)))
        h = np.fft.rfft(self.ir, n) / self.fs
        fg = np.fft.rfftfreq(n, 1.0 / self.fs)
        f = np.asarray(f_hz, dtype=float)
        return np.interp(f, fg, h.real, right=0.0) + 1j * np.interp(f, fg, h.imag, right=0.0)

    def pulse_energy(self, tc: float, *, a_weighted: bool = False) -> float:
        """``int p^2 dt`` [Pa^2 s / (N s)^2] for a unit-impulse half-sine pulse of duration ``tc``."""
        from ..levels import a_weighting_db

        n = 1 << int(math.ceil(math.log2(max(self.ir.size, 2) * 4)))
        f = np.fft.rfftfreq(n, 1.0 / self.fs)
        y2 = np.abs(self.frf(f) * pulse_spectrum(f, tc)) ** 2
        if a_weighted:
            with np.errstate(divide="ignore"):
                y2 = y2 * 10.0 ** (a_weighting_db(f) / 10.0)
        return float(2.0 * np.trapezoid(y2, f))

    def describe(self) -> dict:
        """JSON-ready description."""
        return {"kind": "measured", "source": self.source, "sample_rate_Hz": self.fs, "length": int(self.ir.size)}


def load_impulse_response_wav(path: str | Path) -> MeasuredPath:
    """Read a measured impulse response [Pa/(N s)] from a WAV file (first channel).

    Parameters
    ----------
    path : str or Path
        The WAV file; sample values are the response in Pa/(N s).

    Returns
    -------
    MeasuredPath

    Raises
    ------
    DataFileError
        The file is missing, unreadable, empty or holds non-finite samples.
    """
    import soundfile as sf

    p = Path(path)
    if not p.is_file():
        raise DataFileError(f"transfer_path.impulse_response_wav {str(p)!r} does not exist")
    try:
        data, fs = sf.read(str(p), dtype="float64", always_2d=True)
    except Exception as exc:  # soundfile raises its own LibsndfileError / RuntimeError
        raise DataFileError(f"impulse response {str(p)!r} is not a readable audio file: {exc}") from None
    if data.shape[0] < 2:
        raise DataFileError(f"impulse response {str(p)!r} has {data.shape[0]} samples; at least 2 needed")
    h = data[:, 0]
    if not np.all(np.isfinite(h)):
        raise DataFileError(f"impulse response {str(p)!r} holds non-finite samples")
    if not np.any(h):
        raise DataFileError(f"impulse response {str(p)!r} is all zeros")
    return MeasuredPath(ir=h, fs=float(fs), source=str(p))


def load_frf_csv(path: str | Path, *, fs: float) -> MeasuredPath:
    """Read a measured FRF [Pa/N] from a CSV ``f_Hz,re,im`` and turn it into an impulse response.

    The FRF is interpolated (real and imaginary parts, linearly) onto an FFT grid at sample rate
    ``fs``; above its last frequency the response is zero. Frequencies must increase strictly
    and start at or above 0 Hz.

    Parameters
    ----------
    path : str or Path
        The CSV file, header ``f_Hz,re,im``.
    fs : float
        Sample rate [Hz] of the impulse response built from it.

    Returns
    -------
    MeasuredPath

    Raises
    ------
    DataFileError
        Missing file, wrong header, a malformed line (named by its number), too few rows.
    """
    from .._files import read_text_file

    p = Path(path)
    text = read_text_file(p, "transfer_path.frf_csv")
    rows = list(csv.reader(text.splitlines()))
    if not rows or [c.strip() for c in rows[0]] != ["f_Hz", "re", "im"]:
        got = ",".join(rows[0]) if rows else "(empty file)"
        raise DataFileError(f"{p}: line 1 must be the header 'f_Hz,re,im', got {got!r}")
    vals = []
    for i, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != 3:
            raise DataFileError(f"{p}: line {i} has {len(row)} fields, expected 3 (f_Hz,re,im)")
        try:
            v = [float(c) for c in row]
        except ValueError:
            raise DataFileError(f"{p}: line {i} is not numeric: {','.join(row)!r}") from None
        if not all(math.isfinite(x) for x in v):
            raise DataFileError(f"{p}: line {i} holds a non-finite value")
        if v[0] < 0 or (vals and v[0] <= vals[-1][0]):
            raise DataFileError(f"{p}: line {i}: f_Hz={v[0]} must be >= 0 and increase strictly")
        vals.append(v)
    if len(vals) < 2:
        raise DataFileError(f"{p}: needs at least 2 data rows, got {len(vals)}")
    a = np.array(vals)
    f, h = a[:, 0], a[:, 1] + 1j * a[:, 2]
    df = float(np.min(np.diff(f)))
    n = int(min(max(1 << int(math.ceil(math.log2(fs / df))), 1024), 1 << 19))
    fg = np.fft.rfftfreq(n, 1.0 / fs)
    inside = fg <= f[-1]
    hg = np.where(inside, np.interp(fg, f, h.real) + 1j * np.interp(fg, f, h.imag), 0.0)
    hg[0] = hg[0].real  # a real impulse response has a real DC value
    if n % 2 == 0:
        hg[-1] = hg[-1].real
    ir = np.fft.irfft(hg, n) * fs
    return MeasuredPath(ir=ir, fs=float(fs), source=str(p))


def build_path(tp_cfg, *, fs: float):
    """The transfer path of a ``TransferPathConfig``: measured (IR WAV or FRF CSV) or modal.

    Parameters
    ----------
    tp_cfg : rattlediag.config.TransferPathConfig
        The ``[transfer_path]`` table.
    fs : float
        Sample rate [Hz] the path will be used at.

    Returns
    -------
    ModalPath or MeasuredPath
    """
    if tp_cfg.impulse_response_wav and tp_cfg.frf_csv:
        raise ParameterError("transfer_path: give impulse_response_wav or frf_csv, not both")
    if tp_cfg.impulse_response_wav:
        return load_impulse_response_wav(tp_cfg.impulse_response_wav).resampled(fs)
    if tp_cfg.frf_csv:
        return load_frf_csv(tp_cfg.frf_csv, fs=fs)
    if not tp_cfg.modes:
        raise ParameterError("transfer_path.modes is empty: give at least one mode or a measured path")
    return ModalPath(
        freqs_hz=np.array([m.frequency_Hz for m in tp_cfg.modes], dtype=float),
        damping=np.array([m.damping_ratio for m in tp_cfg.modes], dtype=float),
        participation=np.array([m.participation for m in tp_cfg.modes], dtype=float),
        radiation_efficiency=float(tp_cfg.radiation_efficiency),
        distance_m=float(tp_cfg.distance_m),
        radiating_area_m2=float(tp_cfg.radiating_area_m2),
        rho_c=RHO_C,
    )
