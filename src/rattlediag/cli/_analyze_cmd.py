"""`rattlediag analyze FILE`: diagnostics of a recorded or synthesised signal (thin layer)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._app import JSON_HELP, OUT_HELP, app, emit_json, load_config, out_dir


@app.command("analyze")
def analyze_cmd(
    file: Path = typer.Argument(..., metavar="FILE", help="WAV/FLAC/OGG (any rate and channels), or CSV/NPZ vibration data."),
    channel: str = typer.Option("0", "--channel", help="Channel to analyse: index from 0, or a CSV column / NPZ key name."),
    pa_per_unit: float = typer.Option(1.0, "--pa-per-unit", help="Calibration: Pa (or m/s^2) per file unit."),
    sample_rate: Optional[float] = typer.Option(None, "--sample-rate", help="Sample rate [Hz] of CSV/NPZ data."),
    rpm: Optional[float] = typer.Option(None, "--rpm", help="Constant engine speed [rpm]."),
    rpm_channel: Optional[str] = typer.Option(None, "--rpm-channel", help="Channel whose value times --rpm-scale is rpm."),
    rpm_scale: Optional[float] = typer.Option(None, "--rpm-scale", help="rpm per unit of --rpm-channel."),
    tacho_channel: Optional[str] = typer.Option(None, "--tacho-channel", help="Pulse tacho channel."),
    pulses_per_rev: Optional[float] = typer.Option(None, "--pulses-per-rev", help="Tacho pulses per crank revolution."),
    rpm_csv: Optional[Path] = typer.Option(None, "--rpm-csv", help="Speed track CSV with columns t_s,rpm."),
    cylinders: int = typer.Option(4, "--cylinders", help="Number of cylinders."),
    strokes: int = typer.Option(4, "--strokes", help="4 (four-stroke) or 2 (two-stroke)."),
    orders: Optional[str] = typer.Option(
        None, "--orders", help="Orders extracted by the Vold-Kalman filter, e.g. '2,4' (default: firing order and double)."),
    vk_bandwidth: Optional[float] = typer.Option(
        None, "--vk-bandwidth", help="Vold-Kalman bandwidth [orders] (default: analysis.vk_bandwidth_orders, 0.25)."),
    vk_bandwidth_hz: Optional[float] = typer.Option(
        None, "--vk-bandwidth-hz", help="Constant Vold-Kalman bandwidth [Hz] instead of --vk-bandwidth [orders]."),
    loudness: bool = typer.Option(
        False, "--loudness", help="Add the ISO 532-1 loudness [sone] of the first analysis.loudness_span_s seconds (slower)."),
    a_weighted: bool = typer.Option(False, "--a-weighted", help="A-weight the spectrogram plots."),
    config_file: Optional[Path] = typer.Option(None, "--config", help="TOML file whose [analysis] table sets FFT sizes, impact band and rpm range."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
    out: Optional[Path] = typer.Option(None, "--out", help=OUT_HELP + " PNG plots and rpm_track.csv, order_spectrum.csv, spl_time.csv, third_octave.csv, analysis.json."),
) -> None:
    """Diagnose a recording: levels, engine speed, orders, impulsiveness and rattle.

    The speed comes from one of --rpm, --rpm-channel/--rpm-scale,
    --tacho-channel/--pulses-per-rev, --rpm-csv, or (none given) is estimated
    from the signal with a harmonic comb over the firing orders tracked by
    dynamic programming.  Rattle is judged from impacts in the housing-resonance
    band (analysis.band_low_Hz..band_high_Hz), their lock to the firing and the
    band's impulsiveness; severity 0 = none, 1..10 = just detectable..dominant.
    """
    import warnings

    from .._files import register_input, write_csv, write_json
    from ..errors import ParameterError, RattleDiagWarning

    if strokes not in (2, 4):
        raise ParameterError(f"--strokes={strokes} must be 4 or 2")
    if not 1 <= cylinders <= 24:
        raise ParameterError(f"--cylinders={cylinders} must be in 1..24")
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
    cfg = load_config(config_file)
    register_input(file)
    if rpm_csv is not None:
        register_input(rpm_csv)
    folder = out_dir(out)

    from ..analysis.io import open_signal
    from ..analysis.pipeline import SpeedSource, analyze_source

    speed = SpeedSource(rpm=rpm, rpm_channel=rpm_channel, rpm_scale=rpm_scale, tacho_channel=tacho_channel,
                        pulses_per_rev=pulses_per_rev, rpm_csv=str(rpm_csv) if rpm_csv is not None else None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RattleDiagWarning)
        src = open_signal(file, sample_rate=sample_rate)
        res = analyze_source(src, channel=channel, pa_per_unit=pa_per_unit, speed=speed, cylinders=cylinders,
                             strokes=strokes, acfg=cfg.analysis, weighting="A" if a_weighted else "Z",
                             orders_vk=vk_orders, vk_bandwidth_orders=vk_bandwidth, vk_bandwidth_hz=vk_bandwidth_hz,
                             loudness=loudness)
    doc = res.to_dict()
    doc["warnings"] = doc["warnings"] + [str(w.message) for w in caught if issubclass(w.category, RattleDiagWarning)]
    if folder is not None:
        from ..display.analysis import save_analysis_plots

        if res.track is not None:
            write_csv(folder / "rpm_track.csv", ["t_s", "rpm", "confidence"],
                      zip(res.track.times_s.tolist(), res.track.rpm.tolist(), res.track.confidence.tolist()))
        if res.order_spec is not None:
            write_csv(folder / "order_spectrum.csv", ["order", "level_dB"],
                      zip(res.order_spec.orders.tolist(), res.order_spec.level_db().tolist()))
        for o, (r, lv) in res.order_tracks.items():
            write_csv(folder / f"order_{o:g}_levels.csv", ["rpm", "level_dB"], zip(r.tolist(), lv.tolist()))
        lv = res.extra.get("levels")
        if lv:
            t, laf, las = lv["_track"]
            write_csv(folder / "spl_time.csv", ["t_s", "LAF", "LAS"], zip(t.tolist(), laf.tolist(), las.tolist()))
            to = lv["third_octave"]
            write_csv(folder / "third_octave.csv", ["f_Hz", "LZ_dB", "LA_dB"],
                      zip(to["centres_Hz"], to["Z_dB"], to["A_dB"]))
        save_analysis_plots(res, folder)
        write_json(folder / "analysis.json", doc)
    if as_json:
        emit_json(doc)
        return
    r = doc["rpm"]
    rat = doc["rattle"]
    lines = [
        f"{Path(doc['file']).name}: {doc['duration_s']:.2f} s at {doc['sample_rate_Hz']:g} Hz, channel {doc['channel']}",
        f"level {_f(doc['level_dB'])} dB, {_f(doc['level_dBA'])} dB(A)"
        + (f", loudness {doc['loudness']['loudness_sone']:.1f} sone" if doc.get("loudness") else ""),
        f"speed ({r['source']}): median {_f(r['median'], 0)} rpm, {_f(r['min'], 0)}..{_f(r['max'], 0)} rpm",
        "orders: " + ", ".join(f"{o['order']:g} ({o['level_dB']:.1f} dB)" for o in doc["orders"][:5]),
        f"rattle: {'YES' if rat['detected'] else 'no'} (confidence {rat['confidence']:.2f}, severity {rat['severity']}, "
        f"{rat['impacts_per_s']:.1f} impacts/s, {rat['regime']})",
    ]
    lines += [f"warning: {w}" for w in doc["warnings"]]
    typer.echo("\n".join(lines))


def _f(v, nd: int = 1) -> str:
    return "n/a" if v is None or v != v or v in (float("inf"), float("-inf")) else f"{v:.{nd}f}"
