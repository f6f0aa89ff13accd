"""How impulsive engine noise is in the impact band: real recordings against the project's synthetic engines.

Run:  .venv/bin/python benchmarks/engine_impulsiveness.py [--n 10]

For each signal, the 1-8 kHz band envelope (the impact band of ``analyze``: band-pass, square, 400 Hz low-pass, root,
at about 4 kHz; the upper edge at 0.4 fs below 20 kHz sampling) and the 50th, 90th, 99th and 99.9th percentiles of
it in dB over its 10th.  A real idle engine's envelope is nearly that of Gaussian noise; combustion bursts that stand
far out of their floor are what the impact detector may take for impacts.  Signals: every real engine recording in
``../shared/data/real`` (skipped when absent), ``testing.synth.random_case`` negatives (the training's synthetic
engines), ``testing.synth.engine_signal`` with its defaults (the detector tests' engine), and the render's engine
noise (``EngineNoise`` of the default configuration, 2 x 6 s at 16 kHz) at 600-1200 rpm, periodic (every scatter 0,
the render before session 7) and with its default cycle-to-cycle scatter and wander (docs/physics.md#engine-noise-scatter).

Session 5: real recordings 9-12 dB at the 99th percentile; random_case 26-37 dB before its floor was raised to 1-4x
the combustion RMS, 10-18 dB after; engine_signal's default 33 dB; the render's engine noise 23 dB
(docs/physics.md#rattle-features).
"""

from __future__ import annotations

import argparse
import numpy as np

PERCENTILES = (10, 50, 90, 99, 99.9)


def spread_dB(x: np.ndarray, fs: float) -> np.ndarray:
    """Percentiles 50/90/99/99.9 of the 1-8 kHz envelope in dB over its 10th (the first 0.2 s dropped)."""
    from scipy.signal import butter, sosfilt

    hi = min(7900.0, 0.4 * fs)
    b = sosfilt(butter(4, [1000.0, hi], btype="band", fs=fs, output="sos"), x)
    e2 = sosfilt(butter(2, 400.0, fs=fs, output="sos"), b * b)
    q = max(1, int(fs // 4000))
    e = np.sqrt(np.maximum(e2[::q], 1e-30))[int(0.2 * fs / q):]
    p = np.percentile(e, PERCENTILES)
    return 20.0 * np.log10(p[1:] / p[0])


def _row(name: str, v: np.ndarray) -> str:
    return f"{name:42s} " + "  ".join(f"{x:5.1f}" for x in v)


def main(argv=None) -> int:
    import soundfile as sf

    from rattlediag.testing.synth import engine_signal, random_case
    from rattlediag.testing.training import shared_real_dir

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10, help="random_case negatives")
    a = ap.parse_args(argv)
    print(f"{'signal':42s}   p50    p90    p99  p99.9   [dB over the 10th percentile of the 1-8 kHz envelope]")
    real = shared_real_dir()
    files = sorted((real / "antberg_engine").glob("*.wav")) + [real / "rigsofrods_diesel" / "default_diesel_idle.wav",
                                                              real / "ansys_runup" / "accel_with_rpm.wav"]
    for f in files:
        if f.exists():
            x, fs = sf.read(str(f), always_2d=True)
            print(_row(f"real: {f.name}", spread_dB(x[:, 0], fs)))
    r = np.array([spread_dB(c.p, c.fs) for c in (random_case(s, rattle=False) for s in range(300000, 300000 + a.n))])
    print(_row(f"random_case negatives (n={a.n}), median", np.median(r, axis=0)))
    print(_row("random_case negatives, largest p99 case", r[np.argmax(r[:, 2])]))
    s = engine_signal(fs=16000.0, duration_s=4.0, rpm=800.0, combustion_Pa=0.05, seed=21)
    print(_row("engine_signal (defaults, 800 rpm)", spread_dB(s.p, s.fs)))
    from rattlediag import config
    from rattlediag.synthesis.engine_noise import EngineNoise, EngineScatter, engine_noise_for

    # the render's engine noise itself (what `render` mixes; the rattle of a render with engine noise now rides
    # the wandering crank, so "render minus the same render without engine noise" would keep rattle residue)
    cfg = config.default()
    for rpm in (600.0, 800.0, 1000.0, 1200.0):
        spec = engine_noise_for(cfg, speed_rpm=rpm)
        for name, sc in (("periodic", EngineScatter.none()), ("scatter", EngineScatter())):
            v = [spread_dB(EngineNoise(spec, fs=16000.0, seed=seed, scatter=sc).block(96000), 16000.0) for seed in (3, 4)]
            print(_row(f"render engine noise {rpm:.0f} rpm, {name}", np.mean(v, axis=0)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
