"""Benchmark: ``predict`` over 25 speeds on the default configuration (goal: under 30 s on 2 cores).

Measured in the same run:

* serial baseline: the 25 operating points one after another in this process (``n_jobs=1``);
* parallel: joblib's process pool on 2 workers (``n_jobs=2``), worker start-up included;
* the command line end to end: ``rattlediag predict --speeds 650:950:12.5 --json`` in a fresh process
  (interpreter start, imports, numba cache load, workers).

The JIT is warmed up first. Optional: ``--driveline N`` also times N driveline points serially.
Run from the repository root::

    .venv/bin/python benchmarks/bench_predict.py
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import numpy as np


def main() -> None:
    from rattlediag import config, prediction

    ap = argparse.ArgumentParser()
    ap.add_argument("--driveline", type=int, default=0, help="also time this many driveline points")
    a = ap.parse_args()
    cfg = config.default()
    speeds = list(np.linspace(650.0, 950.0, 25))
    prediction.predict(cfg, speeds_rpm=[800.0], n_jobs=1)  # warm-up: JIT / cache load

    t = time.perf_counter()
    serial = prediction.predict(cfg, speeds_rpm=speeds, n_jobs=1)
    t_serial = time.perf_counter() - t
    t = time.perf_counter()
    par = prediction.predict(cfg, speeds_rpm=speeds, n_jobs=2)
    t_par = time.perf_counter() - t
    assert [p.level_dBA for p in par.points] == [p.level_dBA for p in serial.points]

    exe = Path(sys.executable).with_name("rattlediag")
    t = time.perf_counter()
    subprocess.run([str(exe), "predict", "--speeds", "650:950:12.5", "--json"], check=True, capture_output=True)
    t_cli = time.perf_counter() - t

    print("predict, default configuration (impact model), 25 speeds 650..950 rpm")
    print(f"  serial baseline (n_jobs=1):           {t_serial:7.2f} s")
    print(f"  parallel (n_jobs=2, loky processes):  {t_par:7.2f} s   speed-up {t_serial / t_par:4.2f} x")
    print(f"  CLI end to end (fresh process):       {t_cli:7.2f} s   (goal < 30 s)")
    if a.driveline:
        t = time.perf_counter()
        prediction.predict(cfg, speeds_rpm=speeds[: a.driveline], model="driveline", n_jobs=1)
        dt = time.perf_counter() - t
        print(f"  driveline model, {a.driveline} point(s) serial: {dt:7.2f} s ({dt / a.driveline:.2f} s per point)")


if __name__ == "__main__":
    main()
