"""`rattlediag render` (placeholder until its issue lands)."""

from __future__ import annotations

import typer

from ._app import app


@app.command("render", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def render_cmd(ctx: typer.Context) -> None:
    """Not yet available."""
    typer.echo("rattlediag render: not yet available", err=True)
