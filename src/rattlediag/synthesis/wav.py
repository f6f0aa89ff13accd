"""Render an operating point to a float WAV [Pa] with a JSON sidecar, streamed in blocks.

The WAV (32-bit float, mono, a sample of 1.0 is 1 Pa) and ``FILE.json`` are written to
temporary files beside their targets and renamed only when both are complete, so an error
leaves nothing half-written.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from ..errors import DataFileError, ParameterError

__all__ = ["MIN_SAMPLE_RATE_HZ", "MAX_SAMPLE_RATE_HZ", "MAX_DURATION_S", "LOUDNESS_SPAN_S", "check_output_path", "sidecar_path", "write_render"]

LOUDNESS_SPAN_S = 5.0
"""Seconds at the start of a render whose loudness is computed on request."""

MIN_SAMPLE_RATE_HZ = 16000.0
"""Lowest sample rate accepted for rendering [Hz] (housing modes up to 8 kHz)."""
MAX_SAMPLE_RATE_HZ = 384000.0
"""Highest sample rate accepted [Hz] (as ``render.sample_rate_Hz``)."""
MAX_DURATION_S = 3600.0
"""Longest render [s] (as ``render.duration_s``)."""


def sidecar_path(wav: str | Path) -> Path:
    """``FILE.json`` beside ``FILE.wav``.

    Parameters
    ----------
    wav : str or Path
        The WAV path.
    """
    return Path(wav).with_suffix(".json")


def check_output_path(wav: str | Path, *, flag: str = "-o") -> Path:
    """Validate an output WAV path before any work: suffix, folder (exists, writable), not an input.

    Parameters
    ----------
    wav : str or Path
        Output WAV path.
    flag : str
        Option name used in messages.

    Returns
    -------
    Path
    """
    from .._files import guard_not_input

    p = Path(wav)
    if p.suffix.lower() != ".wav":
        raise ParameterError(f"{flag} {str(p)!r} must end in .wav")
    if p.is_dir():
        raise DataFileError(f"{flag} {str(p)!r} is a directory")
    guard_not_input(p)
    guard_not_input(sidecar_path(p))
    d = p.resolve().parent
    if not d.is_dir():
        raise DataFileError(f"output folder {str(d)!r} does not exist")
    if not os.access(d, os.W_OK | os.X_OK):
        raise DataFileError(f"output folder {str(d)!r} is not writable")
    import tempfile

    try:  # a real probe: permissions alone do not tell (root, read-only mounts, /proc)
        fd, probe = tempfile.mkstemp(prefix=".rattlediag-probe.", dir=d)
    except OSError as exc:
        raise DataFileError(f"output folder {str(d)!r} is not writable: {exc.strerror}") from None
    os.close(fd)
    os.unlink(probe)
    return p


class _LevelMeter:
    """Leq (Z and A, A by the class-1 digital filter) accumulated over blocks."""

    def __init__(self, fs: float):
        from ..levels import a_weighting_sos

        self.sos = a_weighting_sos(fs)
        self.zi = np.zeros((self.sos.shape[0], 2))
        self.sz = self.sa = 0.0
        self.n = 0

    def add(self, x: np.ndarray) -> None:
        from scipy.signal import sosfilt

        y, self.zi = sosfilt(self.sos, x, zi=self.zi)
        self.sz += float(np.dot(x, x))
        self.sa += float(np.dot(y, y))
        self.n += x.size

    def levels(self) -> tuple[float | None, float | None]:
        from ..units import P_REF

        f = lambda s: 10 * math.log10(s / self.n / P_REF**2) if s > 0 and self.n else None  # noqa: E731
        return f(self.sz), f(self.sa)


def write_render(path: str | Path, cfg, *, model: str | None = None, speed_rpm: float | None = None,
                 duration_s: float | None = None, fs: float | None = None, engine_noise: bool | None = None,
                 engine_noise_level_dBA: float | None = None, seed: int | None = None, calibration=None,
                 loudness: bool = False, progress=None, block: int | None = None) -> dict:
    """Simulate an operating point and write its sound to ``path`` (WAV) and ``FILE.json``.

    Parameters
    ----------
    path : str or Path
        Output ``.wav``.
    cfg : rattlediag.config.Config
        Configuration; ``[render]`` gives the defaults of the options below.
    model : {'impact', 'driveline'}, optional
        Model driving the rendering.
    speed_rpm : float, optional
        Engine speed [rpm].
    duration_s : float, optional
        Duration [s] (> 0).
    fs : float, optional
        Sample rate [Hz], an integer >= 16 kHz.
    engine_noise : bool, optional
        Mix in engine noise; without it the file holds the rattle alone, whose level is what
        ``predict`` estimates.
    engine_noise_level_dBA : float, optional
        A-weighted level of the engine noise [dB].
    seed : int, optional
        Seed of the engine noise.
    calibration : rattlediag.prediction.Calibration, optional
        Mapping used for ``predicted_level_dBA`` (default: the configuration's).
    loudness : bool
        Also compute the ISO 532-1 stationary loudness [sone] of the first
        :data:`LOUDNESS_SPAN_S` seconds (rattle alone and total); about 2 s of work per 5 s.
    progress : callable, optional
        ``progress(done_samples, total_samples)``.
    block : int, optional
        Samples per block.

    Returns
    -------
    dict
        The sidecar written to ``FILE.json``.
    """
    from .. import __version__, config
    from .._files import atomic_path, json_dumps
    from ..prediction import calibration_from_config, run_model
    from .engine_noise import EngineNoise
    from .render import DEFAULT_BLOCK, expected_level, infer_restitution, iter_blocks
    from .transfer import build_path, contact_duration_s

    rc = cfg.render
    model = rc.model if model is None else model
    duration_s = rc.duration_s if duration_s is None else float(duration_s)
    fs = rc.sample_rate_Hz if fs is None else float(fs)
    engine_noise = rc.engine_noise if engine_noise is None else bool(engine_noise)
    lvl_eng = rc.engine_noise_level_dBA if engine_noise_level_dBA is None else float(engine_noise_level_dBA)
    seed = rc.seed if seed is None else int(seed)
    if not (math.isfinite(duration_s) and duration_s > 0):
        raise ParameterError(f"--duration={duration_s:g} must be > 0 s")
    if duration_s > MAX_DURATION_S:
        raise ParameterError(f"--duration={duration_s:g} s must be <= {MAX_DURATION_S:g} s")
    if not (math.isfinite(fs) and fs >= MIN_SAMPLE_RATE_HZ):
        raise ParameterError(f"--sample-rate={fs:g} Hz must be >= {MIN_SAMPLE_RATE_HZ:g} Hz")
    if fs > MAX_SAMPLE_RATE_HZ:
        raise ParameterError(f"--sample-rate={fs:g} Hz must be <= {MAX_SAMPLE_RATE_HZ:g} Hz")
    if abs(fs - round(fs)) > 1e-9:
        raise ParameterError(f"--sample-rate={fs:g} Hz must be a whole number of Hz for WAV")
    wav = check_output_path(path)
    side = sidecar_path(wav)
    block = DEFAULT_BLOCK if block is None else int(block)

    tpath = build_path(cfg.transfer_path, fs=fs)  # may raise on a bad measured path, before simulating
    run = run_model(cfg, model, speed_rpm=speed_rpm, duration_s=duration_s)
    t0 = run.t0_s
    n_total = int(round(duration_s * fs))
    rattle = iter_blocks(run.events, tpath, fs=fs, duration_s=duration_s, t0_s=t0, block=block)
    eng = None
    if engine_noise:
        e = cfg.engine
        eng = EngineNoise(speed_rpm=run.speed_rpm, cylinders=e.cylinders, strokes=e.strokes, fs=fs,
                          level_dBA=lvl_eng, seed=seed, t0_s=t0)
    meter_r, meter_t = _LevelMeter(fs), _LevelMeter(fs)
    exp = expected_level(run.events, tpath, t0_s=t0, duration_s=duration_s)
    cal = calibration if calibration is not None else calibration_from_config(cfg)
    ev0 = run.events[0] if run.events else None
    tc = (contact_duration_s(ev0.effective_mass_kg, ev0.contact_stiffness_N_per_m, infer_restitution(ev0))
          if ev0 is not None and len(ev0) else None)

    import soundfile as sf

    with atomic_path(wav) as tmp_wav, atomic_path(side) as tmp_json:
        try:
            with sf.SoundFile(str(tmp_wav), "w", samplerate=int(round(fs)), channels=1, subtype="FLOAT",
                              format="WAV") as fh:
                done = 0
                n_loud = int(min(n_total, round(LOUDNESS_SPAN_S * fs))) if loudness else 0
                keep_r, keep_t = [], []
                for rb in rattle:
                    x = rb if eng is None else rb + eng.block(rb.size)
                    if done < n_loud:
                        keep_r.append(rb[: n_loud - done].copy())
                        keep_t.append(x[: n_loud - done].copy())
                    meter_r.add(rb)
                    meter_t.add(x)
                    fh.write(x.astype(np.float32))
                    done += rb.size
                    if progress is not None:
                        progress(done, n_total)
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
        rz, ra = meter_r.levels()
        tz, ta = meter_t.levels()
        exp_total = None
        parts = [x for x in (exp["level_dBA"], lvl_eng if eng is not None else None) if x is not None]
        if parts:
            exp_total = 10 * math.log10(sum(10 ** (x / 10) for x in parts))
        sidecar = {
            "file": wav.name,
            "format": "WAV, 32-bit float, mono; sound pressure in Pa (a sample of 1.0 is 1 Pa)",
            "sample_rate_Hz": fs,
            "duration_s": duration_s,
            "samples": n_total,
            "t0_s": t0,
            "model": run.model,
            "speed_rpm": run.speed_rpm,
            "regime": run.regime,
            "gamma": run.gamma, "eta": run.eta, "C_M": run.C_M, "C_s": run.C_s,
            "restitution": run.restitution,
            "impacts": int(exp["impacts"]),
            "impacts_per_s": exp["impacts"] / duration_s,
            "rattle_power_W": exp["rattle_power_W"],
            "contact_duration_s": tc,
            "expected_level_dBA": exp["level_dBA"],
            "expected_level_dB": exp["level_dB"],
            "predicted_level_dBA": cal.level_dBA(exp["rattle_power_W"]),
            "calibration": cal.to_dict(),
            "engine_noise": None if eng is None else {**eng.describe(), "seed": seed},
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
