"""What every subcommand shares: error reporting, options, provenance."""

from __future__ import annotations

import math
import os
import sys
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from enum import Enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn

import typer

from handeye_cli.errors import HandeyeError

if TYPE_CHECKING:
    from handeye_cli.core.board import BoardSpec


def _load_config(ctx: typer.Context, value: Path | None) -> Path | None:
    """``--config stage.yaml``: option values keyed by option name, as defaults (docs/pipeline.md)."""
    if value is None:
        return None

    from handeye_cli.errors import InputError
    from handeye_cli.io import yaml_codec

    try:
        doc = yaml_codec.load_any(value.read_bytes(), str(value))
    except OSError as err:
        _fail(f"{value}: cannot read the config ({err.strerror or err})")
    except InputError as err:
        _fail(f"cannot read the config: {' '.join(str(err).split())}")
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


def _fail(message: str) -> NoReturn:
    print(f"handeye: {message}", file=sys.stderr)
    raise typer.Exit(2)


Seed = Annotated[
    int, typer.Option("--seed", help="Seed of every random draw, 0 to 2**63-1 (recorded in provenance).")
]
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


#: Float options that may be negative (clock offsets, heights); every other one is a size,
#: a tolerance or a sigma, so must be >= 0. Every float option must be finite.
SIGNED_OPTIONS = frozenset(
    {"time_offset_ms", "target_height_mm", "target_z_in_base_mm", "camera_z_on_flange_mm"}
)
#: Inclusive bounds of integer options; others are counts in 0..INT_MAX.
INT_LIMITS: dict[str, tuple[int, int]] = {
    "seed": (0, 2**63 - 1),  # numpy seeds are non-negative; 64-bit so every codec carries it
    "jobs": (0, 1024),
    "candidates": (1, 10_000),  # measured: 10000 take 340 MB and ~1 min (400 by default)
    "dof": (4, 6),
}
INT_MAX = 2**31 - 1


def check_options(ctx: typer.Context) -> None:
    """Refuse option values no stage can use: NaN, infinite, a negative size, an absurd count.

    Raises
    ------
    InputError
        ``--name value: must be ...``, naming the option.
    """
    from handeye_cli.errors import InputError

    for p in ctx.command.params:
        value = ctx.params.get(p.name)
        flag = max(p.opts, key=len)
        if isinstance(value, float):
            if not math.isfinite(value):
                raise InputError(f"{flag} {value}: must be a finite number")
            if value < 0 and p.name not in SIGNED_OPTIONS:
                raise InputError(f"{flag} {value}: must not be negative")
        elif isinstance(value, int) and not isinstance(value, bool):
            lo, hi = INT_LIMITS.get(p.name, (0, INT_MAX))
            if not lo <= value <= hi:
                shown = value if len(str(value)) <= 30 else f"{str(value)[:12]}...({len(str(value))} digits)"
                raise InputError(f"{flag} {shown}: must be an integer from {lo} to {hi}")


def _real(path: Path) -> Path:
    return Path(os.path.realpath(path))


def _same(a: Path, b: Path) -> bool:
    try:
        if a.exists() and b.exists():
            return os.path.samefile(a, b)  # hard links too
    except OSError:
        pass
    return _real(a) == _real(b)


def check_paths(inputs: Iterable[Path | None], outputs: Iterable[Path | None]) -> None:
    """Refuse outputs that would destroy an input or each other, before anything is read.

    Every input must exist (so a missing file is named before any other
    complaint). An output may not be an input (as written, through ``./``, ``..``,
    a symlink or a hard link), lie inside an input folder (a recording), be a
    folder holding an input, or be another output of the same command. ``-``
    (stdin/stdout) is not a file and is skipped.

    Raises
    ------
    InputError
        Naming the output and the input it would overwrite.
    """
    from handeye_cli.errors import InputError

    ins = [Path(p) for p in inputs if p is not None and str(p) != "-"]
    outs = [Path(p) for p in outputs if p is not None and str(p) != "-"]
    for inp in ins:
        if not inp.exists():
            raise InputError(f"{inp}: no such file")
    for k, out in enumerate(outs):
        real_out = _real(out)
        for inp in ins:
            real_in = _real(inp)
            if _same(out, inp):
                raise InputError(
                    f"{out}: is the input {inp}; writing it would destroy the input (choose another -o)"
                )
            if inp.is_dir() and real_out.is_relative_to(real_in):
                raise InputError(f"{out}: is inside the input folder {inp}; write it elsewhere")
            if real_in.is_relative_to(real_out):
                raise InputError(f"{out}: holds the input {inp}; replacing it would destroy the input")
        for other in outs[:k]:
            if _same(out, other):
                raise InputError(f"{out}: is also {other}; each output of a command needs its own file")


def check_command(
    ctx: typer.Context, *, inputs: Iterable[Path | None] = (), outputs: Iterable[Path | None] = ()
) -> None:
    """The checks every command makes first: option values (:func:`check_options`), then paths
    (:func:`check_paths`); call it inside :func:`stage_errors` before reading anything."""
    check_options(ctx)
    check_paths(inputs, outputs)


def read_static_tf(path: Path) -> dict | list:
    """``--static-tf FILE``: fixed links ``{parent, child, translation_m, quat_xyzw}``, checked now.

    The links are checked as they are read (a list, or under ``transforms``; each pose valid),
    not when a recording first needs its tf tree, so a bad file is refused even when the
    recording carries its robot poses on a pose topic.

    Raises
    ------
    InputError
        Naming the file and the entry that is not a link.
    """
    from handeye_cli.errors import InputError
    from handeye_cli.io.artefact import read_bytes
    from handeye_cli.io.readers.tf import TfBuilder
    from handeye_cli.io.yaml_codec import load_any

    links = load_any(read_bytes(path), str(path))
    if not isinstance(links, dict | list):
        raise InputError(f"{path}: expected a list of {{parent, child, translation_m, quat_xyzw}}")
    TfBuilder(str(path)).add_static(links, name=str(path))
    return links


def read_board(path: Path) -> BoardSpec:
    """``--board FILE``: a board spec, or a scenario or recording naming one under ``board:``.

    Raises
    ------
    InputError
        Naming the file: bad YAML, not a mapping, or an invalid board.
    """
    from handeye_cli.convert import board_from_dict
    from handeye_cli.errors import InputError
    from handeye_cli.io.artefact import read_bytes
    from handeye_cli.io.yaml_codec import load_any

    spec = load_any(read_bytes(path), str(path))
    spec = spec.get("board", spec) if isinstance(spec, dict) else spec
    if not isinstance(spec, dict):
        raise InputError(f"{path}: expected a board mapping (type, squares_x, squares_y, square_mm, ...)")
    try:
        return board_from_dict(spec)
    except InputError as err:  # the board checks know no file name
        raise InputError(f"{path}: {err}") from err
