"""Measured cylinder-pressure traces (CSV ``crank_angle_deg,pressure_bar``).

A trace replaces the model pressure of the indicator diagram: the same trace
is used for every cylinder, shifted by its firing angle.  The crank angle is
that of the cylinder, 0 = gas-exchange TDC, firing TDC at 360 deg (four-stroke;
a two-stroke trace covers 0..360 with firing TDC at 0).  Pressures are absolute
[bar].

Rules for a valid trace (each violation raises
:class:`~rattlediag.errors.DataFileError` naming the file and line):

- a header line ``crank_angle_deg,pressure_bar`` (blank lines and lines
  starting with ``#`` are ignored);
- two numeric, finite columns on every data line;
- angles strictly increasing, inside [0, cycle] (cycle = 720 or 360 deg);
- pressures > 0 bar (absolute) and below 1000 bar;
- the trace covers the cycle: no gap between consecutive angles, including the
  wrap from the last angle to the first plus one cycle, exceeds
  :data:`MAX_GAP_DEG`.

A point at exactly the cycle end (720 deg) duplicates the one at 0 and is
dropped.  Between samples the pressure is interpolated linearly (periodically).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import read_text_file
from ..errors import DataFileError
from ..units import BAR

__all__ = ["PressureTrace", "read_pressure_trace", "write_pressure_trace", "MAX_GAP_DEG", "HEADER"]

MAX_GAP_DEG = 5.0
"""Largest allowed spacing between trace samples [deg]."""

HEADER = ("crank_angle_deg", "pressure_bar")
"""Column names of a trace file."""

_P_MAX_BAR = 1000.0


@dataclass(frozen=True, eq=False)
class PressureTrace:
    """A cylinder-pressure trace over one cycle.

    Attributes
    ----------
    theta_rad : ndarray
        Crank angle of the cylinder [rad], increasing, in [0, cycle).
    pressure_Pa : ndarray
        Absolute pressure [Pa].
    cycle_rad : float
        Length of the cycle [rad] (4π or 2π).
    source : str
        File the trace came from ('' if built in memory).
    """

    theta_rad: np.ndarray
    pressure_Pa: np.ndarray
    cycle_rad: float
    source: str = ""

    def pressure(self, psi):
        """Pressure [Pa] at cylinder angles ``psi`` [rad] (periodic linear interpolation).

        Parameters
        ----------
        psi : array_like
            Crank angle of the cylinder [rad], any range (taken modulo the cycle).
        """
        return np.interp(np.mod(np.asarray(psi, dtype=float), self.cycle_rad), self.theta_rad,
                         self.pressure_Pa, period=self.cycle_rad)


def _fail(path, lineno: int | None, msg: str):
    where = f"{path}" + (f", line {lineno}" if lineno is not None else "")
    raise DataFileError(f"pressure trace {where}: {msg}")


def read_pressure_trace(path: str | Path, *, strokes: int = 4) -> PressureTrace:
    """Read and validate a pressure trace CSV.

    Parameters
    ----------
    path : str or Path
        CSV file with columns ``crank_angle_deg,pressure_bar``.
    strokes : {4, 2}
        Cycle length 720 deg (four-stroke) or 360 deg (two-stroke).

    Returns
    -------
    PressureTrace

    Raises
    ------
    DataFileError
        Missing or unreadable file, malformed line (file and line named),
        angles not increasing or outside the cycle, non-positive pressure, or
        a trace that does not cover the cycle.
    """
    p = Path(path)
    cycle_deg = 720.0 if strokes == 4 else 360.0
    text = read_text_file(p, "pressure trace")
    angles: list[float] = []
    press: list[float] = []
    lines: list[int] = []
    header_seen = False
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        cols = [c.strip() for c in line.split(",")]
        if not header_seen:
            if tuple(c.lower() for c in cols) != HEADER:
                _fail(p, lineno, f"expected the header 'crank_angle_deg,pressure_bar', got {line!r}")
            header_seen = True
            continue
        if len(cols) != 2:
            _fail(p, lineno, f"expected 2 columns (crank_angle_deg,pressure_bar), got {len(cols)}: {line!r}")
        try:
            a, pb = float(cols[0]), float(cols[1])
        except ValueError:
            _fail(p, lineno, f"not a number: {line!r}")
        if not (math.isfinite(a) and math.isfinite(pb)):
            _fail(p, lineno, f"non-finite value: {line!r}")
        if not 0.0 <= a <= cycle_deg:
            _fail(p, lineno, f"crank_angle_deg={a:g} is outside 0..{cycle_deg:g}")
        if not 0.0 < pb < _P_MAX_BAR:
            _fail(p, lineno, f"pressure_bar={pb:g} must be an absolute pressure in (0, {_P_MAX_BAR:g}) bar")
        if angles and a <= angles[-1]:
            _fail(p, lineno, f"crank_angle_deg={a:g} does not increase (previous {angles[-1]:g})")
        angles.append(a)
        press.append(pb)
        lines.append(lineno)
    if not header_seen:
        _fail(p, None, "empty file: expected the header 'crank_angle_deg,pressure_bar' and data lines")
    if len(angles) < 8:
        _fail(p, None, f"only {len(angles)} data lines; a trace needs at least 8 covering 0..{cycle_deg:g} deg")
    if angles[-1] == cycle_deg and angles[0] == 0.0:
        angles.pop(), press.pop(), lines.pop()
    a = np.asarray(angles)
    gaps = np.diff(np.concatenate([a, [a[0] + cycle_deg]]))
    k = int(np.argmax(gaps))
    if gaps[k] > MAX_GAP_DEG:
        if k == a.size - 1:
            _fail(
                p, lines[k],
                f"the trace does not cover the cycle 0..{cycle_deg:g} deg: it ends at {a[-1]:g} and starts at "
                f"{a[0]:g} (gap {gaps[k]:g} deg > {MAX_GAP_DEG:g})",
            )
        _fail(p, lines[k + 1], f"gap of {gaps[k]:g} deg before crank_angle_deg={a[k + 1]:g} "
                               f"(at most {MAX_GAP_DEG:g} deg)")
    return PressureTrace(np.radians(a), np.asarray(press) * BAR, math.radians(cycle_deg), str(p))


def write_pressure_trace(path: str | Path, theta_rad, pressure_Pa) -> Path:
    """Write a trace CSV atomically (angles in deg, pressures in bar, full precision).

    Parameters
    ----------
    path : str or Path
        Output file (never a registered input file).
    theta_rad : array_like
        Crank angle of the cylinder [rad], increasing, in [0, cycle].
    pressure_Pa : array_like
        Absolute pressure [Pa].

    Returns
    -------
    Path
        The file written.
    """
    from .._files import write_csv

    th = np.degrees(np.asarray(theta_rad, dtype=float))
    pb = np.asarray(pressure_Pa, dtype=float) / BAR
    return write_csv(path, HEADER, zip(th.tolist(), pb.tolist()))
