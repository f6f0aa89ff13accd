"""`simulate --model driveline` (filled in by the driveline issue)."""

from __future__ import annotations


def run_driveline(**kw) -> None:
    import typer

    typer.echo("rattlediag simulate --model driveline: not yet available", err=True)
