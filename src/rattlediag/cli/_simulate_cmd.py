"""`rattlediag simulate` (placeholder until its issue lands)."""

from __future__ import annotations

import typer

from ._app import app


@app.command("simulate", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def simulate_cmd(ctx: typer.Context) -> None:
    """Not yet available."""
    typer.echo("rattlediag simulate: not yet available", err=True)
