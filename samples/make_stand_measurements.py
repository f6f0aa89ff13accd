"""Make ``stand_measurements.csv``: synthetic stand data for ``rattlediag calibrate``.

No real stand data are available (REFERENCE §7), so this script plays the stand: it runs the
impact model on the embedded default configuration at seven idle speeds and three drag torques,
and "measures" each level as

    level_dBA = K_TRUE_SLOPE * log10(P_R / 1e-12 W) + K_TRUE_OFFSET + N(0, NOISE_DB)

with the seeded scatter below. ``rattlediag calibrate samples/stand_measurements.csv -o cal.toml``
should recover about k = 9 dB/decade and K = -5 dB with residuals of about 0.5 dB RMS.

Run from the repository root::

    .venv/bin/python samples/make_stand_measurements.py
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

K_TRUE_SLOPE = 9.0
K_TRUE_OFFSET = -5.0
NOISE_DB = 0.5
SEED = 2024
SPEEDS_RPM = (650.0, 700.0, 750.0, 800.0, 850.0, 900.0, 950.0)
DRAG_TORQUES_NM = (0.01, 0.02, 0.04)


def main() -> int:
    from rattlediag import config
    from rattlediag._files import write_csv
    from rattlediag.models import impact

    rng = np.random.default_rng(SEED)
    base = config.default()
    rows = []
    for drag in DRAG_TORQUES_NM:
        cfg = config.replace(base, "loose_gears.0.drag_torque_Nm", drag)
        for s in SPEEDS_RPM:
            r = impact.simulate(cfg, speed_rpm=s)
            p = r.params
            pr = float(r.rattle_power_W or 0.0)
            if pr <= 0:
                continue
            lv = K_TRUE_SLOPE * math.log10(pr / 1e-12) + K_TRUE_OFFSET + rng.normal(0.0, NOISE_DB)
            rows.append([s, drag, p.C_M, p.C_s, p.gamma, p.eta, p.restitution, p.m2_kg, p.X1_m,
                         p.omega_rad_s / (2 * math.pi), pr, round(lv, 2)])
    out = Path(__file__).resolve().parent / "stand_measurements.csv"
    write_csv(out, ["speed_rpm", "drag_torque_Nm", "C_M", "C_s", "gamma", "eta", "restitution", "mass_kg",
                    "amplitude_m", "frequency_Hz", "rattle_power_W", "level_dBA"], rows)
    print(f"wrote {out}: {len(rows)} operating points", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
