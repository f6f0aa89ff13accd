"""`rattlediag config show`."""

from __future__ import annotations

import sys

import typer

from ._app import config_app


@config_app.command("show")
def config_show(
    no_comments: bool = typer.Option(False, "--no-comments", help="Print the keys without explanations."),
) -> None:
    """Print the embedded default configuration as TOML (a starting point for your own file)."""
    from .. import config

    sys.stdout.write(config.dumps(config.default(), comments=not no_comments))
