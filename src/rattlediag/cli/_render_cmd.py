"""`rattlediag render`: synthesised rattle (and engine) sound as a float WAV in Pa."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._app import CONFIG_ARG_HELP, JSON_HELP, app, emit_json, load_config, progress


@app.command("render")
def render_cmd(
    config_file: Optional[Path] = typer.Argument(None, metavar="[CONFIG]", help=CONFIG_ARG_HELP),
    output: Path = typer.Option(..., "-o", "--output", help="Output WAV (float, Pa); FILE.json is written beside it."),
    duration: Optional[float] = typer.Option(None, "--duration", help="Duration [s] (default: render.duration_s)."),
    sample_rate: Optional[float] = typer.Option(
        None, "--sample-rate", help="Sample rate [Hz], >= 16000 (default: render.sample_rate_Hz, 48000)."
    ),
    model: Optional[str] = typer.Option(None, "--model", help="impact | driveline (default: render.model)."),
    speed_rpm: Optional[float] = typer.Option(None, "--speed-rpm", help="Engine speed [rpm] (default: engine.speed_rpm)."),
    engine_noise: Optional[bool] = typer.Option(
        None, "--engine-noise/--no-engine-noise",
        help="Mix in engine noise (default: on). --no-engine-noise: the rattle alone, whose level predict estimates.",
    ),
    engine_level: Optional[float] = typer.Option(
        None, "--engine-noise-level-dba", help="A-weighted engine-noise level [dB] (default: render.engine_noise_level_dBA)."
    ),
    seed: Optional[int] = typer.Option(None, "--seed", help="Seed of the engine noise and the driver scatter (default: render.seed)."),
    loudness: bool = typer.Option(
        False, "--loudness", help="Add the ISO 532-1 loudness [sone] of the first 5 s to the sidecar (slower)."
    ),
    wav_format: Optional[str] = typer.Option(
        None, "--format", help="float (32-bit, 1.0 = 1 Pa; default) | pcm24 (24-bit, Pa per unit in the sidecar)."
    ),
    force: bool = typer.Option(False, "--force", help="Replace an existing output file (and its FILE.json)."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP + " (the sidecar)"),
    onto: Optional[Path] = typer.Option(
        None, "--onto", help="Add the rattle to this recording, simulated along its own speed history (see --rpm...)."),
    rattle_level: Optional[float] = typer.Option(
        None, "--rattle-level-dBA", help="--onto: A-weighted level of the added rattle [dB] (default: predicted)."),
    pa_per_unit: Optional[float] = typer.Option(None, "--pa-per-unit", help="--onto: Pa per unit of the recording."),
    channel: str = typer.Option("0", "--channel", help="--onto: channel of the recording the rattle is added to."),
    rpm: Optional[float] = typer.Option(None, "--rpm", help="--onto: constant speed [rpm] instead of the estimate."),
    rpm_channel: Optional[str] = typer.Option(None, "--rpm-channel", help="--onto: channel whose value x --rpm-scale is rpm."),
    rpm_scale: Optional[float] = typer.Option(None, "--rpm-scale", help="--onto: rpm per unit of --rpm-channel."),
    rpm_csv: Optional[Path] = typer.Option(None, "--rpm-csv", help="--onto: speed track CSV t_s,rpm."),
) -> None:
    """Synthesised rattle (and engine) sound: float WAV in Pa with a JSON sidecar; with --onto, rattle added
    to a real recording along its own speed history."""
    import sys

    cfg = load_config(config_file)
    if onto is not None:
        from ._onto_cmd import render_onto_cmd

        return render_onto_cmd(cfg, onto=onto, output=output, channel=channel, pa_per_unit=pa_per_unit,
                               rattle_level_dBA=rattle_level, rpm=rpm, rpm_channel=rpm_channel, rpm_scale=rpm_scale,
                               rpm_csv=rpm_csv, model=model, seed=seed, as_json=as_json)

    from .._files import register_input
    from ..jobs.render import write_render
    from ..synthesis.wav import check_output_path

    for p in (cfg.transfer_path.impulse_response_wav, cfg.transfer_path.frf_csv):
        if p:
            register_input(p)
    check_output_path(output)
    d = cfg.render.duration_s if duration is None else duration
    fs = cfg.render.sample_rate_Hz if sample_rate is None else sample_rate
    n = int(round(d * fs))
    with progress(n, "render", enabled=sys.stderr.isatty()) as bar:
        task = bar.add_task("render", total=n)
        side = write_render(
            output, cfg, model=model, speed_rpm=speed_rpm, duration_s=duration, fs=sample_rate,
            engine_noise=engine_noise, engine_noise_level_dBA=engine_level, seed=seed, loudness=loudness,
            progress=lambda done, tot: bar.update(task, completed=done), wav_format=wav_format, force=force,
        )
    typer.echo(
        f"peak {side['peak_Pa']:.4g} Pa"
        + (f" ({side['wav_format']}: {side['pa_per_unit']:.6g} Pa per unit sample value, full scale)"
           if side["wav_format"] != "float" else " (float WAV, 1.0 = 1 Pa: players clip above 1 Pa)"
           if side["peak_Pa"] > 1.0 else " (float WAV, 1.0 = 1 Pa)"),
        err=True,
    )
    if as_json:
        emit_json(side)
        return
    f = lambda x: "-" if x is None else f"{x:.1f}"  # noqa: E731
    eng = side["engine_noise"]
    typer.echo(
        f"wrote {output} and {Path(output).with_suffix('.json').name}: {side['duration_s']:g} s at "
        f"{side['sample_rate_Hz']:g} Hz, {side['model']} model at {side['speed_rpm']:g} rpm, "
        f"{side['impacts']} impacts ({side['regime']})"
    )
    typer.echo(
        f"rattle: expected {f(side['expected_level_dBA'])} dB(A), rendered {f(side['rendered_rattle_level_dBA'])} dB(A)"
        + ("" if eng is None else f"; engine noise {eng['level_dBA']:g} dB(A); total rendered "
                                   f"{f(side['rendered_level_dBA'])} dB(A)")
    )
    if side["loudness"] is not None:
        ld = side["loudness"]
        typer.echo(f"loudness (ISO 532-1, first {ld['span_s']:g} s): rattle {ld['rattle_sone']:.1f} sone, "
                   f"total {ld['total_sone']:.1f} sone")
