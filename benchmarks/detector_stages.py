"""Impact detector on real idle backgrounds with known impacts added: with and without prewhitening.

Cases of ``benchmarks/eval_verdict_real.py`` (:func:`make_case`: rattle, ticks, sparse impulses or nothing added to
excerpts of the real recordings in ``../shared/data/real/``); tuning seeds only (never the judge's 910000+).  For each
family, the impacts the detector keeps (:func:`rattlediag.analysis.rattle.impacts` with the crank angle: candidates
that start abruptly and ring the sub-bands, or fall straight through them as through a shaft/bearing stage and do not
repeat with the firing) and how many of them match a true impact within 3 ms, without prewhitening (``analysis.prewhiten_ms = 0``) and with the default.
Figures are in docs/physics.md#rattle-features.

    python benchmarks/detector_stages.py [--seed 500100] [--n 8]
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

FAMILIES = ("single", "double", "chatter", "tick_firing", "tick_cycle", "sparse", "raw")


def main(argv=None) -> int:
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=500100)
    ap.add_argument("--n", type=int, default=8, help="cases per family")
    a = ap.parse_args(argv)
    if a.seed >= 910000:
        print("error: seeds 910000+ are the judge's (benchmarks/eval_verdict_real.py), not for tuning", file=sys.stderr)
        return 2
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import eval_verdict_real as E
    from bench_onsets import _match as _hits  # detections within a tolerance of a true impact

    from rattlediag import config
    from rattlediag.analysis import rattle as R
    from rattlediag.analysis.pipeline import analyze_array

    kept: dict = {}
    impacts = R.impacts

    def spy(inp, f, theta_env=None, **layout):
        out = impacts(inp, f, theta_env, **layout)
        if theta_env is not None:  # the impacts of the verdict's features (with the crank angle)
            kept["s"] = out / inp.fs_env
        return out

    R.impacts = spy
    off = config.replace(config.default(), "analysis.prewhiten_ms", 0.0).analysis
    bgs = E.load_backgrounds()
    print(f"cases {a.seed}..{a.seed + a.n - 1} per family; kept impacts (matching a true one within 3 ms)")
    print(f"{'family':12s} {'true':>6s} {'plain':>14s} {'prewhitened':>14s}")
    for fam in FAMILIES:
        tot = np.zeros(5)
        for s in range(a.seed, a.seed + a.n):
            c = E.make_case(fam, s, bgs)
            t = np.sort(np.asarray(c["times"], dtype=float))
            analyze_array(c["x"], c["fs"], acfg=off)
            k0 = kept["s"]
            analyze_array(c["x"], c["fs"])
            k1 = kept["s"]
            tot += [t.size, k0.size, _hits(k0, t, 3e-3), k1.size, _hits(k1, t, 3e-3)]
        print(f"{fam:12s} {tot[0]:6.0f} {tot[1]:6.0f} ({tot[2]:5.0f}) {tot[3]:6.0f} ({tot[4]:5.0f})", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
