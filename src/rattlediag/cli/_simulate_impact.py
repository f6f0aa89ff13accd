"""`simulate --model impact` (filled in by the impact-model issue)."""

from __future__ import annotations


def run_impact(**kw) -> None:
    import typer

    typer.echo("rattlediag simulate --model impact: not yet available", err=True)
