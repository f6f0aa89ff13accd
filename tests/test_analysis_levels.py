"""Levels shared with the sound issue, exposed by `analyze`: 1/3-octave bands, L_AF/L_AS maxima."""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from rattlediag.analysis.io import write_wav
from rattlediag.analysis.pipeline import analyze_array
from rattlediag.levels import leq_db, spl_time

FS = 48000.0


def _tone(f_hz: float, amp_pa: float, duration_s: float) -> np.ndarray:
    t = np.arange(int(duration_s * FS)) / FS
    return amp_pa * np.sin(2 * np.pi * f_hz * t + 0.3)


def _levels(x, **kw):
    return analyze_array(x, FS, **kw).extra["levels"]


def _db(values):
    return np.array([-np.inf if v is None else v for v in values], dtype=float)


def test_one_khz_sine_band_level():
    amp = 2.0
    lv = _levels(_tone(1000.0, amp, 6.0))
    to = lv["third_octave"]
    fc, lz, la = np.asarray(to["centres_Hz"]), _db(to["Z_dB"]), _db(to["A_dB"])
    i = int(np.argmin(np.abs(fc - 1000.0)))
    expected = 20 * math.log10(amp / math.sqrt(2) / 20e-6)  # 96.99 dB re 20 µPa
    assert lz[i] == pytest.approx(expected, abs=0.1)
    assert la[i] == pytest.approx(expected, abs=0.1)  # A(1 kHz) = 0 dB
    others = np.delete(lz, i)
    assert np.all(others < expected - 60.0)  # Hann leakage only (sidelobes -31 dB, falling 18 dB/octave)
    assert lv["span"].startswith("whole record")


@pytest.mark.parametrize("f_hz", [500.0, 1000.0, 2000.0], ids=["500Hz", "1kHz", "2kHz"])
def test_fast_and_slow_maximum_of_steady_tone_equal_its_leq_a(f_hz):
    x = _tone(f_hz, 0.5, 8.0)
    lv = _levels(x)
    la = leq_db(x, FS, weighting="A")
    assert lv["LAFmax_dB"] == pytest.approx(la, abs=0.2)  # ripple of the 0.125 s averager ~0.01 dB
    assert lv["LASmax_dB"] == pytest.approx(la, abs=0.2)


def test_streamed_levels_do_not_depend_on_the_block_size(rng):
    x = rng.normal(0.0, 0.1, int(5 * FS)) * np.repeat(rng.uniform(0.2, 1.0, 50), int(0.1 * FS))
    a = _levels(x, block_frames=1 << 17)
    b = _levels(x, block_frames=10007)
    t_ref, laf_ref = spl_time(x, FS, weighting="A", time_weighting="fast")
    t, laf, las = b["_track"]
    np.testing.assert_allclose(laf, np.interp(t, t_ref, laf_ref), atol=1e-6)  # [dB]
    assert a["LAFmax_dB"] == pytest.approx(float(np.max(laf_ref)), abs=1e-6)
    assert b["LAFmax_dB"] == pytest.approx(a["LAFmax_dB"], abs=1e-6)
    np.testing.assert_allclose(_db(b["third_octave"]["Z_dB"]), _db(a["third_octave"]["Z_dB"]), atol=1e-6)


def test_cli_levels_json_and_artefacts(cli, tmp_path):
    p = tmp_path / "tone.wav"
    write_wav(p, _tone(1000.0, 0.2, 3.0), FS)
    out = tmp_path / "out"
    r = cli("analyze", p, "--rpm", "800", "--json", "--out", out)
    assert r.exit_code == 0, r.stderr
    lv = r.json()["levels"]
    assert {"third_octave", "LAFmax_dB", "LASmax_dB", "span"} <= lv.keys()
    assert "_track" not in lv
    with open(out / "spl_time.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t_s", "LAF", "LAS"] and len(rows) > 250  # 10 ms steps over 3 s
    assert float(rows[-1][1]) == pytest.approx(20 * math.log10(0.2 / math.sqrt(2) / 20e-6), abs=0.2)
    with open(out / "third_octave.csv") as fh:
        assert next(csv.reader(fh)) == ["f_Hz", "LZ_dB", "LA_dB"]
    assert (out / "third_octave.png").stat().st_size > 0
