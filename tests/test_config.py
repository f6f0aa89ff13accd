"""Configuration: defaults, merge, validation, TOML round trip."""

from __future__ import annotations

import dataclasses

import pytest

from rattlediag import config
from rattlediag.errors import ConfigError, DataFileError


def test_default_is_four_cylinder_diesel_at_idle():
    cfg = config.default()
    assert cfg.engine.cylinders == 4
    assert cfg.engine.firing_order == (1, 3, 4, 2)
    assert 600 <= cfg.engine.speed_rpm <= 1000
    assert cfg.engine.fourier_terms == 16
    assert len(cfg.loose_gears) >= 1


def test_dump_load_roundtrip_is_identity():
    cfg = config.default()
    again = config.loads(config.dumps(cfg))
    assert again == cfg
    assert config.loads(config.dumps(cfg, comments=False)) == cfg


def test_merge_keeps_unset_keys(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[engine]\nspeed_rpm = 900\n[engine.variation]\nseed = 7\n")
    cfg = config.load(p)
    assert cfg.engine.speed_rpm == 900.0 and isinstance(cfg.engine.speed_rpm, float)
    assert cfg.engine.variation.seed == 7
    assert cfg.engine.bore_m == config.default().engine.bore_m
    assert cfg.clutch == config.default().clutch


@pytest.mark.parametrize(
    "text, match",
    [
        ("[engine]\nbogus = 1\n", r"unknown key 'engine.bogus'"),
        ("[nosuch]\nx = 1\n", r"unknown key 'nosuch'"),
        ("[engine.variation]\nfoo = 1\n", r"unknown key 'engine.variation.foo'"),
        ("[driveline]\nfoo = 1\n", r"unknown key 'driveline.foo'"),
        ("[clutch]\nfoo = 1\n", r"unknown key 'clutch.foo'"),
        ("[impact]\nfoo = 1\n", r"unknown key 'impact.foo'"),
        ("[transfer_path]\nfoo = 1\n", r"unknown key 'transfer_path.foo'"),
        ("[[transfer_path.modes]]\nfoo = 1\n", r"unknown key 'transfer_path.modes\[0\].foo'"),
        ("[render]\nfoo = 1\n", r"unknown key 'render.foo'"),
        ("[predict]\nfoo = 1\n", r"unknown key 'predict.foo'"),
        ("[calibration]\nfoo = 1\n", r"unknown key 'calibration.foo'"),
        ("[analysis]\nfoo = 1\n", r"unknown key 'analysis.foo'"),
        ("[[loose_gears]]\nfoo = 1\n", r"unknown key 'loose_gears\[0\].foo'"),
    ],
    ids=lambda v: v.split("\n")[0] if "\n" in v else None,
)
def test_unknown_keys_are_named(text, match):
    with pytest.raises(ConfigError, match=match):
        config.loads(text)


@pytest.mark.parametrize(
    "text, match",
    [
        ("[engine]\nbore_m = -0.1\n", r"engine.bore_m=-0.1 is out of range: must be > 0.01"),
        ("[engine]\nstrokes = 3\n", r"engine.strokes=3 is not allowed"),
        ("[engine]\nfiring_order = [1, 2, 2, 4]\n", r"engine.firing_order"),
        ("[engine]\ncylinders = 3\n", r"permutation of 1..3"),
        ("[engine]\ncylinders = 2.5\n", r"engine.cylinders must be a integer|engine.cylinders must be an? integer"),
        ("[engine]\nspeed_rpm = 'fast'\n", r"engine.speed_rpm must be a number"),
        ("[engine]\ninclude_inertia = 1\n", r"engine.include_inertia must be a boolean"),
        ("[engine]\nspeed_rpm = nan\n", r"engine.speed_rpm=nan must be finite"),
        ("[[loose_gears]]\nbacklash_m = 0\n", r"loose_gears\[0\].backlash_m=0.0 is out of range"),
        ("[[loose_gears]]\n[[loose_gears]]\nrestitution = 1.5\n", r"loose_gears\[1\].restitution=1.5"),
        ("[impact]\ncycles = 10\ntransient_cycles = 10\n", r"impact.transient_cycles=10 must be less"),
        ("[analysis]\nband_low_Hz = 9000\n", r"band_high_Hz"),
        ("[engine\n", r"invalid TOML"),
    ],
)
def test_bad_values_name_the_key(text, match):
    with pytest.raises(ConfigError, match=match):
        config.loads(text)


def test_missing_file_is_a_data_error(tmp_path):
    with pytest.raises(DataFileError, match="does not exist"):
        config.load(tmp_path / "nope.toml")


def test_relative_paths_resolve_against_the_config_folder(tmp_path):
    p = tmp_path / "sub" / "c.toml"
    p.parent.mkdir()
    p.write_text('[engine]\npressure_trace_csv = "trace.csv"\n')
    cfg = config.load(p)
    assert cfg.engine.pressure_trace_csv == str((p.parent / "trace.csv").resolve())


def test_replace_validates():
    cfg = config.replace(config.default(), "engine.speed_rpm", 900.0)
    assert cfg.engine.speed_rpm == 900.0
    cfg2 = config.replace(cfg, "loose_gears.0.backlash_m", 2e-4)
    assert cfg2.loose_gears[0].backlash_m == 2e-4
    with pytest.raises(ConfigError, match="speed_rpm"):
        config.replace(cfg, "engine.speed_rpm", -1.0)


def test_configs_are_frozen_and_hashable():
    cfg = config.default()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.engine.speed_rpm = 1.0  # type: ignore[misc]
    assert hash(cfg) == hash(config.default())
