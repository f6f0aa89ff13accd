"""The prewhitening's background spectrum: frame length, zero padding and percentile, compared in one run.

Two sets of cases.  (1) A rattle train in every firing period over white noise (``tests/test_timing_scatter.py``'s
``_case("rattle", snr, seed)``, 8 s at 16 kHz, 800 rpm): the rattle fills the record and a background fitted to too
many of its ring-downs cancels them; analyze's impact count with the speed given.  (2) The cases of
``benchmarks/detector_stages.py`` (``eval_verdict_real.py``'s rattle, ticks, sparse impulses or nothing added to
excerpts of the real idle recordings; tuning seeds only, never the judge's 910000+): per family the impacts the
detector keeps and how many match a true impact within 3 ms.  Every variant is run on the same signals; "plain" is
``analysis.prewhiten_ms = 0``.  Figures are in docs/physics.md#rattle-features.

    python benchmarks/whiten_background.py [--seed 500100] [--n 8] [--families single,double,...]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

FAMILIES = ("single", "double", "chatter", "tick_firing", "tick_cycle", "sparse", "raw")
# (label, frame [s], zero padding factor, window, percentile); "16ms_rect" is the session-7 background
VARIANTS = (("16ms_rect", 0.016, 1, "rect", 25.0), ("8ms_nopad", 0.008, 1, "rect", 25.0),
            ("8ms_rect", 0.008, 2, "rect", 25.0), ("8ms_tukey.1", 0.008, 2, "tukey0.1", 25.0),
            ("8ms_hann", 0.008, 2, "hann", 25.0), ("12ms_rect", 0.012, 2, "rect", 25.0))
"""The first is analyze's background (WHITEN_FRAME_S 16 ms, rectangular, unpadded); the others are the measured
alternatives: 8 ms frames unpadded (at 44.1-48 kHz the frame is twice the 4 ms predictor, and the unpadded
transform wraps lag k onto n - k), or with each frame's mean removed, a taper and zero padding to twice its length
(the inverse transform is then the frame's linear autocorrelation at every lag)."""


def _variant(base, pad: int, window: str):
    """A :class:`~rattlediag.analysis.pipeline.BackgroundSpectrum` whose frames are mean-removed, tapered by
    ``window`` ("rect", "hann", "tukey<alpha>") and transformed zero-padded to ``pad`` times their length."""
    from scipy.signal.windows import tukey

    class Variant(base):
        def __init__(self, n: int):
            super().__init__(n)
            self.frame, self.n = self.n, pad * self.n
            self.sum = np.zeros(self.n // 2 + 1)
            m = self.frame
            self.w = (np.hanning(m) if window == "hann" else tukey(m, float(window[5:])) if window.startswith("tukey")
                      else np.ones(m))

        def update(self, x):
            m = self.frame
            if m < 4 or x.size < m:
                return
            fr = np.lib.stride_tricks.sliding_window_view(x, m)[:: m // 2]
            X = np.fft.rfft((fr - fr.mean(axis=1, keepdims=True)) * self.w, n=self.n, axis=1)
            pw = X.real**2 + X.imag**2
            import rattlediag.analysis.pipeline as P

            k = int(round(P.WHITEN_PERCENTILE / 100.0 * (pw.shape[0] - 1)))
            self.sum += np.partition(pw, k, axis=0)[k] * pw.shape[0]
            self.frames += pw.shape[0]

    return Variant if (pad, window) != (1, "rect") else base


def main(argv=None) -> int:
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=500100)
    ap.add_argument("--n", type=int, default=8, help="cases per family")
    ap.add_argument("--families", default=",".join(FAMILIES))
    a = ap.parse_args(argv)
    if a.seed + a.n > 910000:
        print("error: seeds 910000+ are the judge's (benchmarks/eval_verdict_real.py), not for tuning", file=sys.stderr)
        return 2
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here))
    sys.path.insert(0, str(here.parent / "tests"))
    import eval_verdict_real as E
    from bench_onsets import _match as _hits  # detections within a tolerance of a true impact
    from test_timing_scatter import FS, RPM, _case

    import rattlediag.analysis.pipeline as P
    from rattlediag import config
    from rattlediag.analysis import rattle as R
    from rattlediag.analysis.pipeline import SpeedSource, analyze_array

    kept: dict = {}
    stages = R.impact_stages

    def spy(inp, f):
        out = stages(inp, f)
        ev, ex, ab = out
        keep = ab & R.ringing_subbands(ex) if ex is not None else ab
        kept["s"] = ev[keep] / inp.fs_env
        return out

    R.impact_stages = spy
    off = config.replace(config.default(), "analysis.prewhiten_ms", 0.0).analysis
    bs = P.BackgroundSpectrum
    saved = (P.WHITEN_FRAME_S, P.WHITEN_PERCENTILE)

    def each(run):
        """``[plain] + [run() under each variant]``."""
        out = [run(off)]
        for _, frame, pad, window, pct in VARIANTS:
            P.WHITEN_FRAME_S, P.WHITEN_PERCENTILE = frame, pct
            P.BackgroundSpectrum = _variant(bs, pad, window)
            try:
                out.append(run(None))
            finally:
                P.WHITEN_FRAME_S, P.WHITEN_PERCENTILE = saved
                P.BackgroundSpectrum = bs
        return out

    labels = ["plain"] + [v[0] for v in VARIANTS]
    print("rattle train over white noise (tests/test_timing_scatter.py _case): impacts found")
    print(f"{'snr seed':10s} " + " ".join(f"{s:>10s}" for s in labels))
    for snr in (15.0, 25.0, 40.0):
        for seed in (4, 5, 6):
            x, _ = _case("rattle", snr, seed)
            row = each(lambda acfg: analyze_array(x, FS, speed=SpeedSource(rpm=RPM), with_orders=False,
                                                  acfg=acfg).features.n_impacts)
            print(f"{snr:4.0f} {seed:5d} " + " ".join(f"{v:10d}" for v in row), flush=True)

    bgs = E.load_backgrounds()
    print(f"\nreal idle backgrounds, cases {a.seed}..{a.seed + a.n - 1} per family: kept (matching within 3 ms)")
    print(f"{'family':12s} {'true':>6s} " + " ".join(f"{s:>13s}" for s in labels))
    for fam in a.families.split(","):
        tot = np.zeros((1 + len(VARIANTS), 2))
        n_true = 0
        for s in range(a.seed, a.seed + a.n):
            c = E.make_case(fam, s, bgs)
            t = np.sort(np.asarray(c["times"], dtype=float))
            n_true += t.size

            def run(acfg):
                analyze_array(c["x"], c["fs"], acfg=acfg)
                return kept["s"].size, _hits(kept["s"], t, 3e-3)

            tot += np.array(each(run), dtype=float)
        print(f"{fam:12s} {n_true:6d} " + " ".join(f"{k:6.0f} ({m:4.0f})" for k, m in tot), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
