"""The verdict's rules on real backgrounds with known impulses added: before and after a change of the rules.

Cases of ``benchmarks/eval_verdict_real.py`` (:func:`make_case`: rattle, ticks, sparse impulses or nothing added to
excerpts of the real recordings in ``../shared/data/real/``, written as the judge writes them, 16-bit); tuning seeds
only (never the judge's 910000+).  Each case is analysed once (``analyze_array``); its features are then classified
twice in the same run: with the rules as shipped, and as before session 10 (no rule for impulses of some cylinders
only, ``camshaft_tick``; ``--before session9``: the tick rule through one narrow line
only, without its branch for a scatter shown below a free flight's at a repeating level, ``timing_scatter_p``; no
rule for a tick once per engine cycle, ``once_per_cycle_tick``; session 8's comparison, the periodicity rules before
``impact_rate_p`` and ``two_per_period_p``, with ``--before session8``).  Per family: detected, and the reasons.  The real files
of ``data/real/expected.json`` (and the CWRU ones with ``--rpm 1797``) are classified both ways too.  The verdicts
of the rules use the shipped rule rates (detection does not depend on them: a rule never detects).
Figures are in docs/physics.md#rattle-features.

    python benchmarks/verdict_rules.py [--seed 500300] [--n 40] [--jobs 2] [--no-real]
"""

from __future__ import annotations

import argparse
import collections
import json
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
FAMILIES = ("single", "double", "chatter", "raw", "tick_firing", "tick_cycle", "sparse", "tick_firing_stage",
            "tick_cycle_stage")
"""The judge's families, and its ticks heard through a multi-mode housing behind a shaft/bearing stage ("_stage": the
rattle's housing model, ``housing_ir`` with a 300-700 Hz stage, in place of the one narrow line; the session-8 review's
cases)."""


def _case(job):
    fam, seed = job
    sys.path.insert(0, str(HERE))
    import eval_verdict_real as ev

    from rattlediag.analysis.pipeline import analyze_array

    if fam.endswith("_stage"):
        def stage_ir(rng, fs, length_s=0.1):
            return ev.housing_ir(rng, fs, stage=(rng.uniform(300, 700), rng.uniform(0.05, 0.2)))

        saved, ev.tick_ir = ev.tick_ir, stage_ir
        try:
            c = ev.make_case(fam[: -len("_stage")], seed, ev._backgrounds_cached())
        finally:
            ev.tick_ir = saved
    else:
        c = ev.make_case(fam, seed, ev._backgrounds_cached())
    x = np.round(np.clip(c["x"], -1.0, 1.0 - 1.0 / 32768) * 32768) / 32768  # the judge's 16-bit WAV
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        r = analyze_array(x, c["fs"])
    return fam, _keep(r)


def _keep(r):
    t = r.track
    est = float(np.median(t.rpm)) if t is not None and t.source == "estimated" and t.rpm.size else None
    return dict(feat=r.features, reliable=bool(r.extra.get("speed_reliable", False)), est=est,
                free=r.extra.get("speed_free"), verdict=r.verdict)


def _real():
    import rattlediag

    real = HERE.parent.parent / "shared" / "data" / "real"
    spec = json.loads((real / "expected.json").read_text())
    jobs = [(f["path"], list(f["args"])) for f in spec["files"]]
    jobs += [(f["path"], list(f["args"]) + ["--rpm", "1797"]) for f in spec["files"] if "cwru" in f["path"]]
    out = []
    for path, args in jobs:
        kw: dict = {}
        while args:
            key, val = args.pop(0).lstrip("-").replace("-", "_"), args.pop(0)
            kw["fs" if key == "sample_rate" else key] = (float(val) if key in ("sample_rate", "rpm") else
                                                         (int(val) if val.isdigit() else val))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = rattlediag.analyze(str(real / path), **kw).analysis
        out.append((path + (" --rpm 1797" if "rpm" in kw else ""), _keep(r)))
    return out


def _classify(c):
    from rattlediag.analysis import rattle as R

    f = c["feat"]
    if f is None:
        return c["verdict"]
    if c["reliable"]:
        return R.classify(f, speed_reliable=True, estimated_rpm=c["est"])
    if c["free"] is not None:
        return R.classify_speed_free(*c["free"])
    return c["verdict"]


BEFORE = "session10"


def _one_line_tick(f):
    """The tick rule before session 9: one narrow line, the scatter at most 1 %, one impact per period."""
    from rattlediag.analysis import rattle as R

    return (f.timing_triples >= R.TICK_MIN_TRIPLES and f.timing_scatter <= R.TICK_MAX_SCATTER
            and f.resonances <= R.TICK_MAX_RESONANCES and f.multi_impact_fraction <= R.TICK_MAX_MULTI)


def _before(c):
    """The verdict with the rules as before session 10 (``BEFORE`` "session10": no tick of some cylinders only,
    ``camshaft_tick``), before session 9 ("session9": the one-line tick rule only, no
    once-per-cycle tick) or before session 8 ("session8": the periodicity tests passed whatever the evidence)."""
    from rattlediag.analysis import rattle as R

    if BEFORE == "session10":
        names, subs = ("camshaft_tick",), ((lambda f: False),)
    elif BEFORE == "session8":
        names, subs = ("impact_rate_p", "two_per_period_p"), ((lambda f, *a, **k: 0.0), (lambda f: 0.0))
    else:
        names, subs = ("repeating_tick", "once_per_cycle_tick"), (_one_line_tick, (lambda f: False))
    saved = [getattr(R, k) for k in names]
    for k, v in zip(names, subs):
        setattr(R, k, v)
    try:
        return _classify(c)
    finally:
        for k, v in zip(names, saved):
            setattr(R, k, v)


def _table(rows):
    fams = list(dict.fromkeys(fam for fam, _ in rows))
    print(f"{'family':42s} {'n':>4s} {'detected before':>16s} {'after':>6s}  reasons before -> after (changed; else after)")
    for fam in fams:
        cs = [c for g, c in rows if g == fam]
        vb, va = [_before(c) for c in cs], [_classify(c) for c in cs]
        rb = collections.Counter(v.reason for v in vb)
        ra = collections.Counter(v.reason for v in va)
        diff = {k: f"{rb.get(k, 0)}->{ra.get(k, 0)}" for k in sorted(set(rb) | set(ra)) if rb.get(k, 0) != ra.get(k, 0)}
        print(f"{fam:42s} {len(cs):4d} {sum(v.detected for v in vb):16d} {sum(v.detected for v in va):6d}  "
              f"{diff or dict(ra)}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=500300)
    ap.add_argument("--n", type=int, default=40, help="cases per family")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--no-real", action="store_true", help="skip the real files")
    ap.add_argument("--before", choices=("session10", "session9", "session8"), default="session10",
                    help="the rules compared against (see the module docstring)")
    a = ap.parse_args(argv)
    global BEFORE
    BEFORE = a.before
    if not (500000 <= a.seed and a.seed + a.n <= 900000):
        print("error: tuning seeds are 500000..899999 (the judge's are 910000+)", file=sys.stderr)
        return 2
    jobs = [(fam, s) for fam in a.families.split(",") for s in range(a.seed, a.seed + a.n)]
    with ProcessPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(_case, jobs, chunksize=4))
    print(f"seeds {a.seed}..{a.seed + a.n - 1}, {a.n} cases per family")
    _table(rows)
    if not a.no_real:
        print("\nreal files (expected: no rattle)")
        _table(_real())
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
