"""The render job: simulate an operating point and write its sound to a WAV [Pa] with a JSON sidecar.

The orchestration lives here (model run, transfer path, engine-noise mix, level meters, the
calibration for ``predicted_level_dBA``, the sidecar) so that :mod:`rattlediag.synthesis` stays a
signal chain that never calls up into prediction; :mod:`rattlediag.synthesis.wav` writes the
blocks.  The WAV and ``FILE.json`` are written to temporary files beside their targets and
renamed only when both are complete, so an error leaves nothing half-written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DataFileError, ParameterError

__all__ = ["LOUDNESS_SPAN_S", "RenderResult", "render", "write_render"]

LOUDNESS_SPAN_S = 5.0
"""Seconds at the start of a render whose loudness is computed on request."""


@dataclass(frozen=True, eq=False)
class RenderResult:
    """A render written to disk (``rattlediag render``).

    Attributes
    ----------
    path : Path
        The WAV [Pa, 32-bit float].
    sidecar_path : Path
        ``FILE.json`` beside it.
    sidecar : dict
        Its content: parameters, impact count, expected/predicted/rendered levels [dB re 20 µPa].
    """

    path: Path
    sidecar_path: Path
    sidecar: dict

    def to_dict(self) -> dict:
        """The JSON document ``rattlediag render --json`` prints (the sidecar)."""
        return dict(self.sidecar)


def render(path: str | Path, cfg=None, *, model: str | None = None, speed_rpm: float | None = None,
           duration_s: float | None = None, fs: float | None = None, engine_noise: bool | None = None,
           engine_noise_level_dBA: float | None = None, seed: int | None = None, calibration=None,
           loudness: bool = False, wav_format: str | None = None, force: bool = False,
           progress=None) -> RenderResult:
    """Synthesised rattle (and engine) sound: a float WAV in Pa with a JSON sidecar (the ``rattlediag render`` job).

    Parameters
    ----------
    path : str or Path
        Output ``.wav``; ``FILE.json`` is written beside it.
    cfg : rattlediag.config.Config, str, Path or None
        Configuration, a TOML file, or None for the embedded default.
    model : {'impact', 'driveline'}, optional
        Model driving the rendering (``render.model``).
    speed_rpm : float, optional
        Engine speed [rpm] (default ``engine.speed_rpm``).
    duration_s : float, optional
        Duration [s], in (0, 3600] (``render.duration_s``).
    fs : float, optional
        Sample rate [Hz], a whole number in [16000, 384000] (``render.sample_rate_Hz``).
    engine_noise : bool, optional
        Mix in engine noise (``render.engine_noise``); False renders the rattle alone, whose level
        is what :func:`rattlediag.predict` estimates.
    engine_noise_level_dBA : float, optional
        A-weighted engine-noise level [dB re 20 µPa] (``render.engine_noise_level_dBA``).
    seed : int, optional
        Seed of the engine noise and of the impact model's driver scatter, >= 0 (``render.seed``).
    calibration : rattlediag.prediction.Calibration, optional
        Mapping for ``predicted_level_dBA`` (default: the configuration's).
    loudness : bool
        Add the ISO 532-1 loudness [sone] of the first :data:`LOUDNESS_SPAN_S` s to the sidecar.
    wav_format : {'float', 'pcm24'}, optional
        WAV samples (``render.wav_format``): 32-bit float in Pa, or 24-bit PCM with the full scale
        ``pa_per_unit`` [Pa] given in the sidecar.
    force : bool
        Replace an existing file.
    progress : callable, optional
        ``progress(done_samples, total_samples)``.

    Returns
    -------
    RenderResult

    Examples
    --------
    >>> import rattlediag, tempfile, pathlib
    >>> with tempfile.TemporaryDirectory() as d:
    ...     r = rattlediag.render(pathlib.Path(d) / "idle.wav", duration_s=0.5, engine_noise=False)
    >>> r.sidecar["sample_rate_Hz"]
    48000.0
    """
    from .. import config
    from ..synthesis.wav import sidecar_path

    side = write_render(path, config.as_config(cfg), model=model, speed_rpm=speed_rpm, duration_s=duration_s, fs=fs,
                        engine_noise=engine_noise, engine_noise_level_dBA=engine_noise_level_dBA, seed=seed,
                        calibration=calibration, loudness=loudness, progress=progress, wav_format=wav_format,
                        force=force)
    return RenderResult(path=Path(path), sidecar_path=sidecar_path(path), sidecar=side)


def write_render(path: str | Path, cfg, *, model: str | None = None, speed_rpm: float | None = None,
                 duration_s: float | None = None, fs: float | None = None, engine_noise: bool | None = None,
                 engine_noise_level_dBA: float | None = None, seed: int | None = None, calibration=None,
                 loudness: bool = False, progress=None, block: int | None = None,
                 wav_format: str | None = None, force: bool = False) -> dict:
    """Simulate an operating point and write its sound to ``path`` (WAV) and ``FILE.json``.

    The options override the ``[render]`` keys of ``cfg`` and are validated there, once
    (a bad value raises :class:`~rattlediag.errors.ConfigError` naming the parameter).

    Parameters
    ----------
    path : str or Path
        Output ``.wav``.
    cfg : rattlediag.config.Config
        Configuration; ``[render]`` gives the defaults of the options below.
    model : {'impact', 'driveline'}, optional
        Model driving the rendering (``render.model``).
    speed_rpm : float, optional
        Engine speed [rpm] (default ``engine.speed_rpm``).
    duration_s : float, optional
        Duration [s], in (0, 3600] (``render.duration_s``).
    fs : float, optional
        Sample rate [Hz], a whole number in [16000, 384000] (``render.sample_rate_Hz``).
    engine_noise : bool, optional
        Mix in engine noise (``render.engine_noise``); without it the file holds the rattle
        alone, whose level is what ``predict`` estimates.
    engine_noise_level_dBA : float, optional
        A-weighted level of the engine noise [dB re 20 µPa] (``render.engine_noise_level_dBA``;
        0: the engine-noise model's own level at the operating point).
    seed : int, optional
        Seed of the engine noise and of the impact model's per-firing driver scatter, >= 0
        (``render.seed``; the scatter's sds are ``[impact.scatter]``, docs/physics.md#driver-scatter,
        recorded in the sidecar's ``driver_scatter``; ``regime`` is the periodic steady state's).  With
        ``render.shared_combustion`` the engine noise's firings take their draws from the driver's
        (docs/physics.md#shared-combustion; the sidecar's ``shared_combustion``).
    calibration : rattlediag.prediction.Calibration, optional
        Mapping used for ``predicted_level_dBA`` (default: the configuration's).
    loudness : bool
        Also compute the ISO 532-1 stationary loudness [sone] of the first
        :data:`LOUDNESS_SPAN_S` seconds (rattle alone and total); about 2 s of work per 5 s.
    progress : callable, optional
        ``progress(done_samples, total_samples)``.
    block : int, optional
        Samples per block.
    wav_format : {'float', 'pcm24'}, optional
        WAV samples (``render.wav_format``): 32-bit float in Pa, or 24-bit PCM whose full scale is
        the sidecar's ``pa_per_unit`` [Pa] (peak 1 dB below full scale). Either way the mix passes
        a streaming DC-blocking high-pass (:class:`rattlediag.synthesis.wav.DCBlocker`, 5 Hz) and
        its peak [Pa] is in the sidecar (``peak_Pa``).
    force : bool
        Replace an existing ``path`` (or its ``FILE.json``); without it an existing file is an error.

    Returns
    -------
    dict
        The sidecar written to ``FILE.json``.

    Raises
    ------
    ParameterError
        ``path`` exists and ``force`` is not set (``param`` names both), or a bad path.
    ConfigError
        An option out of its ``[render]`` key's range (``param`` names it).
    """
    from .. import __version__, config
    from .._files import atomic_path, json_dumps
    from ..levels import LeqMeter
    from ..prediction.calibration import calibration_from_config
    from ..prediction.level import rattle_levels
    from ..synthesis.render import DEFAULT_BLOCK, iter_blocks, pulse_duration_of
    from ..synthesis.transfer import build_path
    from ..synthesis.wav import DCBlocker, check_output_path, sidecar_path, write_wav_blocks

    for key, value, name in (("model", model, "model"), ("duration_s", duration_s, "duration_s"),
                             ("sample_rate_Hz", fs, "fs"), ("engine_noise", engine_noise, "engine_noise"),
                             ("engine_noise_level_dBA", engine_noise_level_dBA, "engine_noise_level_dBA"),
                             ("seed", seed, "seed"), ("wav_format", wav_format, "wav_format")):
        if value is not None:
            value = float(value) if key in ("duration_s", "sample_rate_Hz", "engine_noise_level_dBA") else value
            cfg = config.override(cfg, f"render.{key}", value, param=name)
    rc = cfg.render
    model, duration_s, fs = rc.model, rc.duration_s, rc.sample_rate_Hz
    engine_noise, lvl_eng, seed = rc.engine_noise, rc.engine_noise_level_dBA, rc.seed
    wav = check_output_path(path)
    side = sidecar_path(wav)
    if not force:
        for f in (wav, side):
            if f.exists():
                raise ParameterError(f"path {str(f)!r} exists; replacing it needs force", param=("path", "force"))
    block = DEFAULT_BLOCK if block is None else int(block)

    tpath = build_path(cfg.transfer_path, fs=fs)  # may raise on a bad measured path, before simulating
    run, eng, events, shared = _sources(cfg, speed_rpm)
    t0 = run.t0_s
    n_total = int(round(duration_s * fs))
    if eng is not None:
        lvl_eng = eng.spectrum.level_dBA
    rattle = iter_blocks(events, tpath, fs=fs, duration_s=duration_s, t0_s=t0, block=block)
    meter_r, meter_t = LeqMeter(fs), LeqMeter(fs)
    cal = calibration if calibration is not None else calibration_from_config(cfg)
    # the rattle's level from the same impulses through the same path (closed form per impact), and what
    # predict says with the calibration in use (the same number unless fitted constants are configured)
    exp = rattle_levels(cfg, events, t0_s=t0, duration_s=duration_s, path=tpath)
    predicted = exp.level_dBA if cal.source == "physical" else cal.level_dBA(exp.rattle_power_W)
    n_imp = int(sum(int(np.sum((ev.t_s >= t0) & (ev.t_s < t0 + duration_s))) for ev in events))
    ev0 = events[0] if events else None
    tc = pulse_duration_of(ev0) if ev0 is not None and len(ev0) else None
    n_loud = int(min(n_total, round(LOUDNESS_SPAN_S * fs))) if loudness else 0
    keep_r: list[np.ndarray] = []
    keep_t: list[np.ndarray] = []

    dc = DCBlocker(fs)

    def mixed():
        done = 0
        for rb in rattle:
            x = dc(rb if eng is None else rb + eng.block(rb.size))
            if done < n_loud:
                keep_r.append(rb[: n_loud - done].copy())
                keep_t.append(x[: n_loud - done].copy())
            meter_r.add(rb)
            meter_t.add(x)
            yield x
            done += rb.size
            if progress is not None:
                progress(done, n_total)

    with atomic_path(wav) as tmp_wav, atomic_path(side) as tmp_json:
        try:
            info = write_wav_blocks(tmp_wav, mixed(), fs=fs, fmt=rc.wav_format)
        except (OSError, RuntimeError) as exc:
            raise DataFileError(f"cannot write {str(wav)!r}: {exc}") from None
        loud = None
        if loudness:
            from ..levels import loudness_zwst

            pr_, pt_ = np.concatenate(keep_r), np.concatenate(keep_t)
            loud = {
                "method": "ISO 532-1 stationary (Zwicker), free field, via MOSQITO",
                "span_s": pr_.size / fs,
                "rattle_sone": loudness_zwst(pr_, fs)[0] if np.any(pr_) else 0.0,
                "total_sone": loudness_zwst(pt_, fs)[0] if np.any(pt_) else 0.0,
            }
        rz, ra = meter_r.level_dB(), meter_r.level_dBA()
        tz, ta = meter_t.level_dB(), meter_t.level_dBA()
        exp_total = None
        parts = [x for x in (exp.level_dBA, lvl_eng if eng is not None else None) if x is not None]
        if parts:
            exp_total = 10 * math.log10(sum(10 ** (x / 10) for x in parts))
        p_in = _housing_input_power(tpath, events, t0, duration_s)
        sidecar = {
            "file": wav.name,
            "format": ("WAV, 32-bit float, mono; sound pressure in Pa (a sample of 1.0 is 1 Pa)"
                       if info["format"] == "float" else
                       "WAV, 24-bit PCM, mono; sound pressure in Pa = sample value (full scale +-1) x pa_per_unit"),
            "wav_format": info["format"],
            "pa_per_unit": info["pa_per_unit"],
            "peak_Pa": info["peak_Pa"],
            "lsb_Pa": info["lsb_Pa"],
            "dc_filter": dc.describe(),
            "sample_rate_Hz": fs,
            "duration_s": duration_s,
            "samples": n_total,
            "t0_s": t0,
            "model": run.model,
            "speed_rpm": run.speed_rpm,
            "regime": run.regime,
            "gamma": run.gamma, "eta": run.eta, "C_M": run.C_M, "C_s": run.C_s,
            "restitution": run.restitution,
            "impacts": n_imp,
            "impacts_per_s": n_imp / duration_s,
            "rattle_power_W": exp.rattle_power_W,
            "impulse_rate_N2_s": exp.impulse_rate_N2_s,
            "contact_duration_s": tc,  # the force-pulse duration pi sqrt(m_eff / k_c) [s]
            # the modal path's radiated sound power W = 2 pi r^2 p^2 / (rho c) and its ratio to the dissipated P_R
            "radiated_power_W": _radiated_power(tpath, exp.level_dB),
            "radiated_over_dissipated": (None if not exp.rattle_power_W > 0 or _radiated_power(tpath, exp.level_dB) is None
                                         else _radiated_power(tpath, exp.level_dB) / exp.rattle_power_W),
            # the power the bearing forces put into the housing, (1/T) sum J_i^2 E_in(t_c), and its ratio to P_R
            # (a consistent chain has radiated < housing input < dissipated; docs/physics.md#energy-consistency)
            "housing_input_power_W": p_in,
            "housing_input_over_dissipated": (None if not exp.rattle_power_W > 0 or p_in is None
                                              else p_in / exp.rattle_power_W),
            "expected_level_dBA": exp.level_dBA,
            "expected_level_dB": exp.level_dB,
            "predicted_level_dBA": predicted,
            "calibration": cal.to_dict(),
            "engine_noise": None if eng is None else {**eng.describe(), "seed": seed,
                                                      "rattle_on_engine_crank": eng.speed_history is not None},
            # what the impact model's driver assumed: per-firing scatter (sds, seed, pattern) or None (periodic)
            "driver_scatter": (None if run.details.get("scatter") is None else
                               {**run.details["scatter"], "shares_engine_noise_combustions":
                                bool(shared is not None and shared[1]["shared"])}),
            # whether the driver's and the engine noise's firings are one combustion each (and how), or why not
            "shared_combustion": _shared_info(rc, shared),
            "expected_total_level_dBA": exp_total,
            "rendered_rattle_level_dBA": ra,
            "rendered_rattle_level_dB": rz,
            "rendered_level_dBA": ta,
            "rendered_level_dB": tz,
            "loudness": loud,
            "transfer_path": tpath.describe(),
            "parameters": {
                "gear": config.to_dict(cfg.gear),
                "transfer_path": config.to_dict(cfg.transfer_path),
                "engine": {"cylinders": cfg.engine.cylinders, "strokes": cfg.engine.strokes,
                           "speed_rpm": run.speed_rpm},
            },
            "rattlediag_version": __version__,
        }
        Path(tmp_json).write_text(json_dumps(sidecar) + "\n", encoding="utf-8")
    return sidecar


def _sources(cfg, speed_rpm):
    """What a render mixes, from ``cfg.render``: ``(run, engine noise or None, impacts on its crank, shared)``,
    ``shared`` as :func:`_shared_combustion` returns it (None: not asked for or no engine noise)."""
    from ..models.run import run as run_model
    from ..synthesis.engine_noise import EngineNoise, EngineScatter, engine_noise_for

    rc = cfg.render
    # the impact model's driver scatters from firing to firing as a real engine does ([impact.scatter],
    # docs/physics.md#driver-scatter), drawn from the render's seed; the regime stays the periodic one's
    run = run_model(cfg, rc.model, speed_rpm=speed_rpm, duration_s=rc.duration_s,
                    scatter_seed=rc.seed if rc.model == "impact" else None)
    if not rc.engine_noise:
        return run, None, run.events, None
    # the engine-noise model of the operating point, the same one predict compares the rattle with, with its
    # cycle-to-cycle scatter and governor wander; the rattle's impacts ride the same wandering crank, and each
    # firing is one combustion for the driver and the noise (docs/physics.md#shared-combustion)
    spec = engine_noise_for(cfg, speed_rpm=run.speed_rpm)
    escat = EngineScatter.from_config(rc)
    shared = _shared_combustion(cfg, run, spec, escat)
    eng = EngineNoise(spec, fs=rc.sample_rate_Hz, seed=rc.seed, t0_s=run.t0_s, scatter=escat,
                      shared=shared[0] if shared is not None and shared[1]["shared"] else None)
    return run, eng, _on_crank(run.events, eng.speed_history), shared


def _shared_combustion(cfg, run, spec, escat):
    """The combustions the engine noise shares with the impact model's driver (docs/physics.md#shared-combustion):
    ``(SharedCombustion, info)``, info saying what was assumed, ``info['shared']`` False with the reason when
    nothing is shared; None when ``render.shared_combustion`` is off."""
    from ..models.impact import scatter_normals
    from ..synthesis.engine_noise import SharedCombustion, forcing_cycle_offsets

    rc = cfg.render
    if not rc.shared_combustion:
        return None
    ds = run.details.get("scatter") if run.model == "impact" else None
    nf = int(cfg.engine.cylinders)
    offs = forcing_cycle_offsets(np.sort(np.mod(spec.firing_phases, 1.0)), nf) if spec.firing_phases else None
    why = None
    if ds is None:
        why = "the driver does not scatter (driveline model or [impact.scatter] sds all 0)"
    elif not escat.per_firing:
        why = "the engine noise does not scatter from firing to firing"
    elif offs is None:
        why = "the firings do not fall one to one on the driver's forcing cycles (uneven firing)"
    info = {"shared": why is None, "reason": why}
    if why is not None:
        return None, info
    seed, stream = ds["seed"], int(ds.get("stream", 0))
    seed = tuple(seed) if isinstance(seed, list) else int(seed)
    rho = float(rc.combustion_strength_correlation)
    info.update({
        "model": ("firing k is one combustion: its timing draw z_t,k shifts the driver's torque pulse by "
                  "timing_sd_deg z_t,k and the engine-noise burst by engine_timing_sd_deg z_t,k; its strength "
                  "draws are correlated (driver z_a,k, noise rho z_a,k + sqrt(1 - rho^2) z'_k), and so are the "
                  "cylinder patterns (cylinder_sd, engine_imbalance_sd)"),
        "timing_correlation": 1.0,
        "strength_correlation": rho,
        "driver_timing_sd_deg": float(cfg.impact.scatter.timing_sd_deg),
        "engine_timing_sd_deg": float(escat.timing_sd_deg),
        "forcing_cycle_of_firing": [int(v) for v in offs],
        "firing_phases": [float(v) for v in np.sort(np.mod(spec.firing_phases, 1.0))],
        "clip_sd": float(ds.get("clip_sd", 3.0)),
    })

    def normals(n, _c=nf, _s=seed, _st=stream):
        return scatter_normals(n, cylinders=_c, seed=_s, stream=_st)

    return SharedCombustion(normals, rho, info), info


def _shared_info(rc, shared):
    """The sidecar's ``shared_combustion``: what was shared, or why nothing was."""
    if shared is not None:
        return shared[1]
    if not rc.shared_combustion:
        return {"shared": False, "reason": "render.shared_combustion is off: independent draws"}
    return {"shared": False, "reason": "no engine noise mixed in"}


def _on_crank(events, history):
    """The impacts moved onto the wandering crank: an impact the model has at nominal crank angle theta
    happens when the engine of ``history`` (:class:`rattlediag.synthesis.engine_noise.SpeedHistory`) reaches
    theta (None: unchanged)."""
    import dataclasses

    if history is None:
        return events
    return [dataclasses.replace(ev, t_s=history.warp(ev.t_s)) for ev in events]


def _housing_input_power(path, events, t0, duration_s):
    """Power [W] the bearing forces of the impacts in the window put into the modal housing (None: measured path)."""
    from ..synthesis.render import pulse_duration_of
    from ..synthesis.transfer import ModalPath

    if not isinstance(path, ModalPath):
        return None
    total = 0.0
    for ev in events:
        sel = (ev.t_s >= t0) & (ev.t_s < t0 + duration_s)
        if np.any(sel):
            total += float(np.sum(np.asarray(ev.impulse_N_s)[sel] ** 2)) * path.input_energy(pulse_duration_of(ev))
    return total / duration_s


def _radiated_power(path, level_dB):
    """Sound power [W] radiated into the half space by the modal path for the Z level ``level_dB`` at its distance."""
    from ..synthesis.transfer import ModalPath
    from ..units import P_REF

    if not isinstance(path, ModalPath) or level_dB is None:
        return None
    p2 = P_REF**2 * 10.0 ** (level_dB / 10.0)
    return 2.0 * math.pi * path.distance_m**2 * p2 / path.rho_c
