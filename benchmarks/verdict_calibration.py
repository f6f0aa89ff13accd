"""The verdict's calibration before and after, on the same features (docs/physics.md#verdict-calibration).

Run:  .venv/bin/python benchmarks/verdict_calibration.py --seed 600000 --n 60 [--jobs 2] [--features F.pkl]
      .venv/bin/python benchmarks/verdict_calibration.py --cache TRAINING_CACHE.pkl   (the training held-out)

Cases of the judge's generator (``eval_verdict_real.make_case``, tuning seeds 500000-909999 only: the script refuses
the judge's 910000+), written as 16-bit WAV and analysed as the judge does (``rattlediag.analyze``, no flags); the
feature objects are kept (``--features``: saved, and reused when the file exists), so both probabilities come from
the same analysis: *before* = the pooled ``RULE_RATES`` and the model as fitted, *after* = the shipped
``CALIBRATION``.  With ``--cache`` (a ``rattlediag.testing.training --cache`` file) the training held-out cases are
scored the same way.  Prints Brier, ECE, recall and precision, the reliability table (ten bins) before/after and the
mean probability per reason; fails if a decision differs (the calibration never changes one).
"""

from __future__ import annotations

import argparse
import collections
import pickle
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
JUDGE_SEEDS = 910000
"""First seed of the judge's own cases: never used here."""


def one_case(family: str, seed: int, folder: str) -> dict:
    """Generate, write and analyse one tuning case; the features and speed information the verdict needs."""
    sys.path.insert(0, str(HERE))
    import eval_verdict_real as J

    import rattlediag

    c = J.make_case(family, seed, J._backgrounds_cached())
    p = Path(folder) / f"{family}_{seed}.wav"
    J.write_wav(p, c["x"], c["fs"])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = rattlediag.analyze(str(p)).analysis
    p.unlink()
    est = float(np.median(r.track.rpm)) if r.track is not None and r.track.source == "estimated" else None
    free = r.extra.get("speed_free") or (None, None)
    return dict(family=family, seed=seed, y=c["y"], feat=r.features,
                rel=(bool(r.extra.get("speed_reliable")), est, free[0], free[1]))


def tuning_cases(seed: int, n: int, jobs: int) -> list:
    """``n`` cases per family of the judge's generator from ``seed`` (seed + 1000 family + i, as the judge)."""
    sys.path.insert(0, str(HERE))
    import eval_verdict_real as J
    from joblib import Parallel, delayed

    if seed < 500000 or seed + 1000 * len(J.FAMILIES) + n > JUDGE_SEEDS:
        raise SystemExit("error: tuning seeds are 500000-909999 (the judge's 910000+ are never tuned on)")
    with tempfile.TemporaryDirectory(prefix="verdict_calibration_") as tmp:
        jobs_ = [delayed(one_case)(f, seed + 1000 * i + k, tmp) for k in range(n) for i, f in enumerate(J.FAMILIES)]
        return Parallel(n_jobs=jobs, batch_size=1)(jobs_)


def reliability(y: np.ndarray, p: np.ndarray) -> list:
    """Ten equal bins: (bin, n, mean p, fraction rattle)."""
    out = []
    for lo in np.arange(10) / 10.0:
        k = (p >= lo) & (p < lo + 0.1 + (1e-9 if lo >= 0.9 else 0.0))
        out.append((f"{lo:.1f}-{lo + 0.1:.1f}", int(k.sum()), float(p[k].mean()) if k.any() else None,
                    float(y[k].mean()) if k.any() else None))
    return out


def compare(name: str, y, feats, rel) -> None:
    """Print the before/after figures of one set of cases."""
    from rattlediag.analysis import _rattle_model as M
    from rattlediag.testing import training as T

    y = np.asarray(y, dtype=bool)
    vb = T._verdicts(feats, rel, None, None, getattr(M, "RULE_RATES", {}))
    va = T._verdicts(feats, rel, None, None, None)
    if any(a.detected != b.detected for a, b in zip(va, vb)):
        raise SystemExit("error: the calibration changed a decision")
    rb, ra = T.report(y, vb), T.report(y, va)
    print(f"### {name}: n={y.size}, rattle {y.mean():.3f}")
    for tag, r in (("before", rb), ("after", ra)):
        print(f"{tag:6s}: Brier {r['brier']:.4f}  ECE {r['ece']:.3f}  recall {r['recall']:.3f}  "
              f"precision {r['precision']:.3f}")
    print("| p | n before | mean p | rattle | n after | mean p | rattle |\n|---|---|---|---|---|---|---|")
    fmt = lambda v: "-" if v is None else f"{v:.2f}"  # noqa: E731
    for (b, n1, p1, f1), (_, n2, p2, f2) in zip(reliability(y, np.array([v.probability for v in vb])),
                                                reliability(y, np.array([v.probability for v in va]))):
        print(f"| {b} | {n1} | {fmt(p1)} | {fmt(f1)} | {n2} | {fmt(p2)} | {fmt(f2)} |")
    by = collections.defaultdict(list)
    for i, v in enumerate(va):
        by[v.reason].append(i)
    print("per reason (n, rattle, mean p before -> after): " + "; ".join(
        f"{r} {len(ix)}, {y[ix].mean():.2f}, {np.mean([vb[i].probability for i in ix]):.3f} -> "
        f"{np.mean([va[i].probability for i in ix]):.3f}" for r, ix in sorted(by.items(), key=lambda kv: -len(kv[1]))))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=None, help="first tuning seed (500000-909999)")
    ap.add_argument("--n", type=int, default=60, help="cases per family")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--features", type=Path, default=None, help="pickle of the tuning cases' features (reused)")
    ap.add_argument("--cache", type=Path, default=None, help="a training --cache file: score its held-out part")
    a = ap.parse_args(argv)
    if a.cache:
        with open(a.cache, "rb") as fh:
            _, (_, yt, _, relt, featst) = pickle.load(fh)
        compare(f"training held-out ({a.cache.name})", yt, featst, relt)
    if a.seed is not None:
        if a.features and a.features.exists():
            with open(a.features, "rb") as fh:
                rows = pickle.load(fh)
        else:
            rows = tuning_cases(a.seed, a.n, a.jobs)
            if a.features:
                with open(a.features, "wb") as fh:
                    pickle.dump(rows, fh)
        rows = [r for r in rows if r["feat"] is not None]
        compare(f"judge's generator, tuning seeds {a.seed}.., {a.n} per family", [r["y"] for r in rows],
                [r["feat"] for r in rows], [r["rel"] for r in rows])
    return 0


if __name__ == "__main__":
    sys.exit(main())
