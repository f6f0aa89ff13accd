"""Does a synchronous average over the firing periods separate faint rattle from the real backgrounds' own locked sound?

Cases of ``benchmarks/eval_verdict_real.py`` (:func:`make_case`), tuning seeds only (never the judge's 910000+), and
the real files of ``../shared/data/real/expected.json`` with their arguments.  Every case is analysed by
``rattlediag.analyze`` (no flags) and the impact band's inputs (the envelope, the crank angle) are taken where the
pipeline hands them to ``rattle_features``, as ``benchmarks/detection_limits.py`` does.  Each unclipped positive is
also analysed as its background alone, at the same gain and sample rate.  On every case with a reliable speed it
computes :func:`rattlediag.analysis.synchronous.locked_excess` of

- ``level``: the envelope over its median;
- ``rise``: its 1 ms onset rise (:func:`rattlediag.analysis.synchronous.onset_rise`), the onset-sharpened envelope;
- ``sharp``: the envelope with each firing period's 8 ms circular moving average removed (``highpass_s``), the part
  of the average sharper than a combustion burst,

and reports, per statistic:

- the paired view: how often the mix's ``z`` exceeds its own background's (and by more than 3), among all paired
  positives and among those the verdict misses (the rattle that single-impact detection cannot hear);
- the unpaired view, which is all a detector has: AUC of the positives (and of the missed ones) against every
  negative with a reliable speed (raw backgrounds, commanded ticks, sparse impacts, the backgrounds alone, the real
  files), and the negatives' spread (10th-90th percentile);
- whether it adds to the shipped verdict: a logistic model of [logit(probability), signed log1p(z)] against
  logit(probability) alone, fitted in 5-fold cross-validation (5 splits), recall at the verdict's own false positives
  and at twice that many.

Figures are in docs/physics.md#synchronous-average.

``--training`` takes the cases of the training generator instead (:func:`rattlediag.testing.training.real_case`: the
project's own rattle rendered along the real recordings' speed, 4 s excerpts, label "rattle in half of the periods"),
seeds ``--seed`` .. ``--seed + 7 n``, with no background-alone pairs.

    python benchmarks/sync_average.py [--seed 500000] [--n 40] [--no-real] [--training]
"""

from __future__ import annotations

import argparse
import math
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

FIRING_ORDER = 2.0  # the analysis assumes four cylinders, four strokes (no flags)


def statistics(c: dict) -> dict:
    """``locked_excess(...).z`` of the captured inputs ``c`` for the three signals."""
    from rattlediag.analysis.synchronous import locked_excess, onset_rise

    env, th, fs = np.asarray(c["env"], float), np.asarray(c["th"], float), c["fs_env"]
    m = min(env.size, th.size)
    env, th = env[:m], th[:m]
    med = float(np.median(env)) or 1.0
    return dict(level=locked_excess(env / med, fs, th, FIRING_ORDER).z,
                rise=locked_excess(onset_rise(env, fs) / med, fs, th, FIRING_ORDER).z,
                sharp=locked_excess(env / med, fs, th, FIRING_ORDER, highpass_s=8e-3).z)


def auc(pos, neg) -> float:
    """Probability that a positive scores over a negative (ties count half)."""
    p, n = np.asarray(pos, float), np.asarray(neg, float)
    if not p.size or not n.size:
        return float("nan")
    return float((np.sum(p[:, None] > n[None]) + 0.5 * np.sum(p[:, None] == n[None])) / (p.size * n.size))


def _logistic(X: np.ndarray, y: np.ndarray, ridge: float = 1e-2) -> np.ndarray:
    """Weights (with the bias last) of a ridge-penalised logistic regression."""
    from scipy.optimize import minimize

    A = np.column_stack([X, np.ones(len(X))])

    def loss(w):
        s = A @ w
        return float(np.sum(np.logaddexp(0.0, s) - y * s) + ridge * np.sum(w[:-1] ** 2))

    def grad(w):
        g = A.T @ (1.0 / (1.0 + np.exp(-(A @ w))) - y)
        g[:-1] += 2 * ridge * w[:-1]
        return g

    return minimize(loss, np.zeros(A.shape[1]), jac=grad, method="L-BFGS-B").x


def cv_recall(X: np.ndarray, y: np.ndarray, n_fp: int, folds: int = 5, splits: int = 5) -> float:
    """Mean recall at ``n_fp`` false positives of a logistic model of ``X``, scored out of fold."""
    out = []
    for seed in range(splits):
        fold = np.random.default_rng(seed).integers(0, folds, y.size)
        s = np.zeros(y.size)
        for f in range(folds):
            w = _logistic(X[fold != f], y[fold != f])
            s[fold == f] = np.column_stack([X[fold == f], np.ones(np.sum(fold == f))]) @ w
        thr = np.sort(s[y == 0])[::-1][min(n_fp, int(np.sum(y == 0)) - 1)]
        out.append(float(np.mean(s[y == 1] > thr)))
    return float(np.mean(out))


def main(argv=None) -> int:
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=500000)
    ap.add_argument("--n", type=int, default=40, help="cases per family")
    ap.add_argument("--no-real", action="store_true", help="leave out the real files of expected.json")
    ap.add_argument("--training", action="store_true", help="cases of testing.training.real_case instead")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import eval_verdict_real as E

    if a.seed < 500000 or a.seed + 1000 * len(E.FAMILIES) + a.n >= 910000:
        print("error: tuning seeds are 500000.. below the judge's 910000+ (benchmarks/eval_verdict_real.py)",
              file=sys.stderr)
        return 2
    import json

    from scipy.signal import resample_poly

    import rattlediag
    from rattlediag.analysis import pipeline as P

    cap: dict = {}
    features = P.rattle_features

    def spy(inp, th, rpm_env, **kw):  # the impact band's inputs (the first call; a lower band's comes second)
        if "env" not in cap:
            cap.update(env=np.asarray(inp.env, np.float32), fs_env=inp.fs_env, th=np.asarray(th[:], float))
        return features(inp, th, rpm_env, **kw)

    P.rattle_features = spy
    tmp = Path(tempfile.mkdtemp())

    def run(x, fs, path=None, args=()):
        if path is None:  # as the judge writes its cases (16-bit PCM); the training's in float, as they are
            import soundfile as sf

            if a.training:
                sf.write(str(tmp / "c.wav"), np.asarray(x, np.float32), int(fs), subtype="FLOAT")
            else:
                E.write_wav(tmp / "c.wav", x, fs)
            path = tmp / "c.wav"
        cap.clear()
        kw: dict = {}
        it = list(args)
        while it:
            key, val = it.pop(0).lstrip("-").replace("-", "_"), it.pop(0)
            kw.update({"fs": float(val)} if key == "sample_rate" else {key: val})
        d = rattlediag.analyze(str(path), **kw).to_dict()
        if "env" not in cap:
            return None
        return dict(stats=statistics(cap), det=bool(d["rattle"]["detected"]), prob=float(d["rattle"]["probability"]),
                    reliable=bool(d["rpm"].get("reliable")), reason=d["rattle"].get("reason"))

    rows = []
    if a.training:
        from rattlediag.testing.training import real_case

        for seed in range(a.seed, a.seed + 7 * a.n):
            x, fs, label, group = real_case(seed)
            r = run(x, fs)
            if r is not None:
                rows.append(dict(r, fam=("rattle_" if label else "none_") + group, seed=seed, y=int(bool(label))))
    bgs = [] if a.training else E.load_backgrounds()
    for fam in () if a.training else E.FAMILIES:
        for i in range(a.n):
            seed = a.seed + 1000 * E.FAMILIES.index(fam) + i
            c = E.make_case(fam, seed, bgs)
            p = c["params"]
            r = run(c["x"], c["fs"])
            if r is None:
                continue
            r.update(fam=fam, seed=seed, y=int(c["y"]))
            if c["y"] == 1 and not p["clipped"]:
                fs_in = int(next(b["fs"] for b in bgs if b["name"] == p["background"]))
                fs_out = int(p["fs_out"])
                g = math.gcd(fs_in, fs_out)

                def to_out(y):
                    return y if fs_out == fs_in else resample_poly(y, fs_out // g, fs_in // g)

                y = to_out(c["background"] + c["added"])
                b = run(float(np.dot(c["x"], y) / np.dot(y, y)) * to_out(c["background"]), fs_out)
                if b is not None:
                    rows.append(dict(b, fam="alone", seed=seed, y=0))
                    r["bg"] = b
            rows.append(r)
    if not a.no_real and E.REAL.is_dir():
        for e in json.load(open(E.REAL / "expected.json"))["files"]:
            r = run(None, None, E.REAL / e["path"], e.get("args", []))
            if r is not None:
                rows.append(dict(r, fam="real", seed=0, y=0))
    rel = [r for r in rows if r["reliable"]]
    y = np.array([r["y"] for r in rel])
    det = np.array([r["det"] for r in rel])
    p = np.clip([r["prob"] for r in rel], 1e-4, 1 - 1e-4)
    lg = np.log(p / (1 - p))
    n_fp = int(np.sum(det & (y == 0)))
    pos = [r for r in rel if r["y"] == 1]
    paired = [r for r in pos if r.get("bg") and r["bg"]["reliable"]]
    missed = [r for r in paired if not r["det"]]
    print(f"seeds {a.seed}.. ({a.n} per family); reliable speed: {len(rel)} of {len(rows)} cases, {len(pos)} positives "
          f"({int(np.sum(det & (y == 1)))} found), {int(np.sum(y == 0))} negatives ({n_fp} called rattle); "
          f"paired with a reliable background alone: {len(paired)} ({len(missed)} missed)")
    base = cv_recall(lg[:, None], y, n_fp)
    base2 = cv_recall(lg[:, None], y, 2 * n_fp)
    print(f"verdict alone (cv logistic of its logit): recall {base:.3f} at {n_fp} false positives, "
          f"{base2:.3f} at {2 * n_fp}")
    for k in ("level", "rise", "sharp"):
        z = np.array([r["stats"][k] for r in rel])
        neg = z[y == 0]
        up = [r["stats"][k] - r["bg"]["stats"][k] for r in paired]
        upm = [r["stats"][k] - r["bg"]["stats"][k] for r in missed]
        X = np.column_stack([lg, np.sign(z) * np.log1p(np.abs(z))])
        print(f"{k:5s} paired: mix over its background {sum(u > 0 for u in up)}/{len(up)} (by > 3: "
              f"{sum(u > 3 for u in up)}), missed {sum(u > 0 for u in upm)}/{len(upm)} (by > 3: {sum(u > 3 for u in upm)})"
              f" | unpaired AUC {auc(z[y == 1], neg):.2f}, missed {auc([r['stats'][k] for r in pos if not r['det']], neg):.2f};"
              f" negatives z p10..p90 {np.percentile(neg, 10):.1f}..{np.percentile(neg, 90):.1f}"
              f" | with the verdict: recall {cv_recall(X, y, n_fp):.3f} / {cv_recall(X, y, 2 * n_fp):.3f}")
    print("z by family (median, reliable speed): " + ", ".join(
        f"{f} {np.median([r['stats']['level'] for r in rel if r['fam'] == f]):.1f}"
        for f in dict.fromkeys(r["fam"] for r in rel)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
