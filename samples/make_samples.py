"""Make samples/measured_pressure_trace.csv, a measured-style cylinder-pressure trace.

It is produced by rattlediag's own engine model, not measured: the indicator
diagram of the four-cylinder reference engine (samples/car_diesel_4cyl.toml,
REFERENCE §4.2) on a 0.5 deg grid, with the corners rounded the way a real
combustion and valve timing round them (a moving average over +-6 deg, applied
periodically) and seeded white noise of 0.03 bar standard deviation, as a
pressure transducer would add.  Angles 0..719.5 deg (0 = gas-exchange TDC,
360 = firing TDC), absolute pressure in bar.

Run from the repository root:  python samples/make_samples.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rattlediag import config
from rattlediag.engine import CycleParams, Geometry, indicator_pressure, write_pressure_trace

HERE = Path(__file__).resolve().parent
STEP_DEG = 0.5
SMOOTH_DEG = 6.0
NOISE_BAR = 0.03
SEED = 2024


def main() -> Path:
    e = config.load(HERE / "car_diesel_4cyl.toml").engine
    g, p = Geometry.from_config(e), CycleParams.from_config(e)
    deg = np.arange(0.0, 720.0, STEP_DEG)
    pres = indicator_pressure(np.radians(deg), g, p)
    half = int(round(SMOOTH_DEG / STEP_DEG))
    kernel = np.ones(2 * half + 1) / (2 * half + 1)
    padded = np.concatenate([pres[-half:], pres, pres[:half]])
    smooth = np.convolve(padded, kernel, mode="valid")
    rng = np.random.default_rng(SEED)
    noisy = smooth + NOISE_BAR * 1e5 * rng.standard_normal(smooth.size)
    noisy = np.maximum(noisy, 0.1e5)  # an absolute pressure stays positive
    return write_pressure_trace(HERE / "measured_pressure_trace.csv", np.radians(deg), noisy)


if __name__ == "__main__":
    print(main())
