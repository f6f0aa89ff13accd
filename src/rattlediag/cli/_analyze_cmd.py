"""`rattlediag analyze FILE...`: diagnostics of recorded or synthesised signals (thin layer over
:mod:`rattlediag.jobs.analyze`)."""

from __future__ import annotations

import re
from pathlib import Path
from typing import List, Optional

import typer

from ._app import JSON_HELP, OUT_HELP, app, emit_json, load_config, out_dir

_FLAGS = {
    "sample_rate": "--sample-rate", "fs": "--sample-rate", "channel": "--channel", "pa_per_unit": "--pa-per-unit",
    "rpm": "--rpm", "rpm_channel": "--rpm-channel", "rpm_scale": "--rpm-scale", "tacho_channel": "--tacho-channel",
    "pulses_per_rev": "--pulses-per-rev", "rpm_csv": "--rpm-csv", "rpm_range": "--rpm-range",
    "cylinders": "--cylinders", "strokes": "--strokes",
}
"""Parameter names of the analyze job -> the flags of this command (for error messages)."""


def _flagged(msg: str) -> str:
    for name, flag in _FLAGS.items():
        msg = re.sub(rf"(?<![\w.\-]){re.escape(name)}(?=[= ]|$)", flag, msg)
    return msg


def _parse_range(spec: str | None):
    from ..errors import ParameterError

    if spec is None:
        return None
    try:
        lo, hi = (float(v) for v in spec.split(":"))
    except ValueError:
        raise ParameterError(f"--rpm-range {spec!r} must be A:B (two speeds in rpm)") from None
    if not 0 < lo < hi:
        raise ParameterError(f"--rpm-range {spec!r} needs 0 < A < B [rpm]")
    return lo, hi


@app.command("analyze")
def analyze_cmd(
    files: List[Path] = typer.Argument(..., metavar="FILE...", help="WAV/FLAC/OGG (any rate and channels), CSV/NPZ vibration data, or folders of them."),
    channel: str = typer.Option("0", "--channel", help="Channel to analyse: index from 0, or a CSV column / NPZ key name."),
    pa_per_unit: Optional[float] = typer.Option(None, "--pa-per-unit", help="Calibration: Pa (or m/s^2) per file unit (default: the file's own calibration, else 1.0 and the levels are relative)."),
    sample_rate: Optional[float] = typer.Option(None, "--sample-rate", help="Sample rate [Hz] of CSV/NPZ data."),
    rpm: Optional[float] = typer.Option(None, "--rpm", help="Constant engine speed [rpm]."),
    rpm_channel: Optional[str] = typer.Option(None, "--rpm-channel", help="Channel whose value times --rpm-scale is rpm."),
    rpm_scale: Optional[float] = typer.Option(None, "--rpm-scale", help="rpm per unit of --rpm-channel."),
    tacho_channel: Optional[str] = typer.Option(None, "--tacho-channel", help="Pulse tacho channel."),
    pulses_per_rev: Optional[float] = typer.Option(None, "--pulses-per-rev", help="Tacho pulses per crank revolution."),
    rpm_csv: Optional[Path] = typer.Option(None, "--rpm-csv", help="Speed track CSV with columns t_s,rpm."),
    rpm_range: Optional[str] = typer.Option(None, "--rpm-range", help="Speeds A:B [rpm] searched by the speed estimator (default: analysis.min_rpm:max_rpm)."),
    cylinders: Optional[int] = typer.Option(None, "--cylinders", help="Number of cylinders (default: --config's [engine] table, else 4)."),
    strokes: Optional[int] = typer.Option(None, "--strokes", help="4 (four-stroke) or 2 (two-stroke) (default: --config's [engine], else 4)."),
    orders: Optional[str] = typer.Option(
        None, "--orders", help="Orders extracted by the Vold-Kalman filter, e.g. '2,4' (default: firing order and double)."),
    vk_bandwidth: Optional[float] = typer.Option(
        None, "--vk-bandwidth", help="Vold-Kalman bandwidth [orders] (default: analysis.vk_bandwidth_orders, 0.25)."),
    vk_bandwidth_hz: Optional[float] = typer.Option(
        None, "--vk-bandwidth-hz", help="Constant Vold-Kalman bandwidth [Hz] instead of --vk-bandwidth [orders]."),
    loudness: bool = typer.Option(
        False, "--loudness", help="Add the ISO 532-1 loudness [sone] of the first analysis.loudness_span_s seconds (slower)."),
    a_weighted: bool = typer.Option(False, "--a-weighted", help="A-weight the spectrogram plots."),
    config_file: Optional[Path] = typer.Option(None, "--config", help="TOML file: its [analysis] table sets FFT sizes, impact band and rpm range, its [engine] table cylinders and strokes."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP + " Several files: {\"files\": [...]}."),
    out: Optional[Path] = typer.Option(None, "--out", help=OUT_HELP + " PNG plots and rpm_track.csv, order_spectrum.csv, spl_time.csv, third_octave.csv, analysis.json; several files: one subfolder each plus summary.csv."),
) -> None:
    """Diagnose recordings: levels, engine speed, orders, impulsiveness and rattle.

    The speed comes from one of --rpm, --rpm-channel/--rpm-scale,
    --tacho-channel/--pulses-per-rev, --rpm-csv, or (none given) is estimated
    from the signal.  Rattle is judged from impacts in the housing-resonance
    band (analysis.band_low_Hz..band_high_Hz), or, with a reliable speed, in the
    lower band 250-1600 Hz when most firing periods hold impacts there that do
    not repeat as combustion does and have an impulse's shape (impacts through
    a shaft/bearing stage): neutral
    gear rattle hits in most firing periods at fixed crank-angle phases; sparse, unlocked or
    non-engine-periodic impulses are not rattle.  Severity 0 = none, 1..10 =
    just detectable..dominant.  Several files or folders run in one process;
    a file that fails is reported and the others still run (exit 2).
    """
    from ..errors import ParameterError, RattleDiagError

    try:
        _run(files, channel, pa_per_unit, sample_rate, rpm, rpm_channel, rpm_scale, tacho_channel, pulses_per_rev,
             rpm_csv, rpm_range, cylinders, strokes, orders, vk_bandwidth, vk_bandwidth_hz, loudness, a_weighted,
             config_file, as_json, out)
    except ParameterError as exc:
        raise type(exc)(_flagged(str(exc))) from None
    except RattleDiagError as exc:
        raise type(exc)(_flagged(str(exc))) from None


def _run(files, channel, pa_per_unit, sample_rate, rpm, rpm_channel, rpm_scale, tacho_channel, pulses_per_rev,
         rpm_csv, rpm_range, cylinders, strokes, orders, vk_bandwidth, vk_bandwidth_hz, loudness, a_weighted,
         config_file, as_json, out) -> None:
    from .._files import register_input, write_csv, write_json
    from ..errors import ParameterError

    if vk_bandwidth is not None and vk_bandwidth_hz is not None:
        raise ParameterError("give --vk-bandwidth [orders] or --vk-bandwidth-hz, not both")
    if vk_bandwidth_hz is not None and not vk_bandwidth_hz > 0:
        raise ParameterError(f"--vk-bandwidth-hz={vk_bandwidth_hz:g} must be > 0 [Hz]")
    if vk_bandwidth is not None and not vk_bandwidth > 0:
        raise ParameterError(f"--vk-bandwidth={vk_bandwidth:g} must be > 0 [orders]")
    vk_orders = None
    if orders:
        try:
            vk_orders = tuple(float(s) for s in orders.split(",") if s.strip())
        except ValueError:
            raise ParameterError(f"--orders {orders!r} must be numbers separated by commas") from None
        if not vk_orders or any(o <= 0 for o in vk_orders):
            raise ParameterError(f"--orders {orders!r} must be positive orders")
    rng = _parse_range(rpm_range)
    cfg = load_config(config_file)
    if rpm_csv is not None:
        register_input(rpm_csv)

    from ..jobs.analyze import analyze, engine_layout, expand_inputs

    engine_layout(cylinders, strokes, cfg, config_file)  # validates --cylinders/--strokes before reading
    paths = expand_inputs(files)
    for p in paths:
        register_input(p)
    folder = out_dir(out)
    kw = dict(fs=sample_rate, channel=channel, pa_per_unit=pa_per_unit, rpm=rpm, rpm_channel=rpm_channel,
              rpm_scale=rpm_scale, tacho_channel=tacho_channel, pulses_per_rev=pulses_per_rev, rpm_csv=rpm_csv,
              rpm_range=rng, cylinders=cylinders, strokes=strokes, config=cfg, config_path=config_file,
              weighting="A" if a_weighted else "Z", orders=vk_orders, vk_bandwidth_orders=vk_bandwidth,
              vk_bandwidth_hz=vk_bandwidth_hz, loudness=loudness)
    single = len(files) == 1 and len(paths) == 1 and not Path(files[0]).is_dir()
    if single:
        res = analyze(paths[0], **kw)
        doc = res.to_dict()
        if folder is not None:
            _write_artefacts(res, doc, folder)
        if as_json:
            emit_json(doc)
        else:
            typer.echo(_long_summary(doc))
        return
    from ..errors import RattleDiagError
    from ..jobs.analyze import SUMMARY_COLUMNS, summary_row

    docs = []
    names: dict = {}
    for p in paths:
        try:
            res = analyze(p, **kw)
            doc = res.to_dict()
        except RattleDiagError as exc:
            res, doc = None, {"file": str(p), "error": _flagged(str(exc))}
        docs.append(doc)
        if folder is not None and res is not None:
            stem = p.stem
            k = names.get(stem, 0)
            names[stem] = k + 1
            _write_artefacts(res, doc, folder / (stem if k == 0 else f"{stem}_{k + 1}"))
        if not as_json:
            typer.echo(_line(doc))
    if folder is not None:
        write_csv(folder / "summary.csv", SUMMARY_COLUMNS, [summary_row(d) for d in docs])
    if as_json:
        emit_json({"files": docs})
    failed = sum("error" in d for d in docs)
    if failed:
        typer.echo(f"error: {failed} of {len(docs)} files could not be analysed", err=True)
        raise typer.Exit(2)


def _write_artefacts(res, doc, folder: Path) -> None:
    from .._files import ensure_out_dir, write_csv, write_json
    from ..display.analysis import save_analysis_plots

    folder = ensure_out_dir(folder)
    a = res.analysis
    if a.track is not None:
        write_csv(folder / "rpm_track.csv", ["t_s", "rpm", "confidence"],
                  zip(a.track.times_s.tolist(), a.track.rpm.tolist(), a.track.confidence.tolist()))
    if a.order_spec is not None:
        write_csv(folder / "order_spectrum.csv", ["order", "level_dB"],
                  zip(a.order_spec.orders.tolist(), a.order_spec.level_db().tolist()))
    for o, (r, lv) in a.order_tracks.items():
        write_csv(folder / f"order_{o:g}_levels.csv", ["rpm", "level_dB"], zip(r.tolist(), lv.tolist()))
    lv = a.extra.get("levels")
    if lv:
        t, laf, las = lv["_track"]
        write_csv(folder / "spl_time.csv", ["t_s", "LAF", "LAS"], zip(t.tolist(), laf.tolist(), las.tolist()))
        to = lv["third_octave"]
        write_csv(folder / "third_octave.csv", ["f_Hz", "LZ_dB", "LA_dB"], zip(to["centres_Hz"], to["Z_dB"], to["A_dB"]))
    save_analysis_plots(a, folder)
    write_json(folder / "analysis.json", doc)


def _unc(doc) -> str:
    return "" if doc.get("calibrated") else " (uncalibrated)"


def _rattle_text(rat) -> str:
    free = ", speed-free evidence" if rat.get("evidence") == "speed_free" else ""
    if rat.get("lower_band"):
        lo, hi = rat["impact_band_Hz"]
        free += f", impacts in the lower band {lo:g}-{hi:g} Hz"
    if rat["detected"]:
        return (f"YES (probability {rat['probability']:.2f}, confidence {rat['confidence']:.2f}, severity "
                f"{rat['severity']}, {rat['impacts_per_s']:.1f} impacts/s, {rat['regime']}{free})")
    return f"no (probability {rat['probability']:.2f}, confidence {rat['confidence']:.2f}, {rat.get('reason')}{free})"


def _line(doc: dict) -> str:
    """One summary line of a file in a batch."""
    name = Path(doc["file"]).name
    if "error" in doc:
        return f"{name}: error: {doc['error']}"
    r = doc["rpm"]
    sp = "n/a" if r.get("median") is None else f"{r['median']:.0f} rpm ({r['source']}{'' if r.get('reliable') else ', unreliable'})"
    return (f"{name}: {doc['duration_s']:.1f} s, {_f(doc['level_dBA'])} dB(A){_unc(doc)}, speed {sp}, rattle "
            f"{_rattle_text(doc['rattle'])}, {len(doc['warnings'])} warning(s)")


def _long_summary(doc: dict) -> str:
    r = doc["rpm"]
    unc = _unc(doc)
    lines = [
        f"{Path(doc['file']).name}: {doc['duration_s']:.2f} s at {doc['sample_rate_Hz']:g} Hz, channel {doc['channel']}",
        f"level {_f(doc['level_dB'])} dB{unc}, {_f(doc['level_dBA'])} dB(A){unc}"
        + (f", loudness {doc['loudness']['loudness_sone']:.1f} sone" if doc.get("loudness") else ""),
        f"speed ({r['source']}{'' if r.get('reliable') else ', not reliable'}): median {_f(r['median'], 0)} rpm, "
        f"{_f(r['min'], 0)}..{_f(r['max'], 0)} rpm; {r['cylinders']} cylinders, {r['strokes']}-stroke "
        f"({r['engine_source']})",
        "orders: " + (", ".join(f"{o['order']:g} ({o['level_dB']:.1f} dB)" for o in doc["orders"][:5]) or "n/a"),
        f"rattle: {_rattle_text(doc['rattle'])}",
    ]
    lines += [f"warning: {w}" for w in doc["warnings"]]
    return "\n".join(lines)


def _f(v, nd: int = 1) -> str:
    return "n/a" if v is None or v != v or v in (float("inf"), float("-inf")) else f"{v:.{nd}f}"
