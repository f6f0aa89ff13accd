"""The tacholess speed on the real engine recordings under a phone's domain (robustness sweep).

Every real engine recording in ../shared/data/real (the six antberg clips, the rigsofrods diesel idle, the ansys
run-up) is put through domain transforms a phone-class recording shows (REFERENCE.md §9): resampling to 8, 16 and
22.05 kHz; at 16 kHz a small microphone's high-pass (2nd order, 100/200/300 Hz), clipping 2 and 6 dB over full scale,
an automatic gain's slow level modulation (+-6 dB at 0.3-0.7 Hz), white noise at 20/10/0 dB SNR, and all of them
together ("phone").  The transforms do not change the speed, so the truth is the untransformed file's:

* antberg audio_train_1 / audio_test_1 and the rigsofrods idle: the expected.json ranges (median speed inside);
* the four higher-speed antberg ramps: their order lines (``calibrate_rpm.order_line_speed`` at 48 kHz), per frame;
* the ansys run-up: its rpm channel, per frame.

A track is *right* when the median speed is in the range (ranges) or the median frame error is within 5 % (order
lines, rpm channel).  Reported per transform: right, wrong-and-reliable (the case that must not happen),
right-but-unreliable (a right speed the estimator does not trust) and wrong-and-unreliable (honest).

Run:  .venv/bin/python benchmarks/rpm_domain.py                       (this tree)
      .venv/bin/python benchmarks/rpm_domain.py --against /tmp/main   (also a baseline source tree, e.g. a
                                                                       ``git archive main`` export, in the same run)
      .venv/bin/python benchmarks/rpm_domain.py -v                    (one line per case)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
from fractions import Fraction
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
REAL = REPO.parent / "shared" / "data" / "real"
TOL = 0.05
ANSYS_SCALE = 4821.4287  # PROVENANCE.md: ch1 (normalised to +-1) times 4821.4287 is rpm

TRANSFORMS = ("native", "rs8k", "rs16k", "rs22k", "hp100", "hp200", "hp300", "clip2dB", "clip6dB", "agc",
              "snr20", "snr10", "snr0", "phone")


def _resample(x, fs, fs2):
    from scipy.signal import resample_poly

    if fs2 == fs:
        return x
    fr = Fraction(int(round(fs2 * 100)), int(round(fs * 100))).limit_denominator(2000)
    return resample_poly(x, fr.numerator, fr.denominator)


def _clip(x, over_db):
    y = x / (np.max(np.abs(x)) + 1e-30) * 10 ** (over_db / 20)  # peak over_db over full scale
    return np.clip(y, -1.0, 1.0)


def transform(x, fs, name, seed=0):
    """``x`` (at ``fs``) through the domain transform ``name``; returns (y, fs_y)."""
    from scipy.signal import butter, sosfilt

    rng = np.random.default_rng(seed)
    if name == "native":
        return x, fs
    if name.startswith("rs"):
        fs2 = {"rs8k": 8000.0, "rs16k": 16000.0, "rs22k": 22050.0}[name]
        return _resample(x, fs, fs2), fs2
    y, f2 = _resample(x, fs, 16000.0), 16000.0  # the rest: a phone's 16 kHz
    t = np.arange(y.size) / f2

    def hp(y, fc):
        return sosfilt(butter(2, fc, btype="high", fs=f2, output="sos"), y)

    def agc(y):
        f_m = rng.uniform(0.3, 0.7)
        return y * 10 ** (6.0 * np.sin(2 * np.pi * f_m * t + rng.uniform(0, 2 * np.pi)) / 20)

    def noise(y, snr):
        return y + np.std(y) * 10 ** (-snr / 20) * rng.standard_normal(y.size)

    if name.startswith("hp"):
        return hp(y, float(name[2:])), f2
    if name.startswith("clip"):
        return _clip(y, float(name[4:-2])), f2
    if name == "agc":
        return agc(y), f2
    if name.startswith("snr"):
        return noise(y, float(name[3:])), f2
    if name == "phone":
        return _clip(noise(agc(hp(y, 200.0)), 20.0), 3.0), f2
    raise ValueError(name)


def recordings():
    """(name, x, fs, truth) with truth ("range", lo, hi) or ("track", t, rpm)."""
    sys.path.insert(0, str(REPO / "benchmarks"))
    from calibrate_rpm import order_line_speed

    from rattlediag.analysis.io import read_signal

    exp = {e["path"]: e for e in json.loads((REAL / "expected.json").read_text())["files"]}
    out = []
    for nm in ("audio_train_1_rec.wav", "audio_test_1_rec.wav"):
        x, fs = read_signal(REAL / "antberg_engine" / nm)
        lo, hi = exp[f"antberg_engine/{nm}"]["rpm"]
        out.append((f"antberg {nm[:-8]}", x, fs, ("range", lo, hi)))
    for nm in ("audio_train_127_rec.wav", "audio_test_42_rec.wav", "audio_test_49_rec.wav", "audio_train_78_rec.wav"):
        x, fs = read_signal(REAL / "antberg_engine" / nm)
        t, r = order_line_speed(x, fs)
        out.append((f"antberg {nm[:-8]}", x, fs, ("track", t, r)))
    x, fs = read_signal(REAL / "rigsofrods_diesel" / "default_diesel_idle.wav")
    lo, hi = exp["rigsofrods_diesel/default_diesel_idle.wav"]["rpm"]
    out.append(("rigsofrods idle", x, fs, ("range", lo, hi)))
    f = REAL / "ansys_runup" / "accel_with_rpm.wav"
    x, fs = read_signal(f, channel=0)
    r, _ = read_signal(f, channel=1)
    out.append(("ansys run-up", x, fs, ("track", np.arange(r.size) / fs, r * ANSYS_SCALE)))
    return out


def judge(tr, truth):
    """(right, error) of a track against the truth (see the module docstring)."""
    if truth[0] == "range":
        med = float(np.median(tr.rpm))
        return bool(truth[1] <= med <= truth[2]), med / (0.5 * (truth[1] + truth[2])) - 1
    ratio = tr.rpm / np.interp(tr.times_s, truth[1], truth[2])
    err = float(np.median(np.abs(ratio - 1)))
    return bool(err <= TOL), float(np.median(ratio) - 1)


def sweep(verbose=False):
    from rattlediag.analysis._blocks import Decimator, decimation_factor
    from rattlediag.analysis.rpm import estimate_rpm

    rows = []
    for name, x, fs, truth in recordings():
        for k, tname in enumerate(TRANSFORMS):
            y, f2 = transform(x, fs, tname, seed=k)
            q = decimation_factor(f2)
            tr = estimate_rpm(Decimator(f2, q)(y), f2 / q)
            right, err = judge(tr, truth)
            rows.append({"rec": name, "transform": tname, "right": right, "reliable": bool(tr.reliable),
                         "median_rpm": float(np.median(tr.rpm)), "err": err,
                         "confidence": float(tr.details["track_confidence"])})
            if verbose:
                print(f"  {name:22s} {tname:8s} {rows[-1]['median_rpm']:7.0f} rpm  err {err:+.3f}  "
                      f"conf {rows[-1]['confidence']:.2f}  {'right' if right else 'WRONG'}"
                      f"{' reliable' if tr.reliable else ''}", file=sys.stderr, flush=True)
    return rows


def table(rows, label):
    print(f"\n{label}")
    print(f"| transform | right | wrong & reliable | right & unreliable | wrong & unreliable |")
    print("|---|---|---|---|---|")
    tot = np.zeros(4, int)
    for tname in TRANSFORMS:
        rr = [r for r in rows if r["transform"] == tname]
        c = np.array([sum(r["right"] for r in rr), sum((not r["right"]) and r["reliable"] for r in rr),
                      sum(r["right"] and not r["reliable"] for r in rr),
                      sum((not r["right"]) and not r["reliable"] for r in rr)])
        tot += c
        wr = ", ".join(f"{r['rec']} {r['median_rpm']:.0f}" for r in rr if not r["right"] and r["reliable"])
        print(f"| {tname} | {c[0]}/{len(rr)} | {c[1]}{' (' + wr + ')' if wr else ''} | {c[2]} | {c[3]} |")
    print(f"| all | {tot[0]}/{len(rows)} | {tot[1]} | {tot[2]} | {tot[3]} |")
    return tot


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--against", help="baseline source tree (its src/ is put first on PYTHONPATH), same run")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON (used for --against)")
    ap.add_argument("-v", "--verbose", action="store_true")
    a = ap.parse_args(argv)
    if not REAL.is_dir():
        print(f"error: {REAL} not found", file=sys.stderr)
        return 2
    if a.json:
        json.dump(sweep(a.verbose), sys.stdout)
        return 0
    base = None
    if a.against:
        src = Path(a.against).resolve() / "src"
        if not (src / "rattlediag").is_dir():
            print(f"error: {src}/rattlediag not found", file=sys.stderr)
            return 2
        env = dict(os.environ, PYTHONPATH=str(src))
        out = subprocess.run([sys.executable, __file__, "--json"] + (["-v"] if a.verbose else []), env=env,
                             check=True, stdout=subprocess.PIPE, text=True).stdout
        base = json.loads(out)
    import rattlediag

    rows = sweep(a.verbose)
    if base is not None:
        table(base, f"baseline ({a.against})")
    table(rows, f"this tree ({Path(rattlediag.__file__).parents[1]})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
