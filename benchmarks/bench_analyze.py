"""Benchmark of `rattlediag analyze`: speed on a 2-minute 16 kHz recording, memory for one hour at 48 kHz.

Run:  .venv/bin/python benchmarks/bench_analyze.py              (both parts; the hour in a subprocess)
      .venv/bin/python benchmarks/bench_analyze.py --no-hour    (speed only)
      .venv/bin/python benchmarks/bench_analyze.py --hour-only  (memory only)

Part 1 writes a 2-minute 16 kHz float WAV (idle with a slow speed drift, rattle, combustion
noise), warms up the JIT on a short file, then times the whole analysis (display spectrogram,
tacholess rpm, order spectrum and rpm-order map, Vold-Kalman order levels, rattle features
and decision) from the file, and its stages one by one.  Baselines measured in the same run:
reading the file alone; the tacholess estimator alone (on the pipeline's 4 kHz signal, and
handed the 16 kHz signal, which it decimates in blocks itself); the Vold-Kalman orders solved
one by one (one banded factorisation per order, as before) against all orders in one
factorisation; the crank angle as a float64 array against the chunk-wise evaluated one.

Part 2 writes a one-hour 48 kHz PCM_16 WAV in blocks (345 MB on disk, in a temporary folder,
deleted afterwards) and analyses it, once with tracemalloc on (peak of traced allocations,
numpy arrays included) and once without (the process's peak resident set, VmHWM), each in a
fresh process.  Target: under 500 MB for the whole process.

Every figure is printed with the 1-minute load average of the (shared, 2-core) machine.
"""

from __future__ import annotations

import argparse
import math
import os
import resource
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

import numpy as np


def _write_two_minutes(path: Path, fs: float = 16000.0, duration_s: float = 120.0) -> None:
    from rattlediag.analysis.io import write_wav
    from rattlediag.testing.synth import engine_signal

    s = engine_signal(fs=fs, duration_s=duration_s, rpm=(780.0, 860.0), rattle_Pa=0.3, combustion_Pa=0.05,
                      seed=1)
    write_wav(path, s.p, fs)


def _analyze(path: Path):
    from rattlediag.analysis.io import open_signal
    from rattlediag.analysis.pipeline import analyze_source

    return analyze_source(open_signal(path))


def _load() -> str:
    return f"load {os.getloadavg()[0]:.2f}"


def _best_of(fn, n: int = 3) -> float:
    best = math.inf
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def speed(folder: Path) -> None:
    from rattlediag.analysis._blocks import Decimator
    from rattlediag.analysis.io import read_signal
    from rattlediag.analysis.rpm import estimate_rpm

    warm = folder / "warm.wav"
    from rattlediag.analysis.io import write_wav
    from rattlediag.testing.synth import engine_signal

    write_wav(warm, engine_signal(fs=16000.0, duration_s=3.0, rpm=800.0, rattle_Pa=0.3, seed=0).p, 16000.0)
    _analyze(warm)  # JIT compile (or load the numba cache)

    f = folder / "two_minutes.wav"
    _write_two_minutes(f)
    dur = 120.0
    t_read = _best_of(lambda: read_signal(f))
    t_all = _best_of(lambda: _analyze(f))
    res = _analyze(f)
    x, fs = read_signal(f)
    xl = Decimator(fs, 4)(x)
    t_rpm_low = _best_of(lambda: estimate_rpm(xl, fs / 4))
    t_rpm_full = _best_of(lambda: estimate_rpm(x, fs), n=1)
    print(f"== analysis of a 2-minute 16 kHz recording (best of 3; {_load()}) ==")
    print(f"read file only               {t_read:8.3f} s")
    print(f"whole analysis               {t_all:8.3f} s   {dur / t_all:7.1f} x real time  (target >= 100)")
    stages = _stages(f)
    for name, sec in stages.items():
        print(f"  {name:27s}{sec:8.3f} s   {100 * sec / sum(stages.values()):5.1f} % of the stages")
    print(f"  tacholess rpm at 4 kHz     {t_rpm_low:8.3f} s   ({dur / t_rpm_low:.0f} x real time; "
          f"{100 * t_rpm_low / t_all:.0f} % of the analysis)")
    print(f"  tacholess rpm from 16 kHz  {t_rpm_full:8.3f} s   (the estimator decimates in blocks itself)")
    print(f"  analysis / file read       {t_all / t_read:8.1f}")
    _vk_and_theta_baselines(res, xl, fs / 4)
    print(f"  result: rpm median {res.track.summary()['median']:.1f}, rattle {res.verdict.detected}, "
          f"{len(res.orders)} order lines  ({_load()})")


def _stages(f: Path) -> dict:
    """Best-of-3 time of each stage of analyze_source (the same calls, one after the other)."""
    from rattlediag.analysis import pipeline as P
    from rattlediag.analysis.io import open_signal
    from rattlediag.config import AnalysisConfig

    acfg = AnalysisConfig()
    layout = P.EngineLayout()
    best: dict = {}

    def timed(name, fn):
        t0 = time.perf_counter()
        out = fn()
        best[name] = min(best.get(name, math.inf), time.perf_counter() - t0)
        return out

    for _ in range(3):
        src = open_signal(f)
        plan = P._plan(src, 0, None, P.SpeedSource(), acfg)
        ps = timed("pass 1 (levels, decimate)", lambda: P._stream(
            src, plan, acfg, weighting="Z", loudness=False, block_frames=1 << 17, max_display_frames=1200,
            progress=None))
        track, reliable, _ = timed("tacholess speed", lambda: P._speed_track(
            ps, plan, P.SpeedSource(), layout, acfg, None))
        timed("pass 2 (impact bands)", lambda: P._stream_bands(src, plan, ps, block_frames=1 << 17, progress=None))
        out = timed("rattle features, verdict", lambda: P._rattle_stage(ps, plan, track, reliable, layout, acfg=acfg))
        th, r_low = out[3], out[4]
        timed("orders (spectrum, VK)", lambda: P._order_stage(
            ps, plan, track, th, r_low, layout, orders_vk=None, vk_bandwidth_orders=acfg.vk_bandwidth_orders,
            vk_bandwidth_hz=None))
    return best


def _vk_and_theta_baselines(res, xl, fs_low: float) -> None:
    """The order stage's time and memory savings against the way it was done before (same run)."""
    from rattlediag.analysis.orders import vold_kalman_amplitude, vold_kalman_amplitudes
    from rattlediag.analysis.rpm import CrankAngleOnSamples, RpmOnSamples, crank_angle_uniform

    xl = np.asarray(xl, dtype=np.float32)
    n = xl.size
    th = CrankAngleOnSamples(res.track, n, fs_low)
    r = RpmOnSamples(res.track, n, fs_low)
    kw = dict(step=8, segment_s=60.0, bandwidth_orders=0.25, rpm=r)
    t_one = _best_of(lambda: [vold_kalman_amplitude(xl, fs_low, th, o, **kw) for o in (2.0, 4.0)])
    t_all = _best_of(lambda: vold_kalman_amplitudes(xl, fs_low, th, (2.0, 4.0), **kw))
    a1 = [vold_kalman_amplitude(xl, fs_low, th, o, **kw) for o in (2.0, 4.0)]
    a2 = vold_kalman_amplitudes(xl, fs_low, th, (2.0, 4.0), **kw)
    same = all(np.array_equal(u, v) for u, v in zip(a1, a2))
    print(f"  VK orders 2, 4 one by one  {t_one:8.3f} s   (baseline)")
    print(f"  VK orders 2, 4 together    {t_all:8.3f} s   {t_one / t_all:.2f} x faster, identical: {same}")
    t_arr = _best_of(lambda: crank_angle_uniform(res.track, n, fs_low, with_rpm=False))
    t_lazy = _best_of(lambda: CrankAngleOnSamples(res.track, n, fs_low))
    arr, _ = crank_angle_uniform(res.track, n, fs_low, with_rpm=False)
    print(f"  crank angle as an array    {t_arr:8.3f} s   {arr.nbytes / 1e6:6.1f} MB held (baseline)")
    print(f"  crank angle chunk-wise     {t_lazy:8.3f} s   {8 * min(n, 3 << 18) / 1e6:6.1f} MB at most "
          f"(3 cached chunks of 2**18; one hour at 4 kHz: 6.3 MB instead of 115 MB), identical: "
          f"{np.array_equal(np.asarray(th), arr)}")


def _write_hour(path: Path, fs: int = 48000, duration_s: float = 3600.0, block_s: float = 10.0) -> None:
    import soundfile as sf

    rng = np.random.default_rng(0)
    n_block = int(block_s * fs)
    n_total = int(duration_s * fs)
    rpm = 800.0
    with sf.SoundFile(str(path), "w", samplerate=fs, channels=1, subtype="PCM_16", format="WAV") as out:
        for a in range(0, n_total, n_block):
            t = (a + np.arange(min(n_block, n_total - a))) / fs
            th = 2 * np.pi * rpm / 60 * t
            x = 0.2 * np.cos(2 * th) + 0.1 * np.cos(4 * th + 1) + 0.02 * rng.standard_normal(t.size)
            imp = np.zeros(t.size)
            k = np.flatnonzero(np.diff(np.floor(2 * th / (2 * np.pi) + 0.3)) > 0)
            imp[k] = 1.0
            ring = np.exp(-np.arange(400) / 60.0) * np.sin(2 * np.pi * 3000 * np.arange(400) / fs)
            x += 0.3 * np.convolve(imp, ring)[: t.size]
            out.write((x / 2).astype(np.float32))


def _peak_rss_mb() -> float:
    """High-water resident set of this process [MB]: VmHWM (Linux; fresh after exec), else ru_maxrss."""
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return float(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def memory(folder: Path, *, trace: bool = True) -> None:
    f = folder / "one_hour.wav"
    t0 = time.perf_counter()
    _write_hour(f)
    t_write = time.perf_counter() - t0
    from rattlediag.analysis.io import write_wav
    from rattlediag.testing.synth import engine_signal

    warm = folder / "warm_hour.wav"
    write_wav(warm, engine_signal(fs=48000.0, duration_s=3.0, rpm=800.0, seed=0).p, 48000.0)
    _analyze(warm)  # libraries and JIT loaded before the baseline is read
    rss0 = _peak_rss_mb()
    if trace:
        tracemalloc.start()
    t0 = time.perf_counter()
    res = _analyze(f)
    t_an = time.perf_counter() - t0
    rss = _peak_rss_mb()
    if trace:
        _cur, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        print("== one hour at 48 kHz (PCM_16 WAV, %.0f MB on disk, written in %.0f s), tracemalloc on; %s =="
              % (f.stat().st_size / 1e6, t_write, _load()))
        print(f"analysis time                {t_an:8.1f} s   {3600 / t_an:7.1f} x real time")
        print(f"peak traced allocations      {peak / 1e6:8.1f} MB  (the whole signal as float64 would be "
              f"{3600 * 48000 * 8 / 1e6:.0f} MB)")
        print(f"peak resident set (VmHWM)    {rss:8.1f} MB  (includes tracemalloc's own bookkeeping)")
    else:
        print(f"== the same, tracemalloc off; {_load()} ==")
        print(f"analysis time                {t_an:8.1f} s   {3600 / t_an:7.1f} x real time")
        print(f"peak resident set (VmHWM)    {rss:8.1f} MB  (target < 500 MB; before: {rss0:.1f} MB = interpreter, "
              f"libraries, JIT, a 3 s warm-up; so {rss - rss0:.0f} MB for the hour)")
    print(f"  result: rpm median {res.track.summary()['median']:.1f}, duration {res.duration_s:.0f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-hour", action="store_true", help="skip the one-hour memory part")
    ap.add_argument("--hour-only", action="store_true", help="only the one-hour memory part (in this process)")
    ap.add_argument("--no-trace", action="store_true", help="with --hour-only: without tracemalloc (clean RSS)")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        if args.hour_only:
            memory(Path(d), trace=not args.no_trace)
            return 0
        speed(Path(d))
    if not args.no_hour:
        # fresh processes, so that the resident-set figures are the analysis's own
        import subprocess

        sys.stdout.flush()
        rc = subprocess.call([sys.executable, __file__, "--hour-only"])
        return rc or subprocess.call([sys.executable, __file__, "--hour-only", "--no-trace"])
    return 0


if __name__ == "__main__":
    sys.exit(main())
