"""Running the CLI in-process, with stdout and stderr apart."""

from __future__ import annotations

from typer.testing import CliRunner

from handeye_cli.cli.app import app


def run_cli(args: list[str], input: bytes | None = None):
    """Invoke `handeye ARGS`; the result has exit_code, stdout, stderr (click >= 8.2 keeps them apart)."""
    return CliRunner().invoke(app, args, input=input, catch_exceptions=False)
