"""One combustion per firing: the impact model's driver and the render's engine noise share their draws.

docs/physics.md#shared-combustion.  Firing k of the driver (its forcing cycle k, the crank angles from firing TDC k
on) must be the engine noise's firing whose combustion follows that TDC, on the same wandering crank; its timing
draw shifts both, its strength draws correlate with ``render.combustion_strength_correlation``.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from rattlediag import config
from rattlediag.errors import ParameterError
from rattlediag.jobs import render as render_job
from rattlediag.models import impact
from rattlediag.models.run import run as run_model
from rattlediag.synthesis.engine_noise import (
    EngineNoise, EngineScatter, SharedCombustion, engine_noise_spectrum, forcing_cycle_offsets,
)


def _cfg(**kv):
    c = config.default()
    for k, v in kv.items():
        c = config.replace(c, k.replace("__", "."), v)
    return c


def _timing_only(shared: bool, *, duration_s: float = 10.0, sd: float = 1.0):
    """A single-sided rattle that sticks on the drive flank before every impact (drag 0.06 N m at 800 rpm): the
    impacts of forcing cycle k are then the periodic run's moved by d_k exactly (the constant-shift solution, cycle by
    cycle), so a rattle impact's shift is its own firing's combustion shift.  Timing scatter only, equal sds, and a
    4x governor wander so that the crank warp is part of what is checked."""
    return _cfg(loose_gears__0__drag_torque_Nm=0.06, impact__scatter__amplitude_sd=0.0,
                impact__scatter__cylinder_sd=0.0, impact__scatter__timing_sd_deg=sd, render__engine_amplitude_sd=0.0,
                render__engine_imbalance_sd=0.0, render__engine_timing_sd_deg=sd, render__speed_wander_sd=4e-3,
                render__shared_combustion=shared, render__duration_s=duration_s, render__seed=7,
                render__sample_rate_Hz=16000.0, engine__speed_rpm=800.0)


def _firings(eng, u):
    """Nominal and actual crank positions [engine cycles] of every firing around crank positions ``u``, in order."""
    cs = np.arange(int(np.floor(u.min())) - 1, int(np.ceil(u.max())) + 2)
    actual, amp = eng.firing_crank_cycles(cs)
    nominal = cs[:, None] + eng.firing_phases[None, :]
    o = np.argsort(nominal.ravel())
    return nominal.ravel()[o], actual.ravel()[o], amp.ravel()[o]


def _rattle_and_burst_shifts(shared: bool):
    """Per forcing cycle: the shift [deg CA] of its first rattle impact (against the periodic driver) and of the
    combustion burst of the firing just before it, both on the engine's own (wandering) crank."""
    cfg = _timing_only(shared)
    run, eng, events, info = render_job._sources(cfg, None)
    nf = cfg.engine.cylinders
    deg = eng.spectrum_cycle_deg()
    u_imp = eng.crank_cycles(events[0].t_s)  # crank position of every rendered impact
    periodic = run_model(config.replace(cfg, "impact.scatter.timing_sd_deg", 0.0), "impact",
                         duration_s=cfg.render.duration_s)
    u0 = periodic.events[0].t_s * eng.f_cyc  # the steady crank of the unwarped, periodic impacts
    k_imp = np.floor(run.events[0].t_s * eng.f_cyc * nf).astype(int)
    k0 = np.floor(u0 * nf).astype(int)
    ks, i1 = np.unique(k_imp, return_index=True)
    ks0, i0 = np.unique(k0, return_index=True)
    _, a, b = np.intersect1d(ks, ks0, return_indices=True)
    ui = u_imp[i1[a]]
    s_imp = (ui - u0[i0[b]]) * deg
    nominal, actual, _ = _firings(eng, ui)
    j = np.searchsorted(nominal, ui) - 1  # the firing whose combustion comes last before the impact
    s_burst = (actual[j] - nominal[j]) * deg
    return s_imp, s_burst, info


def test_the_rattle_moves_with_its_own_firings_combustion_on_the_wandering_crank():
    s_imp, s_burst, info = _rattle_and_burst_shifts(True)
    assert info[1]["shared"] and s_imp.size > 200
    assert np.std(s_burst) > 0.5 and np.std(s_imp) > 0.5  # the draws do scatter (1 deg sd, clipped at 3)
    # one combustion: the impact of forcing cycle k moves with the burst of firing k, firing by firing
    assert np.corrcoef(s_imp, s_burst)[0, 1] > 0.999
    assert np.max(np.abs(s_imp - s_burst)) < 0.01  # deg CA (warp error ~1e-7 s)
    # independent draws: the same spreads, no correlation (within 4 standard errors), the rattle-minus-burst spread
    # is that of two independent shifts, sqrt(2) sd
    t_imp, t_burst, info_off = _rattle_and_burst_shifts(False)
    assert info_off is None  # render.shared_combustion off: nothing asked for
    n = t_imp.size
    assert abs(np.corrcoef(t_imp, t_burst)[0, 1]) < 4.0 / math.sqrt(n)
    assert np.std(t_imp - t_burst) == pytest.approx(math.sqrt(np.var(t_imp) + np.var(t_burst)), rel=0.25)
    # the rattle's own shifts are the same with or without sharing: the driver is not redrawn
    assert np.array_equal(s_imp, t_imp)


def _strength_case(rho: float, *, cycles: int = 1200, rpm: float = 800.0):
    """An engine noise sharing the driver's draws of seed 5, and the driver's scatter over the same firings."""
    ecfg = config.default().engine
    spec = engine_noise_spectrum(ecfg, speed_rpm=rpm)
    nf = ecfg.cylinders
    kw = dict(amplitude_sd=0.05, cylinder_sd=0.04, timing_sd_deg=1.0)
    normals = lambda n: impact.scatter_normals(n, cylinders=nf, seed=5)  # noqa: E731
    esc = EngineScatter(amplitude_sd=0.03, imbalance_sd=0.05, timing_sd_deg=0.7, wander_sd=1e-3)
    eng = EngineNoise(spec, fs=16000.0, seed=9, scatter=esc, shared=SharedCombustion(normals, rho))
    drv = impact.driver_scatter(nf * (cycles + 1), cylinders=nf, strokes=ecfg.strokes, seed=5, **kw)
    nominal, actual, amp = _firings(eng, np.array([0.0, cycles - 1.0]))
    keep = nominal >= 0
    nominal, actual, amp = nominal[keep], actual[keep], amp[keep]
    # the driver's forcing cycle k starts at firing TDC k (crank angle k x 180 deg); firing k's combustion is the burst
    # that follows that TDC within half a firing period (found from the crank positions, not from the code's map)
    k = np.floor(nominal * nf).astype(int)
    assert np.all((nominal * nf - k) < 0.5) and np.unique(k).size == k.size
    return eng, esc, drv, kw, k, nominal, actual, amp


def _slot(eng, nominal):
    """Index of each firing in the engine cycle's firing sequence, from its nominal crank position."""
    return np.argmin(np.abs(np.mod(nominal, 1.0)[:, None] - eng.firing_phases[None, :]), axis=1)


def _norm(eng, esc):
    """The amplitude normalisation of EngineNoise: sqrt(1 + mean(b^2) + amplitude_sd^2) (mean square one)."""
    b = eng.cylinder_factors - 1.0
    return math.sqrt(1.0 + float(np.mean(b * b)) + esc.amplitude_sd**2)


def test_with_full_correlation_the_noise_takes_the_drivers_draws_firing_by_firing():
    eng, esc, drv, kw, k, nominal, actual, amp = _strength_case(1.0)
    deg = eng.spectrum_cycle_deg()
    z_t_noise = (actual - nominal) * deg / esc.timing_sd_deg
    z_t_drv = np.degrees(drv.shift[k]) * (180.0 / 360.0) / kw["timing_sd_deg"]  # tau rad -> deg CA -> sd
    np.testing.assert_allclose(z_t_noise, z_t_drv, atol=1e-12)
    # strength: the cylinder pattern of the same cylinder and the cycle-to-cycle draw of the same firing
    pattern = np.asarray(drv.info["cylinder_pattern"])
    nf = pattern.size
    slot = _slot(eng, nominal)
    cf = eng.cylinder_factors
    # the cylinder firing at TDC k has the driver's pattern value c_(k mod N) and the noise's factor 1 + b
    np.testing.assert_allclose(cf[slot] - 1.0, esc.imbalance_sd / kw["cylinder_sd"] * pattern[np.mod(k, nf)],
                               atol=1e-12)
    a_drv = drv.gain[k] - 1.0 - pattern[np.mod(k, nf)]
    z_a_noise = (amp * _norm(eng, esc) - cf[slot]) / esc.amplitude_sd
    np.testing.assert_allclose(z_a_noise, a_drv / kw["amplitude_sd"], atol=1e-9)


@pytest.mark.parametrize("rho", [0.7, 0.0, -0.5])
def test_the_strength_correlation_is_the_configured_one_within_sampling_error(rho):
    eng, esc, drv, kw, k, nominal, actual, amp = _strength_case(rho)
    nf = eng.firing_phases.size
    slot = _slot(eng, nominal)
    a_noise = amp * _norm(eng, esc) - eng.cylinder_factors[slot]
    a_drv = drv.gain[k] - 1.0 - np.asarray(drv.info["cylinder_pattern"])[np.mod(k, nf)]
    n = k.size
    r = np.corrcoef(a_noise, a_drv)[0, 1]
    assert abs(r - rho) < 4.0 * (1.0 - rho * rho) / math.sqrt(n - 3) + 1e-3
    # the noise's own spread is kept whatever the correlation (unit-variance mixture)
    assert np.std(a_noise) == pytest.approx(esc.amplitude_sd, rel=0.1)
    # and the timing is one draw whatever rho
    z_t = (actual - nominal) * eng.spectrum_cycle_deg() / esc.timing_sd_deg
    np.testing.assert_allclose(z_t, np.degrees(drv.shift[k]) * 0.5 / kw["timing_sd_deg"], atol=1e-12)


def test_the_drivers_draws_do_not_depend_on_how_many_cycles_are_drawn():
    a = impact.scatter_normals(300, cylinders=4, seed=(3, 1), stream=2)
    b = impact.scatter_normals(5000, cylinders=4, seed=(3, 1), stream=2)
    assert np.array_equal(a["pattern"], b["pattern"])
    assert np.array_equal(a["timing"], b["timing"][:300]) and np.array_equal(a["amplitude"], b["amplitude"][:300])
    s = impact.driver_scatter(300, amplitude_sd=0.02, cylinder_sd=0.02, timing_sd_deg=0.5, seed=(3, 1), stream=2)
    np.testing.assert_array_equal(s.shift, a["timing"] * 0.5 * (2 * math.pi / 180.0))


def test_firings_map_one_to_one_onto_forcing_cycles_or_not_at_all():
    assert list(forcing_cycle_offsets([0.0017, 0.2517, 0.5017, 0.7517], 4)) == [0, 1, 2, 3]
    assert list(forcing_cycle_offsets([0.3, 0.65, 0.98], 3)) == [1, 2, 3]  # the last firing is the next cycle's 0
    assert forcing_cycle_offsets([0.0, 0.1, 0.5, 0.75], 4) is None  # two firings nearest one forcing cycle
    spec = engine_noise_spectrum(config.default().engine)
    import dataclasses

    odd = dataclasses.replace(spec, firing_phases=(0.0, 0.1, 0.5, 0.75))
    with pytest.raises(ParameterError, match="one to one"):
        EngineNoise(odd, fs=16000.0, shared=SharedCombustion(lambda n: impact.scatter_normals(n, cylinders=4)))
    with pytest.raises(ParameterError):
        SharedCombustion(lambda n: n, correlation=1.5)


def _samples(path):
    from rattlediag.analysis.io import read_signal

    return read_signal(path)[0]


def test_nothing_shared_leaves_the_render_sample_for_sample(tmp_path):
    def rend(name, **kv):
        cfg = _cfg(render__duration_s=1.0, render__sample_rate_Hz=16000.0, render__seed=4, **kv)
        w = tmp_path / f"{name}.wav"
        side = render_job.write_render(w, cfg)
        return _samples(w), side

    on, s_on = rend("on")
    off, s_off = rend("off", render__shared_combustion=False)
    assert s_on["shared_combustion"]["shared"] and not s_off["shared_combustion"]["shared"]
    assert s_on["driver_scatter"]["shares_engine_noise_combustions"]
    assert s_on["engine_noise"]["shares_driver_combustions"] and not s_off["engine_noise"]["shares_driver_combustions"]
    assert not np.array_equal(on, off)  # sharing changes the engine noise's draws...
    # ...and nothing else: the rattle alone is the same rattle (the driver is never redrawn)
    r_on, _ = rend("r_on", render__engine_noise=False)
    r_off, _ = rend("r_off", render__engine_noise=False, render__shared_combustion=False)
    assert np.array_equal(r_on, r_off)
    # nothing to share -> the independent render, bit for bit: a periodic driver, or an engine noise without
    # per-firing scatter
    zero_drv = dict(impact__scatter__amplitude_sd=0.0, impact__scatter__cylinder_sd=0.0,
                    impact__scatter__timing_sd_deg=0.0)
    a, sa = rend("zd_on", **zero_drv)
    b, _ = rend("zd_off", render__shared_combustion=False, **zero_drv)
    assert np.array_equal(a, b) and not sa["shared_combustion"]["shared"] and "driver" in sa["shared_combustion"]["reason"]
    zero_eng = dict(render__engine_amplitude_sd=0.0, render__engine_imbalance_sd=0.0, render__engine_timing_sd_deg=0.0)
    a, sa = rend("ze_on", **zero_eng)
    b, _ = rend("ze_off", render__shared_combustion=False, **zero_eng)
    assert np.array_equal(a, b) and not sa["shared_combustion"]["shared"]


@pytest.mark.parametrize("key,value", [("combustion_strength_correlation", 1.5),
                                       ("combustion_strength_correlation", -2.0),
                                       ("shared_combustion", '"yes"')])
def test_bad_shared_combustion_keys_exit_2(cli, tmp_path, key, value):
    p = tmp_path / "c.toml"
    p.write_text(f"[render]\n{key} = {value}\n", encoding="utf-8")
    r = cli("render", str(p), "-o", str(tmp_path / "x.wav"), "--duration", "0.2")
    assert r.exit_code == 2
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:") and f"render.{key}" in lines[0]
    assert not (tmp_path / "x.wav").exists()


def test_the_render_sidecar_says_what_was_shared(cli, tmp_path):
    out = tmp_path / "r.wav"
    r = cli("render", "-o", str(out), "--duration", "0.5", "--sample-rate", "16000", "--seed", "2")
    assert r.exit_code == 0, r.stderr
    side = json.loads(out.with_suffix(".json").read_text(encoding="utf-8"))
    sc = side["shared_combustion"]
    assert sc["shared"] and sc["timing_correlation"] == 1.0
    assert sc["strength_correlation"] == config.default().render.combustion_strength_correlation
    assert sc["forcing_cycle_of_firing"] == [0, 1, 2, 3]
    assert side["driver_scatter"]["shares_engine_noise_combustions"] is True
    out2 = tmp_path / "q.wav"
    r = cli("render", "-o", str(out2), "--duration", "0.5", "--sample-rate", "16000", "--no-engine-noise")
    side2 = json.loads(out2.with_suffix(".json").read_text(encoding="utf-8"))
    assert r.exit_code == 0 and side2["shared_combustion"]["shared"] is False
    assert side2["driver_scatter"]["shares_engine_noise_combustions"] is False
