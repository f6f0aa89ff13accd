"""Shared fixtures: seeded rng, the shared data folder, a CLI runner."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MPLBACKEND", "Agg")

REPO = Path(__file__).resolve().parents[1]
SHARED = REPO.parent / "shared"
REAL = SHARED / "data" / "real"
PHYSICS_REFERENCE = SHARED / "physics" / "REFERENCE.md"


# Tests that take 0.6 s or more each (``pytest -m "not slow" --durations=60`` on the 2-core team machine
# under load), marked ``slow`` here so that ``pytest -m "not slow"`` is the fast loop (under a minute)
# while plain ``pytest`` (CI, .ci/run) still runs everything. A test may instead carry
# ``@pytest.mark.slow`` itself; then delete its entry.
SLOW_TESTS = frozenset({
    "tests/test_analysis_cli.py::test_out_dir_artefacts",
    "tests/test_analysis_cli.py::test_output_never_overwrites_input",
    "tests/test_analysis_cli.py::test_vold_kalman_order_levels_csv_in_hz_bandwidth",
    "tests/test_analysis_levels.py::test_cli_levels_json_and_artefacts",
    "tests/test_analysis_real.py::test_ansys_runup_is_not_confident_rattle",
    "tests/test_driveline.py::test_agrees_with_the_impact_model_module[one-sided-sticking]",
    "tests/test_driveline.py::test_agrees_with_the_impact_model_module[paper-example]",
    "tests/test_driveline.py::test_clutch_regularisation_does_not_change_results",
    "tests/test_driveline.py::test_kernel_agrees_with_solve_ivp_hybrid_reference",
    "tests/test_driveline.py::test_regimes_change_as_the_engine_torque_grows",
    "tests/test_driveline.py::test_stalling_engine_is_a_solver_error_not_nan",
    "tests/test_driveline_cli.py::test_bad_input_exits_2_naming_the_parameter[stall]",
    "tests/test_driveline_cli.py::test_speed_and_restitution_flags",
    "tests/test_engine_cli.py::test_engine_out_writes_artefacts",
    "tests/test_engine_cli.py::test_engine_scatter_cli_half_orders",
    "tests/test_impact.py::test_given_equivalent_system_rigid_mass_response",
    "tests/test_impact.py::test_uneven_firing_gives_half_orders_and_a_two_cycle_driver",
    "tests/test_impact_properties.py::test_multi_harmonic_flights_are_consistent_and_stay_in_the_backlash",
    "tests/test_impact_reference.py::test_find_splits_multi_harmonic_against_dense_sampling",
    "tests/test_impact_twomass.py::test_rigid_limit_period_one_orbit",
    "tests/test_levels.py::test_time_varying_loudness_of_a_steady_tone",
    "tests/test_models_consistency.py::test_clutch_friction_gamma_eff_agrees[default]",
    "tests/test_models_consistency.py::test_linear_limit_gamma_eff_agrees[default-900.0]",
    "tests/test_models_consistency.py::test_linear_limit_gamma_eff_agrees[three_cylinder-700.0]",
    "tests/test_models_consistency.py::test_linear_limit_gamma_eff_agrees[three_cylinder-900.0]",
    "tests/test_predict.py::test_monte_carlo_over_the_combustion_scatter",
    "tests/test_predict.py::test_plots_carry_units",
    "tests/test_predict.py::test_predict_json_states_the_rattle_rule",
    "tests/test_predict.py::test_predict_on_a_local_dask_cluster",
    "tests/test_predict.py::test_predict_runs_with_no_arguments",
    "tests/test_predict.py::test_predict_speeds_and_out_folder",
    "tests/test_predict.py::test_predict_unreachable_scheduler",
    "tests/test_readme.py::test_readme_python_block_runs[block0]",
    "tests/test_readme.py::test_readme_python_block_runs[block1]",
    "tests/test_render.py::test_gamma_below_one_renders_exact_silence",
    "tests/test_render.py::test_loudness_in_the_sidecar",
    "tests/test_render.py::test_rattle_only_render_agrees_with_predict",
    "tests/test_render.py::test_render_over_an_existing_file_needs_force",
    "tests/test_render.py::test_render_through_a_measured_frf",
    "tests/test_render.py::test_round_trip_render_then_analyze",
    "tests/test_render.py::test_sidecar_expectation_matches_render_for_isolated_impacts",
    "tests/test_samples.py::test_sample_predicts_with_both_models[car_diesel_4cyl]",
    "tests/test_samples.py::test_sample_predicts_with_both_models[car_diesel_4cyl_trace]",
    "tests/test_samples.py::test_sample_predicts_with_both_models[three_cylinder]",
    "tests/test_samples.py::test_sample_predicts_with_both_models[truck_diesel_6cyl]",
    "tests/test_sound_physics.py::test_measured_frf_of_the_modal_path_gives_the_same_level",
    "tests/test_sound_physics.py::test_predict_agrees_with_render_without_engine_noise",
    "tests/test_sound_wav.py::test_pcm24_file_carries_pa_per_unit_and_matches_the_float_file",
    "tests/test_sound_wav.py::test_render_cli_format_flag_and_peak_on_stderr",
    "tests/test_sound_wav.py::test_render_has_no_dc_offset_and_reports_its_peak",
    "tests/test_sweep.py::test_backlash_moves_the_level_but_not_the_separation",
    "tests/test_sweep.py::test_cli_json_csv_and_pictures",
    "tests/test_sweep.py::test_dask_scheduler_gives_the_local_points",
    "tests/test_sweep.py::test_rank_alone_ranks_the_nvh_levers",
    "tests/test_sweep.py::test_reused_driver_matches_a_fresh_point",
    "tests/test_sweep.py::test_two_keys_make_a_product_grid_and_lines",
    "tests/test_sweep_runner.py::test_results_come_back_in_case_order_with_progress",
    "tests/test_sweep_runner.py::test_unreachable_scheduler_is_a_parameter_error",
})


def pytest_collection_modifyitems(config, items):
    """Mark the tests of :data:`SLOW_TESTS` ``slow``."""
    for item in items:
        if item.nodeid in SLOW_TESTS:
            item.add_marker(pytest.mark.slow)


@pytest.fixture
def rng():
    """A seeded random generator (tests are reproducible)."""
    return np.random.default_rng(12345)


@pytest.fixture(scope="session")
def load_script():
    """``load_script("benchmarks/calibrate_rpm.py")``: a script of the repository (benchmarks/, samples/) as a module."""
    import importlib.util

    def load(rel: str):
        f = REPO / rel
        spec = importlib.util.spec_from_file_location(f.stem, f)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    return load


@pytest.fixture
def real_data():
    """Folder of real recordings in ../shared/data/real; skips when absent."""
    if not REAL.is_dir():
        pytest.skip("../shared/data/real is absent")
    return REAL


class CLIResult:
    def __init__(self, code: int, out: str, err: str):
        self.exit_code = code
        self.stdout = out
        self.stderr = err

    def json(self):
        import json

        return json.loads(self.stdout)


@pytest.fixture
def cli(capsys):
    """Run the CLI in-process: ``cli("engine", "--json")`` -> CLIResult(exit_code, stdout, stderr)."""
    from rattlediag.cli import main

    def run(*args: str) -> CLIResult:
        capsys.readouterr()
        code = main([str(a) for a in args])
        cap = capsys.readouterr()
        return CLIResult(code, cap.out, cap.err)

    return run
