"""render -> analyze round trips through the CLI: the simulator's rattle is found, none in engine noise alone."""

from __future__ import annotations

import json

import numpy as np

import pytest

RATTLE = """
[[loose_gears]]
name = "3rd"
drag_torque_Nm = 0.01
"""  # low drag: Gamma well above 1 at idle, audible rattle whatever the shipped defaults are

DIRECT = """
[transfer_path]
bearing_frequency_Hz = 0.0
"""  # the direct path: the impulses drive the housing modes at the bearing, whose ringing (1-6 kHz) dominates.
# The verdict (issue 12) was trained on such spectra; the default's gear-shaft-bearing stage (450 Hz) moves the
# rattle's spectrum under 1.6 kHz, where the model overstates it (docs/physics.md#energy-consistency), and the
# detector does not find that rattle yet (left for the verdict's training): this round trip checks render ->
# analyze on the spectrum the detector knows.

NO_RATTLE = """
[[loose_gears]]
name = "3rd"
drag_torque_Nm = 5.0
"""  # drag far above the inertia force: Gamma < 1, the gear never leaves the drive flank


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    from rattlediag.cli import main

    from rattlediag import config, prediction

    d = tmp_path_factory.mktemp("rt")
    (d / "norattle.toml").write_text(NO_RATTLE)
    (d / "direct.toml").write_text(DIRECT)
    # the rattle files get an engine 1 dB above the predicted rattle level, where the rattle is audible
    pred = {p.speed_rpm: p.level_dBA for p in prediction.predict(config.loads(DIRECT), speeds_rpm=[750.0, 800.0],
                                                                 n_jobs=1).points}
    eng = lambda rpm: [str(d / "direct.toml"), "--engine-noise-level-dba", f"{pred[rpm] + 1.0:.1f}"]  # noqa: E731
    files = {}
    for name, extra in (("rattle", eng(800.0)), ("quiet", [str(d / "norattle.toml")]),
                        ("rattle750", ["--speed-rpm", "750", "--seed", "4", *eng(750.0)])):
        out = d / f"{name}.wav"
        code = main(["render", *extra, "-o", str(out), "--duration", "4", "--sample-rate", "16000"])
        assert code == 0
        files[name] = (out, json.loads(out.with_suffix(".json").read_text()))
    return files


@pytest.mark.parametrize("name", ["rattle", "rattle750"])
def test_rendered_rattle_is_found(cli, rendered, name):
    wav, side = rendered[name]
    assert side["impacts"] > 0
    # precondition: the rattle is audible next to the engine noise (within 6 dB(A) of it)
    assert side["rendered_rattle_level_dBA"] > side["engine_noise"]["level_dBA"] - 6.0
    r = cli("analyze", wav, "--json")
    assert r.exit_code == 0, r.stderr
    doc = r.json()
    assert doc["rattle"]["detected"] is True
    assert doc["rattle"]["severity"] >= 1
    assert doc["rpm"]["median"] == pytest.approx(side["speed_rpm"], rel=0.01)  # tacholess, 1 %
    # the detector counts impacts that stand out; the simulator also lists chatter micro-impacts
    assert 0 < doc["rattle"]["impacts_per_s"] <= side["impacts_per_s"]
    # streamed blockwise A-weighting against the levels module on the whole record: 0.05 dB
    import soundfile as sf

    from rattlediag.levels import leq_db

    x, fs = sf.read(wav)
    assert doc["level_dBA"] == pytest.approx(leq_db(x, fs, weighting="A"), abs=0.05)


def test_engine_noise_alone_is_not_rattle(cli, rendered):
    wav, side = rendered["quiet"]
    assert side["impacts"] == 0
    r = cli("analyze", wav, "--json")
    assert r.exit_code == 0, r.stderr
    doc = r.json()
    assert doc["rattle"]["detected"] is False and doc["rattle"]["severity"] == 0
    assert doc["rpm"]["median"] == pytest.approx(side["speed_rpm"], rel=0.01)
    assert doc["orders"][0]["order"] == 2.0  # 4-cylinder four-stroke: firing order dominates



@pytest.mark.parametrize("model, rpm", [("impact", 777.0), ("driveline", 745.0)])
def test_rattle_alone_reads_its_speed_and_is_locked(cli, tmp_path, model, rpm):
    """Rattle rendered without engine noise: only the impact train carries the speed.  Its line spectrum is the
    firing comb plus the sidebands of the rattle's own slow modulation, which fall within a line width of the half
    and odd orders; the tacholess speed must come from the order lines themselves (docs/physics.md#tacholess-speed).
    A speed 0.5 % off drifts the crank-angle phase by half a firing period per 4 s phase chunk and the impacts
    read as not locked (main before the fix: impact 777 rpm -0.82 %, Rayleigh p = 0.55; driveline 745 rpm +0.24 %)."""
    wav = tmp_path / f"{model}.wav"
    r = cli("render", "-o", wav, "--model", model, "--speed-rpm", f"{rpm:g}", "--duration", "5", "--sample-rate",
            "16000", "--no-engine-noise")
    assert r.exit_code == 0, r.stderr
    side = json.loads(wav.with_suffix(".json").read_text())
    assert side["engine_noise"] is None and side["impacts"] > 0 and side["speed_rpm"] == rpm
    r = cli("analyze", wav, "--json")
    assert r.exit_code == 0, r.stderr
    doc = r.json()
    assert doc["rpm"]["source"] == "estimated" and doc["rpm"]["reliable"] is True
    assert doc["rpm"]["median"] == pytest.approx(side["speed_rpm"], rel=0.002)
    assert doc["impulsiveness"]["phase_locking_p"] < 1e-6  # impacts locked to the firing along the estimated angle
