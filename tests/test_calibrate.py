"""`rattlediag calibrate STAND.csv -o CAL.toml` and `predict --calibration CAL.toml`."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pytest

SAMPLES = Path(__file__).resolve().parents[1] / "samples"


def stand_csv(path, pr, lv, extra=""):
    rows = "".join(f"{float(p)!r},{float(v)!r}{extra}\n" for p, v in zip(pr, lv))
    path.write_text("rattle_power_W,level_dBA" + ("," + "note" if extra else "") + "\n" + rows)
    return path


def test_calibrate_recovers_k_and_K_from_synthetic_stand_data(cli, tmp_path):
    rng = np.random.default_rng(11)
    pr = 10 ** rng.uniform(-5.5, -2.0, 12)
    k, K = 9.3, -6.2
    csvf = stand_csv(tmp_path / "stand.csv", pr, k * np.log10(pr / 1e-12) + K)
    cal = tmp_path / "cal.toml"
    r = cli("calibrate", csvf, "-o", cal, "--json")
    assert r.exit_code == 0, r.stderr
    fit = r.json()
    assert fit["slope_dB_per_decade"] == pytest.approx(k, abs=1e-8)
    assert fit["offset_dB"] == pytest.approx(K, abs=1e-7)
    assert fit["rms_residual_dB"] < 1e-8 and len(fit["residuals_dB"]) == 12
    tbl = tomllib.loads(cal.read_text())["calibration"]
    assert tbl["source"] == "fitted" and tbl["slope_dB_per_decade"] == pytest.approx(k, abs=1e-8)
    assert tbl["fit_points"] == 12 and tbl["fitted_from"] == "stand.csv"
    # predict uses the fitted mapping: L = k log10(P_R/P0) + K for every point
    pr_doc = cli("predict", "--json", "--speed-rpm", "800", "--calibration", cal, "--jobs", "1").json()
    (pt,) = pr_doc["operating_points"]
    assert pt["level_dBA"] == pytest.approx(k * math.log10(pt["rattle_power_W"] / 1e-12) + K, abs=1e-6)
    assert pr_doc["calibration"]["source"] == "fitted" and pr_doc["calibration"]["file"] == str(cal)


def test_calibrate_the_shipped_sample_stand_data(cli, tmp_path):
    # samples/make_stand_measurements.py: an independent (SEA) stand model, 1 dB scatter (seeded), 21 points;
    # its level follows 10 log10 Q_R, and Q_R ~ P_R at the fixed restitution, so k is near 10
    cal = tmp_path / "cal.toml"
    r = cli("calibrate", SAMPLES / "stand_measurements.csv", "-o", cal, "--json")
    assert r.exit_code == 0, r.stderr
    fit = r.json()
    assert fit["n_points"] == 21 and fit["background_corrected"]
    assert abs(fit["slope_dB_per_decade"] - 10.0) < 4 * fit["slope_stderr"]
    assert 0.6 < fit["rms_residual_dB"] < 1.5  # a 1 dB scatter over 21 points
    pl = fit["plausibility"]
    assert pl["plausible"] and pl["slope_plausible"] and pl["offset_plausible"]
    assert abs(pl["level_difference_dB"]) < 10.0  # the two acoustic models agree within the stated bound
    r = cli("calibrate", SAMPLES / "stand_measurements.csv", "-o", tmp_path / "c2.toml")
    assert r.exit_code == 0 and "residuals: RMS" in r.stdout and "against the path model" in r.stdout


def test_the_shipped_stand_data_are_what_the_generator_makes(tmp_path, load_script):
    # samples/stand_measurements.csv must not go stale: regenerated (seeded) it is the same file; and the
    # generator's stage and boss are its own closed forms, 1-DOF shaft stage and infinite-plate boss
    import csv

    gen = load_script("samples/make_stand_measurements.py")
    out = tmp_path / "stand.csv"
    assert gen.main([str(out)]) == 0
    new = list(csv.DictReader(out.open()))
    old = list(csv.DictReader((SAMPLES / "stand_measurements.csv").open()))
    assert len(new) == len(old) == 21 and new[0].keys() == old[0].keys()
    for a, b in zip(new, old):
        for k in a:
            assert float(a[k]) == pytest.approx(float(b[k]), rel=1e-9, abs=0.011 if k == "level_dBA" else 0), k
    i = math.pi * gen.SHAFT_D_M**4 / 64
    a, L = gen.GEAR_FROM_BEARING_M, gen.SHAFT_SPAN_M
    k_shaft = 3 * gen.E_STEEL_PA * i * L / (a * a * (L - a) ** 2)
    share = ((L - a) / L) ** 2 + (a / L) ** 2
    k = 1 / (1 / k_shaft + share / gen.BEARING_N_PER_M + share / gen.SEAT_N_PER_M)
    assert gen.stage_frequency_Hz() == pytest.approx(math.sqrt(k / gen.STAGE_MASS_KG) / (2 * math.pi), rel=1e-12)
    b = gen.E_AL_PA * gen.BOSS_H_M**3 / (12 * (1 - gen.NU_AL**2))
    assert gen.boss_mobility() == pytest.approx(1 / (8 * math.sqrt(b * gen.RHO_AL * gen.BOSS_H_M)), rel=1e-12)


def test_implausible_constants_are_flagged(cli, tmp_path):
    """Stand levels 30 dB above the path model, or rising 20 dB per decade of P_R, are not plausible."""
    from rattlediag import config
    from rattlediag.prediction.calibration import fit_calibration, fit_plausibility, physical_calibration

    cfg = config.default()
    path = physical_calibration(cfg)
    pr = np.geomspace(1e-5, 1e-2, 8)
    l_path = np.array([path.level_dBA(p) for p in pr])
    ok = fit_plausibility(fit_calibration(pr, l_path), cfg, pr)
    assert ok["plausible"] and abs(ok["level_difference_dB"]) < 1e-9
    loud = fit_plausibility(fit_calibration(pr, l_path + 30.0), cfg, pr)
    assert loud["slope_plausible"] and not loud["offset_plausible"] and not loud["plausible"]
    assert loud["level_difference_dB"] == pytest.approx(30.0, abs=1e-9)
    steep = fit_plausibility(fit_calibration(pr, 2.0 * l_path - np.median(l_path)), cfg, pr)
    assert not steep["slope_plausible"] and steep["slope_difference_dB_per_decade"] == pytest.approx(10.0, abs=1e-9)


def test_fixed_slope_fits_K_only(cli, tmp_path):
    pr = np.array([1e-4, 3e-4, 1e-3])
    csvf = stand_csv(tmp_path / "s.csv", pr, 10 * np.log10(pr / 1e-12) + 1.5)
    r = cli("calibrate", csvf, "-o", tmp_path / "c.toml", "--fixed-slope", "10", "--json")
    assert r.exit_code == 0, r.stderr
    assert r.json()["slope_dB_per_decade"] == 10.0 and r.json()["offset_dB"] == pytest.approx(1.5, abs=1e-9)


@pytest.mark.parametrize(
    "text, match",
    [
        ("speed_rpm,level\n800,70\n", "missing column(s) level_dBA, rattle_power_W"),
        ("speed_rpm,rattle_power_W\n800,1e-3\n", "missing column(s) level_dBA"),
        ("rattle_power_W,level_dBA\n1e-3,70\n2e-3\n", "line 3 has 1 fields"),
        ("rattle_power_W,level_dBA\n1e-3,70\n2e-3,60\n4e-3,50\n", "fitted slope"),
    ],
    ids=["no-columns", "no-level", "short-line", "falling-levels"],
)
def test_calibrate_bad_stand_data_exit_2_and_writes_nothing(cli, tmp_path, text, match):
    csvf = tmp_path / "stand.csv"
    csvf.write_text(text)
    r = cli("calibrate", csvf, "-o", tmp_path / "cal.toml")
    assert r.exit_code == 2 and r.stderr.startswith("error: ") and match in r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["stand.csv"]


def test_calibrate_refuses_its_input_as_output_and_missing_files(cli, tmp_path):
    csvf = stand_csv(tmp_path / "stand.csv", [1e-4, 1e-3, 1e-2], [60.0, 70.0, 80.0])
    before = csvf.read_text()
    r = cli("calibrate", csvf, "-o", csvf)
    assert r.exit_code == 2 and "input file" in r.stderr and csvf.read_text() == before
    r = cli("calibrate", tmp_path / "none.csv", "-o", tmp_path / "c.toml")
    assert r.exit_code == 2 and "does not exist" in r.stderr
    r = cli("calibrate", csvf, "-o", tmp_path / "no" / "c.toml")
    assert r.exit_code == 2 and "does not exist" in r.stderr
    r = cli("calibrate", csvf, "-o", tmp_path)
    assert r.exit_code == 2 and "is a directory" in r.stderr


def test_predict_refuses_a_malformed_calibration_file(cli, tmp_path):
    bad = tmp_path / "cal.toml"
    bad.write_text("[calibration]\nslope_dB_per_decade = -3.0\n")
    r = cli("predict", "--calibration", bad, "--speed-rpm", "800")
    assert r.exit_code == 2 and "calibration.slope_dB_per_decade=-3.0" in r.stderr
    bad.write_text("[engine]\nspeed_rpm = 800\n")
    r = cli("predict", "--calibration", bad, "--speed-rpm", "800")
    assert r.exit_code == 2 and "no [calibration] table" in r.stderr


def test_background_is_subtracted_before_the_fit(cli, tmp_path):
    # rattle levels L_r = k log10(P/P0) + K measured over a background B: L = 10 log10(10^(L_r/10) + 10^(B/10))
    pr = np.array([1e-5, 1e-4, 1e-3, 1e-2, 2e-6])
    k, K = 10.0, -4.0
    lr = k * np.log10(pr / 1e-12) + K
    bg = np.array([60.0, 62.0, 58.0, 61.0, 60.0])
    lm = 10 * np.log10(10 ** (lr / 10) + 10 ** (bg / 10))  # the last point is < 3 dB above B
    assert lm[-1] - bg[-1] < 3.0
    csvf = tmp_path / "s.csv"
    csvf.write_text("rattle_power_W,level_dBA,background_dBA\n"
                    + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n" for a, b, c in zip(pr, lm, bg)))
    r = cli("calibrate", csvf, "-o", tmp_path / "c.toml", "--json")
    assert r.exit_code == 0, r.stderr
    fit = r.json()
    assert fit["background_corrected"] and fit["background_limited_rows"] == [5]
    assert fit["n_points"] == 4 and fit["n_skipped"] == 1
    assert fit["slope_dB_per_decade"] == pytest.approx(k, abs=1e-9)  # the energetic subtraction is exact
    assert fit["offset_dB"] == pytest.approx(K, abs=1e-8)
