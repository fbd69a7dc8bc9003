"""What every subcommand shares: error reporting, options, provenance."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Annotated

import typer

from handeye_cli.errors import HandeyeError

Seed = Annotated[int, typer.Option("--seed", help="Seed of every random draw (recorded in provenance).")]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress or summary on stderr.")]


@contextmanager
def stage_errors(stage: str) -> Iterator[None]:
    """Turn a HandeyeError into one stderr line and its exit code; anything else is a bug."""
    try:
        yield
    except HandeyeError as err:
        message = " ".join(str(err).split())  # one line, whatever the message held
        print(f"handeye {stage}: {message}", file=sys.stderr)
        raise typer.Exit(err.exit_code) from None


def log(message: str, quiet: bool = False) -> None:
    """Progress and summaries go to stderr, never into the artefact on stdout."""
    if not quiet:
        print(message, file=sys.stderr)


def check_output_path(path: Path) -> None:
    """Refuse an output whose directory is missing before any work is done (stdout is fine)."""
    from handeye_cli.errors import InputError

    if str(path) == "-":
        return
    parent = path.resolve().parent
    if not parent.is_dir():
        raise InputError(f"{path}: cannot write, directory '{parent}' does not exist")
