"""Which of the rattle added to real recordings can an impact detector hear? The impacts against the background alone.

Cases of ``benchmarks/eval_verdict_real.py`` (:func:`make_case`), tuning seeds only (never the judge's 910000+).  Each
positive case is analysed twice by ``rattlediag.analyze`` (no flags): the mix, and the background alone at the same
gain and sample rate (clipped cases are skipped: clipping is not linear).  The impact-band inputs of both (the
prewhitened envelope, its sub-band envelopes, the crank angle) are taken where the pipeline hands them to
``rattle_features``.  Per case it reports:

- where the added impacts stand: the mix's envelope peak within 6 ms after each true impact, over the background
  alone's 99.9th percentile (its own loudest 0.1 %: at 4 kHz about one independent excursion per second) [dB], for
  the median impact and for the strongest tenth (occupancy 0.1, the sparse rule, needs about that many);
- how much the rattle lifts the floor the detector measures against: the mix's 10th percentile over the
  background's, in the impact band and in each sub-band [dB];
- what each stage of :func:`rattlediag.analysis.rattle.impacts` keeps (candidates, abrupt, ringing, final) and the
  fraction of the true impacts matched within -1..+8 ms;
- the verdict's reason.

``--rise``/``--onset`` re-run the detection on the kept inputs with other thresholds ([dB]; the shipped ones by
default) and report the false impacts per second and the occupancy on the backgrounds alone, by background.
Figures are in docs/physics.md#detection-limits.

    python benchmarks/detection_limits.py [--seed 500000] [--n 10] [--rise 12 --onset 9]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import tempfile
import warnings
from collections import defaultdict
from pathlib import Path

import numpy as np

POSITIVE = ("single", "double", "chatter")


def _matched(found_s: np.ndarray, true_s: np.ndarray, lo: float = -1e-3, hi: float = 8e-3) -> float:
    """Fraction of the true impacts with a detection within [t + lo, t + hi] (envelope peaks come after arrival)."""
    found_s, true_s = np.sort(found_s), np.sort(true_s)
    if true_s.size == 0 or found_s.size == 0:
        return 0.0
    j = np.searchsorted(found_s, true_s + lo)
    return float(np.mean((j < found_s.size) & (found_s[np.minimum(j, found_s.size - 1)] <= true_s + hi)))


def _db(a: float, b: float) -> float:
    return 20.0 * math.log10(max(a, 1e-30) / max(b, 1e-30))


def main(argv=None) -> int:
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=500000)
    ap.add_argument("--n", type=int, default=10, help="cases per family")
    ap.add_argument("--rise", type=float, default=None, help="candidate height over the floor [dB] for the re-run")
    ap.add_argument("--onset", type=float, default=None, help="onset rise [dB] for the re-run")
    a = ap.parse_args(argv)
    if a.seed + 1000 * len(POSITIVE) + a.n >= 910000:
        print("error: seeds 910000+ are the judge's (benchmarks/eval_verdict_real.py), not for tuning", file=sys.stderr)
        return 2
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import eval_verdict_real as E
    from scipy.signal import resample_poly

    import rattlediag
    from rattlediag.analysis import pipeline as P
    from rattlediag.analysis import rattle as R

    cap: dict = {}
    features = P.rattle_features

    def spy(inp, th, rpm_env, **kw):  # the impact band's inputs (the first call; the lower band's comes second)
        if "inp" not in cap:
            cap.update(inp=dataclasses.replace(inp, spectra=None), th=np.asarray(th[:], dtype=float),
                       rpm=np.asarray(rpm_env, dtype=float))
        return features(inp, th, rpm_env, **kw)

    P.rattle_features = spy
    bgs = E.load_backgrounds()
    tmp = Path(tempfile.mkdtemp())

    def run(x, fs):
        E.write_wav(tmp / "c.wav", x, fs)
        cap.clear()
        d = rattlediag.analyze(str(tmp / "c.wav")).to_dict()
        return d["rattle"].get("reason"), dict(cap)

    def detect(c):
        inp, th = c["inp"], c["th"]
        f = 2.0 * float(np.median(c["rpm"])) / 60.0
        return R.impacts(inp, f, th), f

    rows, bg_inputs = [], []
    print(f"cases {a.seed}.. ({a.n} per family); peaks over the background's p99.9 [dB]: median / strongest tenth; "
          "floor lift [dB]: band / sub-bands; stages: kept (matched)")
    for fam in POSITIVE:
        for i in range(a.n):
            seed = a.seed + 1000 * E.FAMILIES.index(fam) + i
            c = E.make_case(fam, seed, bgs)
            p = c["params"]
            if p["clipped"]:
                continue
            fs_in = next(b["fs"] for b in bgs if b["name"] == p["background"])
            fs_out = int(p["fs_out"])

            def to_out(y):
                if fs_out == int(fs_in):
                    return y
                g_ = math.gcd(int(fs_in), fs_out)
                return resample_poly(y, fs_out // g_, int(fs_in) // g_)

            y = to_out(c["background"] + c["added"])
            gain = float(np.dot(c["x"], y) / np.dot(y, y))
            reason, mix = run(c["x"], fs_out)
            _, bg = run(gain * to_out(c["background"]), fs_out)
            if not mix.get("inp") or not bg.get("inp"):
                continue
            bg_inputs.append((p["background"], bg))
            em, eb = np.asarray(mix["inp"].env, float), np.asarray(bg["inp"].env, float)
            fs_env = mix["inp"].fs_env
            w = int(6e-3 * fs_env)
            idx = np.round(np.asarray(c["times"]) * fs_env).astype(int)
            idx = idx[(idx >= 0) & (idx + w < em.size)]
            pk = np.array([em[j:j + w].max() for j in idx]) if idx.size else np.zeros(1)
            b10, b999 = np.percentile(eb, [10, 99.9])
            lift = [_db(np.percentile(em, 10), b10)] + [
                _db(np.percentile(np.asarray(sm, float), 10), np.percentile(np.asarray(sb, float), 10))
                for sm, sb in zip(mix["inp"].subband_env, bg["inp"].subband_env)]
            f = 2.0 * float(np.median(mix["rpm"])) / 60.0
            ev, raw, abrupt = R._impact_stages(mix["inp"], f)
            ring = abrupt & R.ringing_subbands(np.minimum(raw, R.EXCESS_CAP_DB)) if raw is not None else abrupt
            final = R.impacts(mix["inp"], f, mix["th"])
            t = np.asarray(c["times"])
            st = [(s.size, _matched(s / fs_env, t)) for s in (ev, ev[abrupt], ev[ring], final)]
            row = dict(fam=fam, seed=seed, bg=p["background"], snr=p["band_snr_dB"], reason=reason,
                       med=_db(np.median(pk), b999), top=_db(np.percentile(pk, 90), b999), lift=lift, stages=st,
                       miss=reason in ("sparse", "no_impacts"))
            rows.append(row)
            print(f"{fam:8s} {seed} {p['background'][:16]:16s} {fs_out:5d} snr {p['band_snr_dB']:+5.1f} "
                  f"{row['med']:+6.1f} {row['top']:+6.1f} | lift {lift[0]:+.1f} / "
                  + " ".join(f"{v:+.1f}" for v in lift[1:])
                  + " | " + " ".join(f"{n}({m:.2f})" for n, m in st) + f" | {reason}", flush=True)
    miss = [r for r in rows if r["miss"]]
    print(f"\nmissed ('sparse' / 'no_impacts'): {len(miss)} of {len(rows)}; median impact over the background's "
          f"p99.9: {sum(r['med'] > 0 for r in miss)}; strongest tenth over it: {sum(r['top'] > 0 for r in miss)}")
    if miss:
        print("floor lift of the misses (median): band %.1f dB, sub-bands %s dB" % (
            np.median([r["lift"][0] for r in miss]),
            " ".join(f"{v:+.1f}" for v in np.median([r["lift"][1:] for r in miss], axis=0))))
    if a.rise is not None:
        R.IMPACT_MIN_RISE_DB = a.rise
    if a.onset is not None:
        R.IMPACT_MIN_ONSET_DB = a.onset
    by = defaultdict(list)
    for name, c in bg_inputs:
        pk, _ = detect(c)
        dur = c["inp"].env.size / c["inp"].fs_env
        by[name].append((pk.size / dur, R.firing_period_occupancy(c["th"], pk, 2.0)[2]))
    print(f"\nbackgrounds alone, rise {R.IMPACT_MIN_RISE_DB} dB, onset {R.IMPACT_MIN_ONSET_DB} dB: "
          "false impacts per second, occupancy")
    for name, v in sorted(by.items()):
        print(f"  {name:18s} {np.mean([x[0] for x in v]):5.2f}/s  {np.mean([x[1] for x in v]):.3f}  ({len(v)})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
