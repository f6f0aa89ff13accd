"""Round trip through the product itself: `render --onto` the configured rattle onto each real idle recording, then
`analyze` the result.

For each idle recording of ``../shared/data/real/`` whose speed is known (expected.json gives an rpm range) and each
rattle level relative to the recording's own A-weighted level (and the predicted level), the rattle is rendered along
the recording's estimated speed history (:func:`rattlediag.jobs.onto.render_onto`, seeds 0..n-1) and analysed
(:func:`rattlediag.analysis.pipeline.analyze_array`).  Reported per level: the cases called rattle, the median impacts
found per rendered impact, and the rattle's band levels against the recording's in octave bands 0.25-8 kHz (where the
rendered rattle lies against the impact band 1-8 kHz the detector looks in).  A second configuration can be given
(``--config``) to compare transfer paths.

    python benchmarks/onto_roundtrip.py [--levels -6,0,4] [--seeds 2] [--config FILE]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np


def main(argv=None) -> int:
    warnings.simplefilter("ignore")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--levels", default="-6,0,4", help="rattle level re the recording's dB(A), comma separated")
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--config", default=None)
    a = ap.parse_args(argv)
    from scipy.signal import butter, sosfilt

    from rattlediag import config
    from rattlediag.analysis.io import read_signal
    from rattlediag.analysis.pipeline import analyze_array
    from rattlediag.jobs.onto import render_onto
    from rattlediag.testing.training import shared_real_dir

    root = shared_real_dir()
    if root is None or not (root / "expected.json").exists():
        print("error: ../shared/data/real is not here", file=sys.stderr)
        return 2
    cfg = config.load(a.config) if a.config else config.default()
    files = [f for f in json.loads((root / "expected.json").read_text())["files"] if isinstance(f.get("rpm"), list)]
    levels = [None] + [float(v) for v in a.levels.split(",")]
    bands = [(250.0 * 2**k, 500.0 * 2**k) for k in range(5)]
    print(f"{'recording':34s} {'level':>7s} {'called rattle':>14s} {'found/rendered':>15s}  rattle re recording per "
          f"octave {' '.join(f'{lo / 1000:g}k' for lo, _ in bands)} [dB]")
    with tempfile.TemporaryDirectory() as d:
        for f in files:
            x, fs = read_signal(root / f["path"])
            rec_dBA = render_onto(root / f["path"], Path(d) / "probe.wav", cfg, force=True).sidecar["recording_level_dBA"]
            for lv in levels:
                hits, ratios, rel = 0, [], []
                for seed in range(a.seeds):
                    out = Path(d) / f"o{seed}.wav"
                    lvl_abs = None if lv is None else rec_dBA + lv
                    res = render_onto(root / f["path"], out, cfg, rattle_level_dBA=lvl_abs, seed=seed, force=True)
                    y, _ = read_signal(out)
                    r = analyze_array(y, fs)
                    hits += int(r.verdict.detected)
                    n_r = int(res.sidecar["impacts"])
                    ratios.append(r.features.n_impacts / max(n_r, 1))
                    add = y[: x.size] - x[: y.size]
                    rel.append([10 * math.log10(max(np.mean(sosfilt(butter(4, b, btype="band", fs=fs, output="sos"),
                                                                    add) ** 2), 1e-30)
                                                / max(np.mean(sosfilt(butter(4, b, btype="band", fs=fs, output="sos"),
                                                                      x) ** 2), 1e-30)) for b in bands if b[1] < 0.45 * fs])
                name = Path(f["path"]).name
                tag = "pred" if lv is None else f"{lv:+g}"
                print(f"{name:34s} {tag:>7s} {hits:>6d} of {a.seeds:<5d} {np.median(ratios):15.2f}  "
                      f"{' '.join(f'{v:+5.1f}' for v in np.mean(rel, axis=0))}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
