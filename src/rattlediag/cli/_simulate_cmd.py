"""`rattlediag simulate --model impact|driveline`: dispatch to the model's CLI module."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from ._app import CONFIG_ARG_HELP, JSON_HELP, OUT_HELP, app


@app.command("simulate")
def simulate_cmd(
    config_file: Optional[Path] = typer.Argument(None, metavar="[CONFIG]", help=CONFIG_ARG_HELP),
    model: str = typer.Option("impact", "--model", help="impact | driveline"),
    gamma: Optional[float] = typer.Option(None, "--gamma", help="Impact model: Gamma = m2 X1 omega^2 / R2."),
    eta: Optional[float] = typer.Option(None, "--eta", help="Impact model: eta = backlash / X1."),
    cm: Optional[float] = typer.Option(None, "--cm", help="Impact model: C_M = R2/(m2 omega^2 x_eta) (with --cs)."),
    cs: Optional[float] = typer.Option(None, "--cs", help="Impact model: C_s = x_eta / X1 (with --cm)."),
    restitution: Optional[float] = typer.Option(None, "--restitution", help="Coefficient of restitution e in [0, 1]."),
    cycles: Optional[int] = typer.Option(None, "--cycles", help="Impact model: forcing cycles simulated."),
    transient_cycles: Optional[int] = typer.Option(
        None, "--transient-cycles", help="Impact model: cycles discarded before events are reported."
    ),
    duration: Optional[float] = typer.Option(None, "--duration", help="Simulated time [s] after the transient (impact model with a CONFIG: whole forcing cycles covering it)."),
    speed_rpm: Optional[float] = typer.Option(None, "--speed-rpm", help="Engine speed [rpm] (overrides the config)."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
    out: Optional[Path] = typer.Option(None, "--out", help=OUT_HELP),
) -> None:
    """Time histories, impact events and the teeth-separation regime of one model."""
    from ..errors import ParameterError

    if model == "impact":
        from ._simulate_impact import run_impact

        run_impact(
            config_file=config_file, gamma=gamma, eta=eta, cm=cm, cs=cs, restitution=restitution,
            cycles=cycles, transient_cycles=transient_cycles, speed_rpm=speed_rpm,
            duration=duration, as_json=as_json, out=out,
        )
    elif model == "driveline":
        for flag, v in (("--gamma", gamma), ("--eta", eta), ("--cm", cm), ("--cs", cs), ("--cycles", cycles),
                        ("--transient-cycles", transient_cycles)):
            if v is not None:
                raise ParameterError(f"{flag} applies to --model impact only")
        from ._simulate_driveline import run_driveline

        run_driveline(
            config_file=config_file, duration=duration, speed_rpm=speed_rpm, restitution=restitution,
            as_json=as_json, out=out,
        )
    else:
        raise ParameterError(f"--model {model!r} is not known: use impact or driveline")
