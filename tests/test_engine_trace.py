"""Measured pressure traces: round trip against the model, refusal of bad files."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from rattlediag import config
from rattlediag.engine import (
    CycleParams,
    Geometry,
    engine_torque,
    indicated_work,
    indicator_pressure,
    read_pressure_trace,
    write_pressure_trace,
)
from rattlediag.errors import DataFileError


@pytest.fixture
def model_trace(tmp_path):
    """The §4.2 model pressure written as a trace on the model's own 0.25 deg grid."""
    e = config.default().engine
    g, p = Geometry.from_config(e), CycleParams.from_config(e)
    psi = np.arange(2880) * (4 * np.pi / 2880)
    path = tmp_path / "trace.csv"
    write_pressure_trace(path, psi, indicator_pressure(psi, g, p))
    return e, path


def test_trace_round_trip_gives_model_torque(model_trace):
    e, path = model_trace
    model = engine_torque(e)
    traced = engine_torque(dataclasses.replace(e, pressure_trace_csv=str(path)))
    assert traced.source == str(path)
    # same grid, full-precision CSV: identical torque up to rounding [N m]
    np.testing.assert_allclose(traced.torque_Nm, model.torque_Nm, rtol=0, atol=1e-8)
    assert traced.period_rad == pytest.approx(math.pi)
    # indicated work from ∮p dV of the trace against the closed form (0.25 deg grid: O(h²) ~ 4e-6)
    w = indicated_work(Geometry.from_config(e), CycleParams.from_config(e))
    assert traced.indicated_work_J_per_cylinder == pytest.approx(w, rel=2e-5)
    assert traced.p_max_Pa == pytest.approx(model.p_max_Pa, rel=1e-12)


def test_coarser_trace_interpolates(tmp_path):
    e = config.default().engine
    g, p = Geometry.from_config(e), CycleParams.from_config(e)
    psi = np.radians(np.arange(0.0, 720.0 + 1e-9, 0.5))  # includes 720, dropped as duplicate of 0
    path = tmp_path / "half_deg.csv"
    write_pressure_trace(path, psi, indicator_pressure(psi, g, p))
    tr = read_pressure_trace(path)
    assert tr.theta_rad.size == 1440
    et = engine_torque(dataclasses.replace(e, pressure_trace_csv=str(path)))
    # linear interpolation of a 0.5 deg trace: mean torque within 0.1 % of W_i/π (4 cyl)
    assert et.mean_torque_Nm == pytest.approx(4 * indicated_work(g, p) / (4 * math.pi), rel=1e-3)


def _write(tmp_path, text, name="bad.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def _good_lines(step=1.0, stop=720.0):
    return [f"{a:g},{1.0 + 40 * math.exp(-((a - 360) / 30) ** 2):.6f}" for a in np.arange(0.0, stop, step)]


@pytest.mark.parametrize(
    "make, match",
    [
        (lambda: "angle,p\n0,1\n", r"line 1: expected the header"),
        (lambda: "crank_angle_deg,pressure_bar\n" + "\n".join(_good_lines()[:3]) + "\n3,1.0,7\n",
         r"line 5: expected 2 columns"),
        (lambda: "crank_angle_deg,pressure_bar\n0,1.0\n1,abc\n", r"line 3: not a number"),
        (lambda: "crank_angle_deg,pressure_bar\n0,1.0\n2,1.0\n1,1.0\n", r"line 4: crank_angle_deg=1 does not increase"),
        (lambda: "crank_angle_deg,pressure_bar\n0,1.0\n730,1.0\n", r"line 3: crank_angle_deg=730 is outside 0..720"),
        (lambda: "crank_angle_deg,pressure_bar\n0,1.0\n1,-2\n", r"line 3: pressure_bar=-2 must be an absolute"),
        (lambda: "crank_angle_deg,pressure_bar\n0,1.0\n1,nan\n", r"line 3: non-finite"),
        (lambda: "crank_angle_deg,pressure_bar\n" + "\n".join(_good_lines(stop=600.0)) + "\n",
         r"line 601: the trace does not cover the cycle 0..720 deg: it ends at 599"),
        (lambda: "crank_angle_deg,pressure_bar\n" + "\n".join(_good_lines()[:300] + _good_lines()[310:]) + "\n",
         r"line 302: gap of 11 deg before crank_angle_deg=310"),
        (lambda: "", r"empty file"),
        (lambda: "crank_angle_deg,pressure_bar\n0,1\n1,1\n", r"only 2 data lines"),
    ],
    ids=["header", "columns", "number", "order", "range", "negative", "nan", "short", "gap", "empty", "few"],
)
def test_bad_traces_are_refused_with_line(tmp_path, make, match):
    path = _write(tmp_path, make())
    with pytest.raises(DataFileError, match=match):
        read_pressure_trace(path)
    # the file name is in the message too
    with pytest.raises(DataFileError, match="bad.csv"):
        read_pressure_trace(path)


def test_missing_trace_file(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        read_pressure_trace(tmp_path / "nope.csv")


def test_comments_and_blank_lines_are_skipped(tmp_path):
    text = "# measured at idle\ncrank_angle_deg,pressure_bar\n\n" + "\n".join(_good_lines()) + "\n"
    tr = read_pressure_trace(_write(tmp_path, text, "ok.csv"))
    assert tr.theta_rad.size == 720
    assert tr.pressure(np.radians(360.0)) == pytest.approx(41e5, rel=1e-6)
    # periodic interpolation between the last sample (719 deg) and 720 = 0 deg
    assert tr.pressure(np.radians(719.5)) == pytest.approx(0.5 * (tr.pressure_Pa[-1] + tr.pressure_Pa[0]))


def test_two_stroke_trace_covers_360(tmp_path):
    text = "crank_angle_deg,pressure_bar\n" + "\n".join(_good_lines(stop=360.0)) + "\n"
    tr = read_pressure_trace(_write(tmp_path, text, "two.csv"), strokes=2)
    assert tr.cycle_rad == pytest.approx(2 * math.pi)
    with pytest.raises(DataFileError, match="does not cover the cycle 0..720"):
        read_pressure_trace(tmp_path / "two.csv", strokes=4)


def test_scatter_with_trace_warns_and_is_not_applied(model_trace):
    from rattlediag.engine import engine_report
    from rattlediag.errors import RattleDiagWarning

    e, path = model_trace
    v = dataclasses.replace(e.variation, n_expansion_sd=0.02)
    e = dataclasses.replace(e, pressure_trace_csv=str(path), variation=v)
    with pytest.warns(RattleDiagWarning, match="ignored with engine.pressure_trace_csv"):
        rep = engine_report(e)
    assert rep.random is None and rep.to_dict()["scatter"] == {"active": False}
