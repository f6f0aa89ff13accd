"""`rattlediag calibrate` (placeholder until its issue lands)."""

from __future__ import annotations

import typer

from ._app import app


@app.command("calibrate", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def calibrate_cmd(ctx: typer.Context) -> None:
    """Not yet available."""
    typer.echo("rattlediag calibrate: not yet available", err=True)
