"""What every subcommand shares: error reporting, options, provenance."""

from __future__ import annotations

import sys
from collections.abc import Iterator
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from handeye_cli.errors import HandeyeError


def _load_config(ctx: typer.Context, value: Path | None) -> Path | None:
    """``--config stage.yaml``: option values keyed by option name, as defaults (style.md section 4)."""
    if value is None:
        return None
    import yaml

    try:
        doc = yaml.safe_load(value.read_bytes())
    except (OSError, yaml.YAMLError) as err:
        _fail(f"{value}: cannot read the config ({' '.join(str(err).split())})")
    if not isinstance(doc, dict):
        _fail(f"{value}: expected a mapping of option names to values")
    names = {p.name for p in ctx.command.params if p.param_type_name == "option"} - {"config"}
    defaults = {}
    for key, v in doc.items():
        name = str(key).replace("-", "_")
        if name not in names:
            known = ", ".join(sorted(n.replace("_", "-") for n in names))
            _fail(f"{value}: unknown option {key!r} (known: {known})")
        defaults[name] = v
    ctx.default_map = {**(ctx.default_map or {}), **defaults}
    return value


def _fail(message: str) -> None:
    print(f"handeye: {message}", file=sys.stderr)
    raise typer.Exit(2)


Seed = Annotated[int, typer.Option("--seed", help="Seed of every random draw (recorded in provenance).")]
Quiet = Annotated[bool, typer.Option("--quiet", "-q", help="No progress or summary on stderr.")]
ConfigFile = Annotated[
    Path | None,
    typer.Option(
        "--config",
        help="YAML of option values keyed by option name (provenance.parameters is one).",
        callback=_load_config,
        is_eager=True,
    ),
]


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


def _plain(value: object) -> object:
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, Path):
        return value.name if str(value) != "-" else "-"
    return value


def invocation(ctx: typer.Context, stage: str) -> tuple[list[str], dict]:
    """The command line, canonical, and every parameter by option name.

    The command line lists the arguments and the options whose value differs
    from the declared default, in declaration order, so it does not depend on
    how they were given (typed, reordered or from ``--config``); the
    parameters (all options but ``--config`` and ``--quiet``) are a config
    that ``--config`` reads back.
    """
    argv, params = [stage], {}
    for p in ctx.command.params:
        if p.name in ("config", "quiet"):
            continue
        value = _plain(ctx.params[p.name])
        if p.param_type_name == "argument":
            argv.append(str(value))
            continue
        if p.name != "output":
            params[p.name.replace("_", "-")] = value
        if value == _plain(p.default):
            continue
        flag = max(p.opts, key=len)
        if isinstance(value, bool) and p.secondary_opts:
            argv.append(flag if value else max(p.secondary_opts, key=len))
        elif isinstance(value, bool):
            argv.extend([flag] if value else [])
        elif isinstance(value, list):
            for item in value:
                argv.extend([flag, str(item)])
        elif value is not None:
            argv.extend([flag, str(value)])
    return argv, params
