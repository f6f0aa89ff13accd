"""Where the impact detector loses rattle added to real idle recordings: candidate, sub-band gate, onset.

Run:  .venv/bin/python benchmarks/impact_losses.py [--families single,double,chatter] [--seed 500000] [--n 25]
      [--ringing 3] [--out losses.json]

Each case is an independent judge's case (``benchmarks/eval_verdict_real.py`` ``make_case``: firing-locked impacts
through 3-8 housing modes, half of them through a 300-700 Hz shaft/bearing stage, band SNR -3..+9 dB, over a real
engine recording), on seeds from 500000 by default: NOT the judge's 910000+, which must never be tuned on.  Only
idle backgrounds (true speed under 1100 rpm) are kept.  The case is analysed (``analyze_source``, speed estimated)
and the band envelopes the detector saw are taken; every true impact is then matched (within the refractory time)
to the detector's stages in :mod:`rattlediag.analysis.rattle`:

- ``cand``: a candidate peak (:func:`detect_impacts`);
- ``sb``: ... that rings the sub-bands (:func:`ringing_subbands` with ``--ringing`` bands, default the shipped);
- ``sb2``: ... that rings at least two of them;
- ``on``: ... that starts abruptly (the onset tests of :func:`impacts`);
- ``kept``: sub-bands and onset (what :func:`impacts` keeps), ``kept2``: the same with two sub-bands.

Printed per case (fractions of the true impacts) and as means per family.  Session 5 measured with it that at
+6..+9 dB band SNR the three-band gate drops 80-100 % of the impacts of a stage path while 98-100 % are candidates
(docs/physics.md#rattle-features).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))


def case_losses(family: str, seed: int, backgrounds, ringing: int | None = None) -> dict | None:
    """Stage-wise fractions of the true impacts of one judge-style case found by the detector (None: not idle)."""
    import eval_verdict_real as J

    from rattlediag.analysis import rattle as R
    from rattlediag.analysis.io import open_signal
    from rattlediag.analysis.pipeline import analyze_source

    c = J.make_case(family, seed, backgrounds)
    p = c["params"]
    if p["rpm_true"] > 1100.0 or c["times"].size == 0:
        return None
    seen: dict = {}
    orig = R.impacts

    def spy(inp, f_fire):
        seen.setdefault("inp", (inp, f_fire))
        return orig(inp, f_fire)

    fd, path = tempfile.mkstemp(suffix=".wav")
    os.close(fd)
    try:
        J.write_wav(Path(path), c["x"], c["fs"])
        R.impacts = spy
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = analyze_source(open_signal(path))
    finally:
        R.impacts = orig
        os.unlink(path)
    inp, f_fire = seen["inp"]
    cand, ex, ok_on = R.impact_stages(inp, f_fire)
    ok_sb = R.ringing_subbands(ex, ringing) if ex is not None else np.ones(cand.size, bool)
    ok_sb2 = R.ringing_subbands(ex, 2) if ex is not None else ok_sb
    tc = cand / inp.fs_env
    tol = R._refractory_s(float(np.median(f_fire)))
    hit = {k: 0 for k in ("cand", "sb", "sb2", "on", "kept", "kept2")}
    for tk in c["times"]:
        j = int(np.searchsorted(tc, tk - 1e-3))
        if j >= tc.size or tc[j] - tk >= tol:
            continue
        hit["cand"] += 1
        hit["sb"] += bool(ok_sb[j])
        hit["sb2"] += bool(ok_sb2[j])
        hit["on"] += bool(ok_on[j])
        hit["kept"] += bool(ok_sb[j] and ok_on[j])
        hit["kept2"] += bool(ok_sb2[j] and ok_on[j])
    n = int(c["times"].size)
    return dict(family=family, seed=seed, background=p["background"], fs=int(c["fs"]), band_snr_dB=p["band_snr_dB"],
                stage_Hz=p.get("stage_Hz"), modes_Hz=sorted(round(m) for m in p.get("modes_Hz", [])), n_true=n,
                candidates=int(cand.size), **{k: v / n for k, v in hit.items()},
                verdict=res.verdict.reason, detected=bool(res.verdict.detected))


def main(argv=None) -> int:
    import eval_verdict_real as J

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--families", default="single,double,chatter", help="comma list of eval_verdict_real families")
    ap.add_argument("--seed", type=int, default=500000, help="first seed (never the judge's 910000+)")
    ap.add_argument("--n", type=int, default=25, help="seeds per family (non-idle ones are skipped)")
    ap.add_argument("--ringing", type=int, default=None, help="sub-bands the 'sb' stage requires (default: shipped)")
    ap.add_argument("--out", type=Path, default=None, help="write the rows (JSON) here")
    a = ap.parse_args(argv)
    if a.seed >= 910000:
        print("error: seeds from 910000 are the independent judge's: pick another --seed", file=sys.stderr)
        return 2
    bgs = J._backgrounds_cached()
    rows = []
    for i, fam in enumerate(a.families.split(",")):
        for k in range(a.n):
            r = case_losses(fam, a.seed + 1000 * i + k, bgs, a.ringing)
            if r is None:
                continue
            rows.append(r)
            print(f"{fam:8s} {r['seed']} {r['background'][:16]:16s} {r['fs']:5d} Hz  SNR {r['band_snr_dB']:5.1f} dB  "
                  f"cand {r['cand']:.2f}  sub-bands {r['sb']:.2f} (two {r['sb2']:.2f})  onset {r['on']:.2f}  "
                  f"kept {r['kept']:.2f} (two {r['kept2']:.2f})  {r['verdict']}  stage {r['stage_Hz']}", flush=True)
    for fam in a.families.split(","):
        s = [r for r in rows if r["family"] == fam]
        if s:
            m = {k: np.mean([r[k] for r in s]) for k in ("cand", "sb", "sb2", "on", "kept", "kept2")}
            print(f"{fam}: {len(s)} idle cases, mean fractions " + ", ".join(f"{k} {v:.2f}" for k, v in m.items()))
    if a.out:
        a.out.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
