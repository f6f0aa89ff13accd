"""The rattle verdict on real recordings and hard negatives, honest outputs, multi-file analyze, render onto.

Real recordings come from ../shared/data/real (skipped when absent, never copied here).
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import soundfile as sf

from rattlediag.analysis.pipeline import analyze_array

NOT_LOCKED = "not locked to the firing"


def _expected(real_data):
    return json.loads((real_data / "expected.json").read_text())["files"]


@pytest.mark.real_data
@pytest.mark.slow
def test_every_real_file_has_the_expected_verdict_and_a_plausible_speed(cli, real_data):
    bad = []
    for f in _expected(real_data):
        path = real_data / f["path"]
        r = cli("analyze", path, "--json", *f["args"])
        assert r.exit_code == 0, (f["path"], r.stderr)
        doc = r.json()
        rat = doc["rattle"]
        if rat["detected"] != f["rattle"]:
            bad.append((f["path"], "rattle", rat["probability"], rat["reason"]))
        assert not (rat["detected"] and any(NOT_LOCKED in w for w in doc["warnings"]))
        med = doc["rpm"]["median"]
        if f["rpm"] == "channel":
            x, _ = sf.read(path, always_2d=True)
            truth = float(np.median(x[:, f["rpm_channel"]] * f["rpm_scale"]))
            if med is None or abs(med / truth - 1) > f["rpm_tolerance"]:
                bad.append((f["path"], "rpm", med, truth))
        elif isinstance(f["rpm"], list):
            lo, hi = f["rpm"]
            if med is None or not lo <= med <= hi:
                bad.append((f["path"], "rpm", med, f["rpm"]))
    assert not bad, bad


@pytest.mark.real_data
@pytest.mark.parametrize("name,fs", [("1797_IR_7_DE12.npz", 12000), ("1797_B_7_DE12.npz", 12000)])
def test_bearing_faults_with_the_shaft_speed_are_not_rattle(cli, real_data, name, fs):
    r = cli("analyze", real_data / "cwru_npz" / name, "--sample-rate", fs, "--channel", "DE", "--rpm", "1797",
            "--json")
    assert r.exit_code == 0, r.stderr
    assert r.json()["rattle"]["detected"] is False


@pytest.mark.real_data
@pytest.mark.slow
def test_rattle_rendered_onto_a_real_idle_recording_is_found_at_the_right_speed(tmp_path, real_data, cli):
    # one render is one realisation of a chaotic impact sequence on a 2 s clip: it sits near p = 0.5
    # whichever estimator drew the speed history (seed 1 on audio_train_1: p 0.54 / 0.44 with the old /
    # the calibrated estimator, the same file analysed by either gives the same features).  So the
    # claim is a rate: over 4 seeds x 2 idle clips at -3 dB(A) under the recording, rattle is found in
    # at least half (the verdict's held-out recall on real backgrounds is 0.56), every detection is
    # locked, and every render reads the recording's idle (740-860 rpm, expected.json)
    from rattlediag.analysis.io import open_signal, read_signal
    from rattlediag.analysis.pipeline import analyze_source
    from rattlediag.jobs.onto import render_onto
    from rattlediag.levels import leq_db

    # the direct path: the housing ringing the verdict was trained on (the default stage's rattle is not found
    # by the detector yet, tests/test_analysis_roundtrip.py)
    from rattlediag import config

    direct = config.loads("[transfer_path]\nbearing_frequency_Hz = 0.0\n")
    found, bad = 0, []
    for name in ("audio_train_1_rec.wav", "audio_test_1_rec.wav"):
        rec = real_data / "antberg_engine" / name
        x, fs = read_signal(rec)
        lvl = float(leq_db(x, fs, weighting="A"))
        for seed in range(4):
            out = tmp_path / f"onto_{name}_{seed}.wav"
            res = render_onto(rec, out, direct, rattle_level_dBA=lvl - 3.0, seed=seed)
            side = res.to_dict()
            assert side["impacts"] > 0 and side["rpm_source"] == "estimated"
            if seed == 0:
                assert json.loads(out.with_suffix(".json").read_text())["onto"] == str(rec)
                info = sf.info(str(out))
                assert info.samplerate == 48000 and info.channels == 1
                doc = cli("analyze", out, "--json").json()
            else:
                doc = analyze_source(open_signal(out)).to_dict()
            if not 740 <= doc["rpm"]["median"] <= 860:
                bad.append((name, seed, "rpm", doc["rpm"]["median"]))
            if doc["rattle"]["detected"]:
                found += 1
                if doc["rattle"]["locked"] is not True:
                    bad.append((name, seed, "not locked"))
        # the recording alone stays clean
        assert cli("analyze", rec, "--json").json()["rattle"]["detected"] is False
    assert not bad, bad
    assert found >= 4, found


@pytest.mark.parametrize("kind", ["injector", "sparse", "bearing", "valve"])
def test_synthetic_non_rattle_impulses_are_not_rattle(kind):
    from rattlediag.testing.synth import negative_case
    from rattlediag.testing.training import TEST_SEEDS

    wrong = []
    for seed in list(TEST_SEEDS)[:6]:
        s = negative_case(seed, kind)
        r = analyze_array(s.p, s.fs, cylinders=s.params["cylinders"], strokes=s.params["strokes"])
        assert not (r.verdict.detected and any(NOT_LOCKED in w for w in r.warnings))
        if r.verdict.detected:
            wrong.append((seed, r.verdict.probability, r.verdict.reason))
    # held-out false-positive rates are in the training report; one tick per firing on an engine with
    # knock and combustion bursts is the hardest class (two of these six are called rattle today)
    assert len(wrong) <= (2 if kind == "injector" else 1), wrong


def test_detected_never_beside_not_locked():
    from rattlediag.testing.synth import random_case

    for seed in range(40100, 40120):
        s = random_case(seed)
        r = analyze_array(s.p, s.fs, cylinders=s.params["cylinders"], strokes=s.params["strokes"])
        d = r.to_dict()
        assert not (d["rattle"]["detected"] and any(NOT_LOCKED in w for w in d["warnings"]))
        if d["rattle"]["detected"]:
            assert d["rattle"]["locked"] is True


def test_unreliable_speed_never_detects_and_says_so():
    from rattlediag.analysis.rattle import classify
    from rattlediag.testing.synth import engine_signal

    s = engine_signal(fs=16000.0, duration_s=4.0, rpm=780.0, rattle_Pa=0.6, rattle_miss=0.0, seed=8)
    r = analyze_array(s.p, s.fs)
    assert r.verdict.detected
    v = classify(r.features, speed_reliable=False)
    assert not v.detected and v.locked is None and v.reason == "speed_unreliable"
    assert v.confidence <= 0.6 and v.notes and "not reliable" in v.notes[0]


def _pcm(path, fs=16000, seconds=2.0, subtype="PCM_16"):
    rng = np.random.default_rng(0)
    x = 0.1 * rng.standard_normal(int(fs * seconds))
    sf.write(str(path), x, fs, subtype=subtype)
    return path


def test_calibrated_false_for_pcm_without_calibration(cli, tmp_path):
    p = _pcm(tmp_path / "pcm.wav")
    r = cli("analyze", p, "--rpm", "800", "--json")
    doc = r.json()
    assert doc["calibrated"] is False
    assert any("uncalibrated" in w for w in doc["warnings"])
    txt = cli("analyze", p, "--rpm", "800").stdout
    assert "dB (uncalibrated)" in txt
    assert cli("analyze", p, "--rpm", "800", "--pa-per-unit", "1", "--json").json()["calibrated"] is True
    f = _pcm(tmp_path / "float.wav", subtype="FLOAT")
    assert cli("analyze", f, "--rpm", "800", "--json").json()["calibrated"] is True  # float WAV: pascal
    c = tmp_path / "v.csv"
    c.write_text("a\n" + "\n".join(str(v) for v in np.random.default_rng(1).standard_normal(8000)))
    assert cli("analyze", c, "--sample-rate", "8000", "--rpm", "800", "--json").json()["calibrated"] is False


@pytest.mark.real_data
def test_calibration_chunk_counts_as_calibrated(cli, real_data):
    doc = cli("analyze", real_data / "ansys_runup" / "accel_with_rpm.wav", "--rpm-channel", "1", "--rpm-scale",
              "4821.4287", "--json").json()
    assert doc["calibrated"] is True


def test_constant_speed_order_levels_at_the_given_speed(cli, tmp_path):
    from rattlediag.testing.synth import engine_signal

    s = engine_signal(fs=16000.0, duration_s=4.0, rpm=800.0, seed=3)
    w = tmp_path / "e.wav"
    sf.write(str(w), s.p, 16000, subtype="FLOAT")
    r = cli("analyze", w, "--rpm", "800", "--out", tmp_path / "o")
    assert r.exit_code == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "o" / "order_2_levels.csv")))
    assert len(rows) == 1 and float(rows[0]["rpm"]) == pytest.approx(800.0)
    assert (tmp_path / "o" / "rpm_order_map.png").exists()


def test_multi_file_json_csv_and_exit_code(cli, tmp_path):
    a = _pcm(tmp_path / "a.wav")
    b = _pcm(tmp_path / "b.wav", subtype="FLOAT")
    bad = tmp_path / "broken.wav"
    bad.write_bytes(b"RIFF0000WAVEjunk")
    r = cli("analyze", a, b, "--rpm", "800", "--json")
    assert r.exit_code == 0, r.stderr
    files = r.json()["files"]
    assert [f["file"] for f in files] == [str(a), str(b)] and all("rattle" in f for f in files)
    r = cli("analyze", a, bad, b, "--rpm", "800", "--json", "--out", tmp_path / "o")
    assert r.exit_code == 2
    files = r.json()["files"]
    assert len(files) == 3 and "error" in files[1] and "rattle" in files[2]
    rows = list(csv.DictReader(open(tmp_path / "o" / "summary.csv")))
    assert [row["file"] for row in rows] == [str(a), str(bad), str(b)] and rows[1]["error"]
    assert (tmp_path / "o" / "a" / "analysis.json").exists() and (tmp_path / "o" / "b" / "analysis.json").exists()
    txt = cli("analyze", a, b, "--rpm", "800").stdout.strip().splitlines()
    assert len(txt) == 2 and txt[0].startswith("a.wav:")


def test_folder_input(cli, tmp_path):
    d = tmp_path / "clips"
    d.mkdir()
    _pcm(d / "x.wav")
    _pcm(d / "y.wav")
    r = cli("analyze", d, "--rpm", "800", "--json")
    assert r.exit_code == 0 and len(r.json()["files"]) == 2


def test_engine_layout_from_flags_config_or_default(cli, tmp_path):
    p = _pcm(tmp_path / "a.wav")
    doc = cli("analyze", p, "--rpm", "800", "--json").json()
    assert (doc["rpm"]["cylinders"], doc["rpm"]["strokes"], doc["rpm"]["engine_source"]) == (4, 4, "default")
    cfg = tmp_path / "six.toml"
    cfg.write_text("[engine]\ncylinders = 6\nfiring_order = [1, 5, 3, 6, 2, 4]\n")
    doc = cli("analyze", p, "--rpm", "800", "--config", cfg, "--json").json()
    assert doc["rpm"]["cylinders"] == 6 and doc["rpm"]["engine_source"] == "config six.toml"
    doc = cli("analyze", p, "--rpm", "800", "--cylinders", "3", "--json").json()
    assert doc["rpm"]["cylinders"] == 3 and doc["rpm"]["engine_source"] == "given"


@pytest.mark.slow
def test_six_cylinder_truck_reads_its_speed_with_its_config(cli, tmp_path):
    from pathlib import Path

    sample = Path(__file__).resolve().parents[1] / "samples" / "truck_diesel_6cyl.toml"
    w = tmp_path / "truck.wav"
    assert cli("render", sample, "-o", w, "--duration", "4", "--sample-rate", "16000").exit_code == 0
    doc = cli("analyze", w, "--config", sample, "--json").json()
    assert doc["rpm"]["cylinders"] == 6
    assert doc["rpm"]["median"] == pytest.approx(600, rel=0.05)


def test_rpm_range_reaches_the_estimator(cli, tmp_path):
    from rattlediag.testing.synth import engine_signal

    s = engine_signal(fs=16000.0, duration_s=4.0, rpm=800.0, seed=3)
    w = tmp_path / "e.wav"
    sf.write(str(w), s.p, 16000, subtype="FLOAT")
    doc = cli("analyze", w, "--rpm-range", "600:1200", "--json").json()
    assert 600 <= doc["rpm"]["median"] <= 1200
    r = cli("analyze", w, "--rpm-range", "1200:600")
    assert r.exit_code == 2 and "--rpm-range" in r.stderr


def test_compressed_formats_go_to_librosa_with_a_clear_error(cli, tmp_path):
    p = tmp_path / "phone.m4a"
    p.write_bytes(b"\x00\x00\x00\x18ftypM4A not really")
    r = cli("analyze", p)
    assert r.exit_code == 2
    assert "libsndfile cannot read .m4a" in r.stderr and r.stderr.count("\n") == 1


def test_rule_verdicts_state_the_training_rate_of_rattle():
    # a rule that decides "no rattle" on too little evidence states how often such cases were rattle in training
    from types import SimpleNamespace

    from rattlediag.analysis.rattle import CALIBRATED_RULES, rule_probability
    from rattlediag.testing.training import rule_rates

    from rattlediag.testing.training import RULE_RATE_MIN_CASES

    m = RULE_RATE_MIN_CASES  # each case below m times: every rule that decides cases decides enough of them
    y = [True, False, False, False, True, False] * m
    v = [SimpleNamespace(reason=r) for r in ("sparse", "sparse", "sparse", "no_impacts", "model", "not_locked")] * m
    rates = rule_rates(y, v)
    assert rates["sparse"] == pytest.approx((m + 1) / (3 * m + 2), abs=1e-3)  # Laplace: (k + 1) / (n + 2)
    assert rates["no_impacts"] == pytest.approx(1 / (m + 2), abs=1e-3)
    assert "periodic_non_engine" not in rates  # no case: no rate (Laplace's 1/2 from nothing), the cap applies
    assert rule_probability("sparse", 0.1, rates) == pytest.approx((m + 1) / (3 * m + 2), abs=1e-3)
    assert rule_probability("periodic_non_engine", 0.3, rates) == 0.3
    assert rule_probability("not_locked", 0.3, rates) == 0.3  # a contradiction with rattle keeps its cap
    assert rule_probability("model", 0.8, rates) == 0.8
    assert rule_probability("sparse", 0.1, {}) == 0.1  # nothing shipped: the cap
    # the shipped rates say "less likely than not" (the rules never detect): a rate above 1/2 would contradict it
    from rattlediag.analysis import _rattle_model

    shipped = getattr(_rattle_model, "RULE_RATES", {})
    assert set(shipped) <= set(CALIBRATED_RULES)
    assert all(0.0 < r < 0.5 for r in shipped.values())


def test_linear_model_fit_round_trips_and_is_monotone_in_its_evidence():
    # fit_linear on a toy set where the label rises with feature 0 and ignores feature 1: rattle_probability with the
    # fitted model reproduces the logistic of its linear predictor and rises monotonically along feature 0, also
    # beyond the training range (the clip holds it at the range's end, never turns it back)
    import dataclasses

    from rattlediag.analysis import rattle as R
    from rattlediag.testing.training import fit_linear

    rng = np.random.default_rng(0)
    n = len(R.FEATURE_NAMES)
    X = rng.normal(size=(400, n))
    y = (X[:, 0] + 0.5 * rng.normal(size=400) > 0).astype(float)
    m = fit_linear(X, y, l2=0.1)
    assert m["kind"] == "linear" and m["coef"][0] > 1.0 and abs(m["coef"][0]) > 5 * abs(m["coef"][1])
    special = {"phase_hist_deg": (), "phase_hist": (), "sides": "none", "n_impacts": 0}
    base = R.RattleFeatures(**{f.name: special.get(f.name, 0.0) for f in dataclasses.fields(R.RattleFeatures)
                               if f.default is dataclasses.MISSING})
    ps = []
    for v in np.linspace(-6.0, 6.0, 25):
        f = dataclasses.replace(base, **{R.FEATURE_NAMES[0]: float(v)})
        x = np.clip(f.vector(), m["lo"], m["hi"])
        z = float(m["intercept"] + np.dot(m["coef"], (x - np.asarray(m["mu"])) / np.asarray(m["sd"])))
        p = R.rattle_probability(f, model=m)
        assert p == pytest.approx(1.0 / (1.0 + np.exp(-z)), rel=1e-9)
        ps.append(p)
    assert all(b >= a for a, b in zip(ps, ps[1:])) and ps[0] < 0.1 and ps[-1] > 0.9


def test_shipped_model_is_linear():
    # the shipped verdict's model is monotone in each feature (testing.training.MODEL_KIND): a linear logistic model
    from rattlediag.analysis.rattle import _model
    from rattlediag.testing.training import MODEL_KIND

    assert MODEL_KIND == "linear" and _model()["kind"] == "linear"


def test_linear_model_never_weighs_evidence_against_rattle():
    # a training set where more resonances go with FEWER rattle cases (a confound of the mixture, not physics): the
    # unconstrained fit weighs them negatively, the shipped fit holds the weight of every evidence feature at >= 0
    from rattlediag.analysis.rattle import FEATURE_NAMES
    from rattlediag.testing.training import EVIDENCE_FEATURES, fit_linear

    rng = np.random.default_rng(1)
    X = rng.normal(size=(400, len(FEATURE_NAMES)))
    k = FEATURE_NAMES.index("resonances")
    y = (X[:, 0] - X[:, k] + 0.5 * rng.normal(size=400) > 0).astype(float)
    free = fit_linear(X, y, nonneg=())
    held = fit_linear(X, y)
    assert "resonances" in EVIDENCE_FEATURES and free["coef"][k] < -0.5
    assert held["coef"][k] == pytest.approx(0.0, abs=1e-6)
    assert all(held["coef"][FEATURE_NAMES.index(n)] >= -1e-9 for n in EVIDENCE_FEATURES)
