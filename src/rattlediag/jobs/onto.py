"""`render --onto`: rattle simulated along a real recording's own speed history and added to it.

The recording's speed history is estimated as `analyze` does (or taken from the same speed
sources: a constant, an rpm or tacho channel, a CSV track).  The rattle is simulated piecewise
on segments of near-constant speed (at most ``max_segment_s`` long, speed spread within
``rel_tol``) with the impact model; each segment's impacts keep their phase in the firing cycle
and are placed on the recording's own crank angle, so the added rattle is locked to the
recording's firing through speed changes.  The impacts then go through the configured transfer
path (:func:`rattlediag.synthesis.render.render_impacts`) and are mixed at their predicted level
(the recording scaled by ``pa_per_unit``) or at ``rattle_level_dBA``.

:func:`rattle_along` is also the generator of the classifier's real-background training cases
(:mod:`rattlediag.testing.training`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..errors import ParameterError

__all__ = ["rattle_along", "OntoResult", "render_onto"]


def _segments(t: np.ndarray, r: np.ndarray, max_segment_s: float, rel_tol: float, min_segment_s: float = 0.25):
    """Split sample times into segments of near-constant speed: list of (i0, i1) index ranges."""
    out = []
    n = t.size
    i0 = 0
    while i0 < n:
        i1 = int(np.searchsorted(t, t[i0] + max_segment_s))
        i1 = max(i1, i0 + 1)
        while i1 - i0 > 1:
            seg = r[i0:i1]
            lo, hi = float(seg.min()), float(seg.max())
            if hi - lo <= rel_tol * 0.5 * (hi + lo) or t[i1 - 1] - t[i0] <= min_segment_s:
                break
            i1 = i0 + max(1, (i1 - i0) // 2)
        out.append((i0, i1))
        i0 = i1
    return out


def rattle_along(times_s, rpm, n: int, fs: float, cfg, *, model: str = "impact", phase_rad: float = 0.0,
                 max_segment_s: float = 2.0, rel_tol: float = 0.04, seed: int = 0):
    """Rattle sound pressure [Pa] simulated along a speed history.

    Parameters
    ----------
    times_s, rpm : array_like
        Speed history: times [s] (from the first sample of the recording) and speed [rpm].
    n : int
        Samples to produce.
    fs : float
        Sample rate [Hz].
    cfg : rattlediag.config.Config
        Configuration (engine layout, loose gear, transfer path).
    model : {"impact"}
        Model simulating each segment.
    phase_rad : float
        Firing-cycle phase of the model's forcing origin on the recording's crank angle [rad]
        (the recording carries no TDC reference, so any value is as good as another).
    max_segment_s : float
        Longest segment simulated at one speed [s].
    rel_tol : float
        Largest relative speed spread within a segment.
    seed : int
        Seed of the impact model's per-firing driver scatter (``[impact.scatter]``,
        docs/physics.md#driver-scatter): one cylinder pattern for the whole history, the cycle
        draws of segment ``i`` from stream ``i``.

    Returns
    -------
    p : ndarray, shape (n,)
        Rattle sound pressure at the listener [Pa].
    info : dict
        ``impacts`` (count), ``segments`` (count), ``rpm_mean``, ``regimes`` (regime -> seconds, of
        the periodic steady state), ``driver_scatter`` (what the driver assumed, None: periodic).
    """
    from ..analysis.rpm import RpmTrack, crank_angle_uniform
    from ..models.results import ImpactEvents
    from ..models.run import run as run_model
    from ..synthesis.render import render_impacts
    from ..synthesis.transfer import build_path

    if model != "impact":
        raise ParameterError(f"model={model!r}: render onto a recording supports the impact model only")
    if not (math.isfinite(fs) and fs > 0):
        raise ParameterError(f"fs={fs} must be > 0 [Hz]")
    t = np.asarray(times_s, dtype=float)
    r = np.asarray(rpm, dtype=float)
    if t.size == 0 or r.size != t.size or not np.all(np.isfinite(r)) or np.any(r <= 0):
        raise ParameterError("rpm must be a finite, positive speed history with one value per time")
    if t.size == 1:
        t, r = np.array([0.0, n / fs]), np.array([r[0], r[0]])
    track = RpmTrack(t, r, np.ones_like(r), "given")
    theta, _ = crank_angle_uniform(track, n, fs, with_rpm=False)
    e = cfg.engine
    fo = e.cylinders / (e.strokes / 2.0)
    phi = fo * theta  # firing phase of the recording [rad], increasing
    ts = np.arange(n) / fs
    rs = track.at(ts[:: max(1, int(fs * 0.01))])
    tsub = ts[:: max(1, int(fs * 0.01))]
    events = []
    total = 0
    regimes: dict = {}
    scat = None
    for iseg, (i0, i1) in enumerate(_segments(tsub, rs, max_segment_s, rel_tol)):
        a = float(tsub[i0])
        b = float(tsub[i1]) if i1 < tsub.size else n / fs
        if b - a <= 0:
            continue
        r_seg = float(np.mean(rs[i0:i1]))
        run = run_model(cfg, "impact", speed_rpm=r_seg, duration_s=b - a, scatter_seed=int(seed),
                        scatter_stream=iseg)
        if scat is None and run.details.get("scatter") is not None:
            s0 = run.details["scatter"]
            scat = {k: s0[k] for k in ("model", "amplitude_sd", "cylinder_sd", "timing_sd_deg", "firing_period_deg",
                                       "clip_sd", "seed", "cylinder_pattern")}
            scat["streams"] = "segment index"
        regimes[run.regime] = regimes.get(run.regime, 0.0) + (b - a)
        w = 2 * math.pi * fo * r_seg / 60.0  # model firing angular frequency
        k0 = int(math.floor(a * fs))
        phi_a = float(np.interp(a, ts, phi))
        base = 2 * math.pi * math.ceil((phi_a - phase_rad) / (2 * math.pi)) + phase_rad  # first cycle start >= a
        base -= 2 * math.pi  # allow the impacts of the cycle that straddles a
        for ev in run.events:
            if len(ev) == 0:
                continue
            phase_model = w * (np.asarray(ev.t_s, dtype=float) - run.t0_s)
            target = base + phase_model
            t_new = np.interp(target, phi[k0:], ts[k0:], left=np.nan, right=np.nan)
            keep = np.isfinite(t_new) & (t_new >= a) & (t_new < b)
            if not np.any(keep):
                continue
            sub = replace(ev, t_s=t_new[keep], flank=np.asarray(ev.flank)[keep],
                          speed_m_s=np.asarray(ev.speed_m_s)[keep], impulse_N_s=np.asarray(ev.impulse_N_s)[keep],
                          energy_J=np.asarray(ev.energy_J)[keep], sticks=np.asarray(ev.sticks)[keep],
                          t_start_s=a, duration_s=b - a)
            events.append(sub)
            total += int(keep.sum())
    if not events:
        return np.zeros(n), {"impacts": 0, "segments": 0, "rpm_mean": float(np.mean(r)), "regimes": regimes,
                             "driver_scatter": scat}
    path = build_path(cfg.transfer_path, fs=fs)
    p = render_impacts(events, path, fs=fs, duration_s=n / fs, t0_s=0.0)
    p = p[:n] if p.size >= n else np.pad(p, (0, n - p.size))
    assert isinstance(events[0], ImpactEvents)
    return p, {"impacts": total, "segments": len(events), "rpm_mean": float(np.mean(r)), "regimes": regimes,
               "driver_scatter": scat}


@dataclass(frozen=True, eq=False)
class OntoResult:
    """What `render --onto` wrote.

    Attributes
    ----------
    path : Path
        Output WAV (float, pascal: the recording times ``pa_per_unit`` plus the rattle).
    sidecar : dict
        The ``OUT.json`` document (``onto``, ``rpm_source``, ``impacts``, ``rattle_level_dBA``,
        ``recording_level_dBA`` and the parameters).
    """

    path: Path
    sidecar: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """The sidecar document."""
        return dict(self.sidecar)


def render_onto(recording, out, cfg=None, *, channel: int | str = 0, pa_per_unit: float | None = None,
                speed=None, rattle_level_dBA: float | None = None, model: str = "impact", seed: int = 0,
                sample_rate: float | None = None, force: bool = False) -> OntoResult:
    """Add rattle simulated along ``recording``'s own speed history to it (see the module docstring).

    Parameters
    ----------
    recording : str or Path
        The recording (any format `analyze` reads).
    out : str or Path
        Output WAV; its sidecar is ``OUT.json``.  An existing file needs ``force``.
    cfg : rattlediag.config.Config, optional
        Configuration (engine layout, loose gear, transfer path); default the embedded one.
    channel : int or str
        Channel whose speed is estimated and to which the rattle is added; the other channels are
        copied unchanged (times ``pa_per_unit``).
    pa_per_unit : float, optional
        Calibration of the recording [Pa per file unit] (default: the file's own, else 1.0).
    speed : rattlediag.analysis.pipeline.SpeedSource, optional
        Speed source as for `analyze` (default: estimated from the recording).
    rattle_level_dBA : float, optional
        A-weighted Leq of the added rattle [dB re 20 µPa]; default its predicted level (the
        model's impacts through the transfer path at the configured distance).
    model : {"impact"}
        Model simulating the impacts.
    seed : int
        Seed of the firing-cycle phase of the rattle on the recording and of the impact model's
        per-firing driver scatter (``[impact.scatter]``; the sidecar's ``driver_scatter``).
    sample_rate : float, optional
        Sample rate of CSV/NPZ recordings [Hz].
    force : bool
        Replace an existing ``out``.

    Returns
    -------
    OntoResult
    """
    from .. import config as config_mod
    from .._files import atomic_path, json_dumps
    from ..analysis.io import channel_index, open_signal
    from ..analysis.pipeline import EngineLayout, SpeedSource, analyze_source
    from ..levels import leq_db

    cfg = cfg or config_mod.default()
    outp = Path(out)
    if outp.suffix.lower() != ".wav":
        raise ParameterError(f"output={str(outp)!r} must be a .wav file")
    if outp.exists() and not force:
        raise ParameterError(f"output={str(outp)!r} exists: pass force=True to replace it")
    if Path(recording).resolve() == outp.resolve():
        raise ParameterError("output must not be the recording itself (inputs are never overwritten)")
    if rattle_level_dBA is not None and not math.isfinite(rattle_level_dBA):
        raise ParameterError(f"rattle_level_dBA={rattle_level_dBA} must be finite")
    src = open_signal(recording, sample_rate=sample_rate)
    ch = channel_index(src, channel)
    speed = speed or SpeedSource()
    layout = EngineLayout(cfg.engine.cylinders, cfg.engine.strokes, "config")
    res = analyze_source(src, channel=ch, pa_per_unit=pa_per_unit, speed=speed, layout=layout, with_orders=False)
    if res.track is None:
        raise ParameterError(f"{Path(recording).name}: no engine speed (silent recording)")
    fac = float(res.extra["pa_per_unit"])
    data = np.concatenate(list(src.blocks(list(range(src.n_channels)))), axis=1) * fac
    fs = src.fs
    n = data.shape[1]
    rng = np.random.default_rng(seed)
    p, info = rattle_along(res.track.times_s, res.track.rpm, n, fs, cfg, model=model,
                           phase_rad=float(rng.uniform(0, 2 * math.pi)), seed=int(seed))
    rec_dBA = float(leq_db(data[ch], fs, weighting="A"))
    if info["impacts"] and rattle_level_dBA is not None:
        cur = float(leq_db(p, fs, weighting="A"))
        p = p * 10 ** ((rattle_level_dBA - cur) / 20)
    lvl = float(leq_db(p, fs, weighting="A")) if info["impacts"] else None
    data[ch] = data[ch] + p
    import soundfile as sf

    side = {
        "onto": str(recording),
        "channel": ch,
        "sample_rate_Hz": fs,
        "channels": src.n_channels,
        "duration_s": n / fs,
        "rpm_source": res.track.source,
        "rpm": {k: v for k, v in res.to_dict()["rpm"].items()},
        "model": model,
        "impacts": int(info["impacts"]),
        "segments": int(info["segments"]),
        "rattle_level_dBA": lvl,
        "rattle_level_source": "given" if rattle_level_dBA is not None else "predicted",
        "recording_level_dBA": rec_dBA,
        "pa_per_unit": fac,
        "calibrated": bool(res.extra["calibrated"]),
        "seed": int(seed),
        "driver_scatter": info.get("driver_scatter"),
        # the background is a recording: its combustions are the real engine's, which the model does not know, so
        # only the driver scatters (docs/physics.md#shared-combustion)
        "shared_combustion": {"shared": False, "reason": "the background is a recording: its combustions are not "
                              "modelled, only the impact model's driver scatters"},
        "units": "Pa (float WAV: the recording times pa_per_unit, plus the rattle)",
        "warnings": [w for w in res.warnings if "rattle" not in w],
    }
    sc = outp.with_suffix(".json")
    with atomic_path(outp) as tmp:
        sf.write(str(tmp), data.T, int(round(fs)), subtype="FLOAT", format="WAV")
    with atomic_path(sc) as tmp:
        Path(tmp).write_text(json_dumps(side), encoding="utf-8")
    return OntoResult(path=outp, sidecar=side)
