"""`rattlediag analyze` (placeholder until its issue lands)."""

from __future__ import annotations

import typer

from ._app import app


@app.command("analyze", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def analyze_cmd(ctx: typer.Context) -> None:
    """Not yet available."""
    typer.echo("rattlediag analyze: not yet available", err=True)
